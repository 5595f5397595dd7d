"""Inner loop: the internal moment m_c(s) of paper eq. (m_c).

On the simulator's grid (soft_arm_model.grid) element e obeys
    rho_J ds theta_tt,e = M_{e+1} - M_e + ds (q_e x n_e),    M_i = K_2 u_i - m_c,i,  M_{N-1} = 0,
so asking for the damped wave equation eq. (angular error system)
    theta~_tt = (k_u theta~_s)_s - k_w theta~_t - k_theta theta~
on every element and summing from the free tip gives
    m_c,i = K_2 u_i - sum_{e >= i} [ds (q_e x n_e) - rho_J ds a_e],
    a_e = theta*_tt + [(k_u theta~_s)_s]_e - k_w theta~_t,e - k_theta theta~_e,
which is eq. (m_c) with its boundary condition m_c(l) = K_2 theta_s(l) (no moment beyond the tip).
The discrete Laplacian telescopes to -k_u theta~_s at the hinge, the paper's rho J k_u theta~_s term.

Sampled-data matching. m_c is held over a control period dt while theta, p and the rod's own
elastic and shear moments keep moving. Evaluating everything at the sample instant leaves an
O(dt) error in the modal damping (15 % on the third mode at dt = 5 ms). With `midpoint=True`
(default) the law is evaluated on the state predicted to the middle of the hold interval,
x + dt/2 x_t (and theta* likewise from its derivatives), which makes the held m_c equal to the
continuous law at the interval's midpoint and the error O(dt^2).
"""
from __future__ import annotations

import numpy as np
from soft_arm_model.grid import Grid, curvature, hinge_divergence
from soft_arm_model.rod import elastic_force, local_strain, shear_torque
from soft_arm_model.rod_params import RodParams

from .gains import InnerLoopGains


class InnerLoop:
    def __init__(self, params: RodParams, gains: InnerLoopGains = InnerLoopGains(), dt: float = 0.0,
                 midpoint: bool = True):
        self.params, self.gains = params, gains
        self.half = 0.5 * dt if midpoint else 0.0
        self.grid = Grid(params.length, params.n_nodes)
        self.ds = self.grid.ds
        self.hinge_lengths = self.grid.hinge_lengths
        self.k1_t = np.asarray(params.k1_t)
        self.k1 = np.asarray(params.k1)

    def shear_torque(self, p: np.ndarray, theta: np.ndarray, n_c: np.ndarray | None = None) -> np.ndarray:
        """ds (q_e x n_e) [N m] (N-1,) on the elements, as the simulator computes it (rod.py, with
        the torque's K_1); n_c [N] (N-1,), if given, is the applied axial force (local b_3)."""
        a = (p[1:] - p[:-1]) / self.ds
        c, s = np.cos(theta), np.sin(theta)
        q = local_strain(a, c, s)
        n = elastic_force(q, self.k1_t)
        if n_c is not None:
            n[:, 1] -= n_c
        return shear_torque(q, n, self.ds)

    def desired_acceleration(self, theta, omega, theta_star, theta_star_t, theta_star_tt) -> np.ndarray:
        """a_e [rad/s^2] (N-1,): theta*_tt + (k_u theta~_s)_s - k_w theta~_t - k_theta theta~."""
        g = self.gains
        th_err = theta - theta_star
        lap = hinge_divergence(g.k_u * curvature(th_err, self.hinge_lengths)) / self.ds
        return theta_star_tt + lap - g.k_w * (omega - theta_star_t) - g.k_theta * th_err

    def m_c(self, p, theta, omega, theta_star, theta_star_t, theta_star_tt, v=None, n_c=None) -> np.ndarray:
        """m_c [N m] at the hinges (N-1,) for state (p, v (N,2), theta, omega (N-1,)) and theta* triple;
        n_c [N] (N-1,): the axial force applied with it (solver "axial"), whose couple it balances."""
        h = self.half
        if h > 0.0:
            if v is not None:
                p = p + h * v
            theta = theta + h * omega
            theta_star = theta_star + h * theta_star_t + 0.5 * h * h * theta_star_tt
            theta_star_t = theta_star_t + h * theta_star_tt
        acc = self.desired_acceleration(theta, omega, theta_star, theta_star_t, theta_star_tt)
        per_element = self.shear_torque(p, theta, n_c) - self.params.rho_j * self.ds * acc
        # M_e = M_{e+1} + per_element_e with M_{N-1} = 0: a cumulative sum from the tip.
        big_m = np.cumsum(per_element[::-1])[::-1]
        return self.params.k2 * curvature(theta, self.hinge_lengths) - big_m
