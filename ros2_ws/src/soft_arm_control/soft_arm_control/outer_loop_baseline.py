"""Baseline outer loop as the paper solves it: one nonlinear least-squares problem over all
unknowns (lsqnonlin in MATLAB; here scipy.optimize.least_squares, trust-region reflective,
bounds on K_v and theta, sparse Jacobian pattern), warm-started from the previous step.

Unknowns: theta*_e (N-1) and K_v,j (nodes 1..N-1, two each): 3(N-1), the paper's 3N less the
clamped base. Residuals: the same discrete design equation as outer_loop.OuterLoop, 2(N-1).
"""
from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix
from soft_arm_model.rod import element_forces
from soft_arm_model.rod_params import RodParams

from .gains import OuterLoopGains
from .outer_loop import STATUS_NOT_CONVERGED, STATUS_OK, OuterLoop, OuterLoopResult
from .targets import TargetSample


class BaselineOuterLoop(OuterLoop):
    def __init__(self, params: RodParams, gains: OuterLoopGains = OuterLoopGains(), max_nfev: int | None = 30,
                 tol: float = 1e-10):
        super().__init__(params, gains)
        self.max_nfev, self.tol = max_nfev, tol
        n = params.n_nodes
        pat = lil_matrix((2 * (n - 1), 3 * (n - 1)), dtype=int)
        for j in range(1, n):
            rows = [2 * (j - 1), 2 * (j - 1) + 1]
            cols = [j - 1] + ([j] if j < n - 1 else []) + [n - 1 + 2 * (j - 1), n - 1 + 2 * (j - 1) + 1]
            for r in rows:
                pat[r, cols] = 1
        self.pattern = pat.tocsr()

    def _forces(self, theta, a):
        """Element forces with a zero row beyond the tip, (N, 2)."""
        return np.vstack([element_forces(theta, a, np.asarray(self.params.k1)), np.zeros((1, 2))])

    def solve(self, p, v, target: TargetSample, theta=None) -> OuterLoopResult:
        t0 = time.perf_counter()
        n = self.params.n_nodes
        g = self.gains
        b, pt, lap, kp = self.design_terms(p, v, target)
        a = (p[1:] - p[:-1]) / self.grid.ds
        m = self.mass[1:, None]

        def residual(x):
            th, kv = x[: n - 1], x[n - 1:].reshape(n - 1, 2)
            f = self._forces(th, a)
            rod = (f[1:] - f[:-1]) / m
            return (rod - b[1:] + kv * pt[1:]).ravel()

        th0 = self.theta_prev if self.theta_prev is not None else (
            theta.copy() if theta is not None else np.zeros(n - 1))
        kv0 = self.k_v_prev[1:] if self.k_v_prev is not None else np.tile(g.k_v_ref, (n - 1, 1))
        x0 = np.concatenate([th0, np.clip(kv0, g.k_v_min * 1.0001, g.k_v_max * 0.9999).ravel()])
        lo = np.concatenate([np.full(n - 1, -np.pi), np.full(2 * (n - 1), g.k_v_min)])
        hi = np.concatenate([np.full(n - 1, np.pi), np.full(2 * (n - 1), g.k_v_max)])
        x0[: n - 1] = np.clip(x0[: n - 1], -np.pi + 1e-9, np.pi - 1e-9)
        sol = least_squares(residual, x0, bounds=(lo, hi), jac_sparsity=self.pattern, method="trf",
                            xtol=self.tol, ftol=self.tol, gtol=self.tol, max_nfev=self.max_nfev)
        th, kv = sol.x[: n - 1], sol.x[n - 1:].reshape(n - 1, 2)
        res = np.zeros((n, 2))
        res[1:] = sol.fun.reshape(n - 1, 2)
        k_v = np.vstack([np.asarray(g.k_v_ref, dtype=float)[None, :], kv])
        r_abs, r_rel = self.residual_norms(res, self._forces(th, a), target, lap, k_v * pt, kp)
        self.theta_prev, self.k_v_prev = th.copy(), k_v.copy()
        status = STATUS_OK if r_rel <= g.tolerance else STATUS_NOT_CONVERGED
        return OuterLoopResult(th, k_v, res, r_abs, r_rel, int(sol.nfev), time.perf_counter() - t0, status,
                               solver="least_squares_baseline", message=sol.message if status else "")
