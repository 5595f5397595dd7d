# Step 17 item 7 on the population (seed 16): the law of population_step17_rest.yaml with the integral's input
# low-passed over 0.3 s (controller.physical.integral_filter): the integral feeds a lightly damped mode back as
# a negative damping of about k_i / omega^2, which held the pre-flight's k_i far below what the arm takes; the
# filter cuts it by 1 / (1 + (omega tau_f)^2). Static 30 s and the program to 0.5 Hz (10 s), in arm order: the
# folder resumes.
#   scripts/with_env.sh study studies/population_step17_filter.yaml --out studies/results/population_step17_filter
name: population_step17_filter
description: "population_step17_rest's law with the integral's input low-passed over 0.3 s on 200 arms (seed 16): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  step17_filter: {controller.law: physical, controller.physical.design: step17, controller.physical.axial: true, allocation.n_c_mode: design,
                preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
                preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
                preflight.k_i_rule: disturbance, preflight.design_damping: true, controller.physical.rest_offset: true,
                controller.physical.integral_filter: 0.3}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
