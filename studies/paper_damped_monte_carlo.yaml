# Monte Carlo on paper_damped (Step 16 item 6): the outer gains K_p, K_q and k_v_ref each within
# +-50 % of the paper's, and the arm's bending stiffness K_4 (the paper model's E I) within +-20 %
# while the controller keeps its model of K_4 = 1: 200 cases, Latin hypercube, 10 s each.
#   scripts/with_env.sh study studies/paper_damped_monte_carlo.yaml
name: paper_damped_monte_carlo
description: "paper_damped: K_p, K_q, k_v_ref +-50 %, the arm's K_4 +-20 % (model mismatch), 200 cases of 10 s"
base: paper_damped
set: {controller.model.k4: 1.0}   # the controller's model keeps the paper's K_4
design: lhs
samples: 200
seed: 16
axes:
  - {field: controller.outer.k_p, range: [2.0, 6.0]}
  - {field: controller.outer.k_q, range: [0.5, 1.5]}
  - {field: controller.outer.k_v_ref, range: [2.0, 6.0]}
  - {field: rod.k4, range: [0.8, 1.2]}
metrics: [p_err_ratio, v_err_peak, residual_median]
criteria: {p_err_ratio: 0.01}
time_limit: 300
