"""Inner loop: the internal moment m_c(s) of paper eq. (m_c).

On the simulator's grid (soft_arm_sim.grid) element e obeys
    rho_J ds theta_tt,e = M_{e+1} - M_e + ds (q_e x n_e),    M_i = K_2 u_i - m_c,i,  M_{N-1} = 0,
so asking for the damped wave equation eq. (angular error system)
    theta~_tt = (k_u theta~_s)_s - k_w theta~_t - k_theta theta~
on every element and summing from the free tip gives
    m_c,i = K_2 u_i - sum_{e >= i} [ds (q_e x n_e) - rho_J ds a_e],
    a_e = theta*_tt + [(k_u theta~_s)_s]_e - k_w theta~_t,e - k_theta theta~_e,
which is eq. (m_c) with its boundary condition m_c(l) = K_2 theta_s(l) (no moment beyond the tip).
The discrete Laplacian telescopes to -k_u theta~_s at the hinge, the paper's rho J k_u theta~_s term.
With this m_c held over a control period the discrete closed loop is the discrete wave equation.
"""
from __future__ import annotations

import numpy as np
from soft_arm_sim.grid import Grid, curvature, hinge_divergence
from soft_arm_sim.params import RodParams
from soft_arm_sim.rod import Q_BAR

from .gains import InnerLoopGains


class InnerLoop:
    def __init__(self, params: RodParams, gains: InnerLoopGains = InnerLoopGains()):
        self.params, self.gains = params, gains
        self.grid = Grid(params.length, params.n_nodes)
        self.ds = self.grid.ds
        self.hinge_lengths = self.grid.hinge_lengths
        self.k1_t = np.asarray(params.k1_t)
        self.k1 = np.asarray(params.k1)

    def shear_torque(self, p: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """ds (q_e x n_e) [N m] on the elements, as the simulator computes it (K_1 of the torque)."""
        a = (p[1:] - p[:-1]) / self.ds
        c, s = np.cos(theta), np.sin(theta)
        q0, q1 = c * a[:, 0] + s * a[:, 1], -s * a[:, 0] + c * a[:, 1]
        n0, n1 = self.k1_t[0] * (q0 - Q_BAR[0]), self.k1_t[1] * (q1 - Q_BAR[1])
        return self.ds * (q0 * n1 - q1 * n0)

    def desired_acceleration(self, theta, omega, theta_star, theta_star_t, theta_star_tt) -> np.ndarray:
        """a_e [rad/s^2] (N-1,): theta*_tt + (k_u theta~_s)_s - k_w theta~_t - k_theta theta~."""
        g = self.gains
        th_err = theta - theta_star
        lap = hinge_divergence(g.k_u * curvature(th_err, self.hinge_lengths)) / self.ds
        return theta_star_tt + lap - g.k_w * (omega - theta_star_t) - g.k_theta * th_err

    def m_c(self, p, theta, omega, theta_star, theta_star_t, theta_star_tt) -> np.ndarray:
        """m_c [N m] at the hinges (N-1,) for state (p (N,2), theta, omega (N-1,)) and theta* triple."""
        acc = self.desired_acceleration(theta, omega, theta_star, theta_star_t, theta_star_tt)
        per_element = self.shear_torque(p, theta) - self.params.rho_j * self.ds * acc
        # M_e = M_{e+1} + per_element_e with M_{N-1} = 0: a cumulative sum from the tip.
        big_m = np.cumsum(per_element[::-1])[::-1]
        return self.params.k2 * curvature(theta, self.hinge_lengths) - big_m
