"""The outer loop's tip-to-base sweep (outer_loop.py), compiled with numba.

The sweep is sequential scalar work (node j needs the force fixed at node j+1), so it cannot be
vectorised; compiled, it costs about 1 us per node instead of about 5 us in Python. numba keeps
IEEE semantics (no fastmath): the same floating-point operations in the same order as the Python
reference `sweep.py_func`, which the tests compare it with. The compiled code is cached next to
this file after the first call (about 1 s); `warm_up()` does that call.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def element_force(theta, a0, a1, ks, ka):
    """N(theta) (2,) and dN/dtheta for strain vector a = p_s (global) of one element."""
    c, s = math.cos(theta), math.sin(theta)
    al1, al2 = c * a0 + s * a1, -s * a0 + c * a1
    n1, n2 = ks * al1, ka * (al2 - 1.0)
    d_n1, d_n2 = ks * al2, -ka * al1
    f0, f1 = c * n1 - s * n2, s * n1 + c * n2
    return f0, f1, -f1 + (c * d_n1 - s * d_n2), f0 + (s * d_n1 + c * d_n2)


@njit(cache=True)
def gain(dev, dd, kref, kmin, kmax):
    """K_v component for the deviation dev = D K: dev/D within bounds (k_v_ref when D gives no grip)."""
    if dd == 0.0:
        return kref
    k = dev / dd
    return kmin if k < kmin else kmax if k > kmax else k


@njit(cache=True)
def _kept_residual(dev, dd, kmin, kmax):
    """(True, residual) for a component whose gain would leave [kmin, kmax] or has no grip (D = 0),
    else (False, 0)."""
    if dd == 0.0:
        return True, dev
    k = dev / dd
    if k < kmin or k > kmax:
        return True, dev - dd * (kmin if k < kmin else kmax)
    return False, 0.0


@njit(cache=True)
def node_solve(th, a0, a1, ks, ka, c0, c1, d0, d1, kr0, kr1, kmin, kmax, mu, lam, max_iter):
    """Gauss-Newton on one node's angle: minimise saturated residual^2 + mu |N - c - D k_v_ref|^2
    + lam |dN/dtheta|^2 (theta - theta_warm)^2 (the last term keeps theta* continuous in time).
    Returns (theta, iterations, converged)."""
    th_warm = th
    step = 0.0
    for it in range(1, max_iter + 1):
        f0, f1, g0, g1 = element_force(th, a0, a1, ks, ka)
        dev0, dev1 = f0 - c0, f1 - c1
        r0, r1 = dev0 - d0 * kr0, dev1 - d1 * kr1
        grad = mu * (r0 * g0 + r1 * g1)
        hess = mu * (g0 * g0 + g1 * g1)
        sat0, kept0 = _kept_residual(dev0, d0, kmin, kmax)
        if sat0:
            grad += kept0 * g0
            hess += g0 * g0
        sat1, kept1 = _kept_residual(dev1, d1, kmin, kmax)
        if sat1:
            grad += kept1 * g1
            hess += g1 * g1
        dn = g0 * g0 + g1 * g1
        grad += lam * dn * (th - th_warm)
        hess += lam * dn
        step = -grad / hess if hess > 0.0 else 0.0
        step = -0.3 if step < -0.3 else 0.3 if step > 0.3 else step
        th += step
        if abs(step) < 1e-11:
            return th, it, True
    return th, max_iter, abs(step) < 1e-8


@njit(cache=True)
def sweep(a, b, pt, mass, warm, ks, ka, kr0, kr1, kmin, kmax, mu, lam, max_iter):
    """From the free tip to the base: theta* (N-1,), K_v (N, 2), residual (N, 2) [m/s^2], element
    forces (N, 2) [N] (row N-1 = 0 beyond the tip), summed iterations, all nodes converged.

    a (N-1, 2) = p_s; b (N, 2) the equation's known terms; pt (N, 2) = p~_t; mass (N,) [kg];
    warm (N-1,) the previous theta*."""
    n = mass.shape[0]
    theta = np.empty(n - 1)
    k_v = np.empty((n, 2))
    k_v[0, 0], k_v[0, 1] = kr0, kr1
    res = np.zeros((n, 2))
    forces = np.zeros((n, 2))
    f0 = f1 = 0.0  # N_j of the element beyond node j (none beyond the tip)
    iters = 0
    ok = True
    for j in range(n - 1, 0, -1):
        m = mass[j]
        c0, c1 = f0 - m * b[j, 0], f1 - m * b[j, 1]
        d0, d1 = m * pt[j, 0], m * pt[j, 1]
        a0, a1 = a[j - 1, 0], a[j - 1, 1]
        th, it, conv = node_solve(warm[j - 1], a0, a1, ks, ka, c0, c1, d0, d1, kr0, kr1, kmin, kmax, mu, lam,
                                  max_iter)
        iters += it
        ok = ok and conv
        f0, f1, _, _ = element_force(th, a0, a1, ks, ka)
        k0 = gain(f0 - c0, d0, kr0, kmin, kmax)
        k1 = gain(f1 - c1, d1, kr1, kmin, kmax)
        k_v[j, 0], k_v[j, 1] = k0, k1
        res[j, 0], res[j, 1] = (f0 - c0 - d0 * k0) / m, (f1 - c1 - d1 * k1) / m
        theta[j - 1] = th
        forces[j - 1, 0], forces[j - 1, 1] = f0, f1
    return theta, k_v, res, forces, iters, ok


def warm_up() -> None:
    """Compile (or load from the cache) before the first control step needs it."""
    z = np.zeros((2, 2))
    sweep(np.array([[0.0, 1.0]]), z, z, np.ones(2), np.zeros(1), 1.0, 1.0, 1.0, 1.0, 0.1, 10.0, 1e-3, 1e-3, 20)
