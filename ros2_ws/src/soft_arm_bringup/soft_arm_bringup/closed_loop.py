"""In-process closed loop: simulator core + controller core, no ROS. The node graph runs the
same computations in separate processes; this is the reference it must reproduce. Both build
them with the same factories (Simulator, Target and Controller.from_scenario; with estimation.enabled
the sensor model and the estimator, soft_arm_estimation.estimator.Observer, whose estimate the
controllers read with estimation.feedback, as the graph's mocap_node and estimator_node)."""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from soft_arm_control import metrics
from soft_arm_control.controller import Controller
from soft_arm_control.targets import Target
from soft_arm_estimation.estimator import Observer, estimation_in_loop, estimation_settings
from soft_arm_sim.safety import Envelope
from soft_arm_sim.stepper import BlowUpError, Simulator

from .preflight import designed
from .scenario import Scenario


@dataclass
class ClosedLoopLog:
    t: np.ndarray            # [s] (T,)
    p: np.ndarray            # [m] (T, N, 2)
    v: np.ndarray            # [m/s] (T, N, 2)
    theta: np.ndarray        # [rad] (T, N-1)
    p_star: np.ndarray       # [m] (T, N, 2)
    v_star: np.ndarray       # [m/s] (T, N, 2)
    theta_star: np.ndarray   # [rad] (T, N-1)
    k_v: np.ndarray          # [1/s] (T, N, 2)
    m_c: np.ndarray          # [N m] (T, N-1)
    residual_rel: np.ndarray  # [-] (T,)
    solve_time: np.ndarray   # [s] (T,)
    status: np.ndarray       # (T,)
    weights: np.ndarray      # [m] (N,) node weights of the L2 norm over s
    m_c_design: np.ndarray | None = None   # [N m] (T, N-1) before allocation
    pressures: np.ndarray | None = None    # [Pa] (T, n_seg, alpha) when chambers are configured
    alloc_residual: np.ndarray | None = None  # [-] (T,)
    saturated: np.ndarray | None = None    # (T, n_seg, alpha)
    est_p: np.ndarray | None = None        # [m] (T, N, 2) the estimator's, with estimation.enabled
    est_theta: np.ndarray | None = None    # [rad] (T, N-1)
    est_tip_std: np.ndarray | None = None  # [m] (T,) the tip's standard deviation (the filter's)
    feedback: bool = False                 # the controllers read the estimate (estimation.feedback)
    mocap_t: np.ndarray | None = None      # [s] (S,) when each marker sample delivered was taken
    mocap_p: np.ndarray | None = None      # [m] (S, K, 2) the measured markers, NaN where hidden
    error: str | None = None
    wall_time: float = 0.0

    @property
    def p_err(self):
        """||p~||_L2 (T,) [m^1.5]."""
        return metrics.l2(self.weights, self.p - self.p_star)

    @property
    def v_err(self):
        """||p~_t||_L2 (T,) [m^1.5/s]."""
        return metrics.l2(self.weights, self.v - self.v_star)

    def summary(self) -> dict:
        """metrics.tracking and metrics.outer_loop (over the applied steps: the last is not), and
        with an estimator metrics.estimation."""
        est = {} if self.est_p is None else {**metrics.estimation(self.p, self.est_p, self.theta, self.est_theta),
                                             "estimation_feedback": self.feedback}
        return {**metrics.tracking(self.weights, self.p, self.p_star, self.v, self.v_star, self.t),
                **metrics.outer_loop(self.residual_rel[:-1], self.solve_time[:-1], self.status[:-1]), **est,
                "t_final": float(self.t[-1]), "wall_time": self.wall_time, "error": self.error}


class _Stages:
    """run_closed_loop's stage clock: adds each lap's wall time [s] to stages[name]; with stages
    None it does nothing (one attribute test a lap)."""

    def __init__(self, stages: dict | None):
        self.stages, self.t = stages, 0.0

    def start(self) -> None:
        if self.stages is not None:
            self.t = time.perf_counter()

    def lap(self, name: str) -> None:
        if self.stages is not None:
            now = time.perf_counter()
            self.stages[name] = self.stages.get(name, 0.0) + now - self.t
            self.t = now


def _warn(text: str) -> None:
    print(f"closed_loop: warning: {text}", file=sys.stderr, flush=True)


def run_closed_loop(scenario: Scenario, progress=None, duration: float | None = None,
                    initial_offset: np.ndarray | None = None, stages: dict | None = None) -> ClosedLoopLog:
    """The scenario's closed loop; initial_offset [m] (N, 2), if given, is added to the initial
    node positions (row 0, the clamped base, must be zero): the seam of sensitivity studies.
    stages, if given, gets the loop's wall time [s] by stage (target, estimator, controller, log,
    simulator; bench/profile.py). It runs with the graph's nodes' BLAS threads (one:
    soft_arm_common.blas), so that its numbers are theirs whatever the caller's pool."""
    from soft_arm_common.blas import blas_threads_limited

    with blas_threads_limited():
        return _run_closed_loop(scenario, progress, duration, initial_offset, stages)


