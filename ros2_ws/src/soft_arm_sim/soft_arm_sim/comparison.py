"""Two steppers side by side (the stiff stepper's verification, test_implicit.py and bench/stiff.py):
a drive that excites the arm's bending and extension, the shapes it gives, and the distance
between two runs in units of the arm's length."""
from __future__ import annotations

import math

import numpy as np
from soft_arm_model.grid import Grid
from soft_arm_model.rod_params import Damping, RodParams
from soft_arm_model.statics import solve_static

from .stepper import Simulator


def drive(k: int, period: float, rod: RodParams, start: float = 0.1, frequency: float = 1.0):
    """(m_c (N-1,) [N m], n_c (N-1, 2) [N]) at control step k of `period` [s]: off until `start`
    [s], then at once half of, and then a sine of `frequency` [Hz] between zero and, a uniform
    moment that bends the arm into a quarter circle (K_2 pi / (2 L)) and an axial force of 3 % of
    the axial stiffness (a 3 % stretch)."""
    t, n = k * period, rod.n_nodes - 1
    a = 0.0 if t < start else 0.5 + 0.5 * math.sin(2 * math.pi * frequency * (t - start))
    n_c = np.zeros((n, 2))
    n_c[:, 1] = 0.03 * rod.k1[1] * a
    return np.full(n, rod.k2 * math.pi / (2 * rod.length) * a), n_c


def shapes(sim: Simulator, steps: int, **drive_args) -> np.ndarray:
    """p (steps, N, 2) [m] after each of `steps` control periods of the drive."""
    return np.array([sim.step(*drive(k, sim.control_dt, sim.params, **drive_args)).p.copy() for k in range(steps)])


def rms_shape(a: np.ndarray, b: np.ndarray, length: float) -> float:
    """The RMS over time of ||p_a - p_b||_L2 / sqrt(L) (the shapes' RMS distance over s), over L
    [-], of two runs a, b (T, N, 2) [m]."""
    w = Grid(length, a.shape[1]).node_weights / length
    per_t = np.sqrt(np.einsum("n,tnk->t", w, (a - b) ** 2))
    return float(np.sqrt(np.mean(per_t**2))) / length


def convergence_cases() -> dict:
    """name -> (RodParams, actuator_tau [s], actuator_dead_time [s]): the stiff stepper's order in
    time is checked on these (a light silicone rod with both dampings, with and without the lag and
    a dead time that switches inside a period, and the undamped paper rod)."""
    silicone = RodParams.silicone(21, gravity=(0.0, 9.81), damping=Damping(viscous_linear=0.5, viscous_angular=0.5,
                                                                           kelvin_voigt=1e-4))
    return {"silicone, KV and viscous damping": (silicone, 0.0, 0.0),
            "silicone, lag 20 ms and dead time 7.5 ms": (silicone, 0.02, 0.0075),
            "paper rod, undamped": (RodParams.paper(gravity=(0.0, -0.5)), 0.0, 0.0)}


CONVERGENCE_PERIOD, CONVERGENCE_STEPS = 0.02, 50   # [s] control period, and 1 s of the drive


def convergence_run(case: str, substeps: int, integrator: str = "sdirk2") -> np.ndarray:
    """The shapes (CONVERGENCE_STEPS, N, 2) [m] of a convergence case under the drive at
    CONVERGENCE_PERIOD with `substeps` sub-steps, from its static equilibrium."""
    params, tau, dead = convergence_cases()[case]
    sim = Simulator(params, CONVERGENCE_PERIOD, substeps=substeps, state=solve_static(params), integrator=integrator,
                    actuator_tau=tau, actuator_dead_time=dead)
    return shapes(sim, CONVERGENCE_STEPS)
