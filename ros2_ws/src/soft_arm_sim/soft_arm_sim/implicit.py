"""The stiff stepper (sim.integrator: sdirk2): a two-stage, L-stable, second-order singly diagonally
implicit Runge-Kutta method (Alexander 1977, gamma = 1 - 1/sqrt(2)) on the rod's first-order form
x = (q, v), x_t = (v, a(q, v)), compiled with numba.

Why: a soft arm's shear and extension modes are orders of magnitude faster than its bending; an
explicit step must resolve them (silicone_hanging: 32 Verlet sub-steps in a 5 ms period). An
L-stable implicit step is stable at any step and damps the modes it does not resolve, so the step
is set by the bending motion alone (Till, Aloi and Rucker, IJRR 2019, make the same argument with
BDF-alpha). Its tableau (c | A, b = the last row: stiffly accurate):

    gamma |  gamma      0
    1     |  1-gamma    gamma

Each stage X = B + gamma h f(X) is, for the mechanical system, one equation in the stage
velocity w with the stage position B_q + g w (g = gamma h):

    R(w) = w - B_v - g a(B_q + g w, w) = 0,   dR/dw = I - g (da/dv + g da/dq)  =: J,

solved by Newton with J held over a control period (computed at its start, from 9 coloured
directional differences of the compiled accelerations; the free DOFs in blocks (y_b, z_b,
theta_(b-1)) make J block tridiagonal with 3 x 3 blocks, factored by block Thomas elimination in
O(N)), and kept over periods while Newton converges fast (NewtonState). Newton stops when the
error left, estimated from the contraction of the increments (Hairer and Wanner, Solving ODEs II,
IV.8), is below tol L in every position (tol rad in theta); a stage that does not converge in
max_iter iterations gets J again at its iterate, once.

Inputs: the actuator lag is integrated exactly for a command that switches once in the period
(the dead time's switch at `switch` s after its start), so each stage sees the applied fields at
its own time; without a lag the command at the stage's time acts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from soft_arm_model.kernels import accelerations

GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
STEP = 1e-7      # the directional differences' step: STEP L of position (STEP rad), as linearise.STEP
TOL = 1e-9       # Newton: position increments below TOL L (TOL rad) end a stage
MAX_ITER = 12
MAX_SPLIT = 6        # a sub-step that does not converge is split into at most 2^MAX_SPLIT
REFRESH_ITERS = 3    # a stage that took more Newton iterations: J anew at the next period
REFRESH_EVERY = 20   # and at least every this many periods


@dataclass
class NewtonState:
    """What sdirk2 keeps across control periods: J's blocks and factors (lo, dg, up, dinv, lf),
    the acceleration that guesses the next first stage, and when J is due again."""

    blocks: tuple
    a_p: np.ndarray
    a_t: np.ndarray
    fresh: bool = True
    age: int = 0

    @classmethod
    def of(cls, n_elements: int) -> NewtonState:
        blocks = tuple(np.zeros((n_elements, 3, 3)) for _ in range(5))
        return cls(blocks, np.zeros((n_elements + 1, 2)), np.zeros(n_elements))

    def reset(self) -> None:
        """The state was changed from outside: J and the guess anew."""
        self.fresh = True
        self.a_p[...] = 0.0
        self.a_t[...] = 0.0

    def after(self, fresh: bool, jacobians: int, slowest: int) -> None:
        """Book-keeping after a period: J is due when a stage was slow or J is REFRESH_EVERY old."""
        self.age = 0 if (fresh or jacobians) else self.age + 1
        self.fresh = slowest > REFRESH_ITERS or self.age + 1 >= REFRESH_EVERY


@njit(cache=True)
def _inv3(a, out):
    """out = a^-1 for a 3 x 3 matrix (cofactors)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    inv = 1.0 / det
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * inv
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * inv
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * inv
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * inv
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * inv
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * inv


