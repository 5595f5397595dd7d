"""Controller gains as frozen, validated dataclasses (paper Section IV defaults).

Each field's metadata is its schema entry (unit, meaning, rule, dynamic): `OUTER`, `INNER` and
`FILTER` below are the `controller.*` sections of scenarios and node parameters, and the same
rules validate an instance (schema.check_fields).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section, check_fields, from_dataclass, spec

POSITIVE = {"low": 0.0, "low_open": True}


def _as_pair(obj, name):
    v = getattr(obj, name)
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        v = (float(v), float(v))
    try:
        a, b = v
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {v!r}: must be a number or a pair (y, z)") from None
    object.__setattr__(obj, name, (a, b))


@dataclass(frozen=True)
class OuterLoopGains:
    """Outer loop, paper eq. (desired rotation differential form): K_q = 1, K_p = 4 (times I).

    k_q [m^2/s^2], k_p [1/s^2]: diagonal gains (y, z). K_v(s, t) is solved for; k_v_ref [1/s] is
    the value it is pulled towards when the equation leaves it free, within [k_v_min, k_v_max].
    """

    k_q: tuple = field(default=(1.0, 1.0), metadata=spec("m^2/s^2", "K_q = diag(k_q): the p~_ss gain", dynamic=True,
                                                          **POSITIVE))
    k_p: tuple = field(default=(4.0, 4.0), metadata=spec("1/s^2", "K_p = diag(k_p): the p~ gain", dynamic=True,
                                                          **POSITIVE))
    k_v_ref: tuple = field(default=(4.0, 4.0), metadata=spec("1/s", "K_v where the equation leaves it free",
                                                              dynamic=True, **POSITIVE))
    k_v_min: float = field(default=1e-3, metadata=spec("1/s", "lower bound of K_v", dynamic=True, **POSITIVE))
    k_v_max: float = field(default=1e3, metadata=spec("1/s", "upper bound of K_v", dynamic=True, **POSITIVE))
    ref_weight: float = field(default=1e-2, metadata=spec(
        "-", "weight of |K_v - k_v_ref| against the residual in each node's solve", dynamic=True, **POSITIVE))
    smoothing: float = field(default=1e-3, metadata=spec(
        "-", "weight of |theta* - theta* of the previous step| (force-scaled)", dynamic=True, low=0.0))
    tolerance: float = field(default=1e-6, metadata=spec(
        "-", "relative residual below which a step is STATUS_OK", dynamic=True, **POSITIVE))

    def __post_init__(self):
        for name in ("k_q", "k_p", "k_v_ref"):
            _as_pair(self, name)
        check_fields(self)
        if self.k_v_min >= self.k_v_max:
            raise ParameterError(f"k_v_min = {self.k_v_min!r}: must be < k_v_max = {self.k_v_max!r}")


@dataclass(frozen=True)
class InnerLoopGains:
    """Inner loop, paper eq. (m_c): k_u = 0.5 [m^2/s^2], k_theta = 4 [1/s^2], k_w = 2 [1/s]."""

    k_u: float = field(default=0.5, metadata=spec("m^2/s^2", "theta~_ss gain", dynamic=True, **POSITIVE))
    k_theta: float = field(default=4.0, metadata=spec("1/s^2", "theta~ gain", dynamic=True, **POSITIVE))
    k_w: float = field(default=2.0, metadata=spec("1/s", "theta~_t gain", dynamic=True, **POSITIVE))

    def __post_init__(self):
        check_fields(self)


@dataclass(frozen=True)
class FilterParams:
    """theta* derivative estimator: bandwidth [rad/s] of the third-order tracking filter."""

    bandwidth: float = field(default=40.0, metadata=spec("rad/s", "triple pole of the theta* tracking filter",
                                                         **POSITIVE))

    def __post_init__(self):
        check_fields(self)


SOLVERS = ("sweep", "global", "least_squares_baseline", "axial")
GLOBAL_STARTS = ("previous", "sweep")
LAWS = Section("controller", (
    Param("law", "paper", doc="paper: eq. (m_c) and the design equation, as published; physical: the law "
          "for physical arms (physical.py, docs/physical_control.md); pcc: the PD baseline on segment curvature",
          choices=("paper", "physical", "pcc")),
), "The control law")
OUTER = from_dataclass(OuterLoopGains, "controller.outer", extra=(
    Param("solver", "sweep", doc="the outer-loop solve: sweep from the tip; global (all nodes at once, "
          "global_kernel.py, from global_start); least_squares_baseline (scipy, the paper's method); axial (exact, "
          "in closed form, with the actuator's axial force n_c as a second unknown: outer_axial.py; ideal actuation, "
          "or chambers with allocation.n_c_mode: design)",
          choices=SOLVERS),
    Param("global_start", "previous", doc="global: where each step's solve starts. previous: the last step's "
          "point (a continuation; the equation is met wherever the least-squares baseline meets it), and the "
          "sweep's answer where that fails; sweep: the sweep's answer only (meets it less often, tracks the "
          "transient closer: docs/controller.md)", choices=GLOBAL_STARTS),
    Param("baseline_max_nfev", 30, doc="least_squares_baseline: function evaluations per step", integer=True,
          low=1),
), doc="Outer loop (theta*, K_v), eq. (desired rotation differential form)")
INNER = from_dataclass(InnerLoopGains, "controller.inner", extra=(
    Param("midpoint", True, doc="evaluate eq. (m_c) at the middle of the hold interval", dynamic=True),
), doc="Inner loop, eq. (m_c)")
FILTER = from_dataclass(FilterParams, "controller.filter", doc="theta* derivative filter (derivative_filter.py)")
