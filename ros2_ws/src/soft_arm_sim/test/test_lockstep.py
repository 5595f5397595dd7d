"""The simulator node's run policy (soft_arm_sim.lockstep), ROS-free, on a fake wall clock:
start-up handshake, lockstep stepping, start retries, the timeout policies, realtime stale
counting, blow-up and the end of the run."""
import numpy as np
import pytest
from soft_arm_sim.config import sim_config_from_dicts
from soft_arm_sim.lockstep import LockstepDriver, Timing
from soft_arm_sim.stepper import BlowUpError, Simulator


class Out:
    """Records what the driver asks its node to do."""

    def __init__(self):
        self.offers, self.events, self.logs, self.finished = [], [], [], 0

    def offer(self, step, republish):
        self.offers.append((step, republish))

    def record(self, level, code, text):
        self.events.append((level, code, text))

    def log(self, level, text):
        self.logs.append((level, text))

    def finish(self):
        self.finished += 1

    def codes(self):
        return [c for _, c, _ in self.events]


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def make(sim=None, timing=None, **sim_fields):
    cfg = sim_config_from_dicts({}, {"duration": 0.05, **sim_fields})
    out, clock = Out(), Clock()
    sim = sim or Simulator(cfg.rod, cfg.control_period)
    timing = timing or Timing(settle_time=1.0, start_retry=0.5)
    return LockstepDriver(sim, cfg, out, timing, now=clock), out, clock


def test_start_waits_for_the_graph_and_the_settle_time():
    d, out, clock = make()
    assert not d.try_start(False) and not out.offers
    assert not d.try_start(True)          # graph complete: the settle time starts now
    clock.t += 0.99
    assert not d.try_start(True) and not out.offers
    clock.t += 0.02
    assert d.try_start(True)
    assert out.offers == [(0, False)]
    assert d.try_start(True) and out.offers == [(0, False)]  # once only


def test_lockstep_advances_only_on_the_matching_actuation_and_ends_at_the_duration():
    d, out, clock = make()
    d.try_start(True)
    clock.t += 2.0
    d.try_start(True)
    m_c = np.full(10, 0.01)
    assert "does not match the current state step 0" in d.on_actuation(3, 3 * d.dt_ns, m_c, None)
    assert "does not match" in d.on_actuation(0, 1, m_c, None)  # right step, wrong stamp
    assert d.step == 0
    for k in range(10):
        assert d.on_actuation(k, k * d.dt_ns, m_c, None) is None
    assert d.step == 10 and d.finished and out.finished == 1
    assert [s for s, _ in out.offers] == list(range(11))
    assert out.codes() == ["end_of_run"]
    assert d.on_actuation(10, 10 * d.dt_ns, m_c, None) is None and d.step == 10  # ignored once finished
    ref = Simulator(d.sim.params, 0.005)
    for _ in range(10):
        ref.step(m_c)
    assert np.array_equal(ref.state.p, d.sim.state.p)


def test_state_0_is_offered_again_until_an_actuation_comes_back():
    d, out, clock = make(timing=Timing(settle_time=0.0, start_retry=0.5))
    d.try_start(True)
    clock.t += 0.4
    d.watchdog()
    assert out.offers == [(0, False)]
    clock.t += 0.1
    d.watchdog()
    clock.t += 0.5
    d.watchdog()
    assert out.offers == [(0, False), (0, True), (0, True)] and d.start_retries == 2
    assert out.codes() == ["start_retry", "start_retry"] and d.timeouts == 0
    d.on_actuation(0, 0, None, None)
    clock.t += 1.0
    d.watchdog()  # after step 0 no more retries (and 1 s < the 5 s command timeout)
    assert d.start_retries == 2 and out.offers[-1] == (1, False)


