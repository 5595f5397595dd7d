# Step 17 item 3 on the population: the Step 17 law of population_step17_seed17.yaml with damping from feedback
# (controller.physical.damping_ratio 0.3: the damping added to each arm's controller model's slowest
# mode through the rate of the shape error's two slowest modes) on the 200 arms of seed 17, held out.
# Static 30 s and the program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_step17_damped_seed17.yaml --out studies/results/population_step17_damped_seed17 [--limit 40]
name: population_step17_damped_seed17
description: "the Step 17 law with damping from feedback (damping_ratio 0.3) on 200 held-out arms (seed 17): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 17, tasks: [static, program_0.5]}
variants:
  step17_damped: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
                  preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
                  preflight.design_lead: true, controller.physical.damping_ratio: 0.3}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
