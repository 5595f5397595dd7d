"""The discrete planar Cosserat rod: state, strains, internal loads and energy.

Semi-discretisation of paper eq. (task representation 2D) on the staggered grid of grid.py,
derived from a discrete energy so that it conserves energy when undamped (velocity Verlet then
keeps the drift bounded):
    element strain   q_e = R(theta_e)^T (p_{e+1} - p_e) / ds            (local; straight: q = (0, 1))
    element force    n_e = K_1 (q_e - qbar) - n_c,e,   N_e = R(theta_e) n_e   (paper eq. total internal force)
    hinge moment     m_i = K_2 u_i - m_c,i                               (paper eq. total internal moment)
    nodes            rho_sigma w_j p_tt = N_j - N_{j-1} + rho_sigma w_j g
    elements         rho_j ds theta_tt  = m_{e+1} - m_e + ds (q_e x n_e)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import Grid, curvature, hinge_divergence, node_divergence
from .rod_params import RodParams

Q_BAR = np.array([0.0, 1.0])  # unshearable, unstretched reference strain (local b_2, b_3)


@dataclass
class RodKinematics:
    """Rod state at time t. Shapes: p, v (N, 2) in (y, z) [m], [m/s]; theta, omega (N-1,) [rad], [rad/s].
    (The message soft_arm_msgs/RodState carries the same fields; soft_arm_common.convert maps them.)"""

    p: np.ndarray
    v: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    t: float = 0.0

    @classmethod
    def straight(cls, grid: Grid) -> RodKinematics:
        """The paper's initial condition eq. (IC): straight on the z axis, at rest."""
        n = grid.n_nodes
        p = np.zeros((n, 2))
        p[:, 1] = grid.s_nodes
        return cls(p=p, v=np.zeros((n, 2)), theta=np.zeros(n - 1), omega=np.zeros(n - 1))

    def copy(self) -> RodKinematics:
        return RodKinematics(self.p.copy(), self.v.copy(), self.theta.copy(), self.omega.copy(), self.t)


