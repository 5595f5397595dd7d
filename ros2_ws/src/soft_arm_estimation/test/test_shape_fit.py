"""The shape fit (soft_arm_estimation.shape_fit): exact on the shapes it can represent, its error
on a Cosserat rod's equilibrium, the noise it averages out, the rates of a moving arm, and
dropouts of the tip and of every marker."""
import math

import numpy as np
from soft_arm_estimation.shape_fit import ShapeFitEstimator, ShapeFitSettings, ShapeModel

L, N = 0.3, 31
S = np.linspace(0.0, L, N)
MARKERS = L * np.arange(1, 6) / 5


def arc(kappa: float, s=S) -> np.ndarray:
    """A circular arc of curvature kappa [1/m] from the base along +z, p_s = (-sin theta, cos theta)."""
    th = kappa * s
    return np.stack([(np.cos(th) - 1.0) / kappa, np.sin(th) / kappa], axis=1)


def test_the_model_integrates_an_arc_to_its_trapezoid_error():
    model = ShapeModel(S, MARKERS, 4, 4, stretch=True)
    p, dp = model.evaluate(np.array([3.0, 0.0, 0.0, 0.0, 1.0]))
    err = np.abs(p[model.nodes] - arc(3.0)).max()
    h = L / (N - 1) / 4
    assert err <= 3.0 * h**2 * L / 4   # trapezoids on a unit tangent turning at kappa: ~ kappa h^2 s / 12
    eps = 1e-7                         # the derivative in c against a difference
    c = np.array([3.0, -1.0, 0.5, 0.2, 1.02])
    for i in (2, 4):   # a curvature coefficient and the stretch
        fd = (model.evaluate(c + eps * np.eye(5)[i])[0] - model.evaluate(c - eps * np.eye(5)[i])[0]) / (2 * eps)
        assert np.abs(model.evaluate(c)[1][:, :, i] - fd).max() < 1e-8


def test_exact_markers_of_an_arc_give_the_arc():
    est = ShapeFitEstimator(ShapeFitSettings(), S, MARKERS)
    truth = arc(3.0, MARKERS)
    for k in range(20):
        est.update(0.01 * k, truth, np.ones(5, bool), 1e-6)
    e = est.estimate(0.19)
    assert np.abs(e.p - arc(3.0)).max() < 1e-5                     # [m], the integration's error
    assert np.abs(e.theta - 3.0 * 0.5 * (S[1:] + S[:-1])).max() < 1e-4
    assert np.abs(e.v).max() < 1e-6 and np.abs(e.omega).max() < 1e-5


def test_a_cosserat_rods_equilibrium_is_fitted_to_a_fraction_of_a_millimetre():
    """silicone (51 nodes, 0.5 m, upright under gravity), bent by a uniform moment: the true
    centreline is compressed non-uniformly and shears, which the fit models only as a uniform
    stretch; 5 exact markers (measured: RMS 0.907 mm, tip 0.368 mm of a 42.8 mm deflection;
    without the stretch 1.41 and 0.74 mm; 8 markers and 6 modes 0.14 and 0.25 mm)."""
    from soft_arm_model.grid import Grid
    from soft_arm_model.rod_params import RodParams
    from soft_arm_model.statics import solve_static

    params = RodParams.silicone()
    grid = Grid(params.length, params.n_nodes)
    eq = solve_static(params, m_c=np.full(params.n_nodes - 1, 0.3 * params.k2 / params.length))
    s = grid.s_nodes
    markers = params.length * np.arange(1, 6) / 5
    y = np.stack([np.interp(markers, s, eq.p[:, 0]), np.interp(markers, s, eq.p[:, 1])], axis=1)
    est = ShapeFitEstimator(ShapeFitSettings(), s, markers)
    for k in range(10):
        est.update(0.01 * k, y, np.ones(5, bool), 1e-6)
    e = est.estimate(0.09)
    rms = float(np.sqrt(np.sum(grid.node_weights[:, None] * (e.p - eq.p) ** 2) / params.length))
    tip = float(np.linalg.norm(e.p[-1] - eq.p[-1]))
    bend = float(np.linalg.norm(eq.p[-1] - np.array([0.0, params.length])))
    print(f"\nthe fit of an equilibrium (tip moved {1e3 * bend:.1f} mm): RMS {1e3 * rms:.3f} mm, "
          f"tip {1e3 * tip:.3f} mm")
    assert bend > 0.05 * params.length and rms < 1.2e-3 and tip < 0.6e-3


def test_noise_is_averaged_by_the_filter_on_a_still_arm():
    rng = np.random.default_rng(2)
    est = ShapeFitEstimator(ShapeFitSettings(rate_noise=0.025), S, MARKERS)
    truth = arc(2.0)
    ym = arc(2.0, MARKERS)
    errors = []
    for k in range(200):   # 2 s at 100 Hz, sigma 0.5 mm
        est.update(0.01 * k, ym + rng.normal(0.0, 0.5e-3, ym.shape), np.ones(5, bool), 0.5e-3)
        errors.append(np.sqrt(np.mean(np.sum((est.estimate(0.01 * k).p - truth) ** 2, axis=1))))
    first, last = errors[0], np.mean(errors[-50:])
    print(f"\nRMS position error: {1e3 * first:.3f} mm after one sample, {1e3 * last:.3f} mm over the last 0.5 s")
    assert last < 0.25 * 0.5e-3 and last < first


