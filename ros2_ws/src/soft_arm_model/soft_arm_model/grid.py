"""The staggered arc-length grid shared by the simulator and the controllers.

    nodes     j = 0..N-1   s_j = j ds            p, V          (node 0 clamped at the base)
    elements  e = 0..N-2   s_e = (e + 1/2) ds    theta, w, strains q, n_c
    hinges    i = 0..N-2   s_i = i ds            curvature u, moment m, m_c

Hinge 0 joins the clamped base frame (theta = 0 at s = 0) to element 0 over a half cell
(length ds/2); hinge i >= 1 joins elements i-1 and i. The free tip carries no moment, which is
the boundary condition K_2 theta_s(l) = m_c(l) of paper eq. (BC).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Grid:
    """Arc-length grid; the arrays are computed once (cached) and must not be modified."""

    length: float
    n_nodes: int

    @property
    def ds(self) -> float:
        return self.length / (self.n_nodes - 1)

    @cached_property
    def s_nodes(self) -> np.ndarray:
        """[m] (N,) arc length of the nodes."""
        return np.linspace(0.0, self.length, self.n_nodes)

    @cached_property
    def s_elements(self) -> np.ndarray:
        """[m] (N-1,) arc length of the element midpoints."""
        s = self.s_nodes
        return 0.5 * (s[1:] + s[:-1])

    @cached_property
    def s_hinges(self) -> np.ndarray:
        """[m] (N-1,) arc length of the hinges where curvature and m_c live."""
        return self.s_nodes[:-1]

    @cached_property
    def node_weights(self) -> np.ndarray:
        """[m] (N,) lumped length of each node: ds inside, ds/2 at both ends."""
        w = np.full(self.n_nodes, self.ds)
        w[0] = w[-1] = 0.5 * self.ds
        return w

    @cached_property
    def hinge_lengths(self) -> np.ndarray:
        """[m] (N-1,) distance between the two frames a hinge joins: ds/2 at the base, ds elsewhere."""
        d = np.full(self.n_nodes - 1, self.ds)
        d[0] = 0.5 * self.ds
        return d


def curvature(theta: np.ndarray, hinge_lengths: np.ndarray) -> np.ndarray:
    """u = theta_s at the hinges [1/m], (N-1,), from element angles theta (N-1,) with theta(0) = 0."""
    u = np.empty_like(theta)
    u[0] = theta[0]
    u[1:] = theta[1:] - theta[:-1]
    return u / hinge_lengths


def hinge_divergence(m: np.ndarray) -> np.ndarray:
    """Net moment on each element from the hinge moments m (N-1,): m_{e+1} - m_e, with m = 0 at the tip."""
    tau = -m.copy()
    tau[:-1] += m[1:]
    return tau


def node_divergence(n_global: np.ndarray) -> np.ndarray:
    """Net force on each node (N,2) from element forces N (N-1,2): N_j - N_{j-1}, with N = 0 beyond both ends."""
    f = np.zeros((n_global.shape[0] + 1, 2))
    f[:-1] += n_global
    f[1:] -= n_global
    return f
