# Step 18 item 4, the sensor's share of the static floor: population_step18.yaml's law and EKF on the
# same arms and targets (seed 16), with the markers exact (mocap.noise 0; everything else the
# default sensor: 5 markers, 100 Hz, 10 ms). Beside population_step18's rows (0.5 mm) it separates
# what the 0.5 mm noise costs from what the estimator's model and lag cost. Static 30 s only.
#   scripts/with_env.sh study studies/population_step18_exact_markers.yaml --out studies/results/population_step18_exact_markers [--limit 40]
name: population_step18_exact_markers
description: "population_step18 with exact markers (mocap.noise 0): the EKF loop's static floor without the sensor's noise, 200 arms (seed 16), static 30 s"
population: {size: 200, seed: 16, tasks: [static]}
variants:
  step18_ekf_exact: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
                     preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
                     preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
                     preflight.k_i_rule: disturbance, preflight.design_damping: true, estimation.enabled: true,
                     estimation.method: cosserat_ekf, mocap.noise: 0.0}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final, estimation_p_rms_mm,
          estimation_tip_median_mm, estimation_tip_p95_mm]
time_limit: 900
