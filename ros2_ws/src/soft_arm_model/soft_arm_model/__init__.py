"""soft_arm_model: the planar Cosserat-rod model (paper eq. (task representation 2D)), ROS-free.

    rod_params   RodParams, Damping, MAX_NODES; the scenario's rod: section (ROD, rod_from_dict)
    grid         the staggered arc-length grid, curvature and divergences
    rod          state (RodKinematics), strains, internal forces, accelerations, energy
    kernels      the accelerations compiled (numba), bit for bit rod.py's
    forcing      external loads
    statics      equilibria (solve_static) and the inputs that hold a centreline (hold_inputs)
    stability    the linearisation's top frequency and the explicit step's stability limit
    chambers     fluidic chambers (eq. actuator model) and the segment projection
    references   analytic solutions the simulator is verified against
Used by soft_arm_sim (the time stepper) and soft_arm_control (the controllers), which it imports
neither of.
"""
