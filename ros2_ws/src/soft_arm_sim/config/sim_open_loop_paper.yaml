# Open-loop run of the paper's normalised rod (Section IV) with a travelling bending moment.
name: sim_open_loop_paper
description: Paper rod (K_3 = diag[1, 1.5], K_4 = 1, K_5 = 1.5), no controller, m_c(s, t) prescribed.
rod:
  model: paper
  n_nodes: 11
  length: 0.5
  gravity: [0.0, 0.0]
sim:
  actuator_tau: 0.0        # [s] ideal actuation (the paper's m_c acts as designed)
  control_period: 0.005
  substeps: auto
  duration: 10.0
initial: {type: straight}
actuation:
  type: function
  m_c: "0.2 * sin(2 * pi * 0.2 * t) * (1 - s / 0.5)"
output: {dir: runs/sim_open_loop_paper}
