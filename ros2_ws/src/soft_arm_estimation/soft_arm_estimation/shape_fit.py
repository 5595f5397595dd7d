"""The estimator a user tries first (Step 18 item 2's baseline): a Kirchhoff shape fit of the
markers, with rates from a Kalman filter on the shape's coefficients. ROS-free.

Shape. The centreline of an inextensible, unsheared rod clamped at the base along +z, whose
curvature is M Legendre polynomials in s over [0, L]:
    kappa(s) = sum_i c_i P_i(2 s / L - 1)   [1/m],   theta(s) = int_0^s kappa,
    p(s) = int_0^s (-sin theta, cos theta) ds'   [m]
(p_s = b_3(theta), the rod's convention: soft_arm_model.rod, soft_arm_control.physical's
tangent_rotation). theta is the tangent's angle; a Cosserat rod's section turns from it by the
shear angle, which the fit does not see (small on a slender arm). p is integrated on a grid that
holds the rod's nodes and the markers, each element cut into `quad` pieces (trapezoids: the
error is O((ds / quad)^2 kappa) [m]).

With `stretch`, p_s = lambda b_3(theta) with one uniform stretch lambda, a coefficient more (its
prior N(1, 0.1^2)); the arm's stretch is not uniform (its weight pulls its base most), but most
of it is caught.

Filter. x = (c, c_t), the coefficients and their rates (2 M), starts at the straight rod with a
broad Gaussian prior (kappa_0 = curvature_scale, default 2 pi / L, a rod that curls once, on each
coefficient; 10 kappa_0 per second on the rates), so that an update with few markers visible (a
dropout) stays defined. Each sample is a measurement of the visible markers, r_j = p(s_j; c) - y_j
[m], each of standard deviation sigma (the sensor's noise): the update is the iterated EKF's, the
Gauss-Newton MAP of the prediction and the markers, from the prediction (`iterations` at most;
a step that moves no marker by more than 1e-3 sigma ends it), with the covariance the inverse of
the information at the last linearisation.

Rates. Between samples x follows a constant-rate model with white noise of spectral density
q sigma_i^2 on coefficient i's rate (q = rate_noise^2 [1/s^3], sigma_i its prior's standard
deviation: kappa_0, or 0.1 for the stretch), so the estimate at a time after the last sample (the
latency) is the prediction to it: p, V = dp/dc c_t, theta, omega = dtheta/dc c_t on the rod's grid.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import legendre
from soft_arm_common.schema import check_fields, from_dataclass, spec


@dataclass(frozen=True)
class ShapeFitSettings:
    """The shape fit's settings (the estimation.shape_fit.* parameters)."""

    modes: int = field(default=4, metadata=spec("-", "Legendre polynomials of the curvature (degree + 1)",
                                                integer=True, low=1, high=12))
    quad: int = field(default=4, metadata=spec("-", "pieces each element is cut into to integrate the centreline",
                                               integer=True, low=1))
    iterations: int = field(default=5, metadata=spec("-", "Gauss-Newton iterations per sample at most",
                                                     integer=True, low=1))
    curvature_scale: float = field(default=0.0, metadata=spec("1/m", "kappa_0, the prior's standard deviation of "
                                                              "each coefficient (0: 2 pi / L)", low=0.0))
    stretch: bool = field(default=True, metadata=spec("-", "fit a uniform stretch lambda of the centreline too "
                                                      "(p_s = lambda b_3(theta); its prior N(1, 0.1^2)): a soft arm "
                                                      "stretches under its weight and its chambers' axial force"))
    rate_noise: float = field(default=1.0, metadata=spec("1/s^1.5", "q: the spectral density of the white noise "
                                                         "on each coefficient's rate, as a fraction of the "
                                                         "coefficient's prior standard deviation", low=0.0,
                                                         low_open=True))

    def __post_init__(self):
        check_fields(self)