@njit(cache=True)
def factor(lo, dg, up, dinv, lf):
    """Block LU of the block-tridiagonal J (lo[r] = J[r, r-1], dg[r] = J[r, r], up[r] = J[r, r+1],
    each (nb, 3, 3)) without pivoting (J is close to I + g^2 M^-1 K, positive definite after
    mass scaling): dinv[r] the inverted pivots, lf[r] = lo[r] dinv[r-1]. Scalar loops: numba's
    3 x 3 matrix products go through BLAS at ~1 us a call."""
    nb = dg.shape[0]
    piv = np.empty((3, 3))
    _inv3(dg[0], dinv[0])
    for r in range(1, nb):
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += lo[r, i, k] * dinv[r - 1, k, j]
                lf[r, i, j] = acc
        for i in range(3):
            for j in range(3):
                acc = dg[r, i, j]
                for k in range(3):
                    acc -= lf[r, i, k] * up[r - 1, k, j]
                piv[i, j] = acc
        _inv3(piv, dinv[r])


@njit(cache=True)
def solve(up, dinv, lf, b):
    """x with J x = b (b (nb, 3), overwritten by x) from `factor`'s blocks."""
    nb = b.shape[0]
    y = np.empty(3)
    for r in range(1, nb):
        y0, y1, y2 = b[r - 1, 0], b[r - 1, 1], b[r - 1, 2]
        for i in range(3):
            b[r, i] -= lf[r, i, 0] * y0 + lf[r, i, 1] * y1 + lf[r, i, 2] * y2
    for r in range(nb - 1, -1, -1):
        for i in range(3):
            y[i] = b[r, i]
        if r < nb - 1:
            x0, x1, x2 = b[r + 1, 0], b[r + 1, 1], b[r + 1, 2]
            for i in range(3):
                y[i] -= up[r, i, 0] * x0 + up[r, i, 1] * x1 + up[r, i, 2] * x2
        for i in range(3):
            b[r, i] = dinv[r, i, 0] * y[0] + dinv[r, i, 1] * y[1] + dinv[r, i, 2] * y[2]


@njit(cache=True)
def _lag_at(m0, n0, t0, t1, switch, m_early, n_early, m_late, n_late, tau, m_out, n_out):
    """The lag's applied fields at t1 from m0, n0 at t0 (times within the period [s]), with the
    command (m_early, n_early) before `switch` and (m_late, n_late) from it on: exact."""
    m_out[:] = m0
    n_out[:, :] = n0
    t = t0
    if t < switch:
        t_end = min(t1, switch)
        a = math.exp(-(t_end - t) / tau)
        m_out[:] = m_early + (m_out - m_early) * a
        n_out[:, :] = n_early + (n_out - n_early) * a
        t = t_end
    if t < t1:
        a = math.exp(-(t1 - t) / tau)
        m_out[:] = m_late + (m_out - m_late) * a
        n_out[:, :] = n_late + (n_out - n_late) * a


@njit(cache=True)
def _inputs_at(t0, t1, use_lag, tau, m_app, n_app, switch, m_early, n_early, m_late, n_late, m_out, n_out):
    """The fields acting at t1 (within the period [s]) of a sub-step that starts at t0 with the
    lag's applied fields m_app, n_app."""
    if use_lag:
        _lag_at(m_app, n_app, t0, t1, switch, m_early, n_early, m_late, n_late, tau, m_out, n_out)
    elif t1 < switch:
        m_out[:] = m_early
        n_out[:, :] = n_early
    else:
        m_out[:] = m_late
        n_out[:, :] = n_late


