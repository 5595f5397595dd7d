# Step 16 item 3: today's controllers on the population of arms (population.py, docs/population.md):
# 200 arms of seed 16, each with a static target (30 s) and two pressure programs (10 s, content up
# to 0.5 and 1 Hz), under three laws: the physical law (Step 10), the paper's law and the PD baseline
# (K_2 u* feedforward + PD on segment curvature, Step 10's gains). Step 17's baseline.
#   scripts/with_env.sh study studies/population_baseline.yaml [--limit 9]
name: population_baseline
description: "today's three laws on 200 arms (seed 16): static 30 s, programs to 0.5 and 1 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5, program_1]}
variants:
  physical: {controller.physical.design: step10, controller.law: physical}
  paper: {controller.law: paper}
  pd: {controller.law: pcc, controller.physical.k_p: 1.0, controller.physical.k_d: 0.02}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
