"""The arm's open-loop response to given actuation: what a `pressure_program` target is made of
(soft_arm_control.targets), so that the target is exactly what the arm does under the program,
from the scenario's initial state, through the actuator's lag and at its control rate."""
from __future__ import annotations

import numpy as np
from soft_arm_common.errors import ParameterError

from .config import SimConfig
from .stepper import BlowUpError, Simulator


class OpenLoopResponse:
    """Called with m_c (K, N-1) [N m] and n_c (K, N-1, 2) [N], each held over one control period
    (as a controller's commands are), and the chamber pressures (K, n_seg, alpha) [Pa] that make
    them (which the valves' slew limit takes; None for ideal m_c), it returns p and p_t
    (K + 1, N, 2) [m], [m/s] at the control steps t_k = k dt, k = 0..K, of the simulator of
    `config` started at `initial`."""

    def __init__(self, config: SimConfig, initial: str = "straight"):
        self.config, self.initial = config, initial
        self.dt = config.control_period

    def __call__(self, m_c: np.ndarray, n_c: np.ndarray, pressures: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        sim = Simulator.from_config(self.config, self.initial)
        k_steps = len(m_c)
        p = np.empty((k_steps + 1, *sim.state.p.shape))
        v = np.empty_like(p)
        p[0], v[0] = sim.state.p, sim.state.v
        for k in range(k_steps):
            try:
                st = sim.step(*sim.valves(m_c[k], n_c[k], None if pressures is None else pressures[k]))
            except BlowUpError as e:
                raise ParameterError(f"target.type = pressure_program: the arm's response to the program blew up "
                                     f"at t = {(k + 1) * self.dt:g} s ({e})") from None
            p[k + 1], v[k + 1] = st.p, st.v
        return p, v
