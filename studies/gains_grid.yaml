# A grid over the outer loop's K_p and the inner loop's k_w on paper_damped (in process), 4 s each.
#   scripts/with_env.sh study studies/gains_grid.yaml [--limit 2]
name: gains_grid
description: "||p~||(4 s) / ||p~||(0) of paper_damped over K_p and k_w (the paper's law, in process)"
base: paper_damped
set: {sim.duration: 4.0}
design: grid
axes:
  - {field: controller.outer.k_p, values: [2.0, 4.0, 8.0]}
  - {field: controller.inner.k_w, values: [1.0, 2.0, 4.0]}
metrics: [p_err_ratio, v_err_peak, residual_median]
time_limit: 300
