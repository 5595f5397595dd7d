# Step 17 item 7 on the population: the law of population_step17_ki_seed17.yaml with the feedforward taken from the arm's
# rest (controller.physical.rest_offset: the model's hold of the first, resting shape, which the arm needs
# no input for, is taken off every command: the model's error in the weight's moment then no longer enters
# whole) on the 200 held-out arms of seed 17. Static 30 s and the program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_step17_rest_seed17.yaml --out studies/results/population_step17_rest_seed17 [--limit 80]
name: population_step17_rest_seed17
description: "the Step 17 law of population_step17_ki_seed17 with the feedforward from the arm's rest on 200 held-out arms (seed 17): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 17, tasks: [static, program_0.5]}
variants:
  step17_rest: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
                preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
                preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
                preflight.k_i_rule: disturbance, preflight.design_damping: true, controller.physical.rest_offset: true}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
