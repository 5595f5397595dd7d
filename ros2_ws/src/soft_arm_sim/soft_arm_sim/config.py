"""Simulator configuration: one frozen dataclass, validated in one place, built from a flat dict
(ROS parameters or the `rod:` / `sim:` sections of a scenario YAML)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .params import Damping, ParameterError, RodParams
from .stability import max_stable_dt

ROD_FIELDS = {
    "model": "paper",          # "paper" (normalised K_3, K_4, K_5) or "physical"
    "n_nodes": 11,
    "length": 0.5,             # [m]
    "gravity": [0.0, 0.0],     # [m/s^2] (g_y, g_z)
    # paper model
    "k3": [1.0, 1.5], "k4": 1.0, "k5": 1.5, "k5_reading": "proportional",
    # physical model
    "density": 1070.0, "youngs_modulus": 1.0e6, "poisson_ratio": 0.5, "radius": 0.01,
    # damping (both models)
    "viscous_linear": 0.0, "viscous_angular": 0.0, "kelvin_voigt": 0.0,
}
SIM_FIELDS = {
    "control_period": 0.005,   # [s] period of states and actuation (the paper's dt)
    "substeps": "auto",        # "auto" or an integer
    "cfl": 0.8,                # safety factor on the stability limit, (0, 1]
    "mode": "lockstep",        # "lockstep" or "realtime"
    "rate_factor": 1.0,        # realtime mode: sim seconds per wall second
    "duration": 10.0,          # [s] sim time; <= 0 runs until stopped
    "command_timeout": 5.0,    # [s] wall time without the actuation for the current state
    "timeout_policy": "pause",  # "pause" (lockstep: wait, re-offering the state), "hold" or "zero"
}


@dataclass(frozen=True)
class SimConfig:
    rod: RodParams
    control_period: float = 0.005
    substeps: object = "auto"
    cfl: float = 0.8
    mode: str = "lockstep"
    rate_factor: float = 1.0
    duration: float = 10.0
    command_timeout: float = 5.0
    timeout_policy: str = "pause"
    raw: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        cp = self.control_period
        if not (isinstance(cp, (int, float)) and math.isfinite(cp) and cp > 0):
            raise ParameterError(f"control_period = {cp!r}: must be a finite number > 0")
        if self.mode not in ("lockstep", "realtime"):
            raise ParameterError(f"mode = {self.mode!r}: must be 'lockstep' or 'realtime'")
        if not (isinstance(self.rate_factor, (int, float)) and self.rate_factor > 0):
            raise ParameterError(f"rate_factor = {self.rate_factor!r}: must be > 0")
        if not (isinstance(self.command_timeout, (int, float)) and self.command_timeout > 0):
            raise ParameterError(f"command_timeout = {self.command_timeout!r}: must be > 0")
        if self.timeout_policy not in ("pause", "hold", "zero"):
            raise ParameterError(f"timeout_policy = {self.timeout_policy!r}: must be 'pause', 'hold' or 'zero'")
        if not (isinstance(self.cfl, (int, float)) and 0 < self.cfl <= 1):
            raise ParameterError(f"cfl = {self.cfl!r}: must be in (0, 1]")
        if self.substeps != "auto":
            if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
                raise ParameterError(f"substeps = {self.substeps!r}: must be 'auto' or an integer >= 1")
            limit = max_stable_dt(self.rod)
            if cp / self.substeps >= limit:
                raise ParameterError(
                    f"substeps = {self.substeps}: control_period / substeps = {cp / self.substeps:.3e} s exceeds "
                    f"the stability limit {limit:.3e} s at N = {self.rod.n_nodes}; use 'auto' or "
                    f">= {math.ceil(cp / limit + 1e-12)}")


def _coerce(section: str, defaults: dict, d: dict) -> dict:
    """Merge d over defaults; numbers written as strings (YAML 1.1 reads '5.0e5' as text) become floats."""
    unknown = set(d) - set(defaults)
    if unknown:
        raise ParameterError(f"{section}: unknown field(s) {sorted(unknown)}; known: {sorted(defaults)}")
    out = {**defaults, **d}
    for k, default in defaults.items():
        if isinstance(default, float) and isinstance(out[k], str):
            try:
                out[k] = float(out[k])
            except ValueError:
                raise ParameterError(f"{section}.{k} = {out[k]!r}: must be a number") from None
    return out


def rod_from_dict(d: dict) -> RodParams:
    v = _coerce("rod", ROD_FIELDS, d)
    damping = Damping(viscous_linear=v["viscous_linear"], viscous_angular=v["viscous_angular"],
                      kelvin_voigt=v["kelvin_voigt"])
    if v["model"] == "paper":
        return RodParams.paper(n_nodes=v["n_nodes"], length=v["length"], k3=v["k3"], k4=v["k4"], k5=v["k5"],
                               k5_reading=v["k5_reading"], gravity=v["gravity"], damping=damping)
    if v["model"] == "physical":
        return RodParams.physical(n_nodes=v["n_nodes"], length=v["length"], density=v["density"],
                                  youngs_modulus=v["youngs_modulus"], radius=v["radius"],
                                  poisson_ratio=v["poisson_ratio"], gravity=v["gravity"], damping=damping)
    raise ParameterError(f"rod.model = {v['model']!r}: must be 'paper' or 'physical'")


def sim_config_from_dicts(rod: dict, sim: dict) -> SimConfig:
    v = _coerce("sim", SIM_FIELDS, sim)
    substeps = v["substeps"]
    if isinstance(substeps, str) and substeps != "auto":
        try:
            substeps = int(substeps)
        except ValueError:
            raise ParameterError(f"substeps = {substeps!r}: must be 'auto' or an integer >= 1") from None
    return SimConfig(rod=rod_from_dict(rod), control_period=v["control_period"], substeps=substeps,
                     cfl=v["cfl"], mode=v["mode"], rate_factor=v["rate_factor"], duration=v["duration"],
                     command_timeout=v["command_timeout"], timeout_policy=v["timeout_policy"],
                     raw={"rod": dict(rod), "sim": dict(sim)})
