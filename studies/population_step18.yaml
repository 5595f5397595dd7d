# Step 18 item 4 on Step 17's population: the law of population_step17_ki.yaml (the same 200 arms
# of seed 16 and their targets, each controller with its own model errors) with the loop on the
# Cosserat EKF's estimate from the default sensor (5 markers, 0.5 mm, 100 Hz, 10 ms), so that the
# rows compare arm by arm with the full-state ones (studies.population_compare). Static 30 s and the
# program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_step18.yaml --out studies/results/population_step18 [--limit 80]
name: population_step18
description: "population_step17_ki's law on the EKF's estimate (5 markers, 0.5 mm, 10 ms) on 200 arms (seed 16): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  step18_ekf: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
               preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
               preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
               preflight.k_i_rule: disturbance, preflight.design_damping: true, estimation.enabled: true,
               estimation.method: cosserat_ekf}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final, estimation_p_rms_mm,
          estimation_tip_median_mm, estimation_tip_p95_mm]
time_limit: 900
