"""External loads, as the arrays rod.Rod.accelerations takes.

Gravity is part of RodParams (a body force rho_sigma g). This module adds point loads at the
tip (for verification and user studies).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import Grid


@dataclass(frozen=True)
class ExternalLoads:
    """node_forces (N, 2) [N] global; element_moments (N-1,) [N m] about x."""

    node_forces: np.ndarray
    element_moments: np.ndarray

    @classmethod
    def tip(cls, grid: Grid, force=(0.0, 0.0), moment: float = 0.0) -> ExternalLoads:
        """A global force on the tip node and a moment on the tip element."""
        f = np.zeros((grid.n_nodes, 2))
        f[-1] = force
        tau = np.zeros(grid.n_nodes - 1)
        tau[-1] = moment
        return cls(f, tau)
