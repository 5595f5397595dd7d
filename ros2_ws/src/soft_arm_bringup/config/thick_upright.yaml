# thick_arm standing upright (Step 17 items 5 and 8): the same arm with gravity against it, at 0.9
# of its self-buckling length (Greenhill: 1.986 (EI / rho A g)^(1/3) = 0.334 m; L = 0.3 m), so
# gravity destabilises every bend. The law and the actuators are silicone_vacuum's, on the
# shipped pressure-only chambers (0 to 100 kPa). Arm, damping and sources: thick_arm.yaml.
name: thick_upright
rod:
  model: physical
  n_nodes: 31
  length: 0.3
  density: 1070.0
  youngs_modulus: 5.0e+5
  poisson_ratio: 0.5
  radius: 0.02
  gravity: [0.0, -9.81]   # upright: the arm stands on its clamped base
  viscous_linear: 1.0
  viscous_angular: 1.0
  kelvin_voigt: 1.0e-4
sim: {control_period: 0.005, duration: 60.0, actuator_tau: 0.03, actuator_dead_time: 0.01, actuator_slew: 1.0e+5}
initial: {type: static}
target: {type: pressure_shape, fraction: 0.5, chamber: 0}
controller:
  law: physical
  # design: step10, the law as it ran when this scenario shipped; under the default design the
  # pre-flight finds the integral's slowest mode at 0.042 1/s, below preflight.min_decay, and warns
  # (it holds at 0.147 % at 10 s; docs/physical_control.md)
  # k_i from the model (preflight); the feedforward moves the rod along theta*(t) and leads the valves
  # (preflight.design_lead: their time constant and dead time as sim: has them); the start's ramp is
  # quasi-static (ramp_rates: false: a pressure-only pair cannot make the ramp's inertia); the feedback
  # adds damping to the model's slowest mode (damping_ratio, through the shape error's slow modes)
  physical: {axial: true, ramp: 2.0, ramp_rates: false, feedforward: dynamic, damping_ratio: 0.3, design: step10}
allocation:
  n_segments: 8
  offsets: [0.011, -0.011]
  areas: [2.0e-4, 2.0e-4]
  p_min: 0.0
  p_max: 100000.0
  n_c_mode: design   # the chambers realise m_c and the designed n_c*
  pressure_weight: 1.0e-6   # the lowest pressures: no co-contraction (its n_c would stretch the arm)
preflight: {design_k_i: true, design_lead: true}
output: {dir: runs/thick_upright}
