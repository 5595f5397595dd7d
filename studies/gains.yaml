# The gains study of docs/paper.md (python -m studies.gains, which runs this file on the study
# runner and writes docs/gains_study.md and .json): one gain group at a time on the paper's setup,
# damped (paper_damped: Kelvin-Voigt eta = 0.1 s) and undamped (the paper as stated: eta = 0, with
# the safety envelope off as paper.yaml has it; it does not act on the damped runs).
name: gains
description: "the paper's gains, one group at a time, on the damped and the undamped model (10 s)"
base: paper_damped
set: {safety.m_c_max: unlimited, safety.m_c_rate_max: unlimited}
variants:
  paper gains: {}
  K_p = 1: {controller.outer.k_p: 1.0}
  K_p = 16: {controller.outer.k_p: 16.0}
  K_q = 0.25: {controller.outer.k_q: 0.25}
  K_q = 4: {controller.outer.k_q: 4.0}
  k_v_ref = 1: {controller.outer.k_v_ref: 1.0}
  k_v_ref = 16: {controller.outer.k_v_ref: 16.0}
  "inner x4: k_theta 16, k_w 4, k_u 2": {controller.inner.k_theta: 16.0, controller.inner.k_w: 4.0,
                                         controller.inner.k_u: 2.0}
  "inner x16: k_theta 64, k_w 8, k_u 8": {controller.inner.k_theta: 64.0, controller.inner.k_w: 8.0,
                                          controller.inner.k_u: 8.0}
axes:
  - {field: rod.kelvin_voigt, values: [0.1, 0.0]}
metrics: [p_err_final, p_err_ratio, v_err_peak]