@pytest.mark.parametrize("policy", ["pause", "hold", "zero"])
def test_command_timeout_applies_the_policy_and_a_resumed_command_is_recorded(policy):
    d, out, clock = make(timeout_policy=policy, command_timeout=1.0, duration=1.0)
    d.try_start(True)
    clock.t += 2.0
    d.try_start(True)
    m_c = np.full(10, 0.02)
    d.on_actuation(0, 0, m_c, None)
    clock.t += 1.5
    d.watchdog()
    assert d.timeouts == 1 and out.codes()[-1] == "command_timeout"
    if policy == "pause":
        assert d.step == 1 and out.offers[-1] == (1, True)  # the state offered again, no step
        clock.t += 0.5
        d.watchdog()
        assert out.offers[-1] == (1, True) and len(out.offers) == 3  # not yet a timeout since the offer
        clock.t += 0.6
        d.watchdog()
        assert len(out.offers) == 4 and d.timeouts == 1        # re-offered, counted once
    else:
        assert d.step == 2  # advanced on its own with the held (or zero) command
        held = d._held[0]
        assert (held is m_c) if policy == "hold" else held is None
    step = d.step
    d.on_actuation(step, step * d.dt_ns, m_c, None)
    assert out.codes()[-1] == "command_resumed" and d.step == step + 1


def test_realtime_holds_the_newest_command_and_counts_stale_periods():
    d, out, clock = make(mode="realtime", duration=1.0)
    d.try_start(True)
    clock.t += 2.0
    d.try_start(True)
    m_c = np.full(10, 0.01)
    assert d.on_actuation(0, 0, m_c, None) is None
    for _ in range(4):
        d.realtime_tick()
    assert d.step == 4 and d.stale_commands == 2  # the command of step 0 is stale at steps 2 and 3
    assert d.on_actuation(4, 4 * d.dt_ns, m_c, None) is None
    assert "older than the held step 4" in d.on_actuation(3, 3 * d.dt_ns, m_c, None)


def test_a_blow_up_stops_the_run_with_exit_code_3_and_an_error_event():
    class BlowingUp:  # the stepper's signal; the real blow-up is tested through the graph (test_faults)
        slew = None   # no valves' slew limit: they pass the fields

        def valves(self, m_c, n_c, pressures):
            return m_c, n_c

        def step(self, m_c, n_c):
            raise BlowUpError("element stretch 151 > 100 at t = 0.005 s: numerical blow-up")

    d, out, clock = make(BlowingUp(), duration=1.0)
    d.try_start(True)
    clock.t += 2.0
    d.try_start(True)
    assert d.on_actuation(0, 0, np.zeros(10), None) is None
    assert d.finished and d.exit_code == 3 and out.finished == 1 and d.step == 0
    assert out.events[-1] == ("error", "blow_up", "element stretch 151 > 100 at t = 0.005 s: numerical blow-up")
    assert out.offers == [(0, False)]  # nothing offered after the blow-up


def test_an_actuation_whose_pressures_do_not_fit_the_valves_is_refused_and_the_valves_ramp():
    """With the valves' slew limit (sim.actuator_slew) the driver takes each actuation's chamber
    pressures: the wrong number of them is refused by name (the step does not advance), and a
    step of the command reaches the rod as the limited ramp; the hold policy keeps the valves
    moving toward the held command."""
    from soft_arm_common.errors import InputError
    from soft_arm_model.chambers import ChamberGeometry

    chambers = {"n_segments": 2, "offsets": (0.005, -0.005), "areas": (3.85e-5, 3.85e-5), "p_min": 0.0,
                "p_max": 1e5}
    cfg = sim_config_from_dicts({}, {"duration": 1.0, "actuator_slew": 1e5, "timeout_policy": "hold",
                                     "command_timeout": 1.0}, chambers)
    assert isinstance(cfg.chambers, ChamberGeometry)
    sim = Simulator.from_config(cfg)
    out, clock = Out(), Clock()
    d = LockstepDriver(sim, cfg, out, Timing(settle_time=1.0, start_retry=0.5), now=clock)
    d.try_start(True)
    clock.t += 2.0
    d.try_start(True)
    m = np.full(cfg.rod.n_nodes - 1, 1e-3)
    with pytest.raises(InputError, match=r"pressures: 3 values, but the arm's valves take n_segments x chambers = "
                                        r"2 x 2 = 4"):
        d.on_actuation(0, 0, m, None, np.zeros(3))
    assert d.step == 0 and not sim.slew.pressures.any()
    cmd = np.array([2000.0, 0.0, 0.0, 0.0])
    assert d.on_actuation(0, 0, m, None, cmd) is None
    assert d.step == 1 and sim.slew.pressures[0, 0] == 500.0
    clock.t += 1.5                         # no actuation for step 1: hold
    d.watchdog()
    assert d.step == 2 and sim.slew.pressures[0, 0] == 1000.0 and "command_timeout" in out.codes()
