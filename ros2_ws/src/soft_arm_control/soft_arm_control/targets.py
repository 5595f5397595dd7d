"""Task-space targets p*(s, t) with their first and second time derivatives.

The paper gives no formula for its "initially bent" desired shape. Two families:
  StaticShapeTarget  a fixed shape p*(s) (p*_t = p*_tt = 0), e.g. the equilibrium of the model
                     rod under a uniform m_c = K_2 u*, which is a constant-curvature arc when g = 0
                     and is exactly reachable by the rod (it includes the stretch gravity causes).
  ArcSweepTarget     an unstretched arc whose curvature varies in time,
                     u(t) = u0 + u1 sin(2 pi f t): p*(s) = int_0^s (-sin(u r), cos(u r)) dr.
All arrays are (N, 2) in (y, z) on the node grid.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_sim.grid import Grid
from soft_arm_sim.params import RodParams
from soft_arm_sim.statics import solve_static

TARGET = Section("target", (
    Param("type", "static_shape", doc="static_shape or arc_sweep", choices=("static_shape", "arc_sweep"),
          dynamic=True),
    Param("curvature", 2.0, "1/m", "static_shape: equilibrium of the model rod under m_c = K_2 * curvature",
          dynamic=True),
    Param("u0", 2.0, "1/m", "arc_sweep: mean curvature", dynamic=True),
    Param("u1", 1.0, "1/m", "arc_sweep: curvature amplitude", dynamic=True),
    Param("frequency", 0.2, "Hz", "arc_sweep: u(t) = u0 + u1 sin(2 pi frequency t)", dynamic=True),
), "The task-space target p*(s, t)")
TARGET_FIELDS = {"static_shape": ("type", "curvature"), "arc_sweep": ("type", "u0", "u1", "frequency")}


@dataclass(frozen=True)
class TargetSample:
    p: np.ndarray      # [m]      (N, 2)
    p_t: np.ndarray    # [m/s]    (N, 2)
    p_tt: np.ndarray   # [m/s^2]  (N, 2)


class StaticShapeTarget:
    def __init__(self, p: np.ndarray):
        self.p = np.asarray(p, dtype=float).copy()
        self._zero = np.zeros_like(self.p)

    def __call__(self, t: float) -> TargetSample:
        return TargetSample(self.p, self._zero, self._zero)


class ArcSweepTarget:
    """Arc of curvature u(t) = u0 + u1 sin(2 pi f t) [1/m], arc length parametrised (unstretched)."""

    def __init__(self, s_nodes: np.ndarray, u0: float, u1: float = 0.0, frequency: float = 0.0, order: int = 24):
        self.s = np.asarray(s_nodes, dtype=float)
        self.u0, self.u1, self.f = float(u0), float(u1), float(frequency)
        x, w = np.polynomial.legendre.leggauss(order)
        # Gauss points on [0, s_j] for every node: r = s_j (x + 1)/2, weight s_j w / 2.
        self._r = 0.5 * self.s[:, None] * (x[None, :] + 1.0)
        self._w = 0.5 * self.s[:, None] * w[None, :]

    def curvature(self, t: float):
        ph = 2.0 * math.pi * self.f * t
        u = self.u0 + self.u1 * math.sin(ph)
        u_t = self.u1 * 2.0 * math.pi * self.f * math.cos(ph)
        u_tt = -self.u1 * (2.0 * math.pi * self.f) ** 2 * math.sin(ph)
        return u, u_t, u_tt

    def __call__(self, t: float) -> TargetSample:
        u, u_t, u_tt = self.curvature(t)
        phi = u * self._r
        c, s = np.cos(phi), np.sin(phi)
        r, w = self._r, self._w
        p = np.stack([(-s * w).sum(1), (c * w).sum(1)], axis=1)
        dp = np.stack([(-r * c * w).sum(1), (-r * s * w).sum(1)], axis=1)         # dp/du
        d2p = np.stack([(r * r * s * w).sum(1), (-r * r * c * w).sum(1)], axis=1)  # d2p/du2
        return TargetSample(p, dp * u_t, d2p * u_t**2 + dp * u_tt)


def build_target(section: dict | None, params: RodParams):
    """A scenario's `target:` section (the fields of its type only) as a target p*(t)."""
    d = dict(section or {"type": "static_shape", "curvature": 2.0})
    kind = d.get("type", "static_shape")
    TARGET["type"].check(kind, "target.type")
    unknown = set(d) - set(TARGET_FIELDS[kind])
    if unknown:
        raise ParameterError(f"target: unknown field(s) {sorted(unknown)} for type {kind}; "
                             f"known: {sorted(TARGET_FIELDS[kind])}")
    v = TARGET.merge(d)
    if kind == "static_shape":
        shape = solve_static(params, m_c=np.full(params.n_nodes - 1, params.k2 * v["curvature"]))
        return StaticShapeTarget(shape.p)
    return ArcSweepTarget(Grid(params.length, params.n_nodes).s_nodes, v["u0"], v["u1"], v["frequency"])


def target_of_type(values: dict) -> dict:
    """The fields of values (all of TARGET's) that its type uses."""
    return {k: values[k] for k in TARGET_FIELDS.get(values["type"], values)}
