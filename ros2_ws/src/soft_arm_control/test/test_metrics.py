"""The run metrics against closed forms: the motion's tracking ratio, growth, and pressure use."""
import math

import numpy as np
from soft_arm_control import metrics


def test_the_motion_ratio_is_the_rms_error_over_the_amplitude():
    """p*(s, t) = a sin(w t) on every node, p = p* + e: ||p~|| = |e| sqrt(sum w), amplitude =
    |a| sqrt(sum w) (the mean over whole periods is zero), so the ratio is |e| / |a|."""
    w = np.full(5, 0.1)
    t = 0.01 * np.arange(1201)                       # 2 s dropped, then 10 s = 5 periods of 0.5 Hz
    a, e = np.array([0.03, 0.04]), np.array([0.0, 0.002])
    p_star = np.sin(2 * math.pi * 0.5 * t)[:, None, None] * a + np.zeros((1, 5, 2))
    out = metrics.motion(w, p_star + e, p_star, t)
    assert math.isclose(out["p_err_rms_rel"], 0.002 / 0.05, rel_tol=2e-3)
    assert math.isclose(out["motion_amplitude"], 0.05 * math.sqrt(0.5), rel_tol=1e-3)
    still = metrics.motion(w, p_star[:1].repeat(len(t), 0) + e, p_star[:1].repeat(len(t), 0) + 0.3, t)
    assert math.isnan(still["p_err_rms_rel"]) and still["motion_amplitude"] == 0.0


def test_growth_and_a_target_that_starts_on_the_arm():
    assert metrics.growth({"p_err_ratio_10s": 0.02, "p_err_ratio_max_last_10s": 0.05}) == 2.5
    assert math.isnan(metrics.growth({"p_err_ratio": 0.1}))
    t = np.arange(3.0)
    zero = np.zeros((3, 2, 2))
    out = metrics.tracking(np.ones(2), zero + [[[0.0, 0.0]], [[0.0, 1.0]], [[0.0, 2.0]]], zero, zero, zero, t)
    assert out["p_err_0"] == 0.0 and math.isnan(out["p_err_ratio"])


def test_pressure_use_against_the_bounds():
    t = 0.5 * np.arange(9)                            # 4 s: steps at t >= 2 s are the last 5
    p = np.zeros((9, 2, 2))
    p[:, 0, 0] = 100e3                                # one chamber of four pinned at p_max throughout
    p[6, 1, 1] = -30e3
    out = metrics.pressure_use(p, -60e3, 100e3, t)
    assert out["at_p_max_share"] == 0.25 and out["pressure_high"] == 1.0 and out["pressure_low"] == 0.5
    assert metrics.pressure_use(p, 0.0, 200e3, t)["at_p_max_share"] == 0.0


def test_late_is_the_rms_and_max_of_the_error_from_10_s_or_the_last_sample_of_a_shorter_run():
    from soft_arm_control.metrics import late

    t = np.arange(0.0, 20.0 + 1e-9, 1.0)
    pe = np.where(t >= 10.0, 2.0 + np.cos(np.pi * t), 50.0)   # 3, 1, 3, ..., 3 from 10 s on
    out = late(pe, t)
    assert out["p_err_max_after_10s"] == 3.0
    assert math.isclose(out["p_err_rms_after_10s"], math.sqrt((6 * 9 + 5 * 1) / 11), rel_tol=1e-14)
    short = late(np.array([1.0, 2.0, 7.0]), np.array([0.0, 0.01, 0.02]))   # blew up at 0.02 s
    assert short == {"p_err_rms_after_10s": 7.0, "p_err_max_after_10s": 7.0}
