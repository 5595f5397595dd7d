# The physical law with its defaults as shipped (controller.law: physical alone: design
# adaptive_at_p_min since 2026-12-25's tenth session) on all 200 arms of seed 20 (fresh: drawn after every setting of the default was fixed). Static 30 s and the
# program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_defaults_seed20.yaml --out studies/results/population_defaults_seed20
name: population_defaults_seed20
description: "the physical law with its defaults as shipped (design adaptive_at_p_min) on 200 arms of seed 20: static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 20, tasks: [static, program_0.5]}
variants:
  defaults: {controller.law: physical}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
