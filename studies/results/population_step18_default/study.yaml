# Step 18 item 4 on Step 17's population under today's default law: the physical law's default design
# (adaptive_at_p_min) with the loop on the Cosserat EKF's estimate from the default sensor (5 markers,
# 0.5 mm, 100 Hz, 10 ms), on the arms of seed 16 whose full-state rows are population_vented_seed16's
# (the same design, named), so that the two compare arm by arm (studies.population_compare). Static 30 s
# and the program to 0.5 Hz (10 s), in arm order: the folder resumes (--limit 100: the first 50 arms,
# the subset item 4 asks for).
#   scripts/with_env.sh study studies/population_step18_default.yaml --out studies/results/population_step18_default --limit 100
name: population_step18_default
description: "the physical law's default design on the EKF's estimate (5 markers, 0.5 mm, 10 ms) on 200 arms (seed 16): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  default_ekf: {controller.law: physical, controller.physical.design: adaptive_at_p_min, estimation.enabled: true,
                estimation.method: cosserat_ekf}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final, estimation_p_rms_mm,
          estimation_tip_median_mm, estimation_tip_p95_mm]
time_limit: 900
