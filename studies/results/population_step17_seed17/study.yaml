# Step 17, held out: the Step 17 law of population_step17.yaml on the arms of a fresh seed (17),
# which none of its settings was chosen on; beside it the rows of population_seed17.yaml (today's
# laws and the tuned PD, on its first 30 arms). Static 30 s and the program to 0.5 Hz (10 s), in
# arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_step17_seed17.yaml --out studies/results/population_step17_seed17 [--limit 40]
name: population_step17_seed17
description: "the Step 17 law (axial design, k_i from the model, dynamic feedforward leading the valves) on 200 held-out arms (seed 17): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 17, tasks: [static, program_0.5]}
variants:
  step17: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
           preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
           preflight.design_lead: true}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
