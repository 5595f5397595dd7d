# Step 16 item 3, held out: today's controllers on arms of a fresh seed (17), which no default was
# tuned on (docs/population.md). The same tasks and laws as population_baseline.yaml, plus the PD
# baseline with Optuna's gains (studies/pd_tuning.yaml: tuned on 10 arms of seed 16; its trial 14),
# and the physical law with its opt-in axial design (controller.physical.axial, docs/physical_control.md),
# whose chambers then realise n_c* (allocation.n_c_mode: design; the arms' targets are unchanged).
# 200 arms, as the baseline; 15 cases an arm, in arm order, so --limit 600 runs the first 40 arms
# whole, and a run without --limit goes on to all 200 (the folder resumes).
#   scripts/with_env.sh study studies/population_seed17.yaml --out studies/results/population_seed17 [--limit 600]
name: population_seed17
description: "today's laws and the tuned PD on 200 held-out arms (seed 17): static 30 s, programs to 0.5 and 1 Hz 10 s"
population: {size: 200, seed: 17, tasks: [static, program_0.5, program_1]}
variants:
  physical: {controller.physical.design: step10, controller.law: physical}
  paper: {controller.law: paper}
  pd: {controller.law: pcc, controller.physical.k_p: 1.0, controller.physical.k_d: 0.02}
  pd_tuned: {controller.law: pcc, controller.physical.k_p: 0.0869342378131984, controller.physical.k_d: 0.0013597369179587343}
  physical_axial: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
