"""The estimator node (soft_arm_estimation/estimator_node.py), spun with an rclpy executor: one
estimate per control step, each the core's on exactly the samples the sensor's clock delivers by
that step, whichever of /clock and the markers arrives first; a sample that never comes is given
up after estimation.wait, with an event; a bad sample is rejected by name."""
import time

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros

N, LENGTH, PERIOD_NS = 21, 0.3, 5_000_000


def _p(k: int) -> np.ndarray:
    s = np.linspace(0.0, LENGTH, N)
    kappa = 1.0 + 0.5 * np.sin(0.05 * k)
    return np.stack([(np.cos(kappa * s) - 1.0) / kappa, np.sin(kappa * s) / kappa], axis=1)


def _spin(ctx, steps, clock_first, drop=(), bad=(), wait=1.0):
    """Drive an EstimatorNode with /clock ticks and the sensor model's samples for `steps` steps;
    at step k the tick goes before the step's samples if clock_first(k), else after. Samples whose
    index is in `drop` are not sent; those in `bad` are sent with a NaN. Returns (the estimates
    it published, the samples sent, the events' texts)."""
    import rclpy
    from rosgraph_msgs.msg import Clock
    from soft_arm_common.convert import mocap_to_msg, set_time
    from soft_arm_estimation.estimator_node import EstimatorNode
    from soft_arm_msgs.msg import MocapMarkers, SimEvent, StateEstimate
    from soft_arm_sim.mocap import MocapSensor, MocapSettings

    params = [Parameter("accept_foreign", value=True), Parameter("rod.length", value=LENGTH),
              Parameter("rod.n_nodes", value=N), Parameter("estimation.wait", value=wait),
              Parameter("estimation.method", value="shape_fit")]
    node = EstimatorNode(context=ctx, parameter_overrides=params)
    fake = rclpy.create_node("fake_graph", context=ctx)
    pub_clock = fake.create_publisher(Clock, "/clock", 100)
    pub_mocap = fake.create_publisher(MocapMarkers, "/soft_arm/mocap", 100)
    got, events = [], []
    fake.create_subscription(StateEstimate, "/soft_arm/state_estimate", got.append, 100)
    fake.create_subscription(SimEvent, "/soft_arm/events", lambda m: events.append(m.text), 100)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(fake)
    end = time.monotonic() + 10
    while (pub_clock.get_subscription_count() < 1 or pub_mocap.get_subscription_count() < 1
           or fake.count_publishers("/soft_arm/state_estimate") < 1) and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    time.sleep(0.3)   # the estimate's reader matched too
    sensor = MocapSensor(MocapSettings(), np.linspace(0.0, LENGTH, N))
    sent = []
    for k in range(steps + 1):
        t_ns = k * PERIOD_NS
        sensor.sample(t_ns * 1e-9, _p(k))
        out = []
        for x in sensor.ready(t_ns * 1e-9):
            if x.index in drop:
                continue
            msg = mocap_to_msg(MocapMarkers(), x, x.index, round(x.t * 1e9))
            if x.index in bad:
                msg.p_y[1] = float("nan")
            else:
                sent.append(x)
            out.append(msg)
        tick = Clock()
        set_time(tick.clock, t_ns)
        for m in ([tick, *out] if clock_first(k) else [*out, tick]):
            (pub_clock if isinstance(m, Clock) else pub_mocap).publish(m)
        for _ in range(3):
            ex.spin_once(timeout_sec=0.005)
    end = time.monotonic() + 10
    while len(got) < steps + 1 and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    ex.shutdown()
    node.destroy_node()
    fake.destroy_node()
    return got, sent, events


def _core(sent, steps, drop=()):
    """The estimates of the core, replayed on the samples delivered by each step."""
    from soft_arm_estimation.shape_fit import ShapeFitEstimator, ShapeFitSettings
    from soft_arm_sim.mocap import MocapSettings, SampleClock

    est = ShapeFitEstimator(ShapeFitSettings(), np.linspace(0.0, LENGTH, N),
                            MocapSettings().marker_arc_lengths(LENGTH))
    clock, by_index, out = SampleClock(100.0, 0.01), {x.index: x for x in sent}, []
    expected = []
    for k in range(steps + 1):
        t = k * PERIOD_NS * 1e-9
        i = clock.take(t)
        if i is not None:
            expected.append((i, t))
        due = [j for j, ts in expected if clock.delivered(ts, t)]
        for j in due:
            if j in by_index:
                x = by_index[j]
                est.update(x.t, x.p, x.visible, x.noise)
        expected = expected[len(due):]
        out.append(est.estimate(t))
    return out


