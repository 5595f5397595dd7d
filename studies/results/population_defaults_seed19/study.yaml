# A fresh seed 19 (drawn after every setting of the default design was fixed), under the physical
# law with its defaults as shipped then (controller.law: physical alone: design adaptive, pinned since
# adaptive_at_p_min became the default). Static 30 s and
# the program to 0.5 Hz (10 s), in arm order: the folder resumes (run with --limit 120 so far: the
# first 60 arms).
#   scripts/with_env.sh study studies/population_defaults_seed19.yaml --out studies/results/population_defaults_seed19
name: population_defaults_seed19
description: "the physical law with its defaults as shipped on 2026-12-25 (design adaptive) on 200 arms of a fresh seed 19: static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 19, tasks: [static, program_0.5]}
variants:
  defaults: {controller.law: physical, controller.physical.design: adaptive}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
