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


class DeadTime:
    """A valve dead time d [s]: the command sent at the start of control period k reaches the
    chambers (their lag) at k T + d. With d = q T + r (0 <= r < T), sub-steps of period k whose
    midpoint lies before r see command k - q - 1, the others command k - q; commands before the
    first are zero (chambers vented). The switch is resolved to the sub-step (a delay error of at
    most half a sub-step when r is not a multiple of it)."""

    def __init__(self, delay: float, control_dt: float, n_elements: int):
        if not (isinstance(delay, (int, float)) and math.isfinite(delay) and delay > 0):
            raise ValueError(f"delay = {delay!r}: must be a finite number > 0 (0 is no dead time)")
        q = math.floor(delay / control_dt + 1e-9)
        self.q, self.r = q, max(0.0, delay - q * control_dt)
        if self.r < 1e-9 * control_dt:
            self.r = 0.0
        # queue[0] is the newest command (period k), queue[j] period k - j; j = 0 .. q + 1
        self.m_c = np.zeros((q + 2, n_elements))
        self.n_c = np.zeros((q + 2, n_elements, 2))

    def push(self, m_cmd, n_cmd) -> None:
        """The command of a new control period (None: zero)."""
        for queue, cmd in ((self.m_c, m_cmd), (self.n_c, n_cmd)):
            queue[1:] = queue[:-1].copy()
            queue[0] = 0.0 if cmd is None else np.asarray(cmd, dtype=float).reshape(queue.shape[1:])

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The command (m_c, n_c) that acts at t [s] after the start of the current period."""
        j = self.q if t >= self.r else self.q + 1
        return self.m_c[j], self.n_c[j]
