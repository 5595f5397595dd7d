# The paper's simulation study (Section IV), on the model as the paper states it: no damping.
# Desired shape: the equilibrium of this rod under a uniform m_c = K_2 * 2 N m (curvature 2 1/m,
# tip turned by 1 rad, slightly stretched by gravity): the paper gives no formula for its
# "initially bent" target. Gravity: the paper gives no value; g = 0.1 m/s^2 along +z (the arm
# hangs), which stretches the rod by 1.7 % in all, 3.3 % at the base (g = 9.81: 164 % and 327 %).
name: paper
rod:
  model: paper
  n_nodes: 11              # ds = 0.05
  length: 0.5
  k3: [1.0, 1.5]
  k4: 1.0
  k5: 1.5
  k5_reading: proportional  # K_5 = (sigma/J) K_3 = diag[1, 1.5]; see RodParams.paper
  gravity: [0.0, 0.1]
sim:
  actuator_tau: 0.0        # [s] ideal actuation (the paper's m_c acts as designed)
  control_period: 0.005    # dt
  substeps: auto
  duration: 10.0
initial: {type: straight}
target: {type: static_shape, curvature: 2.0}
controller:
  outer: {solver: sweep, k_q: 1.0, k_p: 4.0}
  inner: {k_u: 0.5, k_theta: 4.0, k_w: 2.0}
output: {dir: runs/paper}
# The paper's law as published: its transients exceed the default safety envelope (safety.py:
# |m_c| <= 4 K_2 2 pi / l, change <= K_2 2 pi / l per period), and this study needs them unclipped.
safety: {m_c_max: unlimited, m_c_rate_max: unlimited}
