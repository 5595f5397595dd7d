"""The motion-capture sensor model (soft_arm_sim.mocap): the markers' true positions on the
discrete centreline, the sensor's own clock against the states', the latency, the noise's
statistics, seeded reproducibility, scripted and random dropouts, and bad settings by name."""
import math

import numpy as np
import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_sim.mocap import MOCAP, MocapSensor, MocapSettings, marker_positions

LENGTH, N = 0.3, 31
S_NODES = np.linspace(0.0, LENGTH, N)


def arc(curvature: float) -> np.ndarray:
    """Nodes (N, 2) [m] of a circular arc of this curvature [1/m] from the base along +z."""
    phi = curvature * S_NODES
    return np.stack([(1.0 - np.cos(phi)) / curvature, np.sin(phi) / curvature], axis=1)


def run(settings: MocapSettings, period: float, duration: float, p=None):
    """Every sample the sensor takes on states every `period` [s] over [0, duration] s."""
    sensor = MocapSensor(settings, S_NODES)
    p = arc(2.0) if p is None else p
    return [x for k in range(round(duration / period) + 1)
            if (x := sensor.sample(k * period, p)) is not None], sensor


def test_default_markers_are_five_equally_spaced_with_the_tip():
    s = MocapSettings().marker_arc_lengths(LENGTH)
    assert s == pytest.approx([0.06, 0.12, 0.18, 0.24, 0.30])


def test_a_marker_between_nodes_is_on_the_discrete_centreline():
    p = arc(3.0)
    s = np.array([0.05, 0.1234, 0.3])
    got = marker_positions(S_NODES, p, s)
    assert got[-1] == pytest.approx(p[-1], abs=1e-15)   # the tip is a node
    j = np.searchsorted(S_NODES, 0.1234) - 1             # between nodes j and j + 1, on their chord
    w = (0.1234 - S_NODES[j]) / (S_NODES[j + 1] - S_NODES[j])
    assert got[1] == pytest.approx((1 - w) * p[j] + w * p[j + 1], abs=1e-15)
    exact = np.array([(1 - math.cos(3 * 0.1234)) / 3, math.sin(3 * 0.1234) / 3])
    chord_sag = 3.0 * (LENGTH / (N - 1)) ** 2 / 8        # the chord's distance from the arc, at most
    assert np.linalg.norm(got[1] - exact) <= chord_sag


def test_without_noise_or_dropouts_a_sample_is_the_true_markers():
    samples, _ = run(MocapSettings(noise=0.0), 0.005, 0.1)
    truth = marker_positions(S_NODES, arc(2.0), MocapSettings().marker_arc_lengths(LENGTH))
    assert all(np.array_equal(x.p, truth) and x.visible.all() for x in samples)


@pytest.mark.parametrize(("period", "expected"), [(0.005, 101), (0.02, 51), (0.0025, 101)])
def test_the_sensor_keeps_its_own_clock(period, expected):
    """100 Hz over [0, 1] s: a sample at 0, 10, ... 1000 ms from states every 5 or 2.5 ms; from
    states every 20 ms (a 50 Hz loop) one per state, which effective_rate says."""
    samples, sensor = run(MocapSettings(), period, 1.0)
    assert len(samples) == expected
    assert samples[1].t == pytest.approx(max(0.01, period))
    assert sensor.effective_rate(period) == pytest.approx(min(100.0, 1.0 / period))


def test_a_sample_is_delivered_after_the_latency_and_once():
    sensor = MocapSensor(MocapSettings(latency=0.012), S_NODES)
    delivered = []
    for k in range(21):   # states every 5 ms to 100 ms
        t = 0.005 * k
        sensor.sample(t, arc(2.0))
        delivered += [(x.t, t) for x in sensor.ready(t)]
    taken = [round(0.01 * i, 6) for i in range(9)]   # 0 .. 80 ms (90 ms's is due at 102 ms)
    assert [round(a, 6) for a, _ in delivered] == taken
    for t_taken, t_delivered in delivered:   # at the first state at or after t + 12 ms
        assert t_taken + 0.012 <= t_delivered + 1e-12 < t_taken + 0.012 + 0.005


