# silicone_hanging with vacuum-capable chambers (Step 17 items 1, 2, 6 and 8): the same arm, its
# chambers driven from -60 kPa (vacuum) to 100 kPa gauge, through valves that slew at most
# 100 kPa/s (the law's commands stay below 48 kPa/s here), a 10 ms valve dead time and a 30 ms
# lag. Step 10's law leaves an 18.7 % floor here: the allocation splits each moment
# antagonistically and drops the target's stretch. This law designs both m_c and n_c* per segment
# (controller.physical.axial; the chambers realise the pair, allocation.n_c_mode: design) and
# takes the integral's rate from the controller's model before the run (preflight.design_k_i).
# Arm, damping and its sources: silicone_hanging.yaml. docs/physical_control.md has the design.
name: silicone_vacuum
rod:
  model: physical
  n_nodes: 51
  length: 0.5
  density: 1070.0
  youngs_modulus: 1.0e+6
  poisson_ratio: 0.5
  radius: 0.01
  gravity: [0.0, 9.81]
  viscous_linear: 1.0
  viscous_angular: 1.0
  kelvin_voigt: 1.0e-4
sim: {control_period: 0.005, duration: 30.0, actuator_tau: 0.03, actuator_dead_time: 0.01, actuator_slew: 1.0e+5}
initial: {type: static}
target: {type: pressure_shape, fraction: 0.5, chamber: 0}
controller:
  law: physical
  # the law's default design (controller.physical.design: adaptive_at_p_min, docs/physical_control.md):
  # m_c and n_c*, the dynamic feedforward from the arm's rest that leads the valves as sim: has them,
  # its E and rho scales estimated online, damping from feedback on the model's slowest modes, the
  # sheared hold, k_i from the model with its input low-passed, the moment kept where a chamber is
  # vented (allocation.design_weight at_p_min); the ramp from the first shape is 2 s
  physical: {ramp: 2.0}
allocation:
  n_segments: 8
  offsets: [0.005, -0.005]
  areas: [3.85e-5, 3.85e-5]
  p_min: -60000.0   # vacuum
  p_max: 100000.0
  n_c_mode: design   # the chambers realise m_c and the designed n_c*
  pressure_weight: 1.0e-6   # the lowest pressures: no co-contraction (its n_c would stretch the arm)
output: {dir: runs/silicone_vacuum}
