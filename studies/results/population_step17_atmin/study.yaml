# Step 17 items 3 and 7: the default design with the scales estimated online (controller.physical.adapt:
# 2 s) and the allocation keeping the moment only where a chamber sits at p_min (allocation.design_weight:
# at_p_min: cancel_weight elsewhere). On silicone_hanging at viscous 0.05 1/s, whose target vents
# chamber 1, cancel_weight makes the loop sit on the allocation's kink and ring (1.79 % at 10 s);
# displacement everywhere stops it but cost seed 16's programs (population_step17_weight). Seed 16,
# static 30 s and the program to 0.5 Hz (10 s), in arm order: the folder resumes (--limit 80: the first
# 40 arms, population_step17_weight's).
#   scripts/with_env.sh study studies/population_step17_atmin.yaml --out studies/results/population_step17_atmin
name: population_step17_atmin
description: "the default design with adapt 2 s and allocation.design_weight at_p_min on 200 arms (seed 16): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  step17_atmin: {controller.law: physical, controller.physical.adapt: 2.0, allocation.design_weight: at_p_min}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
