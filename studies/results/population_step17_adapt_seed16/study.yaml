# Step 17 item 7 on the tuning seed 16 (where the design's settings were chosen): the physical law's
# default design with the feedforward's two scales (E and rho, arm over model) estimated online
# (controller.physical.adapt: 2 s of memory). Static 30 s and the program to 0.5 Hz (10 s), in arm
# order: the folder resumes.
#   scripts/with_env.sh study studies/population_step17_adapt_seed16.yaml --out studies/results/population_step17_adapt_seed16
name: population_step17_adapt_seed16
description: "the default design with controller.physical.adapt 2 s on 200 arms of the tuning seed 16: static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  step17_adapt: {controller.law: physical, controller.physical.design: adaptive, controller.physical.adapt: 2.0}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
