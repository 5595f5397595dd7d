# Step 10's study (python -m studies.physical runs this file on the study runner and writes
# docs/physical_study.md and .json, the table of docs/physical_control.md): the physical law on
# the three silicone arms at 200 and 50 Hz, with the chambers and the 30 ms actuator lag, for
# static targets (with and without model mismatch) and 0.2 Hz sweeps, against two baselines (the
# paper's law as it is; the K_2 u* feedforward plus a PD on segment curvature). 60 s a case.
name: physical
description: "the physical law and two baselines on the three silicone arms, 200 and 50 Hz, 60 s"
base: [silicone_hanging, silicone_soft, thick_arm]
set: {sim.duration: 60.0}
variants:
  - 200 Hz: {sim.control_period: 0.005}
    50 Hz: {sim.control_period: 0.02}
  - static: {}
    "static, model E -20 %, rho +10 %": {controller.model.scale: {youngs_modulus: 0.8, density: 1.1}}
    sweep 0.2 Hz: {target: {type: pressure_sweep, fraction: 0.5, chamber: 0, chamber_b: 1, frequency: 0.2}}
    "baseline: paper's law, chambers and lag": {controller.law: paper}
    "baseline: paper's law, ideal m_c, viscous damping only": {controller.law: paper, allocation.enabled: false,
                                                                sim.actuator_tau: 0.0, rod.kelvin_voigt: 0.0}
    "baseline: K_2 u* feedforward + PD on segment curvature": {controller.law: pcc,
                                                               controller.physical: {k_p: 1.0, k_d: 0.02}}
metrics: [p_err_ratio_10s, p_err_ratio_max_last_10s, p_err_0, t_final, p_err_rms_after_10s, p_err_max_after_10s,
          pressure_min, pressure_max]
time_limit: 900
