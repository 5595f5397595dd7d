"""The simulator's safety envelope (safety.py): whatever actuation arrives, the
rod gets nothing beyond |m_c| <= m_c_max, a change of at most m_c_rate_max per period and
|n_c| <= n_c_max, every clip is recorded as an event, and out-of-range pressures are refused."""
import math

import numpy as np
import pytest
from soft_arm_common.errors import InputError, ParameterError
from soft_arm_sim.config import sim_config_from_dicts
from soft_arm_sim.lockstep import LockstepDriver, Timing
from soft_arm_sim.safety import SAFETY, Envelope
from soft_arm_sim.stepper import Simulator
from test_lockstep import Clock, Out


class Spy(Simulator):
    """A simulator that remembers what it was asked to apply."""

    def step(self, m_c=None, n_c=None, loads=None):
        self.applied = getattr(self, "applied", []) + [(None if m_c is None else m_c.copy(), n_c)]
        return super().step(m_c, n_c, loads)


def driver(**safety):
    cfg = sim_config_from_dicts({}, {"duration": 1.0})
    sim = Spy(cfg.rod, cfg.control_period)
    env = Envelope.of(SAFETY.merge(safety), cfg.rod)
    out, clock = Out(), Clock()
    d = LockstepDriver(sim, cfg, out, Timing(settle_time=0.0), now=clock, envelope=env)
    d.try_start(True)
    d.try_start(True)
    return d, sim, out, env


def test_auto_bounds_come_from_the_rod():
    cfg = sim_config_from_dicts({}, {})
    env = Envelope.of(SAFETY.defaults(), cfg.rod)
    turn = cfg.rod.k2 * 2 * math.pi / cfg.rod.length
    assert env.m_c_max == 4 * turn and env.m_c_rate_max == turn and env.n_c_max == cfg.rod.k1[1]
    off = Envelope.of(SAFETY.merge({"m_c_max": "unlimited", "m_c_rate_max": 3.0}), cfg.rod)
    assert off.m_c_max == math.inf and off.m_c_rate_max == 3.0


def test_a_strangers_huge_moment_is_clipped_and_recorded():
    d, sim, out, env = driver()
    n = sim.params.n_nodes
    big = np.full(n - 1, 1e6)
    assert d.on_actuation(0, 0, big, None) is None
    applied = sim.applied[-1][0]
    assert np.all(applied == env.m_c_max), applied          # not 1e6
    assert out.codes() == ["safety_clip"] and "m_c[0] = 1e+06 N m applied as" in out.events[0][2]
    # the next period may move by m_c_rate_max at most, whatever is asked
    d.on_actuation(1, d.stamp_ns(1), -big, None)
    assert np.allclose(sim.applied[-1][0], env.m_c_max - env.m_c_rate_max)
    assert d.clipped_steps == 2


def test_inputs_within_the_envelope_pass_bit_for_bit():
    d, sim, out, env = driver()
    m = np.linspace(-1.0, 1.0, sim.params.n_nodes - 1)
    n_c = np.full((sim.params.n_nodes - 1, 2), 0.1)
    d.on_actuation(0, 0, m, n_c)
    assert np.array_equal(sim.applied[-1][0], m) and d._held[0] is m   # the same array, untouched
    assert np.array_equal(sim.applied[-1][1], n_c) and out.codes() == []


def test_forces_are_clipped_per_component():
    d, sim, out, env = driver(n_c_max=0.5)
    n_c = np.zeros((sim.params.n_nodes - 1, 2))
    n_c[3] = (-7.0, 9.0)
    d.on_actuation(0, 0, np.zeros(sim.params.n_nodes - 1), n_c)
    assert np.array_equal(sim.applied[-1][1][3], [-0.5, 0.5]) and "n_c: 2 component(s)" in out.events[0][2]


def test_pressures_outside_the_envelope_are_refused_by_name():
    env = Envelope.of(SAFETY.merge({"p_max": 2e5}), sim_config_from_dicts({}, {}).rod)
    env.check_pressures(np.array([0.0, 2e5]))
    with pytest.raises(InputError, match=r"Actuation.pressures\[1\] = 300000 Pa: outside the safety envelope"):
        env.check_pressures(np.array([0.0, 3e5]))
    with pytest.raises(InputError, match=r"pressures\[0\] = nan"):
        env.check_pressures(np.array([np.nan]))


@pytest.mark.parametrize("values, shown", [({"m_c_max": -1.0}, "safety.m_c_max = -1.0"),
                                           ({"m_c_rate_max": "fast"}, "safety.m_c_rate_max = 'fast'"),
                                           ({"p_min": 5.0, "p_max": 1.0}, "safety.p_min = 5.0")])
def test_a_bad_envelope_is_named(values, shown):
    with pytest.raises(ParameterError, match=shown.replace(".", r"\.").replace("'", "'")):
        Envelope.of(SAFETY.merge(values), sim_config_from_dicts({}, {}).rod)
