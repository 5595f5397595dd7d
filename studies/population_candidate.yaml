# Step 17: the candidate physical law on Step 16's population (seed 16, the same 200 arms and
# targets as population_baseline.yaml, whose rows are the baselines): the axial design (both m_c
# and n_c* per segment, controller.physical.axial, realised by the chambers in allocation.n_c_mode:
# design) with the integral's rate from each arm's controller model (preflight.design_k_i).
# Static 30 s and the program to 0.5 Hz (10 s), in arm order: the folder resumes.
#   scripts/with_env.sh study studies/population_candidate.yaml --out studies/results/population_candidate [--limit 40]
name: population_candidate
description: "the Step 17 candidate (axial design, k_i from the model) on 200 arms (seed 16): static 30 s, program to 0.5 Hz 10 s"
population: {size: 200, seed: 16, tasks: [static, program_0.5]}
variants:
  candidate: {controller.physical.design: step10, controller.law: physical, controller.physical.axial: true, allocation.n_c_mode: design,
              preflight.design_k_i: true}
metrics: [p_err_ratio_10s, growth, p_err_ratio_max_last_10s, p_err_rms_rel, motion_amplitude, pressure_min,
          pressure_max, pressure_low, pressure_high, at_p_max_share, p_err_0, t_final]
time_limit: 600
