"""Simulator configuration: the `sim:` schema section (defaults, units, rules), and one frozen,
validated SimConfig built from it and the rod (soft_arm_model.rod_params: ROD, rod_from_dict), from
ROS parameters or a scenario's sections."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_common.timing import (
    ACTUATOR_DEAD_TIME_PARAM,
    ACTUATOR_SLEW_PARAM,
    ACTUATOR_TAU_PARAM,
    CFL_PARAM,
    CONTROL_PERIOD_PARAM,
    INTEGRATOR_PARAM,
    SUBSTEPS_PARAM,
)
from soft_arm_model.chambers import CHAMBER_PARAMS, GEOMETRY_FIELDS, ChamberGeometry, geometry_of
from soft_arm_model.rod_params import RodParams, rod_from_dict
from soft_arm_model.stability import substeps_for

SIM = Section("sim", (
    CONTROL_PERIOD_PARAM,
    SUBSTEPS_PARAM,
    CFL_PARAM,
    INTEGRATOR_PARAM,
    Param("mode", "lockstep", doc="lockstep: wait for each actuation; realtime: a wall timer",
          choices=("lockstep", "realtime")),
    Param("rate_factor", 1.0, "-", "realtime mode: sim seconds per wall second", low=0.0, low_open=True),
    Param("duration", 10.0, "s", "sim time of the run; <= 0 runs until stopped", dynamic=True),
    ACTUATOR_TAU_PARAM,
    ACTUATOR_DEAD_TIME_PARAM,
    ACTUATOR_SLEW_PARAM,
    Param("command_timeout", 5.0, "s", "wall time without the actuation for the current state",
          low=0.0, low_open=True, dynamic=True),
    Param("timeout_policy", "pause", doc="after command_timeout: pause (re-offer the state), hold or zero",
          choices=("pause", "hold", "zero"), dynamic=True),
), "Time stepping and the run")

# The chambers the valves act on (sim.actuator_slew): the scenario's allocation: geometry, fixed for
# a run (n_c_mode is the controller's: the valves pass every chamber's n_c).
VALVES = Section("allocation", tuple(replace(CHAMBER_PARAMS[n], dynamic=False) for n in GEOMETRY_FIELDS
                                     if n != "n_c_mode"),
                 "The chambers the valves' slew limit acts on (sim.actuator_slew; the scenario's allocation:)")


@dataclass(frozen=True)
class SimConfig:
    rod: RodParams
    control_period: float = 0.005
    substeps: object = "auto"      # "auto" or an integer >= 1
    cfl: float = 0.8
    integrator: str = "verlet"
    mode: str = "lockstep"
    rate_factor: float = 1.0
    duration: float = 10.0
    actuator_tau: float = 0.03
    actuator_dead_time: float = 0.0
    actuator_slew: float = 0.0     # [Pa/s], 0: none (needs chambers)
    command_timeout: float = 5.0
    timeout_policy: str = "pause"
    chambers: ChamberGeometry | None = None   # the valves' chambers (actuator_slew > 0 needs them)
    raw: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        SIM.check({k: getattr(self, k) for k in SIM.names()})
        # refuses an unstable count
        substeps_for(self.rod, self.control_period, self.substeps, self.cfl, self.integrator)
        check_valves(self.actuator_slew, self.chambers)


def check_valves(actuator_slew: float, chambers) -> None:
    """A slew limit needs the chambers it limits (ParameterError naming sim.actuator_slew)."""
    if actuator_slew > 0 and chambers is None:
        raise ParameterError(f"sim.actuator_slew = {actuator_slew!r}: a slew limit acts on chamber pressures, "
                             "and this arm has no chambers (an allocation: section; ideal m_c)")


def sim_config_from_dicts(rod: dict, sim: dict, chambers: dict | None = None) -> SimConfig:
    """The SimConfig of a scenario's rod: and sim: sections (or the nodes' rod.* and sim.*
    parameters); chambers: the allocation: section (or allocation.* values) when the arm has
    chambers, None for ideal m_c. Only a slew limit (sim.actuator_slew > 0) takes them."""
    v = SIM.merge(sim)
    substeps = v["substeps"]
    if substeps != "auto":
        try:
            substeps = int(substeps)
        except ValueError:
            raise ParameterError(f"sim.substeps = {substeps!r}: {SIM['substeps'].rule}") from None
    params, valves = rod_from_dict(rod), None
    if chambers is not None and v["actuator_slew"] > 0:
        valves = geometry_of(VALVES.merge({k: x for k, x in chambers.items() if k in VALVES.names()}),
                             params.length)
    return SimConfig(rod=params, control_period=v["control_period"], substeps=substeps,
                     cfl=v["cfl"], integrator=v["integrator"], mode=v["mode"], rate_factor=v["rate_factor"],
                     duration=v["duration"],
                     actuator_tau=v["actuator_tau"], actuator_dead_time=v["actuator_dead_time"],
                     actuator_slew=v["actuator_slew"], command_timeout=v["command_timeout"],
                     timeout_policy=v["timeout_policy"], chambers=valves,
                     raw={"rod": dict(rod), "sim": dict(sim)})
