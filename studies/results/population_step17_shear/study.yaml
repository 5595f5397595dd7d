# Step 17 items 5 and 7 on the population: the Step 17 law of population_step17_damped.yaml with the
# sheared hold (controller.physical.shear_hold: the feedforward holds theta*'s centreline exactly on the
# controller's model, its shear and stretch included: on a sideways arm the base carries the whole weight
# as shear) on the 200 arms of seed 16. Static 30 s and the program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_step17_shear.yaml --out studies/results/population_step17_shear [--limit 40]
name: population_step17_shear
description: "the Step 17 law with damping from feedback and the sheared hold on 200 arms (seed 16): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  step17_shear: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
                 preflight.design_k_i: true, controller.physical.feedforward: dynamic, controller.physical.ramp_rates: false,
                 preflight.design_lead: true, controller.physical.damping_ratio: 0.3, controller.physical.shear_hold: true}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
