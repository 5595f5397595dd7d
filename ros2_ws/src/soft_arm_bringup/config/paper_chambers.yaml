# The damped paper study with fluidic chambers: 8 segments, an antagonistic pair per segment
# (r = +/- 5 cm, A = 20 cm^2, so up to 19 N m per segment), gauge pressures in [-90, 100] kPa,
# n_c cancelled. The simulator applies the realised, piecewise-constant m_c of the chambers.
# N = 41 so that up to 16 segments are resolved by the grid (the paper's N = 11 resolves 10).
name: paper_chambers
rod:
  model: paper
  n_nodes: 41
  length: 0.5
  gravity: [0.0, 0.1]
  kelvin_voigt: 0.1
sim: {control_period: 0.005, duration: 10.0, actuator_tau: 0.0}  # ideal chambers, as the paper's study
initial: {type: straight}
target: {type: static_shape, curvature: 2.0}
controller:
  outer: {k_q: 1.0, k_p: 4.0}
  inner: {k_u: 0.5, k_theta: 4.0, k_w: 2.0}
allocation:
  n_segments: 8
  offsets: [0.05, -0.05]
  areas: [2.0e-3, 2.0e-3]
  p_min: -90000.0
  p_max: 100000.0
  n_c_mode: cancel
output: {dir: runs/paper_chambers}
