# A fresh held-out seed (18), drawn after every Step 17 setting was chosen (on seed 16, then checked
# on seed 17): the defaults as shipped (the physical law as it ships, Step 10's; the paper's law;
# the PD baseline, population_baseline.yaml's three rows) beside the Step 17 candidate of
# population_step17_filter.yaml, on the same arms and targets. Static 30 s and the program to
# 0.5 Hz (10 s); 8 cases an arm, in arm order, so --limit 8K runs the first K arms whole (the folder
# resumes).
#   scripts/with_env.sh study studies/population_seed18.yaml --out studies/results/population_seed18 [--limit 320]
name: population_seed18
description: "the shipped defaults (physical, paper, PD) and the Step 17 candidate on 200 fresh arms (seed 18): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 18, tasks: [static, program_0.5]}
variants:
  physical: {controller.physical.design: step10, controller.law: physical}
  paper: {controller.law: paper}
  pd: {controller.law: pcc, controller.physical.k_p: 1.0, controller.physical.k_d: 0.02}
  step17_filter: {controller.law: physical, controller.physical.design: step17, controller.physical.axial: true, allocation.n_c_mode: design,
                preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
                preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
                preflight.k_i_rule: disturbance, preflight.design_damping: true, controller.physical.rest_offset: true,
                controller.physical.integral_filter: 0.3}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