STRETCH_STD = 0.1   # [-] the prior's standard deviation of the uniform stretch lambda about 1
CONVERGED = 1e-3    # the update's Gauss-Newton ends when a step moves no marker by more than this x sigma

SHAPE_FIT = from_dataclass(ShapeFitSettings, "estimation.shape_fit",
                           doc="The shape fit of the markers (soft_arm_estimation/shape_fit.py)")


@dataclass(frozen=True)
class ShapeEstimate:
    """The estimated state at t [s] on the rod's grid: N nodes, N - 1 elements."""

    t: float
    p: np.ndarray        # [m] (N, 2)
    v: np.ndarray        # [m/s] (N, 2)
    theta: np.ndarray    # [rad] (N - 1,) the tangent's angle at the elements' midpoints
    omega: np.ndarray    # [rad/s] (N - 1,)
    tip_std: float       # [m] sqrt of the trace of the tip position's covariance


class ShapeModel:
    """The centreline of curvature coefficients c (M,) on the integration grid: node and marker
    positions, their derivatives in c, and theta at the elements' midpoints."""

    def __init__(self, s_nodes: np.ndarray, s_markers: np.ndarray, modes: int, quad: int, stretch: bool = False):
        s_nodes = np.asarray(s_nodes, dtype=float)
        self.length = float(s_nodes[-1])
        fine = (s_nodes[:-1, None] + np.diff(s_nodes)[:, None] * np.arange(quad)[None, :] / quad).ravel()
        self.s = np.unique(np.concatenate([fine, s_nodes[-1:], np.asarray(s_markers, dtype=float)]))
        self.nodes = np.searchsorted(self.s, s_nodes)
        self.markers = np.searchsorted(self.s, s_markers)
        self.modes, self.stretch = modes, stretch
        self.size = modes + int(stretch)   # the coefficients: c (M,), then lambda
        self.phi = self._theta_basis(self.s)                                  # (Q, M) [m]
        self.phi_elements = self._theta_basis(0.5 * (s_nodes[1:] + s_nodes[:-1]))   # (N - 1, M)
        self.h = np.diff(self.s)

    def _theta_basis(self, s: np.ndarray) -> np.ndarray:
        """d theta / d c_i at s: the integral of P_i(2 s / L - 1) from 0 [m]."""
        x = 2.0 * s / self.length - 1.0
        out = np.empty((s.size, self.modes))
        for i in range(self.modes):
            antiderivative = legendre.legint(np.eye(self.modes)[i], lbnd=-1.0)   # in x, 0 at x = -1
            out[:, i] = 0.5 * self.length * legendre.legval(x, antiderivative)
        return out

    def _cumulative(self, f: np.ndarray) -> np.ndarray:
        """int_0^s f (Q, ...) on the grid, by trapezoids."""
        steps = 0.5 * self.h.reshape(-1, *([1] * (f.ndim - 1))) * (f[1:] + f[:-1])
        return np.concatenate([np.zeros((1, *f.shape[1:])), np.cumsum(steps, axis=0)])

    def evaluate(self, c: np.ndarray):
        """(p (Q, 2) [m], dp/dc (Q, 2, size) [m^2]) on the integration grid for the coefficients c
        (size,): the curvature's, then (with stretch) lambda."""
        lam = c[self.modes] if self.stretch else 1.0
        theta = self.phi @ c[:self.modes]
        sin, cos = np.sin(theta), np.cos(theta)
        unit = self._cumulative(np.stack([-sin, cos], axis=1))
        dp = lam * self._cumulative(np.stack([-cos[:, None] * self.phi, -sin[:, None] * self.phi], axis=1))
        if self.stretch:
            dp = np.concatenate([dp, unit[:, :, None]], axis=2)
        return lam * unit, dp