def _run_closed_loop(scenario, progress, duration, initial_offset, stages) -> ClosedLoopLog:
    scenario = designed(scenario, say=lambda _: None, warn=_warn)   # preflight.design_k_i, as the launcher runs it
    cfg = scenario.sim
    params = cfg.rod
    dt = cfg.control_period
    sim = Simulator.from_scenario(scenario)
    if initial_offset is not None:
        offset = np.asarray(initial_offset, dtype=float)
        if offset.shape != sim.state.p.shape or np.any(offset[0]) or not np.all(np.isfinite(offset)):
            raise ValueError(f"initial_offset: must be finite, of shape {sim.state.p.shape} with row 0 (the "
                             f"clamped base) zero, got shape {offset.shape}")
        sim.state.p += offset
        sim.state_modified()
    target = Target.from_scenario(scenario)      # on the true arm's shapes
    ctl = Controller.from_scenario(scenario)     # on the controller's own rod
    envelope = Envelope.from_scenario(scenario)  # as the sim node applies it
    applied = None
    n_steps = round((cfg.duration if duration is None else duration) / dt)
    n = params.n_nodes
    T = n_steps + 1
    log = ClosedLoopLog(np.zeros(T), np.zeros((T, n, 2)), np.zeros((T, n, 2)), np.zeros((T, n - 1)),
                        np.zeros((T, n, 2)), np.zeros((T, n, 2)), np.zeros((T, n - 1)), np.zeros((T, n, 2)),
                        np.zeros((T, n - 1)), np.zeros(T), np.zeros(T), np.zeros(T, dtype=np.uint8),
                        sim.rod.grid.node_weights, np.zeros((T, n - 1)))
    observer = None
    if estimation_settings(scenario.sections.get("estimation"))["enabled"]:
        observer = Observer.from_scenario(scenario, sim.rod.grid.s_nodes)
        log.est_p, log.est_theta, log.est_tip_std = np.zeros((T, n, 2)), np.zeros((T, n - 1)), np.zeros(T)
        log.feedback = estimation_in_loop(scenario.sections)
    dt_ns = round(dt * 1e9)   # the graph's stamps: the sensor and the estimator take times from them
    wall0 = time.perf_counter()
    k_last = n_steps
    clock = _Stages(stages)
    for k in range(n_steps + 1):
        t = k * dt
        clock.start()
        tg = target(t)
        clock.lap("target")
        st = sim.state
        if observer is not None:
            est = observer.observe(k * dt_ns * 1e-9, st.p)
            log.est_p[k], log.est_theta[k], log.est_tip_std[k] = est.p, est.theta, est.tip_std
        clock.lap("estimator")
        cmd, act = ctl.step(est if log.feedback else st, tg)
        clock.lap("controller")
        if observer is not None:
            observer.apply(k, act.m_c, act.n_c)   # the command sent, as the estimator node takes it
        log.t[k], log.p[k], log.v[k], log.theta[k] = t, st.p, st.v, st.theta
        log.p_star[k], log.v_star[k], log.theta_star[k] = tg.p, tg.p_t, cmd.theta_star
        log.k_v[k], log.m_c[k], log.m_c_design[k] = cmd.result.k_v, act.m_c, act.m_c_design
        a = act.allocation
        if a is not None:
            if log.pressures is None:
                log.pressures = np.zeros((T, *a.pressures.shape))
                log.alloc_residual = np.zeros(T)
                log.saturated = np.zeros((T, *a.pressures.shape), dtype=np.uint8)
            log.pressures[k], log.alloc_residual[k], log.saturated[k] = a.pressures, a.residual_rel, a.saturated
        log.residual_rel[k], log.solve_time[k], log.status[k] = (cmd.result.residual_rel, cmd.result.solve_time,
                                                                cmd.result.status)
        clock.lap("log")
        if k == n_steps:
            break
        try:
            m_c, n_c = sim.valves(act.m_c, act.n_c, None if a is None else a.pressures)
            m_c, n_c, _ = envelope.clip(m_c, n_c, applied)
            sim.step(m_c, n_c)
            applied = m_c
        except BlowUpError as e:
            log.error, k_last = str(e), k
            break
        clock.lap("simulator")
        if progress and (k + 1) % max(1, round(1.0 / dt)) == 0:
            wall = time.perf_counter() - wall0
            progress(f"t = {(k + 1) * dt:.2f} s sim, real-time factor {(k + 1) * dt / wall:.1f}")
    log.wall_time = time.perf_counter() - wall0
    if observer is not None and observer.samples:
        log.mocap_t = np.array([x.t for x in observer.samples])
        log.mocap_p = np.array([x.p for x in observer.samples])
    if k_last < n_steps:
        for name in ("t", "p", "v", "theta", "p_star", "v_star", "theta_star", "k_v", "m_c", "residual_rel",
                     "solve_time", "status", "m_c_design", "pressures", "alloc_residual", "saturated", "est_p",
                     "est_theta", "est_tip_std"):
            if getattr(log, name) is not None:
                setattr(log, name, getattr(log, name)[: k_last + 1])
    return log
