"""The actuator (soft_arm_sim.actuator): the lag against its analytic step response, inside and
outside the simulator, the lagged simulator's compiled path against its numpy path bit for bit, the
dead time, and the valves' slew limit on the chambers' pressures."""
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


def _chambers(length: float, n_segments: int = 2):
    from soft_arm_model.chambers import ChamberGeometry

    return ChamberGeometry(length=length, n_segments=n_segments, offsets=(0.005, -0.005), areas=(3.85e-5, 3.85e-5),
                           p_min=0.0, p_max=1e5)


def test_the_slew_limit_moves_each_chamber_at_most_rate_times_the_period():
    """SlewLimit (rate 1e5 Pa/s at T = 5 ms: 500 Pa per period): a step of 2 kPa on one chamber
    and -1.2 kPa on another reaches the valves as ramps of 500 Pa per period, each ending on its
    command; the fields are those of the limited pressures (chamber_fields); a period in which no
    chamber is limited passes the fields sent, the same arrays."""
    from soft_arm_model.chambers import SegmentProjection, chamber_fields
    from soft_arm_model.grid import Grid
    from soft_arm_sim.actuator import SlewLimit

    grid = Grid(0.5, 11)
    geometry = _chambers(0.5)
    valves = SlewLimit(1e5, 0.005, geometry, grid)
    cells = SegmentProjection(grid, geometry.boundaries)
    cmd = np.array([[2000.0, 0.0], [0.0, 1200.0]])
    m_sent, n_sent = chamber_fields(cells, geometry, cmd)
    seen = []
    for _ in range(6):
        m, n = valves.command(cmd.ravel(), m_sent, n_sent)
        seen.append(valves.pressures.copy())
        if m is not m_sent:
            m_ref, n_ref = chamber_fields(cells, geometry, valves.pressures)
            assert np.array_equal(m, m_ref) and np.array_equal(n, n_ref)
    assert [p[0, 0] for p in seen] == [500.0, 1000.0, 1500.0, 2000.0, 2000.0, 2000.0]
    assert [p[1, 1] for p in seen] == [500.0, 1000.0, 1200.0, 1200.0, 1200.0, 1200.0]
    assert valves.limited == 3
    assert m is m_sent and n is n_sent          # within the limit: the fields sent, untouched
    m, n = valves.command(None, None, None)     # vent: back at the same rate
    assert np.array_equal(valves.pressures, [[1500.0, 0.0], [0.0, 700.0]]) and m.shape == (10,)


def test_the_valves_refuse_pressures_that_do_not_fit_the_chambers():
    from soft_arm_common.errors import InputError
    from soft_arm_model.grid import Grid
    from soft_arm_sim.actuator import SlewLimit

    valves = SlewLimit(1e5, 0.005, _chambers(0.5), Grid(0.5, 11))
    with pytest.raises(InputError, match=r"pressures: 3 values, but the arm's valves take n_segments x chambers = "
                                         r"2 x 2 = 4"):
        valves.command(np.zeros(3), np.zeros(10), None)
    with pytest.raises(InputError, match=r"pressures: none given with m_c, but the valves' slew limit "
                                         r"\(sim.actuator_slew = 100000 Pa/s\)"):
        valves.command(None, np.zeros(10), None)
    assert not valves.pressures.any()


def test_the_chambers_pressure_obeys_the_slew_limit_through_the_lag_and_the_dead_time():
    """A full-range step (0 to 100 kPa on chamber 0 of segment 0) through the simulator's valves
    (1e5 Pa/s), dead time (10 ms) and lag (30 ms): the applied moment of that segment, m = P A r,
    changes by at most rate T A r per period, and it follows the limited ramp (1 s to the top,
    2 periods late) to within the lag's steady ramp error rate tau A r (3 kPa of pressure)."""
    p = RodParams.silicone(n_nodes=11)
    geometry = _chambers(p.length)
    sim = Simulator(p, 0.005, actuator_tau=TAU, actuator_dead_time=0.010, actuator_slew=1e5, chambers=geometry)
    arm = geometry.moment_arm[0]                       # [m^3]
    cmd = np.zeros((2, 2))
    cmd[0, 0] = 1e5
    from soft_arm_model.chambers import SegmentProjection, chamber_fields

    m_sent, n_sent = chamber_fields(SegmentProjection(sim.rod.grid, geometry.boundaries), geometry, cmd)
    hinge = 2                                          # a hinge inside segment 0
    applied = [0.0]
    for _ in range(240):
        sim.step(*sim.valves(m_sent, n_sent, cmd))
        applied.append(float(sim.actuator.m_c[hinge]))
    rate = np.diff(applied) / arm / 0.005               # [Pa/s] of the chamber
    ramp = np.clip(1e5 * 0.005 * (np.arange(241) - 2), 0.0, 1e5)   # P_v, two periods of dead time late
    lag_error = np.abs(np.array(applied) / arm - ramp)[:200].max()
    print(f"\nslew 1e5 Pa/s through dead time 10 ms and lag 30 ms: max chamber rate {rate.max():.6g} Pa/s, "
          f"max |P - the limited ramp| over the ramp {lag_error:.4g} Pa (tau * rate = {TAU * 1e5:g} Pa)")
    assert rate.max() <= 1e5 * (1 + 1e-9) and rate.min() >= -1e-9
    assert lag_error <= TAU * 1e5 * 1.05
    assert sim.slew.limited == 199 and sim.slew.pressures[0, 0] == 1e5


def test_without_a_slew_limit_the_valves_pass_the_fields_untouched():
    sim = Simulator(RodParams.silicone(n_nodes=11), 0.005, actuator_tau=TAU)
    m, n = np.ones(10), np.ones((10, 2))
    assert sim.slew is None and all(a is b for a, b in zip(sim.valves(m, n, np.ones(4)), (m, n), strict=True))


def test_a_slew_limit_without_chambers_is_refused_by_name():
    from soft_arm_common.errors import ParameterError
    from soft_arm_sim.config import sim_config_from_dicts

    with pytest.raises(ParameterError, match=r"sim.actuator_slew = 100000.0: a slew limit acts on chamber pressures, "
                                             r"and this arm has no chambers"):
        Simulator(RodParams.silicone(n_nodes=11), 0.005, actuator_slew=1e5)
    with pytest.raises(ParameterError, match=r"sim.actuator_slew = 100000.0: a slew limit acts on chamber"):
        sim_config_from_dicts({}, {"actuator_slew": 1e5})
    with pytest.raises(ParameterError, match=r"sim.actuator_slew = -1.0: must be >= 0"):
        sim_config_from_dicts({}, {"actuator_slew": -1.0}, {})
    assert sim_config_from_dicts({}, {"actuator_slew": 1e5}, {"n_segments": 2}).chambers.n_segments == 2
