# Step 18's acceptance in process (python -m studies.estimation runs this file on the study runner
# and writes docs/estimation_study.md and .json): the loop on the true state, on the shape fit's
# estimate and on the Cosserat EKF's, from the default sensor (5 markers, 100 Hz, 0.5 mm, 10 ms),
# on paper_damped and the three shipped silicone arms, 10 s a case; the closed-loop error is the
# true state's.
name: estimation
description: "the loop on the true state, the shape fit's and the Cosserat EKF's estimate; 4 arms, 10 s"
base: [paper_damped, silicone_hanging, silicone_soft, thick_arm]
set: {sim.duration: 10.0}
variants:
  - "true state": {}
    "shape fit": {estimation.enabled: true, estimation.method: shape_fit}
    "Cosserat EKF": {estimation.enabled: true, estimation.method: cosserat_ekf}
metrics: [p_err_ratio_10s, p_err_0, t_final, estimation_p_rms_mm, estimation_theta_rms_mrad,
          estimation_tip_median_mm, estimation_tip_p95_mm]
time_limit: 1800
