"""The real simulator node, spun with an rclpy executor: lockstep states equal the core's run,
invalid actuation is rejected with a named field while the node keeps going, and invalid
parameters are refused when set."""
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros


def _m_c(step, n):
    s = np.linspace(0.0, 1.0, n - 1)
    return 0.05 * np.sin(0.02 * step) * (1.0 - s)


def _run_graph(ctx, steps, bad_every=None, ignore_first=0, start_retry=0.5):
    import rclpy
    from soft_arm_msgs.msg import Actuation, RodState
    from soft_arm_sim.sim_node import SimNode

    sim = SimNode(context=ctx, parameter_overrides=[Parameter("sim.duration", value=steps * 0.005),
                                                    Parameter("start_retry", value=start_retry),
                                                    Parameter("accept_foreign", value=True)])  # the fake controller
    ctl = rclpy.create_node("fake_controller", context=ctx)
    pub = ctl.create_publisher(Actuation, "/soft_arm/actuation", 100)
    states = []

    def on_state(msg):
        if len(states) < ignore_first:  # a start-up message lost on the way
            states.append(None)
            return
        states.append(msg)
        n = len(msg.s)
        if bad_every and msg.step % bad_every == 1:
            bad = Actuation(step=msg.step, m_c=np.full(n - 1, np.nan))
            bad.header.stamp = msg.header.stamp
            pub.publish(bad)
        out = Actuation(step=msg.step, m_c=_m_c(msg.step, n))
        out.header.stamp = msg.header.stamp
        pub.publish(out)

    ctl.create_subscription(RodState, "/soft_arm/state", on_state, 100)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(sim)
    ex.add_node(ctl)
    import time
    end = time.monotonic() + 60
    while (not sim.driver.finished or len(states) - ignore_first < steps + 1) and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)
    rejected = sim.rejected
    if ignore_first:
        states[:] = [m for m in states if m is not None]
        rejected = (rejected, sim.driver.start_retries, sim.driver.timeouts)
    ex.shutdown()
    sim.destroy_node()
    ctl.destroy_node()
    return states, rejected


def test_lockstep_node_reproduces_the_core(ros_context):
    from soft_arm_model.rod_params import RodParams
    from soft_arm_sim.stepper import Simulator

    steps = 200
    states, rejected = _run_graph(ros_context, steps, bad_every=50)
    assert [m.step for m in states] == list(range(steps + 1))
    assert rejected == 4  # one NaN command every 50 steps, each named and skipped
    core = Simulator(RodParams.paper(), 0.005, actuator_tau=0.03)  # the node's default actuator lag
    worst = 0.0
    for k, msg in enumerate(states):
        if k > 0:
            core.step(_m_c(k - 1, 11))
        got = np.stack([msg.p_y, msg.p_z], axis=1)
        worst = max(worst, np.abs(got - core.state.p).max(), np.abs(np.asarray(msg.theta) - core.state.theta).max())
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == k * 5_000_000
    print(f"\nnode vs core over {steps} lockstep steps: max |difference| = {worst:.1e}")
    assert worst == 0.0
    assert np.abs(core.state.p[:, 0]).max() > 1e-4  # the actuation really moved the rod


def test_a_lost_first_message_is_recovered_by_offering_state_0_again(ros_context):
    """The sim re-offers state 0 every start_retry seconds until an actuation comes back; the run
    is then the normal one (the 5 s command timeout would otherwise stall the start)."""
    states, (rejected, retries, timeouts) = _run_graph(ros_context, 20, ignore_first=2, start_retry=0.2)
    print(f"\ntwo lost start-up states: {retries} re-offers, {timeouts} command timeouts")
    assert retries == 2 and rejected == 0
    assert timeouts == 0  # recovered by the retries, not by the 5 s command timeout
    assert [m.step for m in states] == list(range(21))


def test_parameters_follow_the_schema_when_set(ros_context):
    """Read-only parameters are refused by name; dynamic ones are validated in the on-set callback
    (refused with the field and the value) and applied in the post-set one; invalid values at
    construction stop the node with a ParameterError."""
    from soft_arm_common.errors import ParameterError
    from soft_arm_sim.sim_node import SimNode

    node = SimNode(context=ros_context)
    try:
        for name, value in [("rod.n_nodes", 21), ("rod.k4", 2.0), ("rod.model", "physical"), ("sim.substeps", "4"),
                            ("sim.cfl", 0.5), ("sim.mode", "realtime"), ("sim.control_period", 0.01),
                            ("sim.rate_factor", 2.0), ("initial", "static")]:
            res = node.set_parameters([Parameter(name, value=value)])[0]
            assert not res.successful and f"read-only parameter: {name}" in res.reason, (name, res.reason)
        for name, value, text in [("marker_every", 0, "marker_every = 0: must be an integer >= 1"),
                                  ("settle_time", -1.0, "settle_time = -1.0: must be >= 0"),
                                  ("start_retry", 0.0, "start_retry = 0.0: must be >= 0.001"),
                                  ("log_every", 0.0, "log_every = 0.0: must be > 0"),
                                  ("sim.command_timeout", 0.0, "sim.command_timeout = 0.0: must be > 0"),
                                  ("sim.timeout_policy", "later", "sim.timeout_policy = 'later': must be one of")]:
            res = node.set_parameters([Parameter(name, value=value)])[0]
            assert not res.successful and text in res.reason, (name, res.reason)
        assert node.driver.config.command_timeout == 5.0 and node.node_params["marker_every"] == 10  # unchanged
        for name, value in [("sim.duration", 3.0), ("sim.timeout_policy", "hold"), ("marker_every", 5),
                            ("start_retry", 0.2)]:
            assert node.set_parameters([Parameter(name, value=value)])[0].successful, name
        assert node.driver.config.duration == 3.0 and node.driver.config.timeout_policy == "hold"
        assert node.node_params["marker_every"] == 5 and node.driver.timing.start_retry == 0.2
    finally:
        node.destroy_node()
    for overrides, text in [([Parameter("rod.model", value="physical"), Parameter("sim.substeps", value="1")],
                             "stability limit"),
                            ([Parameter("rod.model", value="physical"), Parameter("rod.youngs_modulus", value=0.0)],
                             "youngs_modulus = 0.0"),
                            ([Parameter("rod.n_nodes", value=2)], "n_nodes = 2")]:
        with pytest.raises(ParameterError, match=text):
            SimNode(context=ros_context, parameter_overrides=overrides)