@njit(cache=True)
def jacobian(p, v, theta, omega, g, m_c, n_c, f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1, k2, eta,
             c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity, length, lo, dg, up):
    """J = I - g (da/dv + g da/dq) at (p, v, theta, omega) with the inputs held, into its blocks
    (lo, dg, up (N-1, 3, 3)): for each DOF kind and each third of the blocks, one difference of
    the accelerations along (g e, e) in (position, velocity), step STEP L / g (STEP / g for
    theta), which gives da/dv e + g da/dq e."""
    nb = theta.shape[0]
    a0p, a0t = accelerations(p, v, theta, omega, m_c, True, n_c, True, f_ext, tau_ext, has_loads, ds, k1, k1_t,
                             k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity)
    lo[:, :, :] = 0.0
    dg[:, :, :] = 0.0
    up[:, :, :] = 0.0
    pp, vv, th, om = p.copy(), v.copy(), theta.copy(), omega.copy()
    for kind in range(3):
        d = STEP * length / g if kind < 2 else STEP / g
        for phase in range(3):
            pp[:, :] = p
            vv[:, :] = v
            th[:] = theta
            om[:] = omega
            for b in range(phase, nb, 3):     # block b: node b + 1, element b
                if kind < 2:
                    pp[b + 1, kind] += g * d
                    vv[b + 1, kind] += d
                else:
                    th[b] += g * d
                    om[b] += d
            ap, at = accelerations(pp, vv, th, om, m_c, True, n_c, True, f_ext, tau_ext, has_loads, ds, k1, k1_t,
                                   k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity)
            for r in range(nb):
                b = -1
                for off in range(-1, 2):             # the one perturbed block within reach of row r
                    if 0 <= r + off < nb and (r + off) % 3 == phase:
                        b = r + off
                if b < 0:
                    continue
                col = (ap[r + 1, 0] - a0p[r + 1, 0]) / d, (ap[r + 1, 1] - a0p[r + 1, 1]) / d, (at[r] - a0t[r]) / d
                blk = dg if b == r else (lo if b == r - 1 else up)
                for i in range(3):
                    blk[r, i, kind] = -g * col[i]
    for r in range(nb):
        for i in range(3):
            dg[r, i, i] += 1.0


@njit(cache=True)
def _stage(bq_p, bq_t, bv_p, bv_t, g, w_p, w_t, p, theta, m_c, n_c, f_ext, tau_ext, has_loads, ds, k1, k1_t,
           k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity, up, dinv, lf, res,
           tol_p, tol_t, max_iter):
    """Newton on R(w) = w - B_v - g a(B_q + g w, w) from the guess w (w_p (N, 2), w_t (N-1,),
    updated in place); the stage's positions into p, theta. Returns the iterations, or -1 when
    the increments do not contract below tol in max_iter."""
    nb = theta.shape[0]
    last = 0.0
    for it in range(max_iter):
        p[:, :] = bq_p + g * w_p
        theta[:] = bq_t + g * w_t
        ap, at = accelerations(p, w_p, theta, w_t, m_c, True, n_c, True, f_ext, tau_ext, has_loads, ds, k1, k1_t,
                               k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity)
        for r in range(nb):
            res[r, 0] = -(w_p[r + 1, 0] - bv_p[r + 1, 0] - g * ap[r + 1, 0])
            res[r, 1] = -(w_p[r + 1, 1] - bv_p[r + 1, 1] - g * ap[r + 1, 1])
            res[r, 2] = -(w_t[r] - bv_t[r] - g * at[r])
        solve(up, dinv, lf, res)
        big = 0.0
        for r in range(nb):
            w_p[r + 1, 0] += res[r, 0]
            w_p[r + 1, 1] += res[r, 1]
            w_t[r] += res[r, 2]
            big = max(big, abs(res[r, 0]) * g / tol_p, abs(res[r, 1]) * g / tol_p, abs(res[r, 2]) * g / tol_t)
        # Hairer and Wanner (IV.8): with the contraction rho of the last two increments, the error
        # left is about rho / (1 - rho) times the last one
        rho = big / last if it > 0 else 1.0
        if (it == 0 and big <= 1e-3) or (it > 0 and rho < 1.0 and big * rho <= 1.0 - rho):
            p[:, :] = bq_p + g * w_p
            theta[:] = bq_t + g * w_t
            return it + 1
        if it > 1 and rho >= 1.0:
            break   # diverging
        last = big
    return -1


