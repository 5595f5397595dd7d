# Step 17 items 3 and 7: the law's default design (controller.law: physical alone, Step 17's) with the
# allocation weighing the n_c - n_c* error by the tip displacement it makes (allocation.design_weight:
# displacement, (2 K_2 / (K_a L))^2 of the controller's rod) instead of cancel_weight (1e4 m^2, which
# makes a pair give up the moment where it cannot make both: on silicone_hanging at viscous 0.05 1/s,
# whose target vents chamber 1, the loop then sits on the allocation's kink and rings, 1.79 % at 10 s).
# Seed 16, static 30 s and the program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_step17_weight.yaml --out studies/results/population_step17_weight
name: population_step17_weight
description: "the physical law's default design with allocation.design_weight displacement on 200 arms (seed 16): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  step17_weight: {controller.law: physical, controller.physical.design: step17, allocation.design_weight: displacement}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
