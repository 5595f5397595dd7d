# Step 17 item 7 on the population: the law of population_step17_shear_seed17.yaml (damping from feedback, the
# sheared hold) with the integral's rate from the disturbance rule (preflight.k_i_rule: disturbance: from
# 2/3 of the open loop's slowest decay, the rate that best removes a constant moment on any one segment over
# [10, 30] s on the closed loop's linearisation; the damping ratio halved where the open loop on the model
# does not decay: preflight.design_damping) on the 200 held-out arms of seed 17.
# Static 30 s and the program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_step17_ki_seed17.yaml --out studies/results/population_step17_ki_seed17 [--limit 40]
name: population_step17_ki_seed17
description: "the Step 17 law with damping from feedback, the sheared hold and the disturbance rule for k_i on 200 held-out arms (seed 17): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 17, tasks: [static, program_0.5]}
variants:
  step17_ki: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
              preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
              preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
              preflight.k_i_rule: disturbance, preflight.design_damping: true}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
