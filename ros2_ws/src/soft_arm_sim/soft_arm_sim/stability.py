"""Stability limit of the explicit time step, from the rod's highest natural frequency.

Velocity Verlet is stable for dt < 2 / omega_max on an undamped linear system; with a damping
rate c on that mode the limit becomes (2 / omega_max) (sqrt(1 + zeta^2) - zeta), zeta = c / (2 omega_max).
omega_max is the largest eigenvalue of the rod linearised about its straight, unloaded state
(mass-scaled stiffness of all free DOFs), computed once per parameter set and cached.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from soft_arm_common.errors import ParameterError

from .params import Damping, RodParams
from .rod import Rod, RodKinematics


@lru_cache(maxsize=64)
def max_frequency(params: RodParams) -> float:
    """omega_max [rad/s] of the straight rod (no gravity, no damping)."""
    from dataclasses import replace

    rod = Rod(replace(params, gravity=(0.0, 0.0), damping=Damping()))
    base = RodKinematics.straight(rod.grid)
    n = params.n_nodes
    n_free = 3 * (n - 1)
    h = 1e-7 * params.length
    jac = np.empty((n_free, n_free))

    def flat_acc(st):
        ap, at = rod.accelerations(st)
        return np.concatenate([ap[1:].ravel(), at])

    a0 = flat_acc(base)
    for k in range(n_free):
        st = base.copy()
        if k < 2 * (n - 1):
            st.p[1 + k // 2, k % 2] += h
        else:
            st.theta[k - 2 * (n - 1)] += h / params.length
        step = h if k < 2 * (n - 1) else h / params.length
        jac[:, k] = (flat_acc(st) - a0) / step
    stiffness = -jac
    if params.k1_torque is None:
        # M^-1 K with K symmetric: symmetrise with the square root of the (diagonal) mass.
        mass = np.concatenate([np.repeat(rod.node_mass[1:], 2), rod.element_inertia])
        r = np.sqrt(mass)
        sym = (r[:, None] * stiffness) / r[None, :]
        lam = np.linalg.eigvalsh(0.5 * (sym + sym.T))
    else:
        lam = np.linalg.eigvals(stiffness).real
    return float(math.sqrt(max(lam.max(), 0.0)))


def max_stable_dt(params: RodParams) -> float:
    """Largest stable explicit step [s] for these parameters (damping included)."""
    w = max_frequency(params)
    d = params.damping
    rate = max(d.viscous_linear, d.viscous_angular) + d.kelvin_voigt * w * w
    zeta = rate / (2.0 * w)
    return (2.0 / w) * (math.sqrt(1.0 + zeta * zeta) - zeta)


def substeps_for(params: RodParams, control_dt: float, substeps="auto", cfl: float = 0.8) -> int:
    """Velocity-Verlet sub-steps per control period of control_dt [s]: the smallest count that keeps
    the sub-step below cfl * max_stable_dt for "auto"; an explicit count is refused (ParameterError)
    when its sub-step reaches the stability limit."""
    limit = max_stable_dt(params)
    if substeps == "auto":
        return max(1, math.ceil(control_dt / (cfl * limit) - 1e-12))
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ParameterError(f"substeps = {substeps!r}: must be 'auto' or an integer >= 1")
    dt = control_dt / substeps
    if dt >= limit:
        need = math.ceil(control_dt / limit + 1e-12)
        raise ParameterError(
            f"substeps = {substeps}: dt_sub = {dt:.3e} s exceeds the stability limit {limit:.3e} s "
            f"(2/omega_max, omega_max = {max_frequency(params):.4g} rad/s at N = {params.n_nodes}); "
            f"use substeps >= {need} or 'auto'")
    return substeps
