# The allocation study of docs/controller.md (python -m studies.allocation, which runs this file on
# the study runner and writes docs/allocation_study.md, .json and docs/figures/allocation_study.png):
# the tracking error at 10 s on paper_chambers against the number of chamber segments (P_max
# 100 kPa) and against the pressure bound (8 segments; P_min = -min(P_max, 90 kPa)), for the paper's
# target and for a 0.2 Hz sweep (without gravity). Two variant groups: their product is every case.
name: allocation
description: "tracking at 10 s against chamber segments and pressure bounds, paper target and 0.2 Hz sweep"
base: paper_chambers
variants:
  - paper target: {target: {type: static_shape, curvature: 2.0}}
    0.2 Hz sweep: {target: {type: arc_sweep, u0: 2.0, u1: 1.0, frequency: 0.2}, rod.gravity: [0.0, 0.0]}
  - segments 1: {allocation.n_segments: 1, allocation.p_max: 100000.0, allocation.p_min: -90000.0}
    segments 2: {allocation.n_segments: 2, allocation.p_max: 100000.0, allocation.p_min: -90000.0}
    segments 4: {allocation.n_segments: 4, allocation.p_max: 100000.0, allocation.p_min: -90000.0}
    segments 8: {allocation.n_segments: 8, allocation.p_max: 100000.0, allocation.p_min: -90000.0}
    segments 16: {allocation.n_segments: 16, allocation.p_max: 100000.0, allocation.p_min: -90000.0}
    segments continuous: {allocation.enabled: false}
    P_max 10: {allocation.n_segments: 8, allocation.p_max: 10000.0, allocation.p_min: -10000.0}
    P_max 25: {allocation.n_segments: 8, allocation.p_max: 25000.0, allocation.p_min: -25000.0}
    P_max 50: {allocation.n_segments: 8, allocation.p_max: 50000.0, allocation.p_min: -50000.0}
    P_max 100: {allocation.n_segments: 8, allocation.p_max: 100000.0, allocation.p_min: -90000.0}
    P_max 200: {allocation.n_segments: 8, allocation.p_max: 200000.0, allocation.p_min: -90000.0}
metrics: [p_err_final, p_err_ratio, t_final, alloc_residual_median, saturated_share]
