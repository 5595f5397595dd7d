# Beyond the paper: a time-varying target. The desired shape is an unstretched arc whose
# curvature sweeps u(t) = 2 + 1 sin(2 pi 0.2 t) [1/m] (tip angle 0.5 to 1.5 rad) at 0.2 Hz.
# Paper rod and gains, g = 0 (an arc length parametrised target is only reachable without
# stretch), Kelvin-Voigt damping eta = 0.1 s as in paper_damped.yaml.
name: sweep
rod:
  model: paper
  n_nodes: 11
  length: 0.5
  gravity: [0.0, 0.0]
  kelvin_voigt: 0.1
sim: {control_period: 0.005, duration: 10.0, actuator_tau: 0.0}  # ideal m_c, as the paper
initial: {type: straight}
target: {type: arc_sweep, u0: 2.0, u1: 1.0, frequency: 0.2}
controller:
  outer: {k_q: 1.0, k_p: 4.0}
  inner: {k_u: 0.5, k_theta: 4.0, k_w: 2.0}
output: {dir: runs/sweep}
# The paper's law as published: its transients exceed the default safety envelope (safety.py:
# |m_c| <= 4 K_2 2 pi / l, change <= K_2 2 pi / l per period), and this study needs them unclipped.
safety: {m_c_max: unlimited, m_c_rate_max: unlimited}
