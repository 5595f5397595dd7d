"""Inner loop: with a prescribed smooth theta*(s, t), theta~ decays at the modal rate of
paper eq. (angular error system) in the closed loop with the real simulator."""
import os

import numpy as np
import pytest
from scipy.optimize import curve_fit
from soft_arm_control.gains import InnerLoopGains
from soft_arm_control.inner_loop import InnerLoop
from soft_arm_model.grid import curvature, hinge_divergence
from soft_arm_model.rod_params import RodParams
from soft_arm_sim.stepper import Simulator

DT = float(os.environ.get("DT", 0.005))


def _modes(il, k_u):
    g = il.grid
    n = g.n_nodes - 1
    lap = np.zeros((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = 1.0
        lap[:, k] = hinge_divergence(k_u * curvature(e, g.hinge_lengths)) / g.ds
    lam, vec = np.linalg.eig(-lap)
    order = np.argsort(lam.real)
    return lam.real[order], vec.real[:, order]


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_theta_error_decays_at_the_predicted_modal_rate(mode):
    params = RodParams.paper(n_nodes=21)
    gains = InnerLoopGains()  # k_u = 0.5, k_theta = 4, k_w = 2
    il = InnerLoop(params, gains, DT)
    lam, vec = _modes(il, gains.k_u)
    # The discrete operator converges to the clamped-free one: lambda_n = k_u ((2n-1) pi / 2l)^2.
    assert abs(lam[0] / (gains.k_u * (np.pi / (2 * params.length)) ** 2) - 1) < 0.01
    s = il.grid.s_elements

    def theta_star(t):
        f = 0.3 * s / params.length
        return f * np.sin(t), f * np.cos(t), -f * np.sin(t)

    sim = Simulator(params, DT)
    th0, th0_t, _ = theta_star(0.0)
    shape = vec[:, mode] / np.abs(vec[:, mode]).max()
    sim.state.theta[:] = th0 + 0.05 * shape
    sim.state.omega[:] = th0_t
    proj = np.linalg.inv(vec)[mode]
    t = DT * np.arange(int(8.0 / DT))
    amp = np.empty(t.size)
    for k, tk in enumerate(t):
        th, th_t, th_tt = theta_star(tk)
        amp[k] = proj @ (sim.state.theta - th)
        sim.step(il.m_c(sim.state.p, sim.state.theta, sim.state.omega, th, th_t, th_tt, v=sim.state.v))
    sigma_pred = gains.k_w / 2
    wd_pred = np.sqrt(gains.k_theta + lam[mode] - sigma_pred**2)

    def model(t, a, sig, wd, ph):
        return a * np.exp(-sig * t) * np.cos(wd * t + ph)
    (a, sig, wd, ph), _ = curve_fit(model, t, amp, p0=[0.05, sigma_pred, wd_pred, 0.0])
    fit_err = np.sqrt(np.mean((model(t, a, sig, wd, ph) - amp) ** 2)) / 0.05
    print(f"\nmode {mode + 1}: decay rate {sig:.4f} 1/s (predicted {sigma_pred}), "
          f"frequency {wd:.4f} rad/s (predicted {wd_pred:.4f}), rms fit residual {fit_err:.1e} of the amplitude")
    assert abs(sig / sigma_pred - 1) < 0.05
    assert abs(wd / wd_pred - 1) < 0.05
    assert fit_err < 0.05


def test_stamp_matcher_keeps_the_next_stamps_through_a_burst_of_future_ones():
    from soft_arm_control.matching import StampMatcher

    m = StampMatcher(depth=8)
    m.put_right(10, "target 10")
    for k in range(1000, 1100):  # e.g. a stray publisher with far-future stamps
        m.put_right(k, "stray")
    assert len(m.right) == 8 and 10 in m.right
    m.put_right(11, "target 11")
    m.put_left(10, "state 10")
    assert m.pop_pair(10) == ("state 10", "target 10")
    m.put_left(11, "state 11")
    assert m.pop_pair(11) == ("state 11", "target 11")