@pytest.mark.parametrize("order", ["clock first", "markers first", "alternating"])
def test_one_estimate_per_step_the_cores_whatever_arrives_first(ros_context, order):
    first = {"clock first": lambda k: True, "markers first": lambda k: False,
             "alternating": lambda k: k % 2 == 0}[order]
    steps = 40
    got, sent, events = _spin(ros_context, steps, first)
    assert [m.state.step for m in got] == list(range(steps + 1)) and events == []
    for msg, e in zip(got, _core(sent, steps), strict=True):
        p = np.stack([msg.state.p_y, msg.state.p_z], axis=1)
        assert np.array_equal(p, e.p) and np.array_equal(np.asarray(msg.state.omega), e.omega)
        assert msg.tip_std == e.tip_std and msg.method == "shape_fit"
    assert got[-1].samples == 20 and got[-1].sample_age == pytest.approx(0.01)   # 0 .. 190 ms by 200 ms


def test_a_sample_that_never_comes_is_given_up_after_the_wait_and_a_bad_one_is_rejected(ros_context):
    steps = 20
    got, sent, events = _spin(ros_context, steps, lambda k: True, drop=(3,), bad=(5,), wait=0.2)
    assert [m.state.step for m in got] == list(range(steps + 1))
    assert any(t.startswith("samples [3] of the sensor's clock did not come within estimation.wait = 0.2 s")
               for t in events)
    assert "MocapMarkers.p_y[1] = nan: must be finite for a visible marker" in events
    assert got[-1].samples == 8   # samples 0 .. 9 are delivered by 100 ms; 3 lost, 5 refused


