# The silicone arm of silicone_hanging.yaml in a soft, Ecoflex-like silicone: E = 0.1 MPa,
# rho = 1070 kg/m^3, nu = 0.5, r = 1 cm, L = 0.5 m, g = 9.81 m/s^2 along the arm, N = 51,
# 8 segments x 2 pressure-only chambers, 200 Hz control with the physical law.
#
# Chambers: two pressure-only chambers per segment, 7 mm in diameter (0.385 cm^2 each) centred
# 5 mm off the axis, 0 to 100 kPa gauge: the size and pressure range of the fluidic elastomer
# actuators of Marchese, Katzschmann & Rus, "A recipe for soft fluidic elastomer robots",
# Soft Robotics 2(1):7-25, 2015 (chambers of a few mm in silicone, driven at tens of kPa up to
# about 100 kPa), scaled to this 2 cm thick arm. Their n_c (axial force) is applied ("account").
# Damping: silicone elastomers have a loss factor tan(delta) of about 0.1 to 0.3 from 1 Hz to
# some hundred Hz (e.g. the viscoelastic data collected by Marechal et al., "Toward a common
# framework and database of materials for soft robotics", Soft Robotics 8(3):284-297, 2021). We
# model it as viscous damping c = 1.0 1/s (damping ratio tan(delta)/2 = 0.1 on the first modes,
# omega about 5 rad/s) plus Kelvin-Voigt eta = 1e-4 s (tan(delta) = eta omega = 0.23 at the
# shear-rotation mode, 2350 rad/s). A Kelvin-Voigt term alone large enough for the slow modes
# would need about 2000 explicit sub-steps per 5 ms at N = 51 (docs/model.md); this one needs 32.
name: silicone_soft
rod:
  model: physical
  n_nodes: 51
  length: 0.5
  density: 1070.0
  youngs_modulus: 1.0e+5
  poisson_ratio: 0.5
  radius: 0.01
  gravity: [0.0, 9.81]
  viscous_linear: 1.0
  viscous_angular: 1.0
  kelvin_voigt: 1.0e-4
sim: {control_period: 0.005, duration: 60.0, actuator_tau: 0.03}
initial: {type: static}
target: {type: pressure_shape, fraction: 0.5, chamber: 0}
controller:
  law: physical
  # design: step10, the law as it ran when this scenario shipped (its bags and figures); without it
  # the law takes Step 17's design (controller.physical.design, docs/physical_control.md)
  physical: {k_i: 0.5, ramp: 2.0, design: step10}
allocation:
  n_segments: 8
  offsets: [0.005, -0.005]
  areas: [3.85e-5, 3.85e-5]
  p_min: 0.0
  p_max: 30000.0     # a softer elastomer is driven at lower pressures (tens of kPa)
  n_c_mode: account
  pressure_weight: 1.0e-6   # the lowest pressures: no co-contraction (its n_c would stretch the arm)
output: {dir: runs/silicone_soft}
