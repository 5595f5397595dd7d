# silicone_hanging tracking a moving target at up to 1 Hz (Step 17 items 4 and 8): the target is
# the arm's own response to a seeded program of chamber pressures (Step 16's pressure_program:
# five sinusoids up to 1 Hz, faded in over 2 s), so it is reachable at speed; its first bending
# mode is near 0.9 Hz. The law and the actuators are silicone_vacuum's, on the shipped chambers
# (0 to 100 kPa), with valves that slew at most 100 kPa/s (sim.actuator_slew: the full range in 1 s,
# a slow proportional valve on a long line): the law's commands reach 142 kPa/s here, so the limit
# binds, and the target (the arm's response) is made through the same valves. docs/physical_control.md
# reports what the law tracks here.
name: silicone_tracking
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
sim: {control_period: 0.005, duration: 10.0, actuator_tau: 0.03, actuator_dead_time: 0.01, actuator_slew: 1.0e+5}
initial: {type: static}
target: {type: pressure_program, fraction: 0.5, seed: 1, frequency: 1.0, duration: 10.0}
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
  p_min: 0.0
  p_max: 100000.0
  n_c_mode: design   # the chambers realise m_c and the designed n_c*
  pressure_weight: 1.0e-6   # the lowest pressures: no co-contraction (its n_c would stretch the arm)
output: {dir: runs/silicone_tracking}
