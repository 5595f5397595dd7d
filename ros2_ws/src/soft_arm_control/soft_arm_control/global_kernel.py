"""The outer loop's global solve (outer_loop.py, solver "global"), compiled with numba.

All nodes at once: Levenberg-Marquardt on paper eq. (desired rotation differential form),
discretised as the sweep's (outer_loop.py),

    r_j = (N_j(theta_j) - N_{j-1}(theta_{j-1})) / m_j - b_j + K_v,j p~_t,j,   j = 1..N-1,

with N_{N-1} = 0 beyond the tip, over the unknowns theta_0..theta_{N-2} and K_v,j (two per node),
K_v,j = k_min + (k_max - k_min) sigmoid(z_j) so that k_min < K_v < k_max always. The objective is
sum_j w_j |r_j|^2 (the L2 norm over s of the residual) plus a tiny eps sum_j w_j |z_j - z_ref|^2 +
eps |theta - theta_start|^2 that picks one point among the equally good ones (3(N-1) unknowns,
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
def _sigmoid(z):
    if z >= 0.0:
        e = math.exp(-z)
        return 1.0 / (1.0 + e)
    e = math.exp(z)
    return e / (1.0 + e)


@njit(cache=True)
def _logit(y):
    return math.log(y / (1.0 - y))


@njit(cache=True)
def residuals(theta, z, a, b, pt, mass, ks, ka, kmin, kmax):
    """r (N, 2) [m/s^2] (row 0 unused), K_v (N, 2), element forces f (N, 2) and dN/dtheta g (N, 2)
    (rows N-1: 0 beyond the tip) at theta (N-1,), z (N, 2)."""
    n = mass.shape[0]
    f = np.zeros((n, 2))
    g = np.zeros((n, 2))
    for e in range(n - 1):
        f0, f1, g0, g1 = element_force(theta[e], a[e, 0], a[e, 1], ks, ka)
        f[e, 0], f[e, 1], g[e, 0], g[e, 1] = f0, f1, g0, g1
    r = np.zeros((n, 2))
    k_v = np.zeros((n, 2))
    for j in range(1, n):
        for c in range(2):
            k = kmin + (kmax - kmin) * _sigmoid(z[j, c])
            k_v[j, c] = k
            r[j, c] = (f[j, c] - f[j - 1, c]) / mass[j] - b[j, c] + k * pt[j, c]
    return r, k_v, f, g


@njit(cache=True)
def _objective(r, z, z_ref, theta, theta_start, w, eps):
    n = w.shape[0]
    s = 0.0
    for j in range(1, n):
        s += w[j] * (r[j, 0] * r[j, 0] + r[j, 1] * r[j, 1])
        d0, d1 = z[j, 0] - z_ref[0], z[j, 1] - z_ref[1]
        s += eps * w[j] * (d0 * d0 + d1 * d1)
    for e in range(theta.shape[0]):
        d = theta[e] - theta_start[e]
        s += eps * d * d
    return s


@njit(cache=True)
def _solve3(m, v):
    """x = m^-1 v for a 3x3 m (Gaussian elimination with partial pivoting)."""
    a = m.copy()
    x = v.copy()
    for col in range(3):
        p = col
        for row in range(col + 1, 3):
            if abs(a[row, col]) > abs(a[p, col]):
                p = row
        if p != col:
            for k in range(3):
                a[col, k], a[p, k] = a[p, k], a[col, k]
            x[col], x[p] = x[p], x[col]
        for row in range(col + 1, 3):
            fct = a[row, col] / a[col, col]
            for k in range(col, 3):
                a[row, k] -= fct * a[col, k]
            x[row] -= fct * x[col]
    for col in range(2, -1, -1):
        s = x[col]
        for k in range(col + 1, 3):
            s -= a[col, k] * x[k]
        x[col] = s / a[col, col]
    return x


@njit(cache=True)
def _step(r, z, z_ref, theta, theta_start, g, pt, mass, w, kmin, kmax, eps, lam):
    """The Levenberg-Marquardt step (dtheta (N-1,), dz (N, 2)) for damping lam: block Thomas on
    (J^T W J + eps D + lam diag) d = -(J^T W r + eps D (x - x_reg))."""
    n = mass.shape[0]
    nb = n - 1                       # blocks k = 0..N-2: (theta_k, z_{k+1,0}, z_{k+1,1})
    diag = np.zeros((nb, 3, 3))
    upper = np.zeros((nb, 3, 3))     # block (k, k+1)
    rhs = np.zeros((nb, 3))
    for k in range(nb):
        j = k + 1   # r_j depends on theta_{j-1} and z_j (block k) and on theta_j (block k+1)
        wj = w[j]
        for c in range(2):
            s = _sigmoid(z[j, c])
            dk = (kmax - kmin) * s * (1.0 - s)
            ja = np.zeros(3)         # d r_{j,c} / d block k
            ja[0] = -g[j - 1, c] / mass[j]
            ja[1 + c] = dk * pt[j, c]
            jb = g[j, c] / mass[j] if j < n - 1 else 0.0   # d r_{j,c} / d theta_j (block k+1, column 0)
            for p in range(3):
                rhs[k, p] -= wj * ja[p] * r[j, c]
                for q in range(3):
                    diag[k, p, q] += wj * ja[p] * ja[q]
            if j < n - 1:
                rhs[k + 1, 0] -= wj * jb * r[j, c]
                diag[k + 1, 0, 0] += wj * jb * jb
                for p in range(3):
                    upper[k, p, 0] += wj * ja[p] * jb
        for c in range(2):
            diag[k, 1 + c, 1 + c] += eps * wj
            rhs[k, 1 + c] -= eps * wj * (z[j, c] - z_ref[c])
        diag[k, 0, 0] += eps
        rhs[k, 0] -= eps * (theta[k] - theta_start[k])
    for k in range(nb):
        for p in range(3):
            diag[k, p, p] += lam * (diag[k, p, p] + 1e-300)
    # Block Thomas: forward elimination, then back substitution.
    cprime = np.zeros((nb, 3, 3))
    dprime = np.zeros((nb, 3))
    m = diag[0].copy()
    for col in range(3):
        cprime[0, :, col] = _solve3(m, upper[0, :, col].copy())
    dprime[0] = _solve3(m, rhs[0].copy())
    for k in range(1, nb):
        lower = np.ascontiguousarray(upper[k - 1].T)   # block (k, k-1) of a symmetric matrix
        m = diag[k] - lower @ cprime[k - 1]
        if k < nb - 1:
            for col in range(3):
                cprime[k, :, col] = _solve3(m, upper[k, :, col].copy())
        dprime[k] = _solve3(m, rhs[k] - lower @ dprime[k - 1])
    d = np.zeros((nb, 3))
    d[nb - 1] = dprime[nb - 1]
    for k in range(nb - 2, -1, -1):
        d[k] = dprime[k] - cprime[k] @ d[k + 1]
    dtheta = np.zeros(nb)
    dz = np.zeros((n, 2))
    for k in range(nb):
        dtheta[k] = d[k, 0]
        dz[k + 1, 0], dz[k + 1, 1] = d[k, 1], d[k, 2]
    return dtheta, dz


@njit(cache=True)
def solve(theta0, k_v0, a, b, pt, mass, w, ks, ka, kref0, kref1, kmin, kmax, eps, max_iter, tol):
    """Levenberg-Marquardt from (theta0 (N-1,), K_v0 (N, 2)), e.g. the sweep's answer. Returns
    theta* (N-1,), K_v (N, 2), residual (N, 2) [m/s^2] (row 0: 0), element forces (N, 2),
    iterations, converged (the step fell below tol, or the objective stopped decreasing)."""
    n = mass.shape[0]
    span = kmax - kmin
    z = np.zeros((n, 2))
    for j in range(1, n):
        for c in range(2):
            y = (k_v0[j, c] - kmin) / span
            y = min(max(y, 1e-12), 1.0 - 1e-12)
            z[j, c] = _logit(y)
    z_ref = np.array([_logit(min(max((kref0 - kmin) / span, 1e-12), 1 - 1e-12)),
                      _logit(min(max((kref1 - kmin) / span, 1e-12), 1 - 1e-12))])
    theta = theta0.copy()
    theta_start = theta0.copy()
    r, k_v, f, g = residuals(theta, z, a, b, pt, mass, ks, ka, kmin, kmax)
    obj = _objective(r, z, z_ref, theta, theta_start, w, eps)
    b_scale = 0.0
    for j in range(1, n):
        b_scale += w[j] * (b[j, 0] * b[j, 0] + b[j, 1] * b[j, 1])
    exact = 1e-24 * b_scale + 1e-300   # the equation holds to 1e-12 of its terms (rounding)
    lam = 1e-3
    converged = False
    it = 0
    while it < max_iter:
        it += 1
        dtheta, dz = _step(r, z, z_ref, theta, theta_start, g, pt, mass, w, kmin, kmax, eps, lam)
        step_size = 0.0
        for e in range(n - 1):
            step_size = max(step_size, abs(dtheta[e]))
        th_new = theta + dtheta
        z_new = z + dz
        r_new, kv_new, f_new, g_new = residuals(th_new, z_new, a, b, pt, mass, ks, ka, kmin, kmax)
        obj_new = _objective(r_new, z_new, z_ref, th_new, theta_start, w, eps)
        if obj_new <= obj:
            decrease = obj - obj_new
            theta, z, r, k_v, f, g, obj = th_new, z_new, r_new, kv_new, f_new, g_new, obj_new
            lam = max(lam * 0.3, 1e-12)
            rr = 0.0
            for j in range(1, n):
                rr += w[j] * (r[j, 0] * r[j, 0] + r[j, 1] * r[j, 1])
            if step_size < tol or decrease <= 1e-12 * (obj + 1e-300) or rr <= exact:
                converged = True
                break
        else:
            lam = lam * 10.0
            if lam > 1e12:
                converged = True   # no descent left at this point: a (local) least-squares point
                break
    for c in range(2):
        k_v[0, c] = kref0 if c == 0 else kref1
    r[0, 0] = 0.0
    r[0, 1] = 0.0
    return theta, k_v, r, f, it, converged


def warm_up() -> None:
    """Compile (or load from the cache) before the first control step needs it."""
    z = np.zeros((3, 2))
    solve(np.zeros(2), np.ones((3, 2)), np.array([[0.0, 1.0], [0.0, 1.0]]), z, z, np.ones(3), np.ones(3), 1.0, 1.0,
          1.0, 1.0, 0.1, 10.0, 1e-12, 5, 1e-12)