class ShapeFitEstimator:
    """The shape fit and its filter on a rod with nodes at s_nodes (N,) [m], markers at
    s_markers (K,) [m]. update() with each sample, estimate() at any later time."""

    def __init__(self, settings: ShapeFitSettings, s_nodes: np.ndarray, s_markers: np.ndarray):
        self.settings = settings
        self.model = ShapeModel(s_nodes, s_markers, settings.modes, settings.quad, settings.stretch)
        m = self.model.size
        self.kappa0 = settings.curvature_scale or 2.0 * math.pi / self.model.length
        self.scale = np.r_[np.full(settings.modes, self.kappa0), [STRETCH_STD] * settings.stretch]   # the prior's
        straight = np.r_[np.zeros(settings.modes), [1.0] * settings.stretch]
        self.x = np.r_[straight, np.zeros(m)]                     # (c [1/m] and lambda, their rates [1/s])
        self.P = np.diag(np.r_[self.scale**2, (self.scale / 0.1) ** 2])
        self.t = None                                             # [s] of x
        self.updates = self.skipped = 0

    def _predicted(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(x, P) predicted from self.t to t [s] (constant rates, white noise on them)."""
        if self.t is None or t <= self.t:
            return self.x, self.P
        m, dt = self.model.size, t - self.t
        q = np.diag((self.settings.rate_noise * self.scale) ** 2)   # q sigma_i^2
        f = np.eye(2 * m)
        f[:m, m:] = dt * np.eye(m)
        qq = np.block([[dt**3 / 3 * q, dt**2 / 2 * q], [dt**2 / 2 * q, dt * q]])
        return f @ self.x, f @ self.P @ f.T + qq

    def correct(self, x: np.ndarray, P: np.ndarray, y: np.ndarray, visible: np.ndarray, sigma: float):
        """(x, P) given the visible markers y (K, 2) [m] with noise sigma [m] per axis: the MAP
        state of the predicted Gaussian (x, P) and the markers' likelihood, by Gauss-Newton (the
        iterated EKF's update), and its covariance, the inverse of the information at it."""
        g, model = self.settings, self.model
        m = model.size
        rows = model.markers[np.asarray(visible, dtype=bool)]
        target = np.asarray(y, dtype=float)[np.asarray(visible, dtype=bool)].reshape(-1)
        w = 1.0 / max(sigma, 1e-9) ** 2
        info = np.linalg.inv(P)
        xi, j = x.copy(), np.zeros((target.size, 2 * m))
        for _ in range(g.iterations):
            p, dp = model.evaluate(xi[:m])
            j[:, :m] = dp[rows].reshape(-1, m)
            h = w * j.T @ j + info
            step = np.linalg.solve(h, -(w * j.T @ (p[rows].reshape(-1) - target) + info @ (xi - x)))
            xi = xi + step
            if np.abs(j @ step).max(initial=0.0) <= CONVERGED * max(sigma, 1e-9):
                break
        post = np.linalg.inv(h)   # the information at the last linearisation (a step of < 1e-3 sigma before)
        return xi, 0.5 * (post + post.T)

    def update(self, t: float, y: np.ndarray, visible: np.ndarray, sigma: float) -> None:
        """A sample taken at t [s]: markers y (K, 2) [m] (visible (K,) bool), noise sigma [m]. A
        sample older than the estimate, or with no marker visible, moves nothing (counted)."""
        if (self.t is not None and t < self.t) or not np.any(visible):
            self.skipped += 1
            return
        self.x, self.P = self.correct(*self._predicted(t), y, visible, sigma)
        self.t = t
        self.updates += 1

    def estimate(self, t: float) -> ShapeEstimate:
        """The state at t [s] (after the last sample: predicted to t)."""
        m, model, modes = self.model.size, self.model, self.settings.modes
        x, P = self._predicted(t)
        c, c_t = x[:m], x[m:]
        p, dp = model.evaluate(c)
        tip = dp[-1]                                        # (2, size)
        return ShapeEstimate(t, p[model.nodes], dp[model.nodes] @ c_t, model.phi_elements @ c[:modes],
                             model.phi_elements @ c_t[:modes], float(math.sqrt(np.trace(tip @ P[:m, :m] @ tip.T))))
