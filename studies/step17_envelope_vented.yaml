# Step 17's table (docs/physical_control.md) for the default design since 2026-12-25's tenth session
# (adaptive_at_p_min: the scales estimated online and the allocation's moment kept where a chamber is
# vented): step17_envelope_design.yaml's rows with those two settings more. python -m studies.step17_envelope
# puts it beside the other columns.
#   scripts/with_env.sh study studies/step17_envelope_vented.yaml --out studies/results/step17_envelope_vented
name: step17_envelope_vented
description: "the default design (adaptive_at_p_min: adapt 2 s and design_weight at_p_min) on silicone_hanging, one change at a time, 40 s"
base: silicone_hanging
set: {sim.duration: 40.0}
variants:
  - "the design, adapt 2 s, at_p_min": {controller.physical.design: adaptive_at_p_min, allocation.n_c_mode: design}
  - none: {}
    "vacuum, p_min -60 kPa": {allocation.p_min: -60000.0}
    "viscous 0.3 1/s": {rod.viscous_linear: 0.3, rod.viscous_angular: 0.3}
    "viscous 0.05 1/s": {rod.viscous_linear: 0.05, rod.viscous_angular: 0.05}
    "valve dead time 20 ms": {sim.actuator_dead_time: 0.02}
    "pressure_sweep 0.2 Hz": {target: {type: pressure_sweep, fraction: 0.5, chamber: 0, chamber_b: 1, frequency: 0.2}}
    "pressure_sweep 0.5 Hz": {target: {type: pressure_sweep, fraction: 0.5, chamber: 0, chamber_b: 1, frequency: 0.5}}
    "pressure_sweep 1 Hz": {target: {type: pressure_sweep, fraction: 0.5, chamber: 0, chamber_b: 1, frequency: 1.0}}
    "program to 0.5 Hz": {sim.duration: 10.0, target: {type: pressure_program, fraction: 0.5, seed: 1, frequency: 0.5,
                                                         duration: 10.0}}
    "program to 1 Hz": {sim.duration: 10.0, target: {type: pressure_program, fraction: 0.5, seed: 1, frequency: 1.0,
                                                       duration: 10.0}}
    "program to 0.5 Hz, model E -20 %, rho +10 %": {sim.duration: 10.0, controller.model.scale: {youngs_modulus: 0.8,
                                                    density: 1.1}, target: {type: pressure_program, fraction: 0.5,
                                                    seed: 1, frequency: 0.5, duration: 10.0}}
    "program to 1 Hz, model E -20 %, rho +10 %": {sim.duration: 10.0, controller.model.scale: {youngs_modulus: 0.8,
                                                  density: 1.1}, target: {type: pressure_program, fraction: 0.5,
                                                  seed: 1, frequency: 1.0, duration: 10.0}}
metrics: [p_err_ratio_10s, p_err_ratio_max_last_10s, growth, p_err_rms_rel, p_err_rms_after_10s, motion_amplitude,
          p_err_0, pressure_min, pressure_max, at_p_max_share, t_final]
time_limit: 900
