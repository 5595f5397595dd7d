"""The actuator between the controller and the rod: each chamber's pressure command passes the
valves (a slew limit, SlewLimit, and a dead time, DeadTime), then the pressure follows it through a
first-order lag, tau dP/dt = P_cmd - P, and stays within its bounds.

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
from soft_arm_common.errors import InputError
from soft_arm_model.chambers import ChamberGeometry, SegmentProjection, chamber_fields
from soft_arm_model.grid import Grid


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


class SlewLimit:
    """Valves with a slew limit `rate` [Pa/s]: at the start of every control period of T [s] each
    chamber's pressure command moves toward the one sent by at most rate * T [Pa],
        P_v(k) = P_v(k-1) + clip(P_cmd(k) - P_v(k-1), -rate T, rate T),   P_v(-1) = 0 (vented),
    and the rod gets the fields of P_v (chamber_fields on the simulator's grid), which then pass the
    dead time and the lag. The lag of a command that moves at most rate T per period moves at most
    that much per period too (the error e_k = P_v - P obeys e_(k+1) = dP_v + exp(-T/tau) e_k), so
    the chambers' pressure obeys the limit at the control period's resolution; within a period its
    rate peaks at T / (tau (1 - exp(-T/tau))) times the limit (1.09 at T = 5 ms, tau = 30 ms). A
    period in which no chamber is limited passes the fields sent unchanged (bitwise as without the
    limit). P_v is a convex combination of commands within the bounds, so it stays within them."""

    def __init__(self, rate: float, control_dt: float, geometry: ChamberGeometry, grid: Grid):
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate = {rate!r}: must be a finite number > 0 [Pa/s] (0 is no slew limit)")
        self.rate, self.step_max = float(rate), float(rate) * control_dt       # [Pa/s], [Pa] per period
        self.geometry = geometry
        self.cells = SegmentProjection(grid, geometry.boundaries)
        self.pressures = np.zeros((geometry.n_segments, len(geometry.offsets)))   # P_v [Pa]
        self.limited = 0   # control periods in which at least one chamber was limited

    def sent(self, pressures, m_c=None, n_c=None) -> np.ndarray:
        """The pressure command (n_seg, alpha) [Pa] of the pressures sent (n_seg * alpha values,
        row-major; None with no fields: vent), or InputError naming what does not fit."""
        shape = self.pressures.shape
        if pressures is None:
            if m_c is not None or n_c is not None:
                raise InputError("pressures: none given with m_c, but the valves' slew limit (sim.actuator_slew = "
                                 f"{self.rate:g} Pa/s) needs each chamber's pressure command")
            return np.zeros(shape)
        sent = np.asarray(pressures, dtype=float)
        if sent.size != self.pressures.size:
            raise InputError(f"pressures: {sent.size} values, but the arm's valves take n_segments x chambers = "
                             f"{shape[0]} x {shape[1]} = {self.pressures.size}")
        return sent.reshape(shape)

    def command(self, pressures, m_c, n_c):
        """The fields (m_c (N-1,) [N m], n_c (N-1, 2) [N]) the valves pass for the pressures sent
        (as `sent` takes them) with the fields they realise."""
        sent = self.sent(pressures, m_c, n_c)
        move = sent - self.pressures
        if np.all(np.abs(move) <= self.step_max):
            self.pressures = sent.copy()
            return m_c, n_c
        self.limited += 1
        self.pressures = self.pressures + np.clip(move, -self.step_max, self.step_max)
        return chamber_fields(self.cells, self.geometry, self.pressures)
