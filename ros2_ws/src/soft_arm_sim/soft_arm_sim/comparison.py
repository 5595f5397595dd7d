"""Two steppers side by side (the stiff stepper's verification, test_implicit.py and bench/stiff.py):
a drive that excites the arm's bending and extension, the shapes it gives, and the distance
between two runs in units of the arm's length."""
from __future__ import annotations

import math

import numpy as np
from soft_arm_model.grid import Grid
from soft_arm_model.rod_params import RodParams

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
