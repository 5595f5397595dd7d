# Step 19 item 1 on the population: the law of population_step17_ki.yaml, stepped by Verlet (the default)
# and by the stiff stepper (sim.integrator: sdirk2), on the first arms of seed 16: what the stepper changes
# in each arm's verdict and metrics, and what it saves in wall time a case.
#   scripts/with_env.sh study studies/population_step19_stiff.yaml --out studies/results/population_step19_stiff --limit 20
name: population_step19_stiff
description: "the Step 17 law on the population (seed 16), Verlet against sdirk2: static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  verlet: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
              preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
              preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
              preflight.k_i_rule: disturbance, preflight.design_damping: true}
  sdirk2: {controller.physical.design: step10, sim.integrator: sdirk2, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
              preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
              preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true,
              preflight.k_i_rule: disturbance, preflight.design_damping: true}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
