"""Static equilibrium of the discrete rod (the same discrete loads the dynamics integrate).

Newton's method in strain coordinates: the unknowns are each element's angle theta_e and
local strain q_e, and positions follow by p_{e+1} = p_e + ds R(theta_e) q_e. Rotations then
never fight the stiff axial and shear springs, which makes plain Newton converge on large
deflections. The Jacobian is built by finite differences (dense, 3(N-1) columns), in one compiled call
(StaticResidual). Load
stepping (the factor multiplies gravity, m_c, n_c and external loads together) is adaptive.

The inverse, hold_inputs: the inputs a chamber can make (m_c at the hinges, n_c along b_3) that
hold a given centreline at rest, in closed form on the same discrete loads.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import kernels
from .forcing import ExternalLoads
from .grid import Grid, curvature
from .linearise import is_stable
from .rod import Q_BAR, Rod, RodKinematics, local_strain, shear_torque
from .rod_params import Damping, RodParams


class StaticSolveError(RuntimeError):
    pass


STABLE_RETRIES = 2   # an unstable equilibrium is solved again with 4x, then 16x the load steps


def solve_static(params: RodParams, m_c=None, n_c=None, loads: ExternalLoads | None = None,
                 initial: RodKinematics | None = None, load_steps: int = 5, max_iter: int = 30) -> RodKinematics:
    """Equilibrium state of the discrete rod under gravity, m_c, n_c and loads (velocities zero).
    Full Newton steps on a soft arm can jump to another branch, e.g. a coil (a sideways silicone
    arm whose model is 10 % light): when the equilibrium found is unstable (linearise.is_stable),
    the load is applied again in 4x (then 16x) finer steps, and the first stable one is kept; when
    none is, the first found (an arm whose only equilibrium near straight is unstable, e.g.
    upright beyond buckling)."""
    first = found = _solve_static(params, m_c, n_c, loads, initial, load_steps, max_iter)
    retry = 0
    while not is_stable(found[1], found[0], m_c, n_c, loads):
        retry += 1
        if retry > STABLE_RETRIES:
            return first[0]
        try:
            found = _solve_static(params, m_c, n_c, loads, initial, load_steps * 4**retry, max_iter)
        except StaticSolveError:
            return first[0]
    return found[0]


def _solve_static(params, m_c, n_c, loads, initial, load_steps, max_iter):
    """(the equilibrium, the undamped rod at full load) by load stepping from `initial`."""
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

    def residual_at(lam):
        rod.gravity = lam * g0
        mc = None if m_c is None else lam * np.asarray(m_c)
        nc = None if n_c is None else lam * np.asarray(n_c)
        ld = None if loads is None else ExternalLoads(lam * loads.node_forces, lam * loads.element_moments)
        return StaticResidual(state, weight, (*kernels.input_arrays(n_el, mc, nc, ld), *kernels.constants(rod)))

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
    kernels.strain_positions(z, state.p, state.theta, ds)
    rod.gravity = g0
    return state.copy(), rod


class StaticResidual:
    """The static solve's residual at one load factor, r(z) (3(N-1),): the accelerations of the
    rod at the strain coordinates z (theta_e, then q_e,0, q_e,1; velocities zero) times weight,
    which scales them to forces; and its forward-difference Jacobian. Both compiled
    (kernels.static_residual, static_jacobian: the same operations as set_z and Rod.accelerations
    in numpy, bit for bit; test_statics.py). Evaluating it moves state's p and theta to z.
    inputs: kernels.input_arrays then kernels.constants."""

    def __init__(self, state: RodKinematics, weight: np.ndarray, inputs: tuple):
        self.state, self.weight, self.inputs = state, weight, inputs

    def __call__(self, z: np.ndarray) -> np.ndarray:
        st, out = self.state, np.empty(z.size)
        kernels.static_residual(z, st.p, st.v, st.theta, st.omega, self.weight, out, *self.inputs)
        return out

    def jacobian(self, z: np.ndarray, r: np.ndarray, h: float) -> np.ndarray:
        """(n, n): column k is (r(z + h e_k) - r) / h, r = r(z)."""
        st, jac = self.state, np.empty((z.size, z.size))
        kernels.static_jacobian(z, r, h, st.p, st.v, st.theta, st.omega, self.weight, jac, *self.inputs)
        return jac


def _newton(residual: StaticResidual, z, max_iter):
    """Full Newton steps with a finite-difference Jacobian; the converged z, or None."""
    r = residual(z)
    h = 1e-8
    for _ in range(max_iter):
        jac = residual.jacobian(z, r, h)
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


def distal_weight(params: RodParams, grid: Grid) -> np.ndarray:
    """N_g (N-1, 2) [N], global: the weight of the nodes beyond each element, sum_{j > e} m_j g,
    which the element carries at rest (the momentum balance integrated from the free tip)."""
    node_mass = params.rho_sigma * grid.node_weights
    return np.cumsum(node_mass[1:][::-1])[::-1][:, None] * np.asarray(params.gravity)[None, :]


@dataclass(frozen=True)
class HeldInputs:
    """What holds a centreline at rest (hold_inputs). Shapes (N-1,)."""

    m_c: np.ndarray     # [N m] at the hinges
    n_c: np.ndarray     # [N] along each element's b_3 (local axial)
    theta: np.ndarray   # [rad] the elements' section rotations (the tangent's, less the shear angle)


def hold_inputs(params: RodParams, p: np.ndarray) -> HeldInputs:
    """The inputs m_c (hinges) and n_c (along b_3, no shear part: a chamber's) that hold the
    centreline p (N, 2) [m] at rest under gravity: the exact inverse of solve_static on the same
    discrete loads (rod.py), in closed form.
      - Each element carries the weight beyond it, N_e = N_g (distal_weight: the node balances).
      - Its section rotation theta_e makes the shear force elastic, K_1,2 q_e,2 = (R^T N_e)_2 with
        q_e = R^T a_e, a_e = (p_{e+1} - p_e) / ds: (c, s) is normal to K_1,2 a_e - N_e (theta
        continuous along the rod, so an arm that curls past pi keeps its curvature).
      - Its axial part gives n_c,e = K_1,3 (q_e,3 - 1) - (R^T N_e)_3.
      - The element torque balances, m_{e+1} - m_e + ds (q_e x n_e) = 0 from m = 0 beyond the tip,
        give the hinge moments m, and m_c = K_2 u(theta) - m.
    On a sideways arm the base carries the whole weight as shear: theta there differs from the
    tangent's rotation by the shear angle, over half an element, which K_2 u(theta) sees whole."""
    grid = Grid(params.length, params.n_nodes)
    k1 = np.asarray(params.k1)
    k1_t = k1 if params.k1_torque is None else np.asarray(params.k1_torque)
    weight = distal_weight(params, grid)
    a = (p[1:] - p[:-1]) / grid.ds
    w = k1[0] * a - weight
    theta = np.unwrap(np.arctan2(-w[:, 0], w[:, 1]))   # continuous from the base (theta(0) = 0) on
    c, s = np.cos(theta), np.sin(theta)
    q = local_strain(a, c, s)
    n_local = local_strain(weight, c, s)          # R^T N_e: (shear, axial)
    n_c = k1[1] * (q[:, 1] - Q_BAR[1]) - n_local[:, 1]
    n_t = k1_t * (q - Q_BAR)
    n_t[:, 1] -= n_c
    tau = shear_torque(q, n_t, grid.ds)
    m = np.cumsum(tau[::-1])[::-1]
    return HeldInputs(params.k2 * curvature(theta, grid.hinge_lengths) - m, n_c, theta)
