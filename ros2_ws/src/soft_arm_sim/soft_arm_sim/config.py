"""Simulator configuration: the `rod:` and `sim:` schema sections (defaults, units, rules), and
one frozen, validated SimConfig built from them (ROS parameters or a scenario's sections)."""
from __future__ import annotations

from dataclasses import dataclass, field

from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section

from .params import Damping, RodParams
from .stability import substeps_for

ROD = Section("rod", (
    Param("model", "paper", doc="'paper': the normalised K_3, K_4, K_5; 'physical': from material data",
          choices=("paper", "physical")),
    Param("n_nodes", 11, doc="N: nodes of the grid (N - 1 elements)",
          note="an integer, 3 <= N <= 2001 (RodParams, params.MAX_NODES)"),
    Param("length", 0.5, "m", "l: undeformed length", note="> 0 (RodParams)"),
    Param("gravity", (0.0, 0.0), "m/s^2", "(g_y, g_z); +z along the straight arm"),
    Param("k3", (1.0, 1.5), "m^2/s^2", "paper model: K_3 = K_1 / (rho sigma), (shear, axial)", note="> 0 each"),
    Param("k4", 1.0, "m^2/s^2", "paper model: K_4 = K_2 / (rho J)", note="> 0"),
    Param("k5", 1.5, "1/s^2", "paper model: K_5 = K_1 / (rho J), read as k5_reading says (a pair for matrix)",
          any_type=True),
    Param("k5_reading", "proportional", doc="paper model: how the scalar K_5 is read (RodParams.paper)",
          choices=("proportional", "isotropic", "matrix")),
    Param("density", 1070.0, "kg/m^3", "physical model: rho", note="> 0"),
    Param("youngs_modulus", 1.0e6, "Pa", "physical model: E", note="> 0"),
    Param("poisson_ratio", 0.5, "-", "physical model: nu (G = E / (2 (1 + nu)))", note="in (-1, 0.5]"),
    Param("radius", 0.01, "m", "physical model: solid circular cross-section", note="> 0"),
    Param("viscous_linear", 0.0, "1/s", "viscous damping of V: force -c rho sigma V", note=">= 0"),
    Param("viscous_angular", 0.0, "1/s", "viscous damping of w: moment -c rho J w", note=">= 0"),
    Param("kelvin_voigt", 0.0, "s", "Kelvin-Voigt retardation time eta: n += eta K_1 q_t, m += eta K_2 u_t",
          note=">= 0"),
), "The rod (RodParams validates the values; the rule column says what it requires)")

SIM = Section("sim", (
    Param("control_period", 0.005, "s", "period of states and actuation (the paper's dt)", low=0.0, low_open=True),
    Param("substeps", "auto", doc="Verlet sub-steps per control period", either=("auto",), integer=True, low=1),
    Param("cfl", 0.8, "-", "safety factor on the stability limit (substeps auto)", low=0.0, low_open=True,
          high=1.0),
    Param("mode", "lockstep", doc="lockstep: wait for each actuation; realtime: a wall timer",
          choices=("lockstep", "realtime")),
    Param("rate_factor", 1.0, "-", "realtime mode: sim seconds per wall second", low=0.0, low_open=True),
    Param("duration", 10.0, "s", "sim time of the run; <= 0 runs until stopped", dynamic=True),
    Param("actuator_tau", 0.03, "s", "first-order lag of every chamber's pressure (actuator.py); 0: ideal",
          low=0.0),
    Param("command_timeout", 5.0, "s", "wall time without the actuation for the current state",
          low=0.0, low_open=True, dynamic=True),
    Param("timeout_policy", "pause", doc="after command_timeout: pause (re-offer the state), hold or zero",
          choices=("pause", "hold", "zero"), dynamic=True),
), "Time stepping and the run")
# The controller-side nodes take the graph's control period at the top level.
CONTROL_PERIOD = Section("", (SIM["control_period"],), "The graph's control period")


@dataclass(frozen=True)
class SimConfig:
    rod: RodParams
    control_period: float = 0.005
    substeps: object = "auto"      # "auto" or an integer >= 1
    cfl: float = 0.8
    mode: str = "lockstep"
    rate_factor: float = 1.0
    duration: float = 10.0
    actuator_tau: float = 0.03
    command_timeout: float = 5.0
    timeout_policy: str = "pause"
    raw: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        SIM.check({k: getattr(self, k) for k in SIM.names()})
        substeps_for(self.rod, self.control_period, self.substeps, self.cfl)  # refuses an unstable count


def rod_from_dict(d: dict) -> RodParams:
    """A scenario's `rod:` section (or the rod.* parameters) as RodParams."""
    v = ROD.check(ROD.merge(d))
    damping = Damping(viscous_linear=v["viscous_linear"], viscous_angular=v["viscous_angular"],
                      kelvin_voigt=v["kelvin_voigt"])
    try:
        if v["model"] == "paper":
            return RodParams.paper(n_nodes=v["n_nodes"], length=v["length"], k3=v["k3"], k4=v["k4"], k5=v["k5"],
                                   k5_reading=v["k5_reading"], gravity=v["gravity"], damping=damping)
        return RodParams.physical(n_nodes=v["n_nodes"], length=v["length"], density=v["density"],
                                  youngs_modulus=v["youngs_modulus"], radius=v["radius"],
                                  poisson_ratio=v["poisson_ratio"], gravity=v["gravity"], damping=damping)
    except ParameterError as e:   # RodParams names its own field: say which section it is in
        raise ParameterError(f"rod.{e}") from None


def sim_config_from_dicts(rod: dict, sim: dict) -> SimConfig:
    v = SIM.merge(sim)
    substeps = v["substeps"]
    if substeps != "auto":
        try:
            substeps = int(substeps)
        except ValueError:
            raise ParameterError(f"sim.substeps = {substeps!r}: {SIM['substeps'].rule}") from None
    return SimConfig(rod=rod_from_dict(rod), control_period=v["control_period"], substeps=substeps,
                     cfl=v["cfl"], mode=v["mode"], rate_factor=v["rate_factor"], duration=v["duration"],
                     actuator_tau=v["actuator_tau"], command_timeout=v["command_timeout"],
                     timeout_policy=v["timeout_policy"],
                     raw={"rod": dict(rod), "sim": dict(sim)})