def test_the_rates_of_a_bending_arm_are_estimated():
    """kappa(t) = 1 + 2 sin(2 pi 0.5 t) [1/m]: omega(s) = kappa_t s, V = dp/dt; after 1 s."""
    est = ShapeFitEstimator(ShapeFitSettings(), S, MARKERS)
    kappa = lambda t: 1.0 + 2.0 * math.sin(math.pi * t)   # noqa: E731
    err_w, err_v, peak_w, peak_v = [], [], [], []
    for k in range(300):
        t = 0.01 * k
        est.update(t, arc(kappa(t), MARKERS), np.ones(5, bool), 1e-5)
        if t >= 1.0:
            e = est.estimate(t + 0.01)   # 10 ms after the sample: the latency, predicted
            kt = 2.0 * math.pi * math.cos(math.pi * (t + 0.01))
            w_true = kt * 0.5 * (S[1:] + S[:-1])
            dt = 1e-6
            v_true = (arc(kappa(t + 0.01 + dt)) - arc(kappa(t + 0.01 - dt))) / (2 * dt)
            err_w.append(np.abs(e.omega - w_true).max())
            err_v.append(np.abs(e.v - v_true).max())
            peak_w.append(np.abs(w_true).max())
            peak_v.append(np.abs(v_true).max())
    worst_w, worst_v = max(err_w) / max(peak_w), max(err_v) / max(peak_v)
    print(f"\nworst omega error {100 * worst_w:.3g} % of its peak {max(peak_w):.3g} rad/s, worst V error "
          f"{100 * worst_v:.3g} % of its peak {max(peak_v):.3g} m/s")
    assert worst_w < 0.1 and worst_v < 0.1


def test_a_dropout_of_every_marker_grows_the_covariance_which_then_recovers():
    rng = np.random.default_rng(5)
    est = ShapeFitEstimator(ShapeFitSettings(), S, MARKERS)
    ym = arc(2.0, MARKERS)
    std = []
    for k in range(100):
        t = 0.01 * k
        visible = np.ones(5, bool) if not 0.3 <= t < 0.5 else np.zeros(5, bool)   # all hidden for 0.2 s
        est.update(t, np.where(visible[:, None], ym + rng.normal(0, 0.5e-3, ym.shape), np.nan), visible, 0.5e-3)
        std.append(est.estimate(t).tip_std)
    before, during, after = std[29], std[49], std[99]
    assert est.skipped == 20 and during > 2 * before and after < 1.5 * before
    assert np.abs(est.estimate(0.99).p - arc(2.0)).max() < 1e-3


def test_the_tip_hidden_still_gives_the_shape():
    est = ShapeFitEstimator(ShapeFitSettings(), S, MARKERS)
    visible = np.array([True, True, True, True, False])
    y = arc(2.0, MARKERS)
    y[4] = np.nan
    for k in range(20):
        est.update(0.01 * k, y, visible, 1e-4)
    e = est.estimate(0.19)
    assert np.abs(e.p - arc(2.0)).max() < 2e-4   # the tip from the shape of the rest


class LinearMarkers:
    """A stand-in for ShapeModel whose markers are linear in the coefficients, p = A c: the filter
    on it is a linear Kalman filter, whose errors a consistent filter predicts."""

    def __init__(self, a: np.ndarray):
        self.a = a                                  # (K, 2, M)
        self.size = a.shape[2]
        self.markers = np.arange(a.shape[0])

    def evaluate(self, c):
        return self.a @ c, self.a


def test_the_filter_is_consistent_on_a_linear_problem():
    """NEES (x_hat - x)^T P^-1 (x_hat - x) averaged over 60 runs of 150 samples of a truth that
    follows the filter's own model (constant rates, white noise on them) seen through linear
    markers with the stated noise: within the chi-square bounds of 99 % at every tenth sample."""
    from scipy.stats import chi2

    rng = np.random.default_rng(11)
    g = ShapeFitSettings(modes=3, stretch=False, rate_noise=2.0)
    k, dt, sigma, runs, steps = 4, 0.01, 1e-3, 60, 150
    a = rng.normal(0.0, 0.05, (k, 2, 3))
    nees = np.zeros((runs, steps))
    for r in range(runs):
        est = ShapeFitEstimator(g, S, MARKERS[:k])
        est.model = LinearMarkers(a)
        m = 3
        x = rng.multivariate_normal(est.x, est.P)   # the truth drawn from the filter's prior
        q = np.diag((g.rate_noise * est.scale) ** 2)
        qq = np.block([[dt**3 / 3 * q, dt**2 / 2 * q], [dt**2 / 2 * q, dt * q]])
        f = np.eye(2 * m)
        f[:m, m:] = dt * np.eye(m)
        for i in range(steps):
            if i:
                x = f @ x + rng.multivariate_normal(np.zeros(2 * m), qq)
            y = a @ x[:m] + rng.normal(0.0, sigma, (k, 2))
            est.update(i * dt, y, np.ones(k, bool), sigma)
            e = est.x - x
            nees[r, i] = e @ np.linalg.solve(est.P, e)
    mean = nees.mean(axis=0)
    low, high = chi2.ppf([0.005, 0.995], runs * 2 * m) / runs
    print(f"\nNEES averaged over {runs} runs: {mean[::30].round(2)} (dimension {2 * m}, bounds {low:.2f}-{high:.2f})")
    assert np.all((mean[::10] > low) & (mean[::10] < high))
