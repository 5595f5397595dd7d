"""Controller gains as frozen, validated dataclasses (paper Section IV defaults)."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from soft_arm_sim.params import ParameterError


def _positive(obj, names):
    for name in names:
        v = getattr(obj, name)
        vals = v if isinstance(v, tuple) else (v,)
        for i, x in enumerate(vals):
            label = f"{name}[{i}]" if isinstance(v, tuple) else name
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0:
                raise ParameterError(f"{label} = {x!r}: must be a finite number > 0")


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

    k_q: tuple = (1.0, 1.0)
    k_p: tuple = (4.0, 4.0)
    k_v_ref: tuple = (4.0, 4.0)
    k_v_min: float = 1e-3
    k_v_max: float = 1e3
    ref_weight: float = 1e-2   # weight of |K_v - k_v_ref| against the residual in each node's solve
    smoothing: float = 1e-3    # weight of |theta* - theta*_previous step| (force-scaled) in each node's solve
    tolerance: float = 1e-6    # relative residual below which a step is STATUS_OK

    def __post_init__(self):
        for name in ("k_q", "k_p", "k_v_ref"):
            _as_pair(self, name)
        _positive(self, [f.name for f in fields(self) if f.name != "smoothing"])
        if not (isinstance(self.smoothing, (int, float)) and math.isfinite(self.smoothing) and self.smoothing >= 0):
            raise ParameterError(f"smoothing = {self.smoothing!r}: must be a finite number >= 0")
        if self.k_v_min >= self.k_v_max:
            raise ParameterError(f"k_v_min = {self.k_v_min!r}: must be < k_v_max = {self.k_v_max!r}")


@dataclass(frozen=True)
class InnerLoopGains:
    """Inner loop, paper eq. (m_c): k_u = 0.5 [m^2/s^2], k_theta = 4 [1/s^2], k_w = 2 [1/s]."""

    k_u: float = 0.5
    k_theta: float = 4.0
    k_w: float = 2.0

    def __post_init__(self):
        _positive(self, [f.name for f in fields(self)])


@dataclass(frozen=True)
class FilterParams:
    """theta* derivative estimator: bandwidth [rad/s] of the third-order tracking filter."""

    bandwidth: float = 40.0

    def __post_init__(self):
        _positive(self, ["bandwidth"])