def test_realtime_mode_holds_the_latest_command_and_counts_stale_ones(ros_context):
    """Wall-timer mode at 2x real time with a controller that answers only every 4th state:
    the node advances on its own clock, holds the last command (zero-order hold) and counts
    every period whose command is older than the state as stale."""
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from soft_arm_msgs.msg import Actuation, RodState
    from soft_arm_sim.sim_node import SimNode

    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("sim.mode", value="realtime"), Parameter("sim.rate_factor", value=2.0),
        Parameter("sim.duration", value=1.0), Parameter("accept_foreign", value=True)])
    ctl = rclpy.create_node("quarter_controller", context=ros_context)
    pub = ctl.create_publisher(Actuation, "/soft_arm/actuation", 100)
    seen = []

    def on_state(msg):
        seen.append(msg.step)
        if msg.step % 4 == 0:
            out = Actuation(step=msg.step, m_c=np.full(10, 0.1))
            out.header.stamp = msg.header.stamp
            pub.publish(out)
    ctl.create_subscription(RodState, "/soft_arm/state", on_state, 100)
    ticks = []   # (state step, step of the newest command held) at every period of the wall timer
    tick = sim.driver.realtime_tick

    def counted_tick():
        latest = sim.driver._latest
        ticks.append((sim.driver.step, None if latest is None else latest[0]))
        tick()
    sim.driver.realtime_tick = counted_tick   # the node makes its timer from this at start
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(sim)
    ex.add_node(ctl)
    t0 = time.monotonic()
    while not sim.driver.finished and time.monotonic() - t0 < 30:
        ex.spin_once(timeout_sec=0.005)
    wall = time.monotonic() - t0
    stale, steps = sim.driver.stale_commands, sim.driver.step
    tip_y = sim.driver.sim.state.p[-1, 0]
    ex.shutdown()
    sim.destroy_node()
    ctl.destroy_node()
    assert steps == 200
    print(f"\nrealtime x2: 1 s sim in {wall:.2f} s wall, {stale} stale periods of 200")
    assert 0.4 < wall < 3.0  # paced by the wall timer (1 s sim at 2x), not by the controller
    # A command answers a state one period back at best, so a period is stale when the newest
    # command is older than that: exactly those are counted, however late the machine delivers.
    assert len(ticks) == 200 and all(k is None or k <= s for s, k in ticks)
    assert stale == sum(k is not None and k < s - 1 for s, k in ticks)
    # The controller answers states 0, 4, 8, ...: at states 2 and 3 of every 4 no fresh command
    # can exist (100 of 200 periods), whatever the load; a late delivery can only add to them.
    assert all(k < s - 1 for s, k in ticks if k is not None and s % 4 in (2, 3))
    assert stale >= sum(k is not None and s % 4 in (2, 3) for s, k in ticks) >= 95
    assert tip_y < -1e-4  # the held m_c > 0 bent the rod towards -y


def test_executor_choice_events_by_default_single_on_request_bad_value_named(monkeypatch, ros_context):
    import os
    import subprocess

    from rclpy.executors import SingleThreadedExecutor as Single
    from soft_arm_bringup.launcher import executable
    from soft_arm_common.spin import make_executor

    monkeypatch.delenv("SOFT_ARM_EXECUTOR", raising=False)
    assert type(make_executor(context=ros_context)).__name__ == "EventsExecutor"
    monkeypatch.setenv("SOFT_ARM_EXECUTOR", "single")
    assert isinstance(make_executor(context=ros_context), Single)
    env = dict(os.environ, SOFT_ARM_EXECUTOR="bogus")
    res = subprocess.run([str(executable("soft_arm_sim", "sim_node"))], env=env, capture_output=True, text=True,
                         timeout=60)
    assert res.returncode != 0
    assert "SOFT_ARM_EXECUTOR = 'bogus': must be one of events, single" in res.stderr, res.stderr[-2000:]
