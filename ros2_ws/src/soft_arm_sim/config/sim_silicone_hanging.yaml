# A realistic silicone arm (E = 0.5 MPa, rho = 1070 kg/m^3, r = 1 cm, L = 0.5 m) hanging under
# gravity, released from straight, with light viscous damping (about 5 % of critical on the
# first mode) and a slow bending moment. Kelvin-Voigt damping is available too, but its
# explicit stability limit is tight: eta = 2 ms needs about 10x the sub-steps.
name: sim_silicone_hanging
rod:
  model: physical
  n_nodes: 51
  length: 0.5
  density: 1070.0
  youngs_modulus: 5.0e5
  poisson_ratio: 0.5
  radius: 0.01
  gravity: [0.0, 9.81]        # along +z: the arm hangs from its base
  viscous_linear: 0.2
  viscous_angular: 0.2
sim:
  actuator_tau: 0.0        # [s] open loop: the prescribed m_c acts as given
  control_period: 0.005
  substeps: auto
  duration: 5.0
initial: {type: straight}
actuation:
  type: function
  m_c: "0.002 * sin(2 * pi * 0.5 * t)"
output: {dir: runs/sim_silicone_hanging}