@njit(cache=True)
def _one_step(p, v, theta, omega, t0, h, use_lag, tau, m_app, n_app, m_early, n_early, m_late, n_late, switch,
              f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia,
              hinge_lengths, gravity, length, tol, max_iter, lo, dg, up, dinv, lf, a_p, a_t, stats):
    """One SDIRK2 step of h [s] from t0 (within the period [s]), with J for g = GAMMA h. On success
    p, v, theta, omega, the lag's m_app, n_app and the guess a_p, a_t move to t0 + h and True is
    returned; when a stage does not converge even with J anew at its iterate, False, with all of
    them untouched (J is then that iterate's). stats (int64): iterations, Jacobians, the most
    iterations of a stage (added to, maxed)."""
    nb = theta.shape[0]
    gm = GAMMA
    g = gm * h
    res = np.empty((nb, 3))
    m_s, n_s = np.empty(nb), np.empty((nb, 2))
    bq_p, bv_p, w1_p, w2_p = np.empty_like(p), np.empty_like(v), np.empty_like(v), np.empty_like(v)
    bq_t, bv_t, w1_t, w2_t = np.empty_like(theta), np.empty_like(omega), np.empty_like(omega), np.empty_like(omega)
    ps, ths = np.empty_like(p), np.empty_like(theta)
    tol_p, tol_t = tol * length, tol
    for stage in range(2):
        if stage == 0:
            bq_p[:, :] = p
            bq_t[:] = theta
            bv_p[:, :] = v
            bv_t[:] = omega
            w_p, w_t, c = w1_p, w1_t, gm
            # guess: v + g a, a the last step's acceleration
            w_p[:, :] = v + g * a_p
            w_t[:] = omega + g * a_t
        else:
            # B = x_n + (1 - gamma) h f(X1): f(X1) = (w1, (w1 - v_n) / g)
            bq_p[:, :] = p + (1.0 - gm) * h * w1_p
            bq_t[:] = theta + (1.0 - gm) * h * w1_t
            bv_p[:, :] = v + (1.0 - gm) / gm * (w1_p - v)
            bv_t[:] = omega + (1.0 - gm) / gm * (w1_t - omega)
            w_p, w_t, c = w2_p, w2_t, 1.0
            # guess: v + h a1, a1 = (w1 - v) / g stage 1's acceleration
            w_p[:, :] = v + (w1_p - v) / gm
            w_t[:] = omega + (w1_t - omega) / gm
        w_p[0, 0] = 0.0   # the clamped base
        w_p[0, 1] = 0.0
        _inputs_at(t0, t0 + c * h, use_lag, tau, m_app, n_app, switch, m_early, n_early, m_late, n_late, m_s, n_s)
        n_it = _stage(bq_p, bq_t, bv_p, bv_t, g, w_p, w_t, ps, ths, m_s, n_s, f_ext, tau_ext, has_loads, ds, k1,
                      k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity, up,
                      dinv, lf, res, tol_p, tol_t, max_iter)
        if n_it < 0:   # J again, at the iterate
            jacobian(ps, w_p, ths, w_t, g, m_s, n_s, f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1, k2,
                     eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity, length, lo, dg, up)
            factor(lo, dg, up, dinv, lf)
            stats[1] += 1
            if stage == 0:
                w_p[:, :] = v
                w_t[:] = omega
            n_it = _stage(bq_p, bq_t, bv_p, bv_t, g, w_p, w_t, ps, ths, m_s, n_s, f_ext, tau_ext, has_loads,
                          ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths,
                          gravity, up, dinv, lf, res, tol_p, tol_t, max_iter)
            stats[0] += max_iter
            if n_it < 0:
                stats[0] += max_iter
                return False
            n_it += max_iter
        stats[0] += n_it
        stats[2] = max(stats[2], n_it)
    # stiffly accurate: x_(n+1) = X2; its acceleration (w2 - B_v) / g guesses the next stage 1
    a_p[:, :] = (w2_p - bv_p) / g
    a_t[:] = (w2_t - bv_t) / g
    p[:, :] = ps
    theta[:] = ths
    v[:, :] = w2_p
    omega[:] = w2_t
    if use_lag:
        _lag_at(m_app, n_app, t0, t0 + h, switch, m_early, n_early, m_late, n_late, tau, m_s, n_s)
        m_app[:] = m_s
        n_app[:, :] = n_s
    return True


