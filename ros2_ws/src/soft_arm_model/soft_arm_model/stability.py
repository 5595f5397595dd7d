"""Stability limit of the explicit time step, from the rod's highest natural frequency.

Velocity Verlet is stable for dt < 2 / omega_max on an undamped linear system; with a damping
rate c on that mode the limit becomes (2 / omega_max) (sqrt(1 + zeta^2) - zeta), zeta = c / (2 omega_max).
omega_max^2 is the largest eigenvalue of the rod linearised about its straight, unloaded state
(mass-scaled stiffness of all free DOFs), computed once per parameter set and cached, in O(N).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from soft_arm_common.errors import ParameterError

from .linearise import acceleration_jacobian
from .rod import Rod, RodKinematics
from .rod_params import Damping, RodParams

DENSE_BELOW = 400   # free DOFs up to which the eigenvalue comes from a dense solve (as it always did)


def jacobian(params: RodParams):
    """-d(accelerations)/d(free DOFs) of the straight rod (no gravity, no damping) as a sparse
    matrix (3(N-1) square; order: p[1:] flattened, then theta), and the DOFs' masses."""
    from dataclasses import replace

    rod = Rod(replace(params, gravity=(0.0, 0.0), damping=Damping()))
    k = -acceleration_jacobian(rod, RodKinematics.straight(rod.grid))
    mass = np.concatenate([np.repeat(rod.node_mass[1:], 2), rod.element_inertia])
    return k, mass


def _by_block(n: int) -> np.ndarray:
    """The permutation that orders the free DOFs block by block (y_b, z_b, theta_(b-1)), b = 1..N-1,
    which makes the Jacobian banded with half-bandwidth 5."""
    nn = 2 * (n - 1)
    b = np.arange(n - 1)
    return np.stack([2 * b, 2 * b + 1, nn + b], axis=1).ravel()


@lru_cache(maxsize=64)
def max_frequency(params: RodParams) -> float:
    """omega_max [rad/s] of the straight rod (no gravity, no damping): the square root of the
    largest eigenvalue of M^-1 K. Cost O(N): a Jacobian from 3 * STRIDE evaluations of the
    accelerations, then a dense eigenvalue solve up to DENSE_BELOW free DOFs and LAPACK's banded
    solver for the top eigenvalue alone above (bench `stability` compares it with the dense one)."""
    k, mass = jacobian(params)
    if params.k1_torque is None:
        # M^-1 K with K symmetric: symmetrise with the square root of the (diagonal) mass.
        r = np.sqrt(mass)
        sym = k.multiply(1.0 / r[None, :]).multiply(r[:, None]).tocsr()
        sym = 0.5 * (sym + sym.T)
        if sym.shape[0] <= DENSE_BELOW:
            lam = float(np.linalg.eigvalsh(sym.toarray()).max())
        else:
            from scipy.linalg import eigvals_banded

            perm = _by_block(params.n_nodes)
            band = sym[perm][:, perm].tocoo()
            width = int(np.abs(band.row - band.col).max())
            size = band.shape[0]
            lower = np.zeros((width + 1, size))
            keep = band.row >= band.col
            lower[(band.row - band.col)[keep], band.col[keep]] = band.data[keep]
            lam = float(eigvals_banded(lower, lower=True, select="i", select_range=(size - 1, size - 1))[0])
    else:
        if k.shape[0] > DENSE_BELOW:
            raise ParameterError(f"n_nodes = {params.n_nodes}: with rod.k1_torque set the stability limit needs "
                                 f"a dense eigenvalue solve, which is limited to N <= {DENSE_BELOW // 3 + 1}")
        lam = float(np.linalg.eigvals(k.toarray()).real.max())
    return float(math.sqrt(max(lam, 0.0)))


def max_stable_dt(params: RodParams) -> float:
    """Largest stable explicit step [s] for these parameters (damping included)."""
    w = max_frequency(params)
    d = params.damping
    rate = max(d.viscous_linear, d.viscous_angular) + d.kelvin_voigt * w * w
    zeta = rate / (2.0 * w)
    return (2.0 / w) * (math.sqrt(1.0 + zeta * zeta) - zeta)


# [s] the stiff stepper's (sdirk2) largest "auto" sub-step: 1 sub-step at 200 Hz, 4 at 50 Hz. Its
# response to 1 Hz pressure programs differs from Verlet's by at most 0.006 % of L in RMS shape
# over 12 arms of the population; closed loops feel it more (docs/model.md, the stiff stepper)
IMPLICIT_DT = 5e-3


def substeps_for(params: RodParams, control_dt: float, substeps="auto", cfl: float = 0.8,
                 integrator: str = "verlet") -> int:
    """Sub-steps per control period of control_dt [s]. Velocity Verlet: the smallest count that
    keeps the sub-step below cfl * max_stable_dt for "auto"; an explicit count is refused
    (ParameterError) when its sub-step reaches the stability limit. SDIRK2 (the stiff stepper,
    L-stable at any step): "auto" is the smallest count whose sub-step is at most IMPLICIT_DT
    (set by the bending motion, not by the stiff modes), or the Verlet count if that is smaller;
    any integer >= 1 is accepted."""
    if isinstance(substeps, bool) or (substeps != "auto" and (not isinstance(substeps, int) or substeps < 1)):
        raise ParameterError(f"substeps = {substeps!r}: must be 'auto' or an integer >= 1")
    if integrator == "sdirk2":
        if substeps != "auto":
            return substeps
        return min(max(1, math.ceil(control_dt / IMPLICIT_DT - 1e-12)),
                   substeps_for(params, control_dt, "auto", cfl))
    limit = max_stable_dt(params)
    if substeps == "auto":
        return max(1, math.ceil(control_dt / (cfl * limit) - 1e-12))
    dt = control_dt / substeps
    if dt >= limit:
        need = math.ceil(control_dt / limit + 1e-12)
        raise ParameterError(
            f"substeps = {substeps}: dt_sub = {dt:.3e} s exceeds the stability limit {limit:.3e} s "
            f"(2/omega_max, omega_max = {max_frequency(params):.4g} rad/s at N = {params.n_nodes}); "
            f"use substeps >= {need} or 'auto'")
    return substeps
