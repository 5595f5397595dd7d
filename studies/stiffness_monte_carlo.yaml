# Monte Carlo over the controller's model error on paper_damped: the model's bending stiffness K_4 drawn
# log-uniformly within a factor 1.5 of the arm's, and the Kelvin-Voigt damping, Latin hypercube.
#   scripts/with_env.sh study studies/stiffness_monte_carlo.yaml [--limit 4]
name: stiffness_monte_carlo
description: "paper_damped with a controller model of another stiffness and damping (Latin hypercube, 24 cases)"
base: paper_damped
set: {sim.duration: 4.0}
design: lhs
samples: 24
seed: 7
axes:
  - {field: controller.model.k4, range: [0.67, 1.5], scale: log}
  - {field: rod.kelvin_voigt, range: [0.05, 0.2]}
metrics: [p_err_ratio, v_err_peak]
time_limit: 300
