"""The extended Kalman filter on the discretised Cosserat rod (Step 18 item 2; the paper's route:
"estimate R using the extended Kalman filter for Cosserat-rod models", its reference Zheng and
Lin, PDE-based dynamic control and estimation of soft robotic arms). ROS-free.

State. x = (q, q_t): the free DOFs of the rod's model, q = (p[1:] flattened [m], theta [rad]) and
their rates (v[1:] [m/s], omega [rad/s]), 6 (N - 1) in all (soft_arm_model.linearise's order). The
mean is the model itself: a soft_arm_sim Simulator on the controller's rod model (its sub-steps,
actuator lag and dead time), driven by the commands the controllers sent (apply()), so the
estimate is as good as the model and the commands are.

Prediction over a control period T: the mean by the model's step; the covariance by the
linearisation about the mean, A = [[0, I], [da/dq, da/dq_t]] (coloured finite differences of the
accelerations, linearise.acceleration_jacobian), Phi = expm(A T), P <- Phi P Phi^T + Q_d with
Q_d = (Phi G Q_c G^T Phi^T + G Q_c G^T) T / 2 (the trapezoid of the exact integral): white-noise
accelerations of spectral density Q_c on every DOF (acceleration_noise^2 [m^2/s^3] on the nodes'
coordinates, (acceleration_noise / h)^2 on theta, h the element's length): the model's error,
taken as an unknown force. The linearisation is taken again at the filter's mean every
`relinearise` seconds (expm of a 6 (N - 1) matrix is the filter's dearest part), and Phi^m and
Q_d over the m periods between two samples are kept with it.

Measurement. A marker is a point of the centreline between two nodes (soft_arm_sim.mocap's
marker_positions), so y = H q + y_0 is linear: H holds the interpolation weights of the free
nodes, y_0 the clamped base's; the update is the Kalman filter's on the visible markers, noise
sigma per axis (at least SIGMA_FLOOR: exact markers would make the innovation's covariance
singular once the filter has converged, and the gain garbage).

Delay. A sample taken at t_s (a state's time) is delivered later (the sensor's latency): the
filter stays at the newest sample's time, and the estimate at a later t is the model's prediction
from there with the commands since (and the covariance, for the tip's standard deviation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from soft_arm_common.schema import check_fields, from_dataclass, spec
from soft_arm_model.linearise import acceleration_jacobian, dof_mass, normal_modes, stiffness
from soft_arm_model.rod import RodKinematics
from soft_arm_sim.stepper import BlowUpError

from .shape_fit import ShapeEstimate

SIGMA_FLOOR = 1e-6   # [m] the least marker noise the update assumes (a sensor's sigma 0: exact markers)


@dataclass(frozen=True)
class CosseratEKFSettings:
    """The Cosserat EKF's settings (the estimation.cosserat_ekf.* parameters)."""

    acceleration_noise: float = field(default=0.01, metadata=spec(
        "m/s^1.5", "the square root of the white-noise acceleration's spectral density on each node coordinate "
        "(theta's: this over the element's length): the model's error, as an unknown force", low=0.0, low_open=True))
    initial_std: float = field(default=0.005, metadata=spec(
        "m", "the initial state's standard deviation of each of the tip's coordinates about the scenario's initial "
        "state (the rest of the prior: the rod's linearised equipartition, CosseratEKF.prior)", low=0.0,
        low_open=True))
    disturbance_modes: int = field(default=6, metadata=spec(
        "-", "the model's error also as a constant unknown force in the rod's slowest modes: this many, each "
        "one more state (a random walk; 0: none)", integer=True, low=0))
    disturbance_std: float = field(default=0.2, metadata=spec(
        "-", "the prior's standard deviation of each mode's disturbance (the peak acceleration it gives), as a "
        "fraction of |g| (of 1 m/s^2 without gravity): a model 20 % off", low=0.0, low_open=True))
    disturbance_noise: float = field(default=0.05, metadata=spec(
        "1/s^0.5", "the square root of the spectral density of each mode's disturbance's random walk, as a "
        "fraction of |g| (of 1 m/s^2 without gravity)", low=0.0))
    covariance_modes: int = field(default=0, metadata=spec(
        "-", "the covariance on the rod's slowest this many modes about the initial mean (their amplitudes and "
        "rates) and the disturbances, a reduced-rank filter: its cost a sample no longer grows as the cube of "
        "6 (N - 1) (the mean stays the full model's; 0: on every DOF)", integer=True, low=0))
    relinearise: float = field(default=1.0, metadata=spec(
        "s", "how often the covariance's linearisation is taken again at the filter's mean (the mean is always "
        "the nonlinear model's)", low=0.0))

    def __post_init__(self):
        check_fields(self)


