"""The rod's accelerations linearised about any state: d(accelerations)/d(free DOFs) and
d(accelerations)/d(their rates), by coloured finite differences (the stability limit's Jacobian
and the Cosserat EKF's, soft_arm_estimation/cosserat_ekf.py).

Free DOFs are grouped in blocks: block b holds node b's (y, z) (b = 1..N-1) and element b-1's
theta. Every acceleration of block b depends on blocks b-1..b+1 only (element forces on the two
elements at a node, bending on the two hinges of an element), so DOFs of one kind in blocks STRIDE
apart can be perturbed in one evaluation: 3 * STRIDE evaluations give the whole Jacobian, each
column exactly as a one-at-a-time difference would (STRIDE 5 leaves a margin of two blocks).
Order of the DOFs (and of the rows): p[1:] flattened (y_1, z_1, y_2, ...), then theta.
"""
from __future__ import annotations

import numpy as np

from .rod import Rod, RodKinematics

STRIDE = 5
STEP = 1e-7   # the difference step, a fraction of the rod's length (of L per second for the rates)


def acceleration_jacobian(rod: Rod, state: RodKinematics, m_c=None, n_c=None, loads=None, of: str = "position"):
    """d(accelerations)/d(free DOFs) (of="position": p[1:] [m] and theta [rad]) or d/d(their
    rates) (of="velocity": v[1:] [m/s], omega [rad/s]) at `state` with the inputs m_c (N-1,)
    [N m], n_c (N-1, 2) [N] and loads held, as a scipy CSR matrix 3(N-1) square (1/s^2 or 1/s,
    with m and rad mixed as the DOFs are). One-sided differences of STEP L (STEP for theta)."""
    from scipy.sparse import coo_matrix

    if of not in ("position", "velocity"):
        raise ValueError(f"of = {of!r}: must be 'position' or 'velocity'")
    n = rod.grid.n_nodes
    nn = 2 * (n - 1)
    length = float(rod.grid.s_nodes[-1])
    h = STEP * length
    lin, ang = ("p", "theta") if of == "position" else ("v", "omega")

    def flat_acc(st):
        ap, at = rod.accelerations(st, m_c, n_c, loads)
        return np.concatenate([ap[1:].ravel(), at])

    rows_all = np.arange(3 * (n - 1))
    row_block = np.where(rows_all < nn, 1 + rows_all // 2, 1 + (rows_all - nn))
    a0 = flat_acc(state)
    rows, cols, vals = [], [], []
    for kind in range(3):            # y, z of the node, theta of the element
        for phase in range(STRIDE):
            blocks = np.arange(1 + phase, n, STRIDE)
            if blocks.size == 0:
                continue
            st = state.copy()
            if kind < 2:
                getattr(st, lin)[blocks, kind] += h
                step = h
                col_of_block = 2 * (blocks - 1) + kind
            else:
                getattr(st, ang)[blocks - 1] += h / length
                step = h / length
                col_of_block = nn + blocks - 1
            d = (flat_acc(st) - a0) / step
            # the perturbed block within reach of each row (at most one, by the stride)
            near = np.rint((row_block - 1 - phase) / STRIDE).astype(int)
            ok = (near >= 0) & (near < blocks.size)
            ok[ok] &= np.abs(blocks[near[ok]] - row_block[ok]) <= 1
            rows.append(rows_all[ok])
            cols.append(col_of_block[near[ok]])
            vals.append(d[ok])
    size = 3 * (n - 1)
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(size, size)).tocsr()


def dof_mass(rod: Rod) -> np.ndarray:
    """The free DOFs' inertias (3(N-1),), in the Jacobian's order: each node's mass [kg] twice
    (y, z), then each element's rotational inertia [kg m^2]."""
    return np.r_[np.repeat(rod.node_mass[1:], 2), rod.element_inertia]


def stiffness(rod: Rod, state: RodKinematics, m_c=None, n_c=None, loads=None) -> np.ndarray:
    """K = -M da/dq (3(N-1) square, dense; N/m, N, N m mixed as the DOFs are) about `state` with
    the inputs held: the restoring force per unit displacement of each free DOF."""
    return -dof_mass(rod)[:, None] * acceleration_jacobian(rod, state, m_c, n_c, loads, of="position").toarray()


def normal_modes(mass: np.ndarray, k: np.ndarray, vectors: bool = True):
    """(omega^2 (3(N-1),) [1/s^2] ascending, phi (3(N-1), 3(N-1)) M-orthonormal by column) of
    K phi = omega^2 M phi, K (stiffness) symmetrised, M = diag(mass) (dof_mass); omega^2 alone
    with vectors=False. A negative omega^2: the state is an unstable equilibrium (a buckled or
    coiled branch)."""
    r = np.sqrt(mass)
    sym = k / r[:, None] / r[None, :]
    if not vectors:
        return np.linalg.eigvalsh(0.5 * (sym + sym.T))
    omega2, vec = np.linalg.eigh(0.5 * (sym + sym.T))
    return omega2, vec / r[:, None]


def is_stable(rod: Rod, state: RodKinematics, m_c=None, n_c=None, loads=None, tol: float = 1e-6) -> bool:
    """Whether `state`, an equilibrium under the inputs, is stable: the slowest omega^2 of the
    linearisation is not below -tol x the fastest (the differences' noise is about 1e-7 of it)."""
    omega2 = normal_modes(dof_mass(rod), stiffness(rod, state, m_c, n_c, loads), vectors=False)
    return bool(omega2[0] >= -tol * abs(omega2[-1]))
