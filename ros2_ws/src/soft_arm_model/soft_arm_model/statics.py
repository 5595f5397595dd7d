"""Static equilibrium of the discrete rod (the same discrete loads the dynamics integrate).

Newton's method in strain coordinates: the unknowns are each element's angle theta_e and
local strain q_e, and positions follow by p_{e+1} = p_e + ds R(theta_e) q_e. Rotations then
never fight the stiff axial and shear springs, which makes plain Newton converge on large
deflections. The Jacobian is built by finite differences (dense, 3(N-1) columns). Load
stepping (the factor multiplies gravity, m_c, n_c and external loads together) is adaptive.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .forcing import ExternalLoads
from .rod import Rod, RodKinematics
from .rod_params import Damping, RodParams


class StaticSolveError(RuntimeError):
    pass


def solve_static(params: RodParams, m_c=None, n_c=None, loads: ExternalLoads | None = None,
                 initial: RodKinematics | None = None, load_steps: int = 5, max_iter: int = 30) -> RodKinematics:
    """Equilibrium state of the discrete rod under gravity, m_c, n_c and loads (velocities zero)."""
    rod = Rod(replace(params, damping=Damping()))
    state = initial.copy() if initial is not None else RodKinematics.straight(rod.grid)
    state.v[:] = 0.0
    state.omega[:] = 0.0
    ds = rod.ds
    n_el = params.n_nodes - 1
    _, q0, _, _ = rod.strains(state.p, state.theta)
    z = np.concatenate([state.theta, q0[:, 0], q0[:, 1]])
    g0 = np.asarray(params.gravity)
    weight = np.concatenate([rod.node_mass[1:], rod.node_mass[1:], rod.element_inertia / params.length])

    def set_z(z):
        th, q = z[:n_el], np.stack([z[n_el:2 * n_el], z[2 * n_el:]], axis=1)
        c, s = np.cos(th), np.sin(th)
        dp = ds * np.stack([c * q[:, 0] - s * q[:, 1], s * q[:, 0] + c * q[:, 1]], axis=1)
        state.p[1:] = np.cumsum(dp, axis=0)
        state.theta[:] = th

    def residual_at(lam):
        rod.gravity = lam * g0
        mc = None if m_c is None else lam * np.asarray(m_c)
        nc = None if n_c is None else lam * np.asarray(n_c)
        ld = None if loads is None else ExternalLoads(lam * loads.node_forces, lam * loads.element_moments)

        def residual(z):
            set_z(z)
            ap, at = rod.accelerations(state, mc, nc, ld)
            return np.concatenate([ap[1:, 0], ap[1:, 1], at]) * weight
        return residual

    lam_done, dlam = 0.0, 1.0 / load_steps
    while lam_done < 1.0 - 1e-12:
        lam = min(1.0, lam_done + dlam)
        z_new = _newton(residual_at(lam), z, max_iter)
        if z_new is None:
            dlam *= 0.5  # retry a smaller increment from the last equilibrium
            if dlam < 1e-4:
                raise StaticSolveError(f"Newton did not converge beyond load factor {lam_done:.4g}")
            continue
        z, lam_done = z_new, lam
        dlam = min(2.0 * dlam, 1.0 / load_steps)
    set_z(z)
    return state.copy()


def _newton(residual, z, max_iter):
    """Full Newton steps with a finite-difference Jacobian; the converged z, or None."""
    r = residual(z)
    h = 1e-8
    for _ in range(max_iter):
        jac = np.empty((z.size, z.size))
        for k in range(z.size):
            zp = z.copy()
            zp[k] += h
            jac[:, k] = (residual(zp) - r) / h
        try:
            dz = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            return None
        z = z + dz
        r = residual(z)
        if not np.all(np.isfinite(r)):
            return None
        if np.abs(dz).max() <= 1e-12:
            return z
    return None
