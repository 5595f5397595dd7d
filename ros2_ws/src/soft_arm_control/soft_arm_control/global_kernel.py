"""The outer loop's global solve (outer_loop.py, solver "global"), compiled with numba.

All nodes at once: Levenberg-Marquardt on paper eq. (desired rotation differential form),
discretised as the sweep's (outer_loop.py),

    r_j = (N_j(theta_j) - N_{j-1}(theta_{j-1})) / m_j - b_j + K_v,j p~_t,j,   j = 1..N-1,

with N_{N-1} = 0 beyond the tip, over the unknowns theta_0..theta_{N-2} and K_v,j (two per node)
within [k_min, k_max] (projected steps, and an active set for the gains at a bound). The objective
is sum_j w_j |r_j|^2 (the L2 norm over s of the residual) plus a tiny eps sum_j w_j |K_v,j - k_ref|^2
+ eps |theta - theta_start|^2 that picks one point among the equally good ones (3(N-1) unknowns,
2(N-1) equations). Ordering the unknowns by node, block k = (theta_k, z_{k+1}) (3 values), the
Jacobian is block bidiagonal and the Gauss-Newton matrix block tridiagonal with 3 x 3 blocks: each
iteration costs O(N) (a block Thomas solve). Deterministic: the same operations in the same order
(no fastmath); `solve.py_func` is the Python reference the tests compare bit for bit.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .sweep_kernel import element_force


@njit(cache=True)
def residuals(theta, k_v, a, b, pt, mass, ks, ka):
    """r (N, 2) [m/s^2] (row 0 unused), element forces f (N, 2) and dN/dtheta g (N, 2) (rows N-1:
    0 beyond the tip) at theta (N-1,), K_v (N, 2)."""
    n = mass.shape[0]
    f = np.zeros((n, 2))
    g = np.zeros((n, 2))
    for e in range(n - 1):
        f0, f1, g0, g1 = element_force(theta[e], a[e, 0], a[e, 1], ks, ka)
        f[e, 0], f[e, 1], g[e, 0], g[e, 1] = f0, f1, g0, g1
    r = np.zeros((n, 2))
    for j in range(1, n):
        for c in range(2):
            r[j, c] = (f[j, c] - f[j - 1, c]) / mass[j] - b[j, c] + k_v[j, c] * pt[j, c]
    return r, f, g


@njit(cache=True)
def _objective(r, k_v, kref0, kref1, theta, theta_start, w, eps):
    """sum_j w_j |r_j|^2 and the whole objective with the eps terms."""
    n = w.shape[0]
    rr = 0.0
    reg = 0.0
    for j in range(1, n):
        rr += w[j] * (r[j, 0] * r[j, 0] + r[j, 1] * r[j, 1])
        d0, d1 = k_v[j, 0] - kref0, k_v[j, 1] - kref1
        reg += w[j] * (d0 * d0 + d1 * d1)
    for e in range(theta.shape[0]):
        d = theta[e] - theta_start[e]
        reg += d * d
    return rr, rr + eps * reg


@njit(cache=True)
def _solve3(m, v):
    """x = m^-1 v for a symmetric positive definite 3x3 m (Cholesky, unrolled)."""
    l00 = math.sqrt(m[0, 0])
    l10 = m[1, 0] / l00
    l20 = m[2, 0] / l00
    l11 = math.sqrt(m[1, 1] - l10 * l10)
    l21 = (m[2, 1] - l20 * l10) / l11
    l22 = math.sqrt(m[2, 2] - l20 * l20 - l21 * l21)
    y0 = v[0] / l00
    y1 = (v[1] - l10 * y0) / l11
    y2 = (v[2] - l20 * y0 - l21 * y1) / l22
    x2 = y2 / l22
    x1 = (y1 - l21 * x2) / l11
    x0 = (y0 - l10 * x1 - l20 * x2) / l00
    return x0, x1, x2


@njit(cache=True)
def _step(r, k_v, kref0, kref1, theta, theta_start, g, pt, mass, w, eps, lam, fixed, diag, upper, rhs, cp, dp, d):
    """The projected Levenberg-Marquardt step d (N-1, 3) = (dtheta_k, dK_v,k+1) by block Thomas on
    (J^T W J + eps I + lam diag) d = -(J^T W r + eps (x - x_reg)); the gains in `fixed` (N, 2)
    keep d = 0 (their bound is active). The work arrays are filled in place."""
    n = mass.shape[0]
    nb = n - 1
    diag[:] = 0.0
    upper[:] = 0.0
    rhs[:] = 0.0
    for k in range(nb):
        j = k + 1   # r_j depends on theta_{j-1} and K_v,j (block k) and on theta_j (block k+1)
        wj = w[j]
        inv_m = 1.0 / mass[j]
        for c in range(2):
            ja0 = -g[j - 1, c] * inv_m
            jk = pt[j, c]
            jb = g[j, c] * inv_m if j < n - 1 else 0.0
            rc = r[j, c]
            rhs[k, 0] -= wj * ja0 * rc
            rhs[k, 1 + c] -= wj * jk * rc
            diag[k, 0, 0] += wj * ja0 * ja0
            diag[k, 0, 1 + c] += wj * ja0 * jk
            diag[k, 1 + c, 0] += wj * ja0 * jk
            diag[k, 1 + c, 1 + c] += wj * jk * jk
            if j < n - 1:
                rhs[k + 1, 0] -= wj * jb * rc
                diag[k + 1, 0, 0] += wj * jb * jb
                upper[k, 0, 0] += wj * ja0 * jb
                upper[k, 1 + c, 0] += wj * jk * jb
        diag[k, 1, 1] += eps * wj
        diag[k, 2, 2] += eps * wj
        rhs[k, 1] -= eps * wj * (k_v[j, 0] - kref0)
        rhs[k, 2] -= eps * wj * (k_v[j, 1] - kref1)
        diag[k, 0, 0] += eps
        rhs[k, 0] -= eps * (theta[k] - theta_start[k])
    for k in range(nb):
        for p in range(3):
            diag[k, p, p] += lam * diag[k, p, p] + 1e-300
        for c in range(2):
            if fixed[k + 1, c]:   # an active bound: the variable stays
                p = 1 + c
                for q in range(3):
                    diag[k, p, q] = 0.0
                    diag[k, q, p] = 0.0
                    upper[k, p, q] = 0.0
                diag[k, p, p] = 1.0
                rhs[k, p] = 0.0
                if k > 0:
                    for q in range(3):
                        upper[k - 1, q, p] = 0.0
    # Block Thomas on the symmetric block-tridiagonal system.
    m = np.empty((3, 3))
    v = np.empty(3)
    for k in range(nb):
        for p in range(3):
            v[p] = rhs[k, p]
            for q in range(3):
                m[p, q] = diag[k, p, q]
        if k > 0:
            for p in range(3):
                for q in range(3):
                    s = 0.0
                    for t in range(3):
                        s += upper[k - 1, t, p] * cp[k - 1, t, q]
                    m[p, q] -= s
                s = 0.0
                for t in range(3):
                    s += upper[k - 1, t, p] * dp[k - 1, t]
                v[p] -= s
        x0, x1, x2 = _solve3(m, v)
        dp[k, 0], dp[k, 1], dp[k, 2] = x0, x1, x2
        if k < nb - 1:
            for col in range(3):
                for p in range(3):
                    v[p] = upper[k, p, col]
                x0, x1, x2 = _solve3(m, v)
                cp[k, 0, col], cp[k, 1, col], cp[k, 2, col] = x0, x1, x2
    for p in range(3):
        d[nb - 1, p] = dp[nb - 1, p]
    for k in range(nb - 2, -1, -1):
        for p in range(3):
            s = dp[k, p]
            for q in range(3):
                s -= cp[k, p, q] * d[k + 1, q]
            d[k, p] = s


@njit(cache=True)
def solve(theta0, k_v0, a, b, pt, mass, w, ks, ka, kref0, kref1, kmin, kmax, eps, max_iter, tol):
    """Projected Levenberg-Marquardt from (theta0 (N-1,), K_v0 (N, 2)), e.g. the sweep's answer,
    with k_min <= K_v <= k_max (an active set: a gain at a bound whose gradient points outwards
    stays there). Returns theta* (N-1,), K_v (N, 2), residual (N, 2) [m/s^2] (row 0: 0), element
    forces (N, 2), iterations, converged."""
    n = mass.shape[0]
    nb = n - 1
    theta = theta0.copy()
    theta_start = theta0.copy()
    k_v = k_v0.copy()
    for j in range(1, n):
        for c in range(2):
            k_v[j, c] = min(max(k_v[j, c], kmin), kmax)
    r, f, g = residuals(theta, k_v, a, b, pt, mass, ks, ka)
    rr, obj = _objective(r, k_v, kref0, kref1, theta, theta_start, w, eps)
    b_scale = 0.0
    for j in range(1, n):
        b_scale += w[j] * (b[j, 0] * b[j, 0] + b[j, 1] * b[j, 1])
    exact = 1e-24 * b_scale + 1e-300   # the equation holds to 1e-12 of its terms (rounding)
    diag, upper, cp = np.zeros((nb, 3, 3)), np.zeros((nb, 3, 3)), np.zeros((nb, 3, 3))
    rhs, dp, d = np.zeros((nb, 3)), np.zeros((nb, 3)), np.zeros((nb, 3))
    fixed = np.zeros((n, 2), dtype=np.bool_)
    th_new, kv_new = np.empty(nb), k_v.copy()
    lam = 1e-3
    converged = rr <= exact
    it = 0
    while it < max_iter and not converged:
        it += 1
        # Active set: a gain at its bound whose descent direction (-gradient) points outwards.
        for j in range(1, n):
            for c in range(2):
                grad = w[j] * pt[j, c] * r[j, c] + eps * w[j] * (k_v[j, c] - (kref0 if c == 0 else kref1))
                fixed[j, c] = (k_v[j, c] <= kmin and grad > 0.0) or (k_v[j, c] >= kmax and grad < 0.0)
        _step(r, k_v, kref0, kref1, theta, theta_start, g, pt, mass, w, eps, lam, fixed, diag, upper, rhs, cp, dp, d)
        step_size = 0.0
        for k in range(nb):
            th_new[k] = theta[k] + d[k, 0]
            step_size = max(step_size, abs(d[k, 0]))
            for c in range(2):
                kv_new[k + 1, c] = min(max(k_v[k + 1, c] + d[k, 1 + c], kmin), kmax)
        r_new, f_new, g_new = residuals(th_new, kv_new, a, b, pt, mass, ks, ka)
        rr_new, obj_new = _objective(r_new, kv_new, kref0, kref1, th_new, theta_start, w, eps)
        if obj_new <= obj:
            decrease = obj - obj_new
            theta, k_v = th_new.copy(), kv_new.copy()
            r, f, g, rr, obj = r_new, f_new, g_new, rr_new, obj_new
            lam = max(lam * 0.3, 1e-12)
            converged = step_size < tol or decrease <= 1e-12 * (obj + 1e-300) or rr <= exact
        else:
            lam = lam * 10.0
            converged = lam > 1e12   # no descent left: a (local) least-squares point
    k_v[0, 0], k_v[0, 1] = kref0, kref1
    r[0, 0] = 0.0
    r[0, 1] = 0.0
    return theta, k_v, r, f, it, converged


def warm_up() -> None:
    """Compile (or load from the cache) before the first control step needs it."""
    z = np.zeros((3, 2))
    solve(np.zeros(2), np.ones((3, 2)), np.array([[0.0, 1.0], [0.0, 1.0]]), z, z, np.ones(3), np.ones(3), 1.0, 1.0,
          1.0, 1.0, 0.1, 10.0, 1e-20, 5, 1e-12)
