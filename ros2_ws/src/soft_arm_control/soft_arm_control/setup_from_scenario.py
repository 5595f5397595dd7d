"""Build targets and controller settings from a scenario's `target:` and `controller:` sections.

target:
  type: static_shape | arc_sweep
  curvature: 2.0            # static_shape: equilibrium of the model rod under m_c = K_2 * curvature [1/m]
  u0: 2.0, u1: 1.0, frequency: 0.2    # arc_sweep: u(t) = u0 + u1 sin(2 pi f t) [1/m], [Hz]
controller:
  outer:  {solver: sweep | least_squares_baseline, k_q, k_p, k_v_ref, k_v_min, k_v_max, ref_weight,
           smoothing, tolerance, baseline_max_nfev}
  inner:  {k_u, k_theta, k_w, midpoint}
  filter: {bandwidth}
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from soft_arm_sim.params import ParameterError, RodParams
from soft_arm_sim.statics import solve_static

from .gains import FilterParams, InnerLoopGains, OuterLoopGains
from .targets import ArcSweepTarget, StaticShapeTarget

TARGET_FIELDS = {"static_shape": {"type", "curvature"}, "arc_sweep": {"type", "u0", "u1", "frequency"}}


@dataclass(frozen=True)
class ControllerSettings:
    outer: OuterLoopGains
    inner: InnerLoopGains
    filter: FilterParams
    solver: str = "sweep"
    baseline_max_nfev: int | None = 30
    midpoint: bool = True


def _build(cls, section: str, d: dict, extra=()):
    known = {f.name for f in fields(cls)} | set(extra)
    unknown = set(d) - known
    if unknown:
        raise ParameterError(f"controller.{section}: unknown field(s) {sorted(unknown)}; known: {sorted(known)}")
    try:
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items() if k not in extra})
    except TypeError as e:
        raise ParameterError(f"controller.{section}: {e}") from None


def controller_settings(section: dict | None) -> ControllerSettings:
    section = dict(section or {})
    unknown = set(section) - {"outer", "inner", "filter"}
    if unknown:
        raise ParameterError(f"controller: unknown field(s) {sorted(unknown)}; known: ['filter', 'inner', 'outer']")
    outer_d, inner_d = dict(section.get("outer", {})), dict(section.get("inner", {}))
    solver = outer_d.get("solver", "sweep")
    if solver not in ("sweep", "least_squares_baseline"):
        raise ParameterError(f"controller.outer.solver = {solver!r}: must be 'sweep' or 'least_squares_baseline'")
    nfev = outer_d.get("baseline_max_nfev", 30)
    midpoint = inner_d.get("midpoint", True)
    if not isinstance(midpoint, bool):
        raise ParameterError(f"controller.inner.midpoint = {midpoint!r}: must be true or false")
    return ControllerSettings(
        outer=_build(OuterLoopGains, "outer", outer_d, extra=("solver", "baseline_max_nfev")),
        inner=_build(InnerLoopGains, "inner", inner_d, extra=("midpoint",)),
        filter=_build(FilterParams, "filter", dict(section.get("filter", {}))),
        solver=solver, baseline_max_nfev=nfev, midpoint=midpoint)


def build_target(section: dict | None, params: RodParams):
    d = dict(section or {"type": "static_shape", "curvature": 2.0})
    kind = d.get("type", "static_shape")
    if kind not in TARGET_FIELDS:
        raise ParameterError(f"target.type = {kind!r}: must be one of {sorted(TARGET_FIELDS)}")
    unknown = set(d) - TARGET_FIELDS[kind]
    if unknown:
        raise ParameterError(f"target: unknown field(s) {sorted(unknown)} for type {kind}; "
                             f"known: {sorted(TARGET_FIELDS[kind])}")
    from soft_arm_sim.grid import Grid
    grid = Grid(params.length, params.n_nodes)
    if kind == "static_shape":
        u = float(d.get("curvature", 2.0))
        shape = solve_static(params, m_c=np.full(params.n_nodes - 1, params.k2 * u))
        return StaticShapeTarget(shape.p)
    return ArcSweepTarget(grid.s_nodes, float(d.get("u0", 2.0)), float(d.get("u1", 1.0)),
                          float(d.get("frequency", 0.2)))
