"""The sensor model node (soft_arm_sim/mocap_node.py), spun with an rclpy executor: fed states as
the simulator sends them, it publishes what the core (mocap.MocapSensor) gives on the same states,
bit for bit, each sample after its latency; a bad state is rejected by name and the node goes on."""
import time

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros

N, LENGTH, PERIOD = 21, 0.3, 0.005


def _p(k: int) -> np.ndarray:
    """The rod's nodes (N, 2) [m] at step k: an arc whose curvature moves."""
    s = np.linspace(0.0, LENGTH, N)
    kappa = 1.0 + 0.5 * np.sin(0.05 * k)
    return np.stack([(1.0 - np.cos(kappa * s)) / kappa, np.sin(kappa * s) / kappa], axis=1)


def _state(k: int, p=None, s=None):
    from soft_arm_common.convert import f64, set_time
    from soft_arm_msgs.msg import RodState

    msg = RodState(step=k)
    set_time(msg.header.stamp, k * 5_000_000)
    p = _p(k) if p is None else p
    msg.s = f64(np.linspace(0.0, LENGTH, N) if s is None else s)
    msg.p_y, msg.p_z = f64(p[:, 0]), f64(p[:, 1])
    return msg


def _spin(ctx, params, states):
    """Feed `states` (RodState messages) to a MocapNode one at a time; every MocapMarkers it sends,
    with the step of the state it was sent on (the node's sim time then), and the texts of the
    inputs it rejected."""
    import rclpy
    from soft_arm_msgs.msg import MocapMarkers, RodState
    from soft_arm_sim.mocap_node import MocapNode

    node = MocapNode(context=ctx, parameter_overrides=[Parameter("accept_foreign", value=True),
                                                       *(Parameter(k, value=v) for k, v in params.items())])
    fake = rclpy.create_node("fake_sim", context=ctx)
    pub = fake.create_publisher(RodState, "/soft_arm/state", 100)
    got, sent_at = [], {}
    publish = node.pub.publish

    def publish_noting_when(msg):   # the node's sim time when it sends a sample
        sent_at[msg.sample] = node.clock_ns // 5_000_000
        publish(msg)

    node.pub.publish = publish_noting_when
    texts, reject = [], node.reject

    def reject_noting(text, stamp_ns=0):
        texts.append(text)
        reject(text, stamp_ns)

    node.reject = reject_noting
    fake.create_subscription(MocapMarkers, "/soft_arm/mocap", lambda m: got.append(m), 100)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(fake)
    end = time.monotonic() + 10
    while (pub.get_subscription_count() < 1 or node.count_publishers("/soft_arm/state") < 1
           or fake.count_subscribers("/soft_arm/mocap") < 1 or node.pub.get_subscription_count() < 1) \
            and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    for msg in states:
        seen = node.rejected + len(got)
        pub.publish(msg)
        until = time.monotonic() + 2.0
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        while time.monotonic() < until:   # until the node has taken the state (or rejected it)
            ex.spin_once(timeout_sec=0.01)
            if node.clock_ns >= stamp or node.rejected + len(got) > seen:
                break
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    assert node.rejected == len(texts)
    ex.shutdown()
    node.destroy_node()
    fake.destroy_node()
    return [(m, sent_at[m.sample]) for m in got], texts


def test_the_node_publishes_the_cores_samples_after_their_latency(ros_context):
    from soft_arm_sim.mocap import MocapSensor, MocapSettings

    params = {"mocap.noise": 0.5e-3, "mocap.latency": 0.012, "mocap.seed": 4, "mocap.dropout_marker": [4.0],
              "mocap.dropout_start": [0.1], "mocap.dropout_length": [0.05]}
    steps = 60
    got, rejected = _spin(ros_context, params, [_state(k) for k in range(steps + 1)])
    core = MocapSensor(MocapSettings(noise=0.5e-3, latency=0.012, seed=4, dropout_marker=(4.0,),
                                     dropout_start=(0.1,), dropout_length=(0.05,)), np.linspace(0.0, LENGTH, N))
    expected = []
    for k in range(steps + 1):
        core.sample(k * PERIOD, _p(k))
        expected += [(x, k) for x in core.ready(k * PERIOD)]
    assert rejected == [] and len(got) == len(expected) == 29   # 0 .. 280 ms; 290 ms's is due at 302 ms
    for (msg, step), (x, k) in zip(got, expected, strict=True):
        t_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert t_ns == round(x.t * 1e9) and msg.sample == x.index and step == k   # sent after the latency
        assert np.array_equal(np.stack([msg.p_y, msg.p_z], axis=1), x.p, equal_nan=True)
        assert list(msg.visible) == list(x.visible) and msg.noise == 0.5e-3
    hidden = [msg.sample for msg, _ in got if not msg.visible[4]]
    assert hidden == list(range(10, 15))   # the tip from 100 ms for 50 ms


def test_a_bad_state_is_rejected_by_name_and_the_node_goes_on(ros_context):
    bad_p = _p(2).copy()
    bad_p[3, 1] = np.nan
    states = [_state(0), _state(1), _state(2, p=bad_p), _state(3, s=np.linspace(0.0, 2 * LENGTH, N)),
              *(_state(k) for k in range(4, 10))]
    got, rejected = _spin(ros_context, {"mocap.noise": 0.0, "mocap.latency": 0.0}, states)
    assert len(rejected) == 2
    assert rejected[0] == "RodState.p_z[3] = nan: must be finite"
    assert rejected[1].startswith("RodState.s: grid with N = 21 [0 .. 0.6] differs from this node's N = 21 [0 .. 0.3]")
    # Samples at 0, 20, 30 and 40 ms: the states at 10 and 15 ms were bad, and a sample the sensor
    # could not take is not made up later (its index 1 is missing)
    assert [m.sample for m, _ in got] == [0, 2, 3, 4]
    assert [m.header.stamp.nanosec for m, _ in got] == [0, 20_000_000, 30_000_000, 40_000_000]


