"""The outer loop with the actuator's axial force (solver "axial"): paper eq. (desired rotation
differential form) solved exactly, in closed form, with n_c as a second unknown per element.

With m_c alone the equation has one actuated unknown per element (theta*) for two equations per
node, and K_v > 0 must absorb the rest; where p~_t has the wrong sign it cannot (the status
NOT_CONVERGED of the sweep and the global solve). An internal moment bends the rod but cannot
stretch it, so the rod's axial mode is out of m_c's reach (docs/controller.md). The paper's
actuator model, eq. (actuator model), also has an axial force n_c = sum_i P_i A_i (local b_3),
which pressure-driven chambers do make. Taking it as the second unknown, the element force

    N_e(theta_e, n_e) = R(theta_e) (K_1 (R(theta_e)^T a_e - qbar) - n_e b_3),   a_e = p_s,

can take any value F_e: with K_v = k_v_ref the equation fixes F from the free tip
(F_{N-1} = 0, F_{j-1} = F_j - m_j (b_j - K_v p~_t,j)), and each element then has

    b_2 . (K_s a_e - F_e) = 0   ->   b_3(theta*_e) = d_e / |d_e|,  d_e = K_s a_e - F_e,
    n_e = K_a (a_e . b_3 - 1) - F_e . b_3,

one rotation (the branch with b_3 . a_e > 0, unwrapped to the measured theta) and one force. So
the closed loop is the paper's target dynamics wherever theta follows theta*. Vectorised: O(N).
"""
from __future__ import annotations

import time

import numpy as np
from soft_arm_model.rod import elastic_force, local_strain, to_global

from .outer_loop import STATUS_NOT_CONVERGED, STATUS_OK, OuterLoop, OuterLoopResult


def tip_forces(b: np.ndarray, pt: np.ndarray, mass: np.ndarray, k_v: np.ndarray) -> np.ndarray:
    """F (N, 2) [N]: the element forces that meet the equation at every node for the gains K_v
    (N, 2), with F[N-1] = 0 beyond the tip; b, p~_t (N, 2) and the node masses m_j (N,) [kg]."""
    load = mass[1:, None] * (b[1:] - k_v[1:] * pt[1:])
    forces = np.zeros_like(b)
    forces[:-1] = -np.cumsum(load[::-1], axis=0)[::-1]
    return forces


def rotation_and_axial_force(a: np.ndarray, forces: np.ndarray, ks: float, ka: float, theta_ref: np.ndarray):
    """(theta* (N-1,) [rad], n_c* (N-1,) [N] along b_3, degenerate (N-1,) bool) with
    N_e(theta*_e, n_c*_e) = forces_e for the strain vectors a = p_s (N-1, 2). theta* is the branch
    with b_3 . a > 0, within pi of theta_ref (the measured rotation). Where d = K_s a - F vanishes
    (degenerate) no rotation is preferred and theta_ref is kept."""
    d = ks * a - forces
    flip = np.einsum("ec,ec->e", d, a) < 0.0
    d[flip] *= -1.0
    size = np.hypot(d[:, 0], d[:, 1])
    degenerate = size <= 1e-12 * (ks * np.hypot(a[:, 0], a[:, 1]) + np.hypot(forces[:, 0], forces[:, 1]) + 1e-300)
    raw = np.arctan2(-d[:, 0], d[:, 1])
    theta = np.where(degenerate, theta_ref, theta_ref + np.angle(np.exp(1j * (raw - theta_ref))))
    c, s = np.cos(theta), np.sin(theta)
    n_c = elastic_force(local_strain(a, c, s), (ks, ka))[:, 1] - local_strain(forces, c, s)[:, 1]
    return theta, n_c, degenerate


def element_forces_with_n_c(theta: np.ndarray, n_c: np.ndarray, a: np.ndarray, ks: float, ka: float) -> np.ndarray:
    """N_e(theta_e, n_c,e) (N-1, 2) [N], global: the elastic force minus n_c along b_3."""
    c, s = np.cos(theta), np.sin(theta)
    local = elastic_force(local_strain(a, c, s), (ks, ka))
    local[:, 1] -= n_c
    return to_global(local, c, s)


class AxialOuterLoop(OuterLoop):
    """Solver "axial": theta* and n_c* in closed form, K_v = k_v_ref (module docstring)."""

    def solve(self, p: np.ndarray, v: np.ndarray, target, theta: np.ndarray | None = None) -> OuterLoopResult:
        """theta* (N-1,), n_c* (N-1,) and K_v = k_v_ref for the measured p, v (N, 2), theta (N-1,)."""
        t0 = time.perf_counter()
        n = self.params.n_nodes
        ks, ka = (float(k) for k in self.params.k1)
        b, pt, lap, kp = self.design_terms(p, v, target)
        a = (p[1:] - p[:-1]) / self.grid.ds
        k_v = np.tile(np.asarray(self.gains.k_v_ref, dtype=float), (n, 1))
        ref = (np.asarray(theta, dtype=float) if theta is not None else
               self.theta_prev if self.theta_prev is not None else np.zeros(n - 1))
        theta_star, n_c, degenerate = rotation_and_axial_force(a, tip_forces(b, pt, self.mass, k_v)[:-1], ks, ka, ref)
        forces = np.zeros((n, 2))
        forces[:-1] = element_forces_with_n_c(theta_star, n_c, a, ks, ka)
        res = np.zeros((n, 2))   # the sweep's sign: right-hand side minus left-hand side
        res[1:] = b[1:] - k_v[1:] * pt[1:] - (forces[1:] - forces[:-1]) / self.mass[1:, None]
        r_abs, r_rel = self.residual_norms(res, forces, target, lap, k_v * pt, kp)
        self.theta_prev = theta_star.copy()
        ok = r_rel <= self.gains.tolerance and not degenerate.any()
        msg = ""
        if not ok:
            where = np.flatnonzero(degenerate)
            msg = (f"element(s) {where.tolist()[:5]}: the required force equals K_s p_s (no rotation preferred); "
                   if where.size else "") + f"relative residual {r_rel:.2e}"
        return OuterLoopResult(theta_star, k_v, res, r_abs, r_rel, 0, time.perf_counter() - t0,
                               STATUS_OK if ok else STATUS_NOT_CONVERGED, solver="axial", message=msg, n_c_star=n_c)
