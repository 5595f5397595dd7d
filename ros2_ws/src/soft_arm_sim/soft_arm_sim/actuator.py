"""The actuator between the controller and the rod: each chamber's pressure follows its command
through a first-order lag, tau dP/dt = P_cmd - P, and stays within its bounds.

The realised m_c and n_c are linear in the chamber pressures (soft_arm_control.allocation:
m_c = sum_i P_i A_i r_i, n_c = sum_i P_i A_i per segment, then cell averages on the grid), and
every chamber has the same tau, so lagging the fields is the same as lagging each pressure. A
lagged pressure is a convex combination of commands that lie within the bounds, so it stays
within them. The lag is integrated exactly over each Verlet sub-step (the command is held over a
control period): P(t + h) = P_cmd + (P(t) - P_cmd) exp(-h / tau). tau = 0 is the ideal actuator.
"""
from __future__ import annotations

import math

import numpy as np


class FirstOrderLag:
    """The applied m_c (N-1,) [N m] and n_c (N-1, 2) [N], starting at zero (chambers vented)."""

    def __init__(self, tau: float, n_elements: int):
        if not (isinstance(tau, (int, float)) and math.isfinite(tau) and tau > 0):
            raise ValueError(f"tau = {tau!r}: must be a finite number > 0 (0 is the ideal actuator: no lag)")
        self.tau = float(tau)
        self.m_c = np.zeros(n_elements)
        self.n_c = np.zeros((n_elements, 2))

    def advance(self, m_cmd, n_cmd, h: float) -> tuple[np.ndarray, np.ndarray]:
        """The applied fields after h [s] with the commands held (None: zero). Updated in place."""
        a = math.exp(-h / self.tau)
        for applied, cmd in ((self.m_c, m_cmd), (self.n_c, n_cmd)):
            target = 0.0 if cmd is None else np.asarray(cmd, dtype=float).reshape(applied.shape)
            applied[...] = target + (applied - target) * a
        return self.m_c, self.n_c