# --- the discrete mechanics, one home for the numpy paths (simulator, outer and inner loops) --------
# kernels.py and the outer loop's sweep_kernel.py are their compiled copies; tests keep them bit
# for bit equal. Shapes: a, q, n (N-1, 2); c, s, theta (N-1,).
def local_strain(a: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """q_e = R(theta_e)^T a_e (N-1, 2), local (b_2, b_3), of the global p_s a_e."""
    q = np.empty_like(a)
    q[:, 0] = c * a[:, 0] + s * a[:, 1]
    q[:, 1] = -s * a[:, 0] + c * a[:, 1]
    return q


def to_global(n: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """N_e = R(theta_e) n_e (N-1, 2): a local element force in the global frame."""
    big_n = np.empty_like(n)
    big_n[:, 0] = c * n[:, 0] - s * n[:, 1]
    big_n[:, 1] = s * n[:, 0] + c * n[:, 1]
    return big_n


def elastic_force(q: np.ndarray, k1) -> np.ndarray:
    """n_e = K_1 (q_e - qbar) [N] (N-1, 2), local: paper eq. (total internal force) without n_c."""
    return k1 * (q - Q_BAR)


def element_forces(theta: np.ndarray, a: np.ndarray, k1) -> np.ndarray:
    """Global elastic element forces N_e(theta_e) [N] (N-1, 2) for the strain vectors a = p_s (N-1, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return to_global(elastic_force(local_strain(a, c, s), k1), c, s)


def shear_torque(q: np.ndarray, n: np.ndarray, ds: float) -> np.ndarray:
    """ds (q_e x n_e) [N m] (N-1,): the couple of an element's shear and stretch forces about x."""
    return ds * (q[:, 0] * n[:, 1] - q[:, 1] * n[:, 0])


def clamp_base(nodal: np.ndarray) -> np.ndarray:
    """The clamped base, paper eq. (BC): node 0 neither moves nor accelerates. Zeroes its row of a
    nodal field (N, 2) (velocity or acceleration) in place and returns the field."""
    nodal[0] = 0.0
    return nodal


class Rod:
    """Internal loads and energy of a discretised rod with fixed parameters."""

    def __init__(self, params: RodParams):
        self.params = params
        self.grid = Grid(params.length, params.n_nodes)
        self.ds = self.grid.ds
        self.k1 = np.asarray(params.k1)
        self.k1_t = self.k1 if params.k1_torque is None else np.asarray(params.k1_torque)
        self.k2 = params.k2
        self.node_mass = params.rho_sigma * self.grid.node_weights          # (N,) [kg]
        self.element_inertia = np.full(params.n_nodes - 1, params.rho_j * self.ds)  # (N-1,) [kg m^2]
        self.hinge_lengths = self.grid.hinge_lengths
        self.gravity = np.asarray(params.gravity)
        self.eta = params.damping.kelvin_voigt
        self.c_lin = params.damping.viscous_linear
        self.c_ang = params.damping.viscous_angular

    def strains(self, p: np.ndarray, theta: np.ndarray):
        """Return (a, q, c, s): a = p_s (N-1,2) global, q = R^T p_s (N-1,2) local, cos/sin of theta."""
        a = (p[1:] - p[:-1]) / self.ds
        c, s = np.cos(theta), np.sin(theta)
        return a, local_strain(a, c, s), c, s

    def accelerations(self, state: RodKinematics, m_c=None, n_c=None, loads=None):
        """Accelerations (p_tt (N,2), theta_tt (N-1,)) of the free DOFs; the clamped node gets 0.

        m_c: (N-1,) [N m] internal moment input at the hinges; n_c: (N-1, 2) [N] local internal
        force input on the elements (b_2, b_3); loads: forcing.ExternalLoads (global nodal forces
        and element moments). None means zero.
        """
        p, v, theta, omega = state.p, state.v, state.theta, state.omega
        _, q, c, s = self.strains(p, theta)
        n = elastic_force(q, self.k1)
        n_t = n if self.k1_t is self.k1 else elastic_force(q, self.k1_t)
        u = curvature(theta, self.hinge_lengths)
        m = self.k2 * u
        if self.eta > 0.0:
            q_t, u_t = self._strain_rates(v, omega, q, c, s)
            n = n + self.eta * self.k1 * q_t
            n_t = n if self.k1_t is self.k1 else n_t + self.eta * self.k1_t * q_t
            m = m + self.eta * self.k2 * u_t
        if n_c is not None:
            n = n - n_c
            n_t = n if self.k1_t is self.k1 else n_t - n_c
        if m_c is not None:
            m = m - m_c
        force = node_divergence(to_global(n, c, s))
        torque = hinge_divergence(m) + shear_torque(q, n_t, self.ds)
        if loads is not None:
            force += loads.node_forces
            torque += loads.element_moments
        acc_p = force / self.node_mass[:, None] + self.gravity
        acc_th = torque / self.element_inertia
        if self.c_lin > 0.0:
            acc_p -= self.c_lin * v
        if self.c_ang > 0.0:
            acc_th -= self.c_ang * omega
        return clamp_base(acc_p), acc_th

    def _strain_rates(self, v, omega, q, c, s):
        a_t = (v[1:] - v[:-1]) / self.ds
        q_t = np.empty_like(a_t)
        q_t[:, 0] = c * a_t[:, 0] + s * a_t[:, 1] + omega * q[:, 1]
        q_t[:, 1] = -s * a_t[:, 0] + c * a_t[:, 1] - omega * q[:, 0]
        return q_t, curvature(omega, self.hinge_lengths)

    def energy(self, state: RodKinematics, m_c=None, n_c=None) -> dict:
        """Energies [J]: kinetic, elastic, gravity, and the potential of constant inputs (m_c, n_c).

        With constant inputs and no damping, 'total' is conserved by the semi-discrete model.
        """
        _, q, _, _ = self.strains(state.p, state.theta)
        e = q - Q_BAR
        u = curvature(state.theta, self.hinge_lengths)
        kinetic = 0.5 * (np.sum(self.node_mass[1:] * np.sum(state.v[1:] ** 2, axis=1))
                         + np.sum(self.element_inertia * state.omega**2))
        elastic = 0.5 * self.ds * np.sum(self.k1 * e**2) + 0.5 * self.k2 * np.sum(self.hinge_lengths * u**2)
        gravity = -np.sum(self.node_mass * (state.p @ self.gravity))
        inputs = 0.0
        if m_c is not None:
            inputs -= np.sum(self.hinge_lengths * m_c * u)
        if n_c is not None:
            inputs -= self.ds * np.sum(n_c * e)
        total = kinetic + elastic + gravity + inputs
        return {"kinetic": kinetic, "elastic": elastic, "gravity": gravity, "inputs": inputs, "total": total}
