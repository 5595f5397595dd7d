"""Estimate theta*_t and theta*_tt from the sequence of outer-loop solutions theta*_k.

Finite differences over dt amplify solver noise by 1/dt^2 (4e4 at dt = 5 ms). Instead a
third-order tracking filter (a discrete triple integrator observer, i.e. an alpha-beta-gamma
filter) runs per element: predict with the constant-jerk-free model, correct with the new
theta*_k. Its gains place all three error poles at exp(-bandwidth dt), so the estimate settles
in a few 1/bandwidth and noise at frequencies above the bandwidth is attenuated. The bandwidth
(default 40 rad/s) sits well above the inner loop's (sqrt(k_theta) = 2 rad/s): the lag it adds
is about 3/bandwidth = 75 ms in theta*_tt and smaller in theta*_t.
"""
from __future__ import annotations

import math

import numpy as np


def observer_gain(dt: float, bandwidth: float) -> np.ndarray:
    """L (3,) such that (I - L H) Phi has the triple eigenvalue exp(-bandwidth dt)."""
    phi = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    h = np.array([1.0, 0.0, 0.0])
    z = math.exp(-bandwidth * dt)
    want = np.poly([z, z, z])

    def coeffs(gain):
        return np.poly(phi - np.outer(gain, h @ phi))

    # The characteristic polynomial is affine in L (rank-one update), so three probes solve it.
    c0 = coeffs(np.zeros(3))
    basis = np.stack([coeffs(e) - c0 for e in np.eye(3)], axis=1)[1:]
    return np.linalg.solve(basis, (want - c0)[1:])


class DerivativeFilter:
    """Per-element state [theta*, theta*_t, theta*_tt]; update() returns the filtered triple."""

    def __init__(self, n: int, dt: float, bandwidth: float = 40.0):
        self.dt = dt
        self.phi = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        self.gain = observer_gain(dt, bandwidth)
        self.x: np.ndarray | None = None
        self.n = n

    def reset(self, theta_star: np.ndarray) -> None:
        self.x = np.zeros((3, self.n))
        self.x[0] = theta_star

    def update(self, theta_star: np.ndarray):
        """Feed theta*_k (N-1,); returns (theta*, theta*_t, theta*_tt) estimates at step k."""
        if self.x is None:
            self.reset(theta_star)
            return self.x[0].copy(), self.x[1].copy(), self.x[2].copy()
        pred = self.phi @ self.x
        self.x = pred + np.outer(self.gain, theta_star - pred[0])
        return self.x[0].copy(), self.x[1].copy(), self.x[2].copy()