COSSERAT_EKF = from_dataclass(CosseratEKFSettings, "estimation.cosserat_ekf",
                              doc="The EKF on the Cosserat rod (soft_arm_estimation/cosserat_ekf.py)")


def marker_matrix(s_nodes: np.ndarray, s_markers: np.ndarray) -> np.ndarray:
    """W (K, N): the markers' positions W p of the centreline's nodes p (N, 2), the piecewise linear
    interpolation of soft_arm_sim.mocap.marker_positions."""
    s_nodes = np.asarray(s_nodes, dtype=float)
    eye = np.eye(s_nodes.size)
    return np.stack([np.interp(s_markers, s_nodes, eye[i]) for i in range(s_nodes.size)], axis=1)


class CosseratEKF:
    """The EKF on a model Simulator `model` (its state: the initial mean; the filter owns it),
    markers at s_markers (K,) [m]. apply() each control step's command, update() with each
    sample, estimate() at any time after the last sample."""

    needs_commands = True

    def __init__(self, settings: CosseratEKFSettings, model, s_markers: np.ndarray):
        self.settings, self.sim = settings, model
        grid = model.rod.grid
        self.n = grid.n_nodes
        self.T = model.control_dt
        self.nq = nq = 3 * (self.n - 1)
        rod = model.rod
        self.mass = dof_mass(rod)   # [kg], [kg m^2] per DOF
        self.stiffness = stiffness(rod, model.state)   # K = -M da/dq at the initial mean (prior, slow modes)
        self.B = self.slow_modes(settings.disturbance_modes)                        # (nq, m)
        self.m = m = self.B.shape[1]
        self.d = np.zeros(m)           # [m/s^2] the modes' disturbances
        self.size = 2 * nq + m
        w = marker_matrix(grid.s_nodes, np.asarray(s_markers, dtype=float))          # (K, N)
        self.H = np.zeros((2 * w.shape[0], self.size))   # rows y_1, z_1, y_2, ...; columns p[1:] flat, theta, rates, d
        for axis in range(2):
            self.H[axis::2, axis:2 * (self.n - 1):2] = w[:, 1:]
        self.w_base = w[:, 0]
        per_dof = np.r_[np.ones(2 * (self.n - 1)), np.full(self.n - 1, 1.0 / float(model.rod.ds))]
        self.qc = (settings.acceleration_noise * per_dof) ** 2                       # (nq,)
        self.P = np.zeros((self.size, self.size))
        self.P[:2 * nq, :2 * nq] = self.prior(settings.initial_std)
        self.g = float(np.linalg.norm(rod.gravity)) or 1.0   # [m/s^2] the disturbances' scale
        self.P[2 * nq:, 2 * nq:] = np.eye(m) * (settings.disturbance_std * self.g) ** 2
        self.basis = self.basis_inv = None   # covariance_modes: x = basis z, z = basis_inv x (modal_basis)
        if settings.covariance_modes:
            self.basis, self.basis_inv = self.modal_basis(settings.covariance_modes)
            self.P = self.basis_inv @ self.P @ self.basis_inv.T
        self.H_cov = self.H if self.basis is None else self.H @ self.basis   # the measurement on P's coordinates
        self.loads = None
        self.k = 0                     # the filter's step: its mean is the state at k T
        self.commands: dict[int, tuple] = {}
        self.phi = self.qd = None
        self.powers: dict = {}
        self.linearised_at = -math.inf
        self.updates = self.skipped = self.resets = 0
        self.start = (model.state.copy(), self.P.copy())   # what a reset goes back to (reset)

    def prior(self, tip_std: float) -> np.ndarray:
        """The initial covariance: the rod's linearised equipartition about the initial mean (positions
        kT K^-1, rates kT M^-1, K = -M da/dq symmetrised, its eigenvalues kept >= 1e-9 of the
        largest), kT set so that the tip's coordinates have tip_std [m] each. A prior of
        independent DOFs would put the nodes and the sections' angles apart (a shear the rod's
        stiff modes do not allow), and the first update would kick the model into them."""
        nq, mass = self.nq, self.mass
        k = self.stiffness
        lam, vec = np.linalg.eigh(0.5 * (k + k.T))
        lam = np.maximum(lam, 1e-9 * lam.max())
        compliance = (vec / lam) @ vec.T
        tip = slice(2 * (self.n - 2), 2 * (self.n - 1))
        kt = 2.0 * tip_std**2 / np.trace(compliance[tip, tip])
        p = np.zeros((2 * nq, 2 * nq))
        p[:nq, :nq] = kt * compliance
        p[nq:, nq:] = np.diag(kt / mass)
        return p

    def modal_basis(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """(T (size, 2 r + m), T_inv (2 r + m, size)) of covariance_modes = r: x = T z with z the
        amplitudes of the r slowest modes about the initial mean (M-orthonormal, V), their rates
        and the disturbances; T_inv = blockdiag(V^T M, V^T M, I) projects onto them."""
        r = min(int(count), self.nq)
        v = normal_modes(self.mass, self.stiffness)[1][:, :r]
        vm = v.T * self.mass[None, :]
        t = np.zeros((self.size, 2 * r + self.m))
        t_inv = np.zeros((2 * r + self.m, self.size))
        nq = self.nq
        t[:nq, :r], t[nq:2 * nq, r:2 * r], t_inv[:r, :nq], t_inv[r:2 * r, nq:2 * nq] = v, v, vm, vm
        t[2 * nq:, 2 * r:] = t_inv[2 * r:, 2 * nq:] = np.eye(self.m)
        return t, t_inv

    def slow_modes(self, count: int) -> np.ndarray:
        """B (3(N-1), count): the rod's `count` slowest modes about the initial mean (K phi = omega^2 M phi),
        each scaled to a peak of 1 over the nodes' coordinates: a disturbance d_i [m/s^2] gives the
        accelerations B d."""
        if count == 0:
            return np.zeros((self.nq, 0))
        phi = normal_modes(self.mass, self.stiffness)[1][:, :count]
        return phi / np.abs(phi[:2 * (self.n - 1)]).max(axis=0)

    def _loads(self):
        """The disturbance's loads on the model (forcing.ExternalLoads): M B d."""
        from soft_arm_model.forcing import ExternalLoads

        if self.m == 0:
            return None
        f = self.mass * (self.B @ self.d)
        n1 = self.n - 1
        nodes = np.zeros((self.n, 2))
        nodes[1:] = f[:2 * n1].reshape(n1, 2)
        return ExternalLoads(nodes, f[2 * n1:].copy())

    # --- the model ------------------------------------------------------------------------------
    def apply(self, step: int, m_c=None, n_c=None) -> None:
        """The command (m_c (N-1,) [N m], n_c (N-1, 2) [N] or None) sent for control step `step`:
        it acts over [step T, (step + 1) T]."""
        self.commands[int(step)] = (None if m_c is None else np.array(m_c, dtype=float),
                                    None if n_c is None else np.array(n_c, dtype=float))

    def _command(self, i: int):
        return self.commands.get(i, (None, None))

    def transition(self, state: RodKinematics, m_c=None, n_c=None) -> np.ndarray:
        """Phi = expm(A T) (6(N-1) + m square) of the model linearised about `state` with the command
        and the disturbance (constant over the period); with covariance_modes, that of the model
        reduced to P's coordinates, A_r = T_inv A T (2 r + m square: the slow modes' Galerkin
        projection, the fast modes' coupling left out)."""
        from scipy.linalg import expm

        rod, nq = self.sim.rod, self.nq
        a = np.zeros((self.size, self.size))
        a[:nq, nq:2 * nq] = np.eye(nq)
        a[nq:2 * nq, :nq] = acceleration_jacobian(rod, state, m_c, n_c, self.loads, of="position").toarray()
        a[nq:2 * nq, nq:2 * nq] = acceleration_jacobian(rod, state, m_c, n_c, self.loads, of="velocity").toarray()
        a[nq:2 * nq, 2 * nq:] = self.B
        if self.basis is not None:
            a = self.basis_inv @ a @ self.basis
        return expm(a * self.T)

    def _linearise(self) -> None:
        """Phi and Q_d of one period at the filter's mean, once `relinearise` seconds have passed."""
        t = self.k * self.T
        if self.phi is not None and t - self.linearised_at < self.settings.relinearise - 1e-9:
            return
        phi = self.transition(self.sim.state, *self._command(self.k))
        gq = np.zeros(self.size)
        gq[self.nq:2 * self.nq] = self.qc
        gq[2 * self.nq:] = (self.settings.disturbance_noise * self.g) ** 2
        g = np.diag(gq) if self.basis is None else (self.basis_inv * gq[None, :]) @ self.basis_inv.T
        self.phi, self.qd = phi, 0.5 * (phi @ g @ phi.T + g) * self.T
        self.powers = {1: (self.phi, self.qd)}
        self.linearised_at = t

    def _over(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """(Phi^m, Q_d over m periods) of the current linearisation."""
        if m not in self.powers:
            phi, qd = self._over(m - 1)
            self.powers[m] = (self.phi @ phi, self.phi @ qd @ self.phi.T + self.qd)
        return self.powers[m]

    def _step_mean(self, sim, k_from: int, k_to: int) -> None:
        for i in range(k_from, k_to):
            sim.step(*self._command(i), self.loads)

    # --- the state vector ---------------------------------------------------------------------
    def _vector(self, st: RodKinematics) -> np.ndarray:
        return np.r_[st.p[1:].ravel(), st.theta, st.v[1:].ravel(), st.omega, self.d]

    def _set(self, st: RodKinematics, x: np.ndarray) -> None:
        n1, nq = self.n - 1, self.nq
        st.p[1:] = x[:2 * n1].reshape(n1, 2)
        st.theta[:] = x[2 * n1:nq]
        st.v[1:] = x[nq:nq + 2 * n1].reshape(n1, 2)
        st.omega[:] = x[nq + 2 * n1:2 * nq]
        self.d = x[2 * nq:].copy()
        self.loads = self._loads()

    # --- the filter -----------------------------------------------------------------------------
    def update(self, t: float, y: np.ndarray, visible: np.ndarray, sigma: float) -> None:
        """A sample taken at t [s] (a state's time: a whole number of periods): markers y (K, 2)
        [m] (visible (K,) bool), noise sigma [m] per axis (SIGMA_FLOOR at least). One older than the filter, or with no
        marker visible, moves nothing (counted)."""
        j = round(t / self.T)
        visible = np.asarray(visible, dtype=bool)
        if j < self.k or not np.any(visible):
            self.skipped += 1
            return
        if j > self.k:
            self._linearise()
            phi, qd = self._over(j - self.k)
            self.P = phi @ self.P @ phi.T + qd
            try:
                self._step_mean(self.sim, self.k, j)
            except BlowUpError:
                self.reset(j)
            self.k = j
        rows = np.repeat(visible, 2)
        h = self.H[rows]
        st = self.sim.state
        x = self._vector(st)
        base = np.outer(self.w_base, st.p[0]).ravel()[rows]
        r = np.asarray(y, dtype=float).ravel()[rows] - (h @ x + base)
        h = self.H_cov[rows]
        hp = h @ self.P
        sigma = max(float(sigma), SIGMA_FLOOR)
        gain = np.linalg.solve(hp @ h.T + sigma**2 * np.eye(h.shape[0]), hp).T
        self._set(st, x + (gain @ r if self.basis is None else self.basis @ (gain @ r)))
        self.sim.state_modified()
        p = self.P - gain @ hp
        self.P = 0.5 * (p + p.T)
        self.updates += 1
        for i in [i for i in self.commands if i < self.k]:   # commands before the filter's time: used
            del self.commands[i]

    def reset(self, step: int) -> None:
        """Start the filter again (its model blew up: a model far from the arm, kicked by an update):
        the mean back to the initial state, at rest, the covariance back to the prior, the
        disturbances to zero, at control step `step`; counted in `resets`."""
        state, p = self.start
        self.sim.state = state.copy()
        self.sim.state.t = step * self.T
        self.sim.state_modified()
        self.P, self.d, self.loads = p.copy(), np.zeros(self.m), None
        self.phi, self.powers, self.linearised_at = None, {}, -math.inf
        self.resets += 1

    def _tip(self, p: np.ndarray, tip: slice) -> np.ndarray:
        """The tip's 2 x 2 block of a covariance p on P's coordinates."""
        return p[tip, tip] if self.basis is None else self.basis[tip] @ p @ self.basis[tip].T

    def estimate(self, t: float) -> ShapeEstimate:
        """The state at t [s] (a state's time, not before the last sample): the model's prediction
        from the filter's mean with the commands since, and the tip's standard deviation."""
        k = round(t / self.T)
        n1 = self.n - 1
        tip = slice(2 * (n1 - 1), 2 * n1)
        sim, cov = self.sim, self._tip(self.P, tip)
        if k > self.k:
            sim = self.sim.fork()
            try:
                self._step_mean(sim, self.k, k)
            except BlowUpError:   # the prediction from the mean blew up: the filter starts again
                self.reset(self.k)
                sim, cov = self.sim, self._tip(self.P, tip)
            if self.phi is not None:
                phi, qd = self._over(k - self.k)
                cov = (phi[tip] @ self.P @ phi[tip].T + qd[tip, tip] if self.basis is None else
                       self._tip(phi @ self.P @ phi.T + qd, tip))
        st = sim.state
        return ShapeEstimate(float(t), st.p.copy(), st.v.copy(), st.theta.copy(), st.omega.copy(),
                             float(math.sqrt(max(np.trace(cov), 0.0))))


def model_simulator(rod: dict, control_period: float, stepping: dict, initial: str = "straight"):
    """The EKF's model: a Simulator on the rod model `rod` (the rod.* values: the controller's model,
    not the arm) at the control period [s], with the stepping's substeps, cfl, integrator,
    actuator_tau and actuator_dead_time (the sim.* values), from the scenario's initial state on that model
    (straight, or its static equilibrium)."""
    from soft_arm_model.rod_params import rod_from_dict
    from soft_arm_model.statics import solve_static
    from soft_arm_sim.stepper import Simulator

    params = rod_from_dict(rod)
    sim = Simulator(params, control_period, stepping.get("substeps", "auto"), stepping.get("cfl", 0.8),
                    actuator_tau=stepping.get("actuator_tau", 0.0),
                    actuator_dead_time=stepping.get("actuator_dead_time", 0.0),
                    integrator=stepping.get("integrator", "verlet"))
    if initial == "static":
        sim.state = solve_static(params)
    return sim
