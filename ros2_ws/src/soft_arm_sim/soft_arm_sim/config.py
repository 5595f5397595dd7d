"""Simulator configuration: the `sim:` schema section (defaults, units, rules), and one frozen,
validated SimConfig built from it and the rod (soft_arm_model.rod_params: ROD, rod_from_dict), from
ROS parameters or a scenario's sections."""
from __future__ import annotations

from dataclasses import dataclass, field

from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_common.timing import (
    ACTUATOR_DEAD_TIME_PARAM,
    ACTUATOR_TAU_PARAM,
    CFL_PARAM,
    CONTROL_PERIOD_PARAM,
    SUBSTEPS_PARAM,
)
from soft_arm_model.rod_params import RodParams, rod_from_dict
from soft_arm_model.stability import substeps_for

SIM = Section("sim", (
    CONTROL_PERIOD_PARAM,
    SUBSTEPS_PARAM,
    CFL_PARAM,
    Param("mode", "lockstep", doc="lockstep: wait for each actuation; realtime: a wall timer",
          choices=("lockstep", "realtime")),
    Param("rate_factor", 1.0, "-", "realtime mode: sim seconds per wall second", low=0.0, low_open=True),
    Param("duration", 10.0, "s", "sim time of the run; <= 0 runs until stopped", dynamic=True),
    ACTUATOR_TAU_PARAM,
    ACTUATOR_DEAD_TIME_PARAM,
    Param("command_timeout", 5.0, "s", "wall time without the actuation for the current state",
          low=0.0, low_open=True, dynamic=True),
    Param("timeout_policy", "pause", doc="after command_timeout: pause (re-offer the state), hold or zero",
          choices=("pause", "hold", "zero"), dynamic=True),
), "Time stepping and the run")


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
    actuator_dead_time: float = 0.0
    command_timeout: float = 5.0
    timeout_policy: str = "pause"
    raw: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        SIM.check({k: getattr(self, k) for k in SIM.names()})
        substeps_for(self.rod, self.control_period, self.substeps, self.cfl)  # refuses an unstable count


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
                     actuator_tau=v["actuator_tau"], actuator_dead_time=v["actuator_dead_time"],
                     command_timeout=v["command_timeout"],
                     timeout_policy=v["timeout_policy"],
                     raw={"rod": dict(rod), "sim": dict(sim)})