def test_the_noise_is_white_with_its_sigma():
    samples, _ = run(MocapSettings(noise=0.5e-3, seed=3), 0.01, 40.0)
    truth = marker_positions(S_NODES, arc(2.0), MocapSettings().marker_arc_lengths(LENGTH))
    e = np.stack([x.p - truth for x in samples])          # (T, K, 2)
    n = e.size
    assert np.std(e) == pytest.approx(0.5e-3, rel=0.03)
    assert abs(np.mean(e)) < 4 * 0.5e-3 / math.sqrt(n)
    flat = e.reshape(len(samples), -1)
    corr = np.corrcoef(flat.T)                             # between markers and axes
    assert np.abs(corr - np.eye(corr.shape[0])).max() < 0.1
    lag1 = np.mean([np.corrcoef(flat[:-1, i], flat[1:, i])[0, 1] for i in range(flat.shape[1])])
    assert abs(lag1) < 0.05                                # and over time


def test_the_same_seed_gives_the_same_samples():
    a, _ = run(MocapSettings(seed=7, dropout_rate=2.0), 0.005, 2.0)
    b, _ = run(MocapSettings(seed=7, dropout_rate=2.0), 0.005, 2.0)
    c, _ = run(MocapSettings(seed=8, dropout_rate=2.0), 0.005, 2.0)
    assert all(np.array_equal(x.p, y.p, equal_nan=True) and np.array_equal(x.visible, y.visible)
               for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[5].p, c[5].p, equal_nan=True)


def test_a_scripted_dropout_hides_the_tip_marker_for_its_length():
    g = MocapSettings(noise=0.0, dropout_marker=(4.0,), dropout_start=(0.5,), dropout_length=(0.5,))
    samples, _ = run(g, 0.005, 1.5)
    for x in samples:
        hidden = 0.5 <= x.t < 1.0 - 1e-9
        assert x.visible[:4].all() and x.visible[4] == (not hidden)
        assert np.isnan(x.p[4]).all() == hidden and np.isfinite(x.p[:4]).all()


def test_random_dropouts_hide_the_share_their_rate_and_length_give():
    """A marker visible drops at rate r for an exponential time of mean d: hidden a share
    r d / (1 + r d) of the time (1/6 at r = 1 1/s, d = 0.2 s)."""
    samples, _ = run(MocapSettings(noise=0.0, dropout_rate=1.0, dropout_duration=0.2, seed=1), 0.01, 400.0)
    hidden = 1.0 - np.mean([x.visible for x in samples])
    assert hidden == pytest.approx(1 / 6, rel=0.1)
    assert all(np.isnan(x.p[~x.visible]).all() for x in samples)


def test_measured_pressures_carry_their_noise():
    sensor = MocapSensor(MocapSettings(pressures=True, pressure_noise=200.0), S_NODES)
    true = np.full((3, 2), 20e3)
    got = np.stack([sensor.sample(0.01 * k, arc(2.0), true).pressures for k in range(2000)])
    assert np.mean(got) == pytest.approx(20e3, abs=4 * 200 / math.sqrt(got.size))
    assert np.std(got) == pytest.approx(200.0, rel=0.05)
    assert MocapSensor(MocapSettings(), S_NODES).sample(0.0, arc(2.0), true).pressures is None


@pytest.mark.parametrize(("settings", "length", "message"), [
    ({"arc_lengths": (0.1, 0.1)}, LENGTH, r"mocap.arc_lengths\[1\] = 0.1: must be greater than"),
    ({"arc_lengths": (0.1, 0.4)}, LENGTH, r"mocap.arc_lengths\[1\] = 0.4: must be at most rod.length"),
    ({"arc_lengths": (0.0, 0.2)}, LENGTH, r"arc_lengths\[0\] = 0.0: must be > 0"),
    ({"rate": 0.0}, LENGTH, r"rate = 0.0: must be > 0"),
    ({"noise": -1e-3}, LENGTH, r"noise = -0.001: must be >= 0"),
    ({"count": 0}, LENGTH, r"count = 0: must be an integer >= 1"),
    ({"dropout_marker": (4.0,), "dropout_start": (1.0,)}, LENGTH, "must have one entry each"),
    ({"dropout_marker": (1.5,), "dropout_start": (1.0,), "dropout_length": (0.5,)}, LENGTH,
     r"dropout_marker\[0\] = 1.5: must be a whole marker index"),
    ({"dropout_marker": (5.0,), "dropout_start": (1.0,), "dropout_length": (0.5,)}, LENGTH,
     r"dropout_marker\[0\] = 5.0: there are 5 markers"),
])
def test_bad_settings_are_named(settings, length, message):
    with pytest.raises(ParameterError, match=message):
        MocapSettings(**settings).marker_arc_lengths(length)


def test_the_section_is_the_settings():
    assert {p.name for p in MOCAP} == set(MocapSettings.__dataclass_fields__)
    assert MOCAP["rate"].default == 100.0 and MOCAP["noise"].unit == "m"
