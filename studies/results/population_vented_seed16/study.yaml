# Step 17 items 3 and 7: the default design (adaptive) with allocation.design_weight at_p_min, which blends
# the displacement weight's allocation in on the segments whose cancel allocation leaves a chamber at p_min
# and the moment unmet (item 3's row: 1.79 -> 0.112 % at 10 s), judged on all 200 arms of seed 16 before it
# can be the default. Static 30 s and the program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_vented_seed16.yaml --out studies/results/population_vented_seed16
name: population_vented_seed16
description: "the default design (adaptive) with allocation.design_weight at_p_min on 200 arms (seed 16): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  adaptive_at_p_min: {controller.law: physical, controller.physical.design: adaptive, allocation.design_weight: at_p_min}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
