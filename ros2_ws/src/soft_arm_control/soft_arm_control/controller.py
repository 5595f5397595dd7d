"""The whole inner-outer loop controller for one control step (what the two nodes do together):
outer loop -> theta* derivative filter -> inner loop m_c."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from soft_arm_sim.params import RodParams
from soft_arm_sim.rod import RodState

from .allocation import Allocator, allocate
from .derivative_filter import DerivativeFilter
from .gains import FilterParams, InnerLoopGains, OuterLoopGains
from .inner_loop import InnerLoop
from .outer_loop import STATUS_HELD, OuterLoop, OuterLoopResult
from .outer_loop_baseline import BaselineOuterLoop
from .targets import TargetSample


@dataclass
class OuterCommand:
    """What the outer-loop node publishes: the solve and the filtered theta* triple."""

    result: OuterLoopResult
    theta_star: np.ndarray
    theta_star_t: np.ndarray
    theta_star_tt: np.ndarray


class OuterStage:
    """Outer-loop solve plus the theta* derivative filter (the outer-loop node's core)."""

    def __init__(self, params: RodParams, dt: float, gains=OuterLoopGains(), filt=FilterParams(),
                 solver: str = "sweep", baseline_max_nfev: int | None = 30):
        if solver == "sweep":
            self.solver = OuterLoop(params, gains)
        elif solver == "least_squares_baseline":
            self.solver = BaselineOuterLoop(params, gains, max_nfev=baseline_max_nfev)
        else:
            from soft_arm_sim.params import ParameterError
            raise ParameterError(f"outer.solver = {solver!r}: must be 'sweep' or 'least_squares_baseline'")
        self.filter = DerivativeFilter(params.n_nodes - 1, dt, filt.bandwidth)
        self._last: OuterCommand | None = None

    def step(self, state: RodState, target: TargetSample) -> OuterCommand:
        try:
            res = self.solver.solve(state.p, state.v, target, theta=state.theta)
            ok = np.all(np.isfinite(res.theta_star)) and np.all(np.isfinite(res.k_v))
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
            res, ok = None, False
            err = str(e)
        if not ok:
            if self._last is None:
                raise RuntimeError("outer loop failed on its first step")
            held = self._last.result
            res = OuterLoopResult(held.theta_star, held.k_v, held.residual, held.residual_abs, held.residual_rel,
                                  0, 0.0, STATUS_HELD, held.solver,
                                  message=f"solver failed ({err if res is None else 'non-finite output'}); held")
        th, th_t, th_tt = self.filter.update(res.theta_star)
        self._last = OuterCommand(res, res.theta_star, th_t, th_tt)
        return self._last


class Controller:
    """Outer stage + inner loop, in process."""

    def __init__(self, params: RodParams, dt: float, outer_gains=OuterLoopGains(), inner_gains=InnerLoopGains(),
                 filt=FilterParams(), solver: str = "sweep", baseline_max_nfev: int | None = 30,
                 midpoint: bool = True, geometry=None):
        self.outer = OuterStage(params, dt, outer_gains, filt, solver, baseline_max_nfev)
        self.inner = InnerLoop(params, inner_gains, dt, midpoint)
        self.allocator = None if geometry is None else Allocator(geometry, self.inner.grid)
        self.last_allocation = None

    @classmethod
    def from_settings(cls, params: RodParams, dt: float, settings, geometry=None) -> Controller:
        return cls(params, dt, settings.outer, settings.inner, settings.filter, settings.solver,
                   settings.baseline_max_nfev, settings.midpoint, geometry)

    def step(self, state: RodState, target: TargetSample):
        """(outer command, designed m_c, realised m_c, realised n_c or None)."""
        cmd = self.outer.step(state, target)
        m_c = self.inner.m_c(state.p, state.theta, state.omega, cmd.theta_star, cmd.theta_star_t,
                             cmd.theta_star_tt, v=state.v)
        if self.allocator is None:
            return cmd, m_c, m_c, None
        self.last_allocation = alloc = allocate(self.allocator, m_c)
        return cmd, m_c, alloc.m_c, alloc.n_c
