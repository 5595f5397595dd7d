# Step 18's sensitivity study (python -m studies.estimation runs it and draws
# docs/figures/estimation_sensitivity.png): the closed loop on the estimate against the sensor's
# noise (0.1-2 mm), latency (0-30 ms), number of markers (2-8) and a 0.5 s dropout of the tip
# marker, one at a time from the default sensor (5 markers, 0.5 mm, 10 ms), for both estimators,
# on paper_damped and silicone_hanging, 10 s a case.
name: estimation_sensitivity
description: "the loop on the estimate against the sensor's noise, latency, markers and a tip dropout"
base: [paper_damped, silicone_hanging]
set: {sim.duration: 10.0, estimation.enabled: true}
variants:
  - "default": {}
    "noise 0.1 mm": {mocap.noise: 1.0e-4}
    "noise 1 mm": {mocap.noise: 1.0e-3}
    "noise 2 mm": {mocap.noise: 2.0e-3}
    "latency 0 ms": {mocap.latency: 0.0}
    "latency 20 ms": {mocap.latency: 0.02}
    "latency 30 ms": {mocap.latency: 0.03}
    "2 markers": {mocap.count: 2}
    "3 markers": {mocap.count: 3}
    "8 markers": {mocap.count: 8}
    "tip hidden 1.0-1.5 s": {mocap.dropout_marker: [4], mocap.dropout_start: [1.0], mocap.dropout_length: [0.5]}
  - "shape fit": {estimation.method: shape_fit}
    "Cosserat EKF": {estimation.method: cosserat_ekf}
metrics: [p_err_ratio_10s, p_err_0, t_final, estimation_p_rms_mm, estimation_tip_median_mm, estimation_tip_p95_mm]
time_limit: 1800
