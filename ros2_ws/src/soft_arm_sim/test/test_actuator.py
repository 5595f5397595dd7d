"""The actuator lag (soft_arm_sim.actuator) against its analytic step response, inside and outside
the simulator, and the lagged simulator's compiled path against its numpy path bit for bit."""
import math

import numpy as np
import pytest
from soft_arm_model.rod_params import Damping, RodParams
from soft_arm_sim.actuator import FirstOrderLag
from soft_arm_sim.stepper import Simulator

TAU = 0.03


def test_step_response_is_the_exponential():
    lag = FirstOrderLag(TAU, 4)
    cmd = np.array([1.0, -2.0, 0.5, 3.0])
    h = 0.005 / 7
    worst = 0.0
    for k in range(1, 400):
        m, n = lag.advance(cmd, None, h)
        exact = cmd * (1.0 - math.exp(-k * h / TAU))
        worst = max(worst, float(np.abs(m - exact).max() / np.abs(cmd).max()))
        assert not n.any()
    print(f"\nfirst-order lag vs 1 - exp(-t/tau) over {399 * h:.3f} s: max relative error {worst:.1e}")
    assert worst < 1e-14
    assert np.allclose(m, cmd * (1 - math.exp(-399 * h / TAU)), rtol=0, atol=1e-15)


def test_a_lagged_field_stays_within_the_commands_bounds():
    lag = FirstOrderLag(TAU, 3)
    rng = np.random.default_rng(0)
    lo, hi = -1.0, 2.0
    for _ in range(200):
        cmd = rng.uniform(lo, hi, 3)
        m, _ = lag.advance(cmd, None, rng.uniform(1e-4, 0.05))
        assert np.all(m >= lo) and np.all(m <= hi)


def test_bad_tau_is_refused():
    with pytest.raises(ValueError, match="tau = 0: must be a finite number > 0"):
        FirstOrderLag(0, 3)
    with pytest.raises(ValueError, match="actuator_tau = -0.01: must be >= 0"):
        Simulator(RodParams.paper(), 0.005, actuator_tau=-0.01)


def test_the_simulator_applies_the_lagged_moment():
    """A constant command on the paper rod: the applied m_c after k control periods is the
    command times 1 - exp(-k dt / tau), and the rod responds more slowly than to the ideal input."""
    p = RodParams.paper(damping=Damping(kelvin_voigt=0.1))
    ideal, lagged = Simulator(p, 0.005), Simulator(p, 0.005, actuator_tau=TAU)
    cmd = np.full(10, 0.2)
    for k in range(1, 21):
        ideal.step(cmd)
        lagged.step(cmd)
        assert np.allclose(lagged.actuator.m_c, cmd * (1 - math.exp(-k * 0.005 / TAU)), rtol=1e-13, atol=0)
    tip_ideal, tip_lagged = ideal.state.p[-1, 0], lagged.state.p[-1, 0]
    print(f"\ntip after 0.1 s: ideal {tip_ideal:.4e} m, lagged (tau 30 ms) {tip_lagged:.4e} m")
    assert abs(tip_lagged) < abs(tip_ideal)


def test_lagged_compiled_path_equals_the_numpy_path_bit_for_bit():
    p = RodParams.silicone(n_nodes=11)
    sims = [Simulator(p, 0.005, compiled=c, actuator_tau=TAU) for c in (True, False)]
    rng = np.random.default_rng(3)
    for _ in range(40):
        m_c, n_c = 1e-3 * rng.standard_normal(10), 1e-2 * rng.standard_normal((10, 2))
        a, b = (s.step(m_c, n_c) for s in sims)
        for field in ("p", "v", "theta", "omega"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert np.abs(sims[0].state.p[:, 0]).max() > 1e-6
