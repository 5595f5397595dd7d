"""Outer loop: desired rotation theta*(s) and damping K_v(s) from paper eq. (desired rotation
differential form), solved by a sweep from the free tip.

Discretised exactly as the simulator applies forces (soft_arm_model.rod), the equation at node j is
    (N_j(theta*_j) - N_{j-1}(theta*_{j-1})) / (rho_sigma w_j) + g - p*_tt,j
        = [(K_q p~_s)_s]_j - K_v,j p~_t,j - K_p p~_j,           j = 1..N-1,
with N_e(theta) = R(theta) K_1 (R(theta)^T (p_{e+1} - p_e)/ds - qbar) the element force for the
measured positions and N_{N-1} = 0 beyond the free tip. Going from the tip to the base, node j
fixes N_{j-1}: one angle theta*_{j-1} and two gains K_v,j > 0 must meet two equations. Each node
is a 1-D problem in the angle (Gauss-Newton with analytic derivatives, warm-started from the
previous step): the residual where the gains saturate comes first, then the distance of K_v from
k_v_ref. theta*(0) = 0 (the base frame) and theta*_s(l) = theta_s(l) (no moment beyond the tip)
hold by construction of the grid.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from soft_arm_model.grid import Grid
from soft_arm_model.rod_params import RodParams

from . import global_kernel
from .gains import OuterLoopGains
from .sweep_kernel import sweep, warm_up
from .targets import TargetSample

STATUS_OK, STATUS_NOT_CONVERGED, STATUS_HELD = 0, 1, 2


class LazyText:
    """A str field that may be given as a function of no arguments: the text is built the first
    time it is read, and kept (a diagnostic that costs more than the step it explains, e.g. the
    outer loop's NOT_CONVERGED reasons, is built only for whoever reads it)."""

    def __set_name__(self, owner, name):
        self.slot = "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:
            return ""   # the dataclass's default
        value = obj.__dict__.get(self.slot, "")
        if callable(value):
            value = obj.__dict__[self.slot] = value()
        return value

    def __set__(self, obj, value):
        obj.__dict__[self.slot] = value


@dataclass
class OuterLoopResult:
    theta_star: np.ndarray   # [rad] (N-1,) on the elements
    k_v: np.ndarray          # [1/s] (N, 2) diagonal of K_v on the nodes (node 0 unused: k_v_ref)
    residual: np.ndarray     # [m/s^2] (N, 2) design-equation residual per node (node 0: 0)
    residual_abs: float      # [m/s^2] ||residual||_L2 over s
    residual_rel: float      # [-] residual_abs / (sum of the L2 norms of the equation's terms)
    iterations: int          # Gauss-Newton iterations summed over the nodes
    solve_time: float        # [s] wall
    status: int
    solver: str = "sweep"
    message: str = LazyText()   # "" when OK, else why not (built when first read)
    n_c_star: np.ndarray | None = None   # [N] (N-1,) designed axial force on the elements (solver "axial")


def laplacian(p_tilde: np.ndarray, k_q, grid: Grid, weights: np.ndarray) -> np.ndarray:
    """[(K_q p~_s)_s] on the nodes (N, 2), zero flux beyond the tip (the natural BC p~_s(l) = 0)."""
    flux = np.asarray(k_q) * (p_tilde[1:] - p_tilde[:-1]) / grid.ds
    out = np.zeros_like(p_tilde)
    out[:-1] += flux
    out[1:] -= flux
    return out / weights[:, None]


class OuterLoop:
    """The sweep from the tip (solver "sweep"); with global_solve=True (solver "global") a
    Levenberg-Marquardt solve over all nodes at once (global_kernel.py), from the previous step's
    point and, where that does not meet the equation, from the sweep's answer (_global)."""

    def __init__(self, params: RodParams, gains: OuterLoopGains = OuterLoopGains(), max_iter: int = 20,
                 global_solve: bool = False, global_iter: int = 60, global_start: str = "previous"):
        self.params, self.gains, self.max_iter = params, gains, max_iter
        self.global_solve, self.global_iter, self.global_start = global_solve, global_iter, global_start
        if global_solve:
            global_kernel.warm_up()
        self.grid = Grid(params.length, params.n_nodes)
        self.weights = self.grid.node_weights
        self.mass = params.rho_sigma * self.weights
        self.gravity = np.asarray(params.gravity)
        self.theta_prev: np.ndarray | None = None
        self.k_v_prev: np.ndarray | None = None
        warm_up()  # compiled now, not in the first control step

    def design_terms(self, p, v, target: TargetSample):
        """b_j = p*_tt - g + [(K_q p~_s)_s] - K_p p~ and p~_t: the equation's known parts (N, 2)."""
        g = self.gains
        p_tilde = p - target.p
        lap = laplacian(p_tilde, g.k_q, self.grid, self.weights)
        kp = np.asarray(g.k_p) * p_tilde
        b = target.p_tt - self.gravity + lap - kp
        return b, v - target.p_t, lap, kp

    def residual_norms(self, res, forces, target: TargetSample, lap, damping, kp) -> tuple[float, float]:
        """(||residual||_L2 [m/s^2], relative to the sum of the L2 norms of the equation's terms).

        forces (N, 2): element forces N_e(theta*_e), with forces[N-1] = 0 beyond the tip; damping = K_v p~_t.
        """
        rod_term = np.zeros_like(forces)
        rod_term[1:] = (forces[1:] - forces[:-1]) / self.mass[1:, None]
        terms = np.stack([res, rod_term, target.p_tt - self.gravity, lap, damping, kp])
        norms = np.sqrt(np.einsum("n,knc->k", self.weights[1:], terms[:, 1:] ** 2))
        r_abs = float(norms[0])
        return r_abs, r_abs / (float(norms[1:].sum()) + 1e-300)

    def solve(self, p: np.ndarray, v: np.ndarray, target: TargetSample, theta: np.ndarray | None = None
              ) -> OuterLoopResult:
        """theta*, K_v for the measured p, v (N, 2) and target; theta (N-1,) seeds the first call."""
        t0 = time.perf_counter()
        g = self.gains
        b, pt, lap, kp = self.design_terms(p, v, target)
        a = (p[1:] - p[:-1]) / self.grid.ds
        if self.global_solve:
            theta_star, k_v, res, forces, iters, ok, r_abs, r_rel = self._global(a, b, pt, target, lap, kp, theta)
            solver = "global"
        else:
            theta_star, k_v, res, forces, iters, ok = self._sweep(a, b, pt, theta)
            r_abs, r_rel = self.residual_norms(res, forces, target, lap, k_v * pt, kp)
            solver = "sweep"
        self.theta_prev = theta_star.copy()
        self.k_v_prev = k_v.copy()
        status = STATUS_OK if ok and r_rel <= g.tolerance else STATUS_NOT_CONVERGED
        msg = "" if status == STATUS_OK else lambda g=g: not_converged_text(g, res, k_v, pt, ok, r_rel)
        return OuterLoopResult(theta_star, k_v, res, r_abs, r_rel, iters, time.perf_counter() - t0, status,
                               solver=solver, message=msg)

    def _sweep(self, a, b, pt, theta):
        """The sweep from the tip, warm-started from the previous step's theta* (else theta, else 0)."""
        g = self.gains
        ks, ka = self.params.k1
        warm = (self.theta_prev if self.theta_prev is not None else
                theta if theta is not None else np.zeros(self.params.n_nodes - 1))
        kr0, kr1 = (float(k) for k in g.k_v_ref)
        return sweep(a, b, pt, self.mass, np.ascontiguousarray(warm, dtype=float), float(ks), float(ka), kr0, kr1,
                     float(g.k_v_min), float(g.k_v_max), float(g.ref_weight), float(g.smoothing), self.max_iter)

    def _global(self, a, b, pt, target, lap, kp, theta):
        """The global solve: with global_start "previous", first from the previous step's
        (theta*, K_v), a continuation; where that does not meet the equation (or on the first
        step, or with global_start "sweep"), from the sweep's answer, and the smaller residual is
        kept. Returns the sweep's tuple (the residual with the sweep's
        sign: right-hand side minus left-hand side) and (||r||_L2, relative).

        Continuation is what keeps the closed loop where the equation can hold: the design
        equation leaves one degree of freedom per node (3 unknowns, 2 equations), and a point
        near the last one keeps K_v off its bounds. On paper_damped (N = 11) the loop from the
        sweep's answer alone met the equation on 41.6 % of its steps (median relative residual
        1.8e-4), the least-squares baseline, warm-started, on 54.7 % (9.6e-9); this one on
        65.4 % (1.8e-13), and on the baseline's own states wherever the baseline does
        (docs/controller.md)."""
        g = self.gains
        ks, ka = self.params.k1
        kr0, kr1 = (float(k) for k in g.k_v_ref)

        def from_start(theta0, k_v0):
            theta_star, k_v, r_glob, forces, it, ok = global_kernel.solve(
                theta0, k_v0, a, b, pt, self.mass, self.weights, float(ks), float(ka), kr0, kr1, float(g.k_v_min),
                float(g.k_v_max), 1e-20, self.global_iter, 1e-12)
            res = -r_glob
            return (theta_star, k_v, res, forces, it, ok) + self.residual_norms(res, forces, target, lap,
                                                                                  k_v * pt, kp)
        best, iters = None, 0
        if self.global_start == "previous" and self.theta_prev is not None and self.k_v_prev is not None:
            best = from_start(self.theta_prev, self.k_v_prev)
            iters = best[4]
            if best[5] and best[7] <= g.tolerance:
                return best
        theta_s, k_v_s, _, _, it_s, _ = self._sweep(a, b, pt, theta)
        other = from_start(theta_s, k_v_s)
        iters += it_s + other[4]
        if best is None or other[6] < best[6]:
            best = other
        return best[:4] + (iters,) + best[5:]


def text_on_change(result: OuterLoopResult, previous_status: int | None) -> str:
    """The result's message when its status differs from the previous step's, else "" (a run of
    steps of one status explains itself at its first step; the text is then not built at all: it
    costs more than the solve). The graph's outer_command carries this."""
    return result.message if result.status != previous_status else ""


def not_converged_text(g: OuterLoopGains, res, k_v, pt, converged: bool, r_rel: float) -> str:
    """Why the equation does not hold (the result's message): the nodes where a gain sits at its
    bound (p~_t has the wrong sign for a K_v within bounds) or where p~_t = 0 (no gain has any
    grip), else that the iteration did not converge. res, k_v, pt (N, 2) as solve has them."""
    scale, grip = np.abs(res).max(), 1e-12 * max(np.abs(pt).max(), 1e-300)
    parts = []
    for j in range(1, res.shape[0]):
        left = [c for c in range(2) if abs(res[j, c]) > 1e-6 * scale]
        still = [c for c in left if abs(pt[j, c]) <= grip]
        bound = [c for c in left if c not in still and (
            k_v[j, c] <= g.k_v_min * (1 + 1e-6) or k_v[j, c] >= g.k_v_max * (1 - 1e-6))]
        if bound:
            parts.append(f"node {j}: p~_t has the wrong sign for K_v > 0 in {' and '.join('yz'[c] for c in bound)}")
        if still:
            parts.append(f"node {j}: p~_t = 0 in {' and '.join('yz'[c] for c in still)} (K_v has no grip)")
    if not parts:
        what = "the iteration did not converge" if not converged else "no gain at a bound"
        return f"relative residual {r_rel:.2e} above the tolerance ({what})"
    more = f" (+{len(parts) - 3} more)" if len(parts) > 3 else ""
    return "; ".join(parts[:3]) + more + f"; least-squares point returned (relative residual {r_rel:.2e})"
