"""Outer loop: desired rotation theta*(s) and damping K_v(s) from paper eq. (desired rotation
differential form), solved by a sweep from the free tip.

Discretised exactly as the simulator applies forces (soft_arm_sim.rod), the equation at node j is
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

import math
import time
from dataclasses import dataclass

import numpy as np
from soft_arm_sim.grid import Grid
from soft_arm_sim.params import RodParams

from .gains import OuterLoopGains
from .targets import TargetSample

STATUS_OK, STATUS_NOT_CONVERGED, STATUS_HELD = 0, 1, 2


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
    message: str = ""


def laplacian(p_tilde: np.ndarray, k_q, grid: Grid, weights: np.ndarray) -> np.ndarray:
    """[(K_q p~_s)_s] on the nodes (N, 2), zero flux beyond the tip (the natural BC p~_s(l) = 0)."""
    flux = np.asarray(k_q) * (p_tilde[1:] - p_tilde[:-1]) / grid.ds
    out = np.zeros_like(p_tilde)
    out[:-1] += flux
    out[1:] -= flux
    return out / weights[:, None]


def element_force(theta: float, a0: float, a1: float, ks: float, ka: float):
    """N(theta) (2,) and its first derivative for strain vector a = p_s (global)."""
    c, s = math.cos(theta), math.sin(theta)
    al1, al2 = c * a0 + s * a1, -s * a0 + c * a1
    n1, n2 = ks * al1, ka * (al2 - 1.0)
    d_n1, d_n2 = ks * al2, -ka * al1
    f0, f1 = c * n1 - s * n2, s * n1 + c * n2
    return f0, f1, -f1 + (c * d_n1 - s * d_n2), f0 + (s * d_n1 + c * d_n2)


class OuterLoop:
    def __init__(self, params: RodParams, gains: OuterLoopGains = OuterLoopGains(), max_iter: int = 20):
        self.params, self.gains, self.max_iter = params, gains, max_iter
        self.grid = Grid(params.length, params.n_nodes)
        self.weights = self.grid.node_weights
        self.mass = params.rho_sigma * self.weights
        self.gravity = np.asarray(params.gravity)
        self.theta_prev: np.ndarray | None = None
        self.k_v_prev: np.ndarray | None = None

    def design_terms(self, p, v, target: TargetSample):
        """b_j = p*_tt - g + [(K_q p~_s)_s] - K_p p~ and p~_t: the equation's known parts (N, 2)."""
        g = self.gains
        p_tilde = p - target.p
        lap = laplacian(p_tilde, g.k_q, self.grid, self.weights)
        kp = np.asarray(g.k_p) * p_tilde
        b = target.p_tt - self.gravity + lap - kp
        return b, v - target.p_t, lap, kp

    def solve(self, p: np.ndarray, v: np.ndarray, target: TargetSample, theta: np.ndarray | None = None
              ) -> OuterLoopResult:
        """theta*, K_v for the measured p, v (N, 2) and target; theta (N-1,) seeds the first call."""
        t0 = time.perf_counter()
        n = self.params.n_nodes
        g = self.gains
        ks, ka = self.params.k1
        b, pt, lap, kp = self.design_terms(p, v, target)
        a = (p[1:] - p[:-1]) / self.grid.ds
        warm = self.theta_prev if self.theta_prev is not None else (
            theta.copy() if theta is not None else np.zeros(n - 1))
        theta_star = np.empty(n - 1)
        k_v = np.tile(np.asarray(g.k_v_ref, dtype=float), (n, 1))
        res = np.zeros((n, 2))
        forces = np.zeros((n, 2))  # forces[e] = N_e(theta*_e); forces[N-1] = 0 beyond the tip
        f_next = (0.0, 0.0)  # N_j of the element beyond node j (none beyond the tip)
        iters = 0
        ok = True
        kref, kmin, kmax, mu = g.k_v_ref, g.k_v_min, g.k_v_max, g.ref_weight
        for j in range(n - 1, 0, -1):
            m = self.mass[j]
            c0 = f_next[0] - m * b[j, 0]
            c1 = f_next[1] - m * b[j, 1]
            d0, d1 = m * pt[j, 0], m * pt[j, 1]
            th, it, conv = _node_solve(warm[j - 1], a[j - 1, 0], a[j - 1, 1], ks, ka, c0, c1, d0, d1,
                                       kref, kmin, kmax, mu, g.smoothing, self.max_iter)
            iters += it
            ok &= conv
            f0, f1, _, _ = element_force(th, a[j - 1, 0], a[j - 1, 1], ks, ka)
            for i, (dev, dd) in enumerate(((f0 - c0, d0), (f1 - c1, d1))):
                kk = _gain(dev, dd, kref[i], kmin, kmax)
                k_v[j, i] = kk
                res[j, i] = (dev - dd * kk) / m
            theta_star[j - 1] = th
            forces[j - 1] = f0, f1
            f_next = (f0, f1)
        # Residual and the size of the equation's terms, as L2 norms over s.
        w = self.weights

        def l2(x):
            return float(np.sqrt(np.sum(w[1:] * np.sum(x[1:] ** 2, axis=1))))
        r_abs = l2(res)
        rod_term = np.zeros((n, 2))
        rod_term[1:] = (forces[1:] - forces[:-1]) / self.mass[1:, None]
        scale = l2(rod_term) + l2(target.p_tt - self.gravity) + l2(lap) + l2(k_v * pt) + l2(kp) + 1e-300
        r_rel = r_abs / scale
        self.theta_prev = theta_star.copy()
        self.k_v_prev = k_v.copy()
        status = STATUS_OK if ok and r_rel <= g.tolerance else STATUS_NOT_CONVERGED
        msg = "" if ok else "a node's angle iteration did not converge"
        return OuterLoopResult(theta_star, k_v, res, r_abs, r_rel, iters, time.perf_counter() - t0, status,
                               message=msg)


def _gain(dev, dd, kref, kmin, kmax):
    """K_v component for the deviation dev = D K: dev/D within bounds (k_v_ref when D gives no grip)."""
    if abs(dd) < 1e-300:
        return kref
    k = dev / dd
    return kmin if k < kmin else kmax if k > kmax else k


def _node_solve(th, a0, a1, ks, ka, c0, c1, d0, d1, kref, kmin, kmax, mu, lam, max_iter):
    """Gauss-Newton on one node's angle: minimise saturated residual^2 + mu |N - c - D k_v_ref|^2
    + lam |dN/dtheta|^2 (theta - theta_warm)^2 (the last term keeps theta* continuous in time)."""
    th_warm = th
    for it in range(1, max_iter + 1):
        f0, f1, g0, g1 = element_force(th, a0, a1, ks, ka)
        grad = hess = 0.0
        for dev, dd, der, kr in ((f0 - c0, d0, g0, kref[0]), (f1 - c1, d1, g1, kref[1])):
            k = _gain(dev, dd, kr, kmin, kmax)
            sat = abs(dd) < 1e-300 or k in (kmin, kmax)
            r_ref = dev - dd * kr
            if sat:
                r_sat = dev - dd * k
                grad += r_sat * der
                hess += der * der
            grad += mu * r_ref * der
            hess += mu * der * der
        dn2 = g0 * g0 + g1 * g1
        grad += lam * dn2 * (th - th_warm)
        hess += lam * dn2
        step = -grad / hess if hess > 0 else 0.0
        step = max(-0.3, min(0.3, step))
        th += step
        if abs(step) < 1e-12:
            return th, it, True
    return th, max_iter, abs(step) < 1e-8
