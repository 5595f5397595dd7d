"""Independent reference solutions the simulator is verified against (tests and benchmarks)."""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_bvp

from .rod_params import RodParams

EB_BETA1_L = 1.8751040687119611  # first root of 1 + cos(x) cosh(x) = 0


def arc_tip(length: float, curvature: float) -> np.ndarray:
    """Tip (y, z) [m] of a rod bent into a circular arc of constant curvature theta_s = u [1/m].

    theta(s) = u s rotates b_3 = (-sin theta, cos theta), so p(l) = ((cos(u l) - 1)/u, sin(u l)/u).
    """
    u = curvature
    return np.array([(math.cos(u * length) - 1.0) / u, math.sin(u * length) / u])


def hanging_length(params: RodParams) -> float:
    """Stretched length [m] of a rod hanging along +z under g_z > 0 (clamped at the top).

    Tension N(s) = rho_sigma g (l - s), strain N / K_1[axial], so l' = l + rho_sigma g l^2 / (2 K_1[axial]).
    """
    g = params.gravity[1]
    return params.length + params.rho_sigma * g * params.length**2 / (2.0 * params.k1[1])


def euler_bernoulli_f1(params: RodParams) -> float:
    """First bending natural frequency [Hz] of a clamped-free Euler-Bernoulli beam."""
    return EB_BETA1_L**2 / (2.0 * math.pi) * math.sqrt(params.k2 / (params.rho_sigma * params.length**4))


def static_cantilever_bvp(params: RodParams, n_mesh: int = 400, tol: float = 1e-9):
    """Static planar Cosserat rod (shear and extension included) under gravity, by solve_bvp.

    Unknowns along s: p (2), theta, N (global internal force, 2), M (internal moment):
        p_s = R q,  q = qbar + K_1^{-1} R^T N,  theta_s = M / K_2,
        N_s = -rho_sigma g,  M_s = -(p_s x N)_x,
    with p(0) = 0, theta(0) = 0 and N(l) = 0, M(l) = 0 (paper eq. (BC 3D), static).
    Solved with gravity continuation. Returns (s, p (n, 2), theta (n,)).
    """
    k1 = np.asarray(params.k1)
    g_full = np.asarray(params.gravity)
    s = np.linspace(0.0, params.length, n_mesh)

    def make_rhs(g):
        def rhs(_s, y):
            th = y[2]
            c, sn = np.cos(th), np.sin(th)
            n_loc = np.vstack([c * y[3] + sn * y[4], -sn * y[3] + c * y[4]])
            q = np.vstack([n_loc[0] / k1[0], 1.0 + n_loc[1] / k1[1]])
            ps = np.vstack([c * q[0] - sn * q[1], sn * q[0] + c * q[1]])
            cross = ps[0] * y[4] - ps[1] * y[3]
            return np.vstack([ps[0], ps[1], y[5] / params.k2,
                              -params.rho_sigma * g[0] * np.ones_like(th), -params.rho_sigma * g[1] * np.ones_like(th),
                              -cross])
        return rhs

    def bc(ya, yb):
        return np.array([ya[0], ya[1], ya[2], yb[3], yb[4], yb[5]])

    y = np.zeros((6, s.size))
    y[1] = s
    for lam in np.linspace(0.1, 1.0, 10):
        sol = solve_bvp(make_rhs(lam * g_full), bc, s, y, tol=tol, max_nodes=200000)
        if not sol.success:
            raise RuntimeError(f"solve_bvp failed at load factor {lam:.2f}: {sol.message}")
        s, y = sol.x, sol.y
    return s, y[:2].T, y[2]
