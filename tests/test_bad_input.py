"""Bad input reaches every node: each case is rejected with a message naming the field and the
value, the node keeps running, and the loop goes on. Invalid parameters are refused when set.
A fuzz test throws random and malformed messages of every type at all nodes."""
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros


class Graph:
    """The four nodes of the loop in one executor (the real node classes), plus a probe."""

    def __init__(self, ctx, steps=100):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from soft_arm_control.inner_loop_node import InnerLoopNode
        from soft_arm_control.outer_loop_node import OuterLoopNode
        from soft_arm_control.target_node import TargetNode
        from soft_arm_msgs.msg import Actuation, OuterLoopCommand, RodState, SimEvent, Target
        from soft_arm_sim.sim_node import SimNode

        # accept_foreign: the probe's bad messages must reach the nodes' checks (by default a
        # publisher outside the graph is refused before them: tests/test_strangers.py)
        rod = [Parameter("rod.kelvin_voigt", value=0.1), Parameter("rod.gravity", value=[0.0, 0.1]),
               Parameter("accept_foreign", value=True)]
        self.sim = SimNode(context=ctx, parameter_overrides=rod + [
            Parameter("sim.duration", value=steps * 0.005),
            Parameter("wait_for", value=["/soft_arm/state:3:1", "/soft_arm/actuation:1:1", "/clock:1:1",
                                         "/soft_arm/target:1:1", "/soft_arm/outer_command:1:1"])])
        self.target = TargetNode(context=ctx, parameter_overrides=rod)
        self.outer = OuterLoopNode(context=ctx, parameter_overrides=rod)
        self.inner = InnerLoopNode(context=ctx, parameter_overrides=rod)
        self.probe = rclpy.create_node("bad_input_probe", context=ctx)
        self.events, self.states = [], []
        self.probe.create_subscription(SimEvent, "/soft_arm/events", self.events.append, 100)
        self.probe.create_subscription(RodState, "/soft_arm/state", self.states.append, 100)
        self.pubs = {t: self.probe.create_publisher(m, f"/soft_arm/{t}", 100) for t, m in (
            ("state", RodState), ("target", Target), ("outer_command", OuterLoopCommand), ("actuation", Actuation))}
        self.pubs["clock"] = self.probe.create_publisher(Clock, "/clock", 100)
        self.ex = SingleThreadedExecutor(context=ctx)
        for n in (self.sim, self.target, self.outer, self.inner, self.probe):
            self.ex.add_node(n)

    def spin(self, seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            self.ex.spin_once(timeout_sec=0.01)

    def close(self):
        self.ex.shutdown()
        for n in (self.sim, self.target, self.outer, self.inner, self.probe):
            n.destroy_node()


def _state_msg(n=11, stamp_ns=0):
    from soft_arm_msgs.msg import RodState
    s = np.linspace(0, 0.5, n)
    m = RodState(step=stamp_ns // 5_000_000, s=s, p_y=np.zeros(n), p_z=s.copy(), v_y=np.zeros(n), v_z=np.zeros(n),
                 s_theta=0.5 * (s[1:] + s[:-1]), theta=np.zeros(n - 1), omega=np.zeros(n - 1))
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    return m


def test_bad_inputs_are_named_and_survived(ros_context):
    from soft_arm_msgs.msg import Actuation, OuterLoopCommand, Target

    g = Graph(ros_context, steps=100_000)
    try:
        g.spin(20, until=lambda: len(g.states) > 20)  # the loop runs
        cases = []
        bad = _state_msg(stamp_ns=10**12)
        bad.p_y = np.zeros(10)
        cases.append(("state", bad, "RodState.p_y: length 10, expected 11"))
        cases.append(("state", _state_msg(n=21, stamp_ns=10**12 + 5_000_000), "grid with N = 21"))
        wrong_step = _state_msg(stamp_ns=10**12 + 10_000_000)
        wrong_step.step = 7
        cases.append(("state", wrong_step, "RodState.step = 7 does not match its stamp"))
        nan = _state_msg(stamp_ns=10**12 + 15_000_000)
        nan.theta = np.array([0, 0, 0, np.nan, 0, 0, 0, 0, 0, 0.0])
        cases.append(("state", nan, "RodState.theta[3] = nan: must be finite"))
        cases.append(("state", _state_msg(stamp_ns=5_000_000), "older than the last processed"))
        tg = Target(step=3, s=np.linspace(0, 0.5, 11), p_y=np.zeros(11), p_z=np.zeros(11), v_y=np.zeros(11),
                    v_z=np.zeros(11), a_y=np.full(11, np.inf), a_z=np.zeros(11))
        cases.append(("target", tg, "Target.a_y[0] = inf: must be finite"))
        from rosgraph_msgs.msg import Clock
        tick = Clock()
        tick.clock.sec, tick.clock.nanosec = 3, 1234
        cases.append(("clock", tick, "Clock.clock = 3000001234 ns is not a whole number of control periods"))
        far = Target(step=4, s=np.linspace(0, 0.5, 11), p_y=np.full(11, 1e6), p_z=np.zeros(11), v_y=np.zeros(11),
                     v_z=np.zeros(11), a_y=np.zeros(11), a_z=np.zeros(11))
        far.header.stamp.nanosec = 20_000_000
        cases.append(("target", far, "Target.p[0] = (1e+06, 0) m: outside the envelope"))
        jump = Clock()
        jump.clock.sec = 4000
        cases.append(("clock", jump, "Clock.clock = 4000000000000 ns jumps"))
        over = Actuation(step=0, m_c=np.zeros(10), pressures=np.array([0.0, 5e6]))
        cases.append(("actuation", over, "Actuation.pressures[1] = 5e+06 Pa: outside the safety envelope"))
        cmd = OuterLoopCommand(s=np.linspace(0, 0.5, 11), theta_star=np.zeros(3))
        cases.append(("outer_command", cmd, "OuterLoopCommand.theta_star: length 3, expected 10"))
        ghost = Actuation(step=999_999, m_c=np.zeros(10))
        ghost.header.stamp.sec = 4999
        cases.append(("actuation", ghost, "Actuation for step 999999"))
        act_nan = Actuation(step=0, m_c=np.array([np.nan] + [0.0] * 9))
        cases.append(("actuation", act_nan, "Actuation.m_c[0] = nan: must be finite"))
        act_len = Actuation(step=0, m_c=np.zeros(4))
        cases.append(("actuation", act_len, "Actuation.m_c: length 4, expected 10"))
        for topic, msg, expected in cases:
            n_events = len(g.events)
            g.pubs[topic].publish(msg)
            g.spin(5, until=lambda n=n_events, x=expected: any(x in e.text for e in g.events[n:]))
            texts = [e.text for e in g.events[n_events:]]
            print(f"\n{topic}: {texts[:1]}")
            assert any(expected in t for t in texts), (expected, texts)
        steps_before = len(g.states)
        g.spin(10, until=lambda: len(g.states) > steps_before + 50)
        assert len(g.states) > steps_before + 50  # the loop kept going through all of it
        p = np.stack([g.states[-1].p_y, g.states[-1].p_z])
        assert np.all(np.isfinite(p))
    finally:
        g.close()


def test_invalid_controller_parameters_are_refused_when_set(ros_context):
    from soft_arm_control.inner_loop_node import InnerLoopNode
    from soft_arm_control.outer_loop_node import OuterLoopNode

    outer, inner = OuterLoopNode(context=ros_context), InnerLoopNode(context=ros_context)
    try:
        cases = [(outer, "controller.outer.k_p", [-4.0, 4.0], "k_p[0] = -4.0"),
                 (outer, "controller.outer.k_v_min", 5e3, "k_v_min"),
                 (outer, "controller.filter.bandwidth", 0.0, "read-only parameter: controller.filter.bandwidth"),
                 (outer, "rod.n_nodes", 51, "read-only parameter: rod.n_nodes"),
                 (inner, "controller.inner.k_w", -2.0, "k_w = -2.0"),
                 (inner, "allocation.p_min", 2e5, "allocation.p_min = 200000.0"),
                 (inner, "allocation.areas", [1e-4, 0.0], "allocation.areas[1] = 0.0")]
        for node, name, value, expected in cases:
            res = node.set_parameters([Parameter(name, value=value)])[0]
            print(f"\n{name}={value}: {res.reason}")
            assert not res.successful and expected in res.reason, (name, res.reason)
        assert outer.set_parameters([Parameter("controller.outer.k_p", value=[8.0, 8.0])])[0].successful
        assert outer.stage.solver.gains.k_p == (8.0, 8.0)
    finally:
        outer.destroy_node()
        inner.destroy_node()


def test_fuzz_every_node_with_random_and_malformed_messages(ros_context):
    from rosgraph_msgs.msg import Clock
    from soft_arm_msgs.msg import Actuation, OuterLoopCommand, RodState, Target

    g = Graph(ros_context, steps=100_000)
    rng = np.random.default_rng(0)
    types = {"state": RodState, "target": Target, "outer_command": OuterLoopCommand, "actuation": Actuation,
             "clock": Clock}
    specials = [np.nan, np.inf, -np.inf, 1e308, -1e308, 0.0]

    def random_msg(cls):
        m = cls()
        for field, ftype in cls.get_fields_and_field_types().items():
            if ftype == "sequence<double>":
                n = int(rng.choice([0, 1, 10, 11, 12, 200]))
                a = rng.normal(0, 10 ** rng.uniform(-3, 6), n)
                if n and rng.random() < 0.3:
                    a[rng.integers(n)] = rng.choice(specials)
                setattr(m, field, a)
            elif ftype == "uint64":
                setattr(m, field, int(rng.integers(0, 2**63)))
            elif ftype == "uint32":
                setattr(m, field, int(rng.integers(0, 2**32)))
            elif ftype in ("uint8",):
                setattr(m, field, int(rng.integers(0, 256)))
            elif ftype == "sequence<uint8>":
                setattr(m, field, bytes(rng.integers(0, 256, int(rng.integers(0, 50))).astype(np.uint8)))
            elif ftype == "double":
                setattr(m, field, float(rng.choice(specials + [1.0])))
        stamp = m.clock if cls is Clock else m.header.stamp
        stamp.sec = int(rng.integers(0, 100))
        # mostly whole control periods (as the graph's), sometimes any nanosecond
        stamp.nanosec = int(rng.choice([0, 5_000_000 * int(rng.integers(0, 200)), int(rng.integers(0, 10**9))]))
        return m
    try:
        g.spin(20, until=lambda: len(g.states) > 5)
        sent = 0
        end = time.monotonic() + 6.0
        while time.monotonic() < end:
            for topic, cls in types.items():
                g.pubs[topic].publish(random_msg(cls))
                sent += 1
            for _ in range(8):  # any exception in a callback would surface here
                g.ex.spin_once(timeout_sec=0.0)
        g.spin(1.0)
        rejected = {n.get_name(): n.rejected for n in (g.sim, g.target, g.outer, g.inner)}
        print(f"\nfuzz: {sent} messages sent in 6 s; rejected with a named field: {rejected}; "
              f"loop at step {g.sim.driver.step}")
        st = g.sim.driver.sim.state
        assert all(np.all(np.isfinite(x)) for x in (st.p, st.v, st.theta, st.omega))
        assert all(n >= 50 for n in rejected.values()), rejected
        before = g.sim.driver.step
        g.spin(10, until=lambda: g.sim.driver.step > before + 20)
        assert g.sim.driver.step > before + 20 or g.sim.driver.finished  # still alive and advancing
    finally:
        g.close()
