# Step 16 item 4: the PD baseline (controller.law: pcc, K_2 u* feedforward + PD on segment
# curvature) tuned with Optuna on 10 arms of the population (seed 16, static targets, 10 s), judged
# on 30 held-out arms of a fresh seed (17) beside Step 10's gains (k_p 1.0, k_d 0.02).
#   scripts/with_env.sh study studies/pd_tuning.yaml
name: pd_tuning
description: "the PD baseline's k_p and k_d, tuned on 10 arms (seed 16), judged on 30 arms of seed 17"
population: {size: 10, seed: 16, tasks: [static]}
variants:
  pd: {controller.law: pcc, controller.physical.k_p: 1.0, controller.physical.k_d: 0.02}
set: {sim.duration: 10.0}
metrics: [p_err_ratio_10s, p_err_ratio, pressure_effort, at_p_max_share, p_err_0, t_final]
tune:
  trials: 24
  seed: 0
  objective: {metric: p_err_ratio_10s, statistic: median, effort_weight: 0.05, failed: 10.0}
  params:
    - {field: controller.physical.k_p, range: [0.01, 20.0], scale: log}
    - {field: controller.physical.k_d, range: [1.0e-4, 1.0], scale: log}
  held_out: {seed: 17, size: 30}
time_limit: 600
