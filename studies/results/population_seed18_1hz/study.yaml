# Step 17 item 4 on the fresh seed 18: the programs with content up to 1 Hz (10 s, the arm's response
# to a pressure program, Step 16), under the physical law as it ships and the Step 17 candidate of
# population_step17_filter.yaml; the same arms as population_seed18.yaml. 2 cases an arm, in arm
# order (the folder resumes).
#   scripts/with_env.sh study studies/population_seed18_1hz.yaml --out studies/results/population_seed18_1hz [--limit 200]
name: population_seed18_1hz
description: "the physical law as shipped and the Step 17 candidate on programs to 1 Hz, 200 fresh arms (seed 18)"
population: {size: 200, seed: 18, tasks: [program_1]}
variants:
  physical: {controller.physical.design: step10, controller.law: physical}
  step17_filter: {controller.law: physical, controller.physical.design: step17, controller.physical.axial: true, allocation.n_c_mode: design,
                preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
                preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
                preflight.k_i_rule: disturbance, preflight.design_damping: true, controller.physical.rest_offset: true,
                controller.physical.integral_filter: 0.3}
metrics: [p_err_rms_rel, motion_amplitude, pressure_min, pressure_max, pressure_low, pressure_high, at_p_max_share,
          p_err_0, t_final]
time_limit: 600
