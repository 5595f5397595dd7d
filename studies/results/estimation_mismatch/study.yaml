# Step 18 with a model that differs from the arm (python -m studies.estimation): the controllers'
# and the Cosserat EKF's rod model 20 % soft and 10 % heavy (controller.model.scale), on the three
# shipped silicone arms, 10 s a case.
name: estimation_mismatch
description: "as studies/estimation.yaml, the model E -20 %, rho +10 %; the three silicone arms, 10 s"
base: [silicone_hanging, silicone_soft, thick_arm]
set: {sim.duration: 10.0, controller.model.scale: {youngs_modulus: 0.8, density: 1.1}}
variants:
  - "true state": {}
    "shape fit": {estimation.enabled: true, estimation.method: shape_fit}
    "Cosserat EKF": {estimation.enabled: true, estimation.method: cosserat_ekf}
metrics: [p_err_ratio_10s, p_err_0, t_final, estimation_p_rms_mm, estimation_theta_rms_mrad,
          estimation_tip_median_mm, estimation_tip_p95_mm]
time_limit: 1800