def test_a_sample_round_trips_and_a_bad_message_is_refused_by_name():
    """mocap_to_msg / mocap_fields (soft_arm_common/convert.py): what an estimator reads of the
    markers, checked: NaN on a visible marker, a wrong count, s out of order, a bad noise."""
    from soft_arm_common.convert import InputError, mocap_fields, mocap_to_msg
    from soft_arm_msgs.msg import MocapMarkers
    from soft_arm_sim.mocap import MocapSensor, MocapSettings

    g = MocapSettings(pressures=True, dropout_marker=(2.0,), dropout_start=(0.0,), dropout_length=(1.0,))
    x = MocapSensor(g, np.linspace(0.0, LENGTH, N)).sample(0.0, _p(0), np.full((3, 2), 1e4))
    msg = mocap_to_msg(MocapMarkers(), x, x.index, 0)
    s, p, visible, noise, pressures = mocap_fields(msg, 6)
    assert np.array_equal(s, x.s) and np.array_equal(p, x.p, equal_nan=True) and list(visible) == list(x.visible)
    assert noise == 0.5e-3 and np.array_equal(pressures, x.pressures.ravel()) and not visible[2]

    def refused(change, n_pressures=6):
        bad = mocap_to_msg(MocapMarkers(), x, x.index, 0)
        change(bad)
        with pytest.raises(InputError) as e:
            mocap_fields(bad, n_pressures)
        return str(e.value)

    def nan_on_visible(m):
        m.p_y[0] = float("nan")

    def swap_s(m):
        m.s[1], m.s[2] = m.s[2], m.s[1]

    assert refused(nan_on_visible) == "MocapMarkers.p_y[0] = nan: must be finite for a visible marker"
    assert refused(lambda m: setattr(m, "visible", [True] * 4)) == ("MocapMarkers.visible: length 4, expected 5 "
                                                                     "(one per marker)")
    assert refused(swap_s) == "MocapMarkers.s[2] = 0.12: must be greater than s[1] = 0.18"
    assert refused(lambda m: setattr(m, "noise", -1.0)) == "MocapMarkers.noise = -1.0: must be finite and >= 0"
    assert refused(lambda m: None, 4) == "MocapMarkers.pressures: length 6, expected 4"
    mocap_fields(msg, 6)   # a hidden marker's NaN is not read


def test_the_graph_runs_the_sensor_model_when_the_scenario_asks_and_the_bag_holds_its_samples(tmp_path):
    """launch_graph --set mocap.enabled=true: the sensor model runs beside the loop, the recorder
    records /soft_arm/mocap, and the samples in the bag are the core's on the bag's own states, bit
    for bit (the recorded true state and the markers measured from it)."""
    import json
    import subprocess

    from rosbags.rosbag2 import Reader
    from soft_arm_bringup.bag import typestore
    from soft_arm_sim.mocap import MocapSensor, MocapSettings

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    exe = root / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"
    out = tmp_path / "run"
    res = subprocess.run([str(exe), "paper_damped", "--duration", "0.5", "--out", str(out), "--set",
                          "mocap.enabled=true", "--set", "mocap.seed=3"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["published"]["/soft_arm/mocap"] == 50   # 0 .. 490 ms at 100 Hz (500 ms's is due at 510)
    assert metrics["foreign_topics"] == {}   # a graph topic to the recorder, not a capped foreign one
    ts = typestore()
    states, samples = [], []
    with Reader(out / "bag") as reader:
        for conn, _, raw in reader.messages():
            if conn.topic == "/soft_arm/state":
                m = ts.deserialize_cdr(raw, conn.msgtype)
                states.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, np.stack([m.p_y, m.p_z], 1),
                               np.asarray(m.s)))
            elif conn.topic == "/soft_arm/mocap":
                samples.append(ts.deserialize_cdr(raw, conn.msgtype))
    # On a loaded machine the simulator offers state 0 again (start_retry, by design): the bag then
    # holds it twice, the same state; the sensor samples it once.
    by_stamp = {t_ns: (t_ns, p, s) for t_ns, p, s in states}
    repeated = {t_ns for t_ns, _, _ in states if sum(t == t_ns for t, _, _ in states) > 1}
    assert len(samples) == 50 and len(by_stamp) == 101 and repeated <= {0}, repeated
    core = MocapSensor(MocapSettings(seed=3), states[0][2])
    expected = []
    for t_ns, p, _ in sorted(by_stamp.values(), key=lambda x: x[0]):
        core.sample(t_ns * 1e-9, p)
        expected += core.ready(t_ns * 1e-9)
    assert len(expected) == 50
    for msg, x in zip(sorted(samples, key=lambda m: m.sample), expected, strict=True):
        assert msg.sample == x.index and np.array_equal(np.stack([msg.p_y, msg.p_z], 1), x.p)
    assert (out / "logs" / "soft_arm_mocap.log").exists()   # started by the launcher, as every node