@njit(cache=True)
def sdirk2(p, v, theta, omega, substeps, h, use_lag, tau, m_app, n_app, m_early, n_early, m_late, n_late, switch,
           f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia,
           hinge_lengths, gravity, length, tol, max_iter, lo, dg, up, dinv, lf, fresh, a_p, a_t):
    """One control period of `substeps` SDIRK2 steps of h [s] in place on p, v, theta, omega (the
    base node clamped), the lag's applied fields m_app, n_app advanced to the period's end with
    use_lag. J's blocks (lo, dg, up) and factors (dinv, lf), each (N-1, 3, 3), are the caller's:
    computed at the period's start with `fresh`, else those of an earlier period (Newton's
    matrix only: the solution's accuracy is set by tol, not by J); a stage that does not converge
    gets J anew at its iterate. A sub-step that still does not converge (a large, sudden load on a
    long step) is taken again as 2, 4, ... 2^MAX_SPLIT equal steps. a_p (N, 2), a_t (N-1,): the
    acceleration that guesses the first stage (the caller's, updated to the period's last).
    Returns int64 (Newton iterations in all, Jacobians computed, the most iterations a stage
    took, sub-steps split), iterations -1 when even the finest split did not converge (the state
    is then left at the start of that sub-step)."""
    stats = np.zeros(4, dtype=np.int64)
    v[0, 0] = 0.0
    v[0, 1] = 0.0
    g = GAMMA * h
    m_s, n_s = np.empty(theta.shape[0]), np.empty((theta.shape[0], 2))
    if fresh:
        _inputs_at(0.0, g, use_lag, tau, m_app, n_app, switch, m_early, n_early, m_late, n_late, m_s, n_s)
        jacobian(p, v, theta, omega, g, m_s, n_s, f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1, k2, eta,
                 c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity, length, lo, dg, up)
        factor(lo, dg, up, dinv, lf)
        stats[1] += 1
    for j in range(substeps):
        t0 = j * h
        if _one_step(p, v, theta, omega, t0, h, use_lag, tau, m_app, n_app, m_early, n_early, m_late, n_late, switch,
                     f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia,
                     hinge_lengths, gravity, length, tol, max_iter, lo, dg, up, dinv, lf, a_p, a_t, stats):
            continue
        stats[3] += 1
        p0, v0, th0, om0 = p.copy(), v.copy(), theta.copy(), omega.copy()
        m0, n0, ap0, at0 = m_app.copy(), n_app.copy(), a_p.copy(), a_t.copy()
        done = False
        for k in range(1, MAX_SPLIT + 1):
            pieces = 2 ** k
            hp = h / pieces
            _inputs_at(t0, t0 + GAMMA * hp, use_lag, tau, m_app, n_app, switch, m_early, n_early, m_late, n_late,
                       m_s, n_s)
            jacobian(p, v, theta, omega, GAMMA * hp, m_s, n_s, f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1,
                     k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity, length, lo, dg, up)
            factor(lo, dg, up, dinv, lf)
            stats[1] += 1
            done = True
            for i in range(pieces):
                if not _one_step(p, v, theta, omega, t0 + i * hp, hp, use_lag, tau, m_app, n_app, m_early, n_early,
                                 m_late, n_late, switch, f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1, k2,
                                 eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity, length, tol,
                                 max_iter, lo, dg, up, dinv, lf, a_p, a_t, stats):
                    done = False
                    break
            if done:
                break
            p[:, :] = p0
            v[:, :] = v0
            theta[:] = th0
            omega[:] = om0
            m_app[:] = m0
            n_app[:, :] = n0
            a_p[:, :] = ap0
            a_t[:] = at0
        if not done:
            stats[0] = -1
            return stats
        # J back to the sub-step's g
        _inputs_at(t0 + h, t0 + h, use_lag, tau, m_app, n_app, switch, m_early, n_early, m_late, n_late, m_s, n_s)
        jacobian(p, v, theta, omega, g, m_s, n_s, f_ext, tau_ext, has_loads, ds, k1, k1_t, k1_t_is_k1, k2, eta,
                 c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity, length, lo, dg, up)
        factor(lo, dg, up, dinv, lf)
        stats[1] += 1
    return stats
