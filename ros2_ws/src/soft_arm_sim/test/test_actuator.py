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


@pytest.mark.parametrize("tau", [TAU, 0.0], ids=["with the lag", "no lag"])
def test_a_dead_time_of_whole_periods_delays_the_commands_exactly(tau):
    """d = 2 T: bitwise the arm of d = T driven by the same commands one period later."""
    p = RodParams.silicone(n_nodes=11)
    rng = np.random.default_rng(5)
    cmds = [(1e-3 * rng.standard_normal(10), 1e-2 * rng.standard_normal((10, 2))) for _ in range(30)]
    delayed = Simulator(p, 0.005, actuator_tau=tau, actuator_dead_time=0.010)
    shifted = Simulator(p, 0.005, actuator_tau=tau, actuator_dead_time=0.005)
    for k, (m_c, n_c) in enumerate(cmds):
        delayed.step(m_c, n_c)
        shifted.step(*((np.zeros(10), np.zeros((10, 2))) if k == 0 else cmds[k - 1]))
    assert (delayed.dead_time.q, delayed.dead_time.r) == (2, 0.0)
    for field in ("p", "v", "theta", "omega"):
        assert np.array_equal(getattr(delayed.state, field), getattr(shifted.state, field)), field
    assert np.abs(delayed.state.p[:, 0]).max() > 1e-7


def test_nothing_acts_before_the_dead_time():
    """d = 7.5 ms at T = 5 ms: after one period the rod is bitwise the unactuated rod, and the lag
    starts within the second period, half way through it (to a sub-step)."""
    p = RodParams.silicone(n_nodes=11)
    sim = Simulator(p, 0.005, actuator_tau=TAU, actuator_dead_time=0.0075)
    rest = Simulator(p, 0.005, actuator_tau=TAU)
    cmd = np.full(10, 1e-3)
    sim.step(cmd)
    rest.step(None)
    assert np.array_equal(sim.state.p, rest.state.p) and not sim.actuator.m_c.any()
    sim.step(cmd)
    started = (sim.substeps - math.ceil(sim.substeps / 2 - 0.5)) * sim.dt   # time the lag has run
    assert np.allclose(sim.actuator.m_c, cmd * (1 - math.exp(-started / TAU)), rtol=1e-12, atol=0)
    assert 0.0024 <= started <= 0.0026 + sim.dt


def test_bad_dead_time_is_refused():
    with pytest.raises(ValueError, match=r"actuator_dead_time = -0.01: must be in \[0, 1\]"):
        Simulator(RodParams.paper(), 0.005, actuator_dead_time=-0.01)