def test_the_graph_runs_the_estimator_on_the_markers_and_the_bag_holds_an_estimate_per_step(tmp_path):
    """launch_graph with the estimator beside the loop (estimation.feedback false: the controllers
    read the true state): the bag holds one estimate per step, each
    the core's on the bag's own samples, bit for bit; the estimation error against the bag's true
    state is reported (RMS of p over the nodes and the run, after 0.2 s)."""
    import json
    import subprocess
    from pathlib import Path

    from rosbags.rosbag2 import Reader
    from soft_arm_bringup.bag import typestore
    from soft_arm_estimation.shape_fit import ShapeFitEstimator, ShapeFitSettings
    from soft_arm_sim.mocap import MocapSettings, SampleClock

    exe = Path(__file__).resolve().parents[1] / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"
    out = tmp_path / "run"
    res = subprocess.run([str(exe), "paper_damped", "--duration", "0.5", "--out", str(out), "--set",
                          "mocap.enabled=true", "--set", "estimation.enabled=true", "--set",
                          "estimation.feedback=false", "--set", "estimation.method=shape_fit"], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    published = json.loads((out / "metrics.json").read_text())["published"]
    # one estimate per state offered: 101, and one more for each offer of state 0 again (start_retry)
    assert published["/soft_arm/state_estimate"] == published["/soft_arm/state"] >= 101
    # the recorder has the estimator's and the sensor's topics as the graph's, not as capped foreign ones
    assert json.loads((out / "metrics.json").read_text())["foreign_topics"] == {}
    ts = typestore()
    states, samples, estimates = {}, {}, {}
    with Reader(out / "bag") as reader:
        for conn, _, raw in reader.messages():
            if conn.topic in ("/soft_arm/state", "/soft_arm/mocap", "/soft_arm/state_estimate"):
                m = ts.deserialize_cdr(raw, conn.msgtype)
                if conn.topic == "/soft_arm/state":
                    states[m.step] = (np.stack([m.p_y, m.p_z], 1), np.asarray(m.s))
                elif conn.topic == "/soft_arm/mocap":
                    samples[m.sample] = m
                else:
                    estimates[m.state.step] = m
    assert sorted(estimates) == list(range(101)) and len(samples) == 50
    s_nodes = states[0][1]
    est = ShapeFitEstimator(ShapeFitSettings(), s_nodes, MocapSettings().marker_arc_lengths(float(s_nodes[-1])))
    clock, expected, errors = SampleClock(100.0, 0.01), [], []
    for k in range(101):
        t = k * 5_000_000 * 1e-9   # as the node has it: the stamp in ns, times 1e-9
        i = clock.take(t)
        if i is not None:
            expected.append((i, t))
        due = [j for j, ts_ in expected if clock.delivered(ts_, t)]
        for j in due:
            m = samples[j]
            est.update((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) * 1e-9, np.stack([m.p_y, m.p_z], 1),
                       np.asarray(m.visible), m.noise)
        expected = expected[len(due):]
        p = np.stack([estimates[k].state.p_y, estimates[k].state.p_z], 1)
        assert np.array_equal(p, est.estimate(t).p), k
        if t >= 0.2:
            errors.append(np.sqrt(np.mean(np.sum((p - states[k][0]) ** 2, axis=1))))
    rms = float(np.sqrt(np.mean(np.square(errors))))
    print(f"\nestimation on paper_damped, 0.2-0.5 s: RMS of p {1e3 * rms:.3f} mm over the nodes (5 markers, 0.5 mm)")
    assert rms < 2e-3
    # the launcher's analysis of the bag: the estimator's figures against the true state, and its figure
    m = json.loads((out / "metrics.json").read_text())
    whole = np.sqrt(np.mean([np.mean(np.sum((np.stack([estimates[k].state.p_y, estimates[k].state.p_z], 1)
                                              - states[k][0]) ** 2, axis=1)) for k in range(101)]))
    assert m["estimation_p_rms_mm"] == pytest.approx(1e3 * whole, rel=1e-12)
    assert 0 < m["estimation_tip_median_mm"] <= m["estimation_tip_p95_mm"] and m["estimation_theta_rms_mrad"] > 0
    assert Path(m["figures"]["estimation"]).stat().st_size > 10_000


@pytest.mark.parametrize("method", ["shape_fit", "cosserat_ekf"])
def test_with_estimation_enabled_the_controllers_read_the_estimate_and_the_graph_is_the_in_process_loop(tmp_path,
                                                                                                        method):
    """`--set estimation.enabled=true` alone closes the loop through the estimator (the sensor model
    started with it, the outer and inner loops reading state_estimate): every true state in the
    bag is the in-process loop's with the same Observer in it, bit for bit, and differs from the
    full-state loop's (the controllers did read the estimate); the analysis reports both the
    estimation error and the tracking error, on the true state. The Cosserat EKF's estimate waits
    for the inner loop's commands as well."""
    import json
    import subprocess
    from pathlib import Path

    from soft_arm_bringup.bag import read_bag
    from soft_arm_bringup.closed_loop import run_closed_loop
    from soft_arm_bringup.scenario import load_scenario

    root = Path(__file__).resolve().parents[1]
    exe = root / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"
    out = tmp_path / "run"
    res = subprocess.run([str(exe), "paper_damped", "--duration", "0.5", "--out", str(out), "--set",
                          "estimation.enabled=true", "--set", f"estimation.method={method}"], capture_output=True,
                         text=True, timeout=300)
    # 5: the safety envelope clipped some steps' commands (the estimate's noise reaches the inner
    # loop's rate terms): reported, and the run is complete
    assert res.returncode in (0, 5), res.stdout[-2000:] + res.stderr[-2000:]
    m = json.loads((out / "metrics.json").read_text())
    assert not m["refused_input"], m["refused_input"]
    assert m["published"]["/soft_arm/mocap"] == 50
    assert m["published"]["/soft_arm/state_estimate"] == m["published"]["/soft_arm/state"] >= 101   # start_retry
    d = read_bag(out / "bag")
    config = root / "ros2_ws/src/soft_arm_bringup/config/paper_damped.yaml"
    ref = run_closed_loop(load_scenario(config, {"sim.duration": 0.5, "estimation.enabled": True,
                                                 "estimation.method": method}))
    full = run_closed_loop(load_scenario(config, {"sim.duration": 0.5}))
    assert ref.feedback and d.p.shape == ref.p.shape == (101, *ref.p.shape[1:])
    np.testing.assert_array_equal(d.p, ref.p)
    np.testing.assert_array_equal(d.theta, ref.theta)
    np.testing.assert_array_equal(d.est_p, ref.est_p)
    assert np.abs(full.p[-1] - ref.p[-1]).max() > 1e-5   # [m] the loop on the estimate is another loop
    summary = ref.summary()
    for key in ("estimation_p_rms_mm", "estimation_tip_p95_mm", "p_err_final"):
        assert m[key] == pytest.approx(summary[key], rel=1e-9), key
