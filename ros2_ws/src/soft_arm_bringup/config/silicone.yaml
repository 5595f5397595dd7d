# Beyond the paper: a realistic silicone arm under gravity. E = 0.5 MPa, rho = 1070 kg/m^3,
# r = 1 cm, L = 0.5 m, nu = 0.5, hanging along +z under g = 9.81 m/s^2, N = 51 nodes,
# 200 Hz control with automatic sub-steps. Target: the arm's own equilibrium under a uniform
# m_c = K_2 * 2 1/m (bent by about 1 rad at the tip against gravity).
name: silicone
rod:
  model: physical
  n_nodes: 51
  length: 0.5
  density: 1070.0
  youngs_modulus: 5.0e+5
  poisson_ratio: 0.5
  radius: 0.01
  gravity: [0.0, 9.81]
  viscous_linear: 0.5
  viscous_angular: 0.5
sim: {control_period: 0.005, duration: 10.0, actuator_tau: 0.0}  # ideal actuation: the paper's law as published
initial: {type: static}
target: {type: static_shape, curvature: 2.0}
controller:
  outer: {k_q: 1.0, k_p: 4.0}
  inner: {k_u: 0.5, k_theta: 4.0, k_w: 2.0}
output: {dir: runs/silicone}
# The paper's law as published: its transients exceed the default safety envelope (safety.py:
# |m_c| <= 4 K_2 2 pi / l, change <= K_2 2 pi / l per period), and this study needs them unclipped.
safety: {m_c_max: unlimited, m_c_rate_max: unlimited}
