"""Replay: republishing with the original timing and a rate factor, and the regression mode."""
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]


def test_regression_recomputes_the_recorded_controller_outputs_exactly(graph_run):
    from soft_arm_bringup.replay import regression

    out, res = graph_run
    assert res.returncode == 0
    r = regression(out / "bag")
    print(f"\nregression over {r['steps']} steps: {r['max_abs_difference']}")
    assert r["steps"] == 201 and r["passed"]


def test_regression_detects_a_controller_that_changed(graph_run, tmp_path):
    from soft_arm_bringup.graph import node_parameters
    from soft_arm_bringup.replay import regression

    out, _ = graph_run
    bag = tmp_path / "bag"
    shutil.copytree(out / "bag", bag)
    meta_path = bag / "metadata.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    info = meta["rosbag2_bagfile_information"]
    params = yaml.safe_load(info["custom_data"]["soft_arm.graph_params"])
    node_parameters(params, "soft_arm_inner_loop")["controller"]["inner"]["k_w"] = 2.5
    info["custom_data"]["soft_arm.graph_params"] = yaml.safe_dump(params)
    meta_path.write_text(yaml.safe_dump(meta))
    r = regression(bag)
    assert not r["passed"] and r["max_abs_difference"]["m_c_design"] > 1e-6
    assert r["max_abs_difference"]["theta_star"] == 0.0  # the outer loop did not change


def test_republish_with_rate_factor(graph_run, ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from soft_arm_bringup.bag.read import read_bag
    from soft_arm_msgs.msg import RodState

    out, _ = graph_run
    # The bag holds state 0 once more per start-up retry of the run (lockstep.py).
    retries = sum(1 for e in read_bag(out / "bag").events if e[3] == "start_retry")
    expected = [0] * retries + list(range(201))
    node = rclpy.create_node("replay_probe", context=ros_context)
    got, clocks = [], []
    node.create_subscription(RodState, "/soft_arm/state", lambda m: got.append((time.monotonic(), m.step)), 100)
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m), 100)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    proc = subprocess.Popen([sys.executable, "-m", "soft_arm_bringup.replay", str(out / "bag"), "--rate", "2.0",
                             "--topics", "/soft_arm/state", "--wait-for-subscribers", "1"])
    t_end = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.02)
    t_end = time.monotonic() + 5.0
    while len(got) < len(expected) and time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.02)
    ex.shutdown()
    node.destroy_node()
    assert proc.returncode == 0
    steps = [s for _, s in got]
    assert steps == expected  # every state, in order
    span = got[-1][0] - got[0][0]
    print(f"\nreplayed 1.0 s of sim time at rate 2 in {span:.3f} s wall; {len(clocks)} /clock messages")
    assert 0.4 < span < 0.75
    assert len(clocks) == len(expected)


def test_compare_keeps_both_runs_apart(graph_run, tmp_path):
    """Two bags both called 'bag' (runs/a/bag, runs/b/bag): both curves and columns, by run name."""
    import json

    out, _ = graph_run
    for name in ("a", "b"):
        shutil.copytree(out / "bag", tmp_path / name / "bag")
    res = subprocess.run([sys.executable, "-m", "soft_arm_bringup.bag.cli", "compare", str(tmp_path / "a/bag"),
                          str(tmp_path / "b/bag"), "--out", str(tmp_path / "cmp")], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.splitlines()[0].split()[1:] == ["a", "b"], res.stdout
    both = json.loads((tmp_path / "cmp/compare.json").read_text())
    assert (both["a"]["label"], both["b"]["label"]) == ("a", "b")
    assert both["a"]["p_err_final"] == both["b"]["p_err_final"]


def test_a_strangers_messages_of_another_size_leave_the_bag_readable(graph_run, tmp_path):
    """A stranger's RodState and Target with N = 21 in the run's bag (one of them at a
    step the run also has, written before the run's own), and state 0 offered twice (as a loaded
    machine's start-up retry does): info, analyze and replay --regression read the bag on the run's
    grid and report what they set aside."""
    import subprocess

    from rosbags.rosbag2 import Reader
    from soft_arm_bringup.bag.read import read_bag
    from soft_arm_bringup.bag.typestore import typestore
    from soft_arm_bringup.bag.writer import BagWriter
    from soft_arm_bringup.replay import regression

    out, _ = graph_run
    src, bag = out / "bag", tmp_path / "bag"
    ts = typestore()
    RodState, Target = ts.types["soft_arm_msgs/msg/RodState"], ts.types["soft_arm_msgs/msg/Target"]
    s = np.linspace(0.0, 0.5, 21)
    meta = yaml.safe_load((src / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    w = BagWriter(bag)
    w.set_custom_data("soft_arm.graph_params", meta["custom_data"]["soft_arm.graph_params"])
    with Reader(src) as reader:
        for c in reader.connections:
            w.add_topic(c.topic, c.msgtype)
        for conn, stamp, raw in reader.messages():
            if conn.topic in ("/soft_arm/state", "/soft_arm/target") and stamp == 25_000_000:
                Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
                head = Header(stamp=Time(sec=0, nanosec=25_000_000), frame_id="base")
                z = np.zeros(21)
                if conn.topic == "/soft_arm/state":
                    msg = RodState(header=head, step=5, s=s, s_theta=s[:-1], p_y=z, p_z=s, v_y=z, v_z=z,
                                   theta=z[:-1], omega=z[:-1], energy=0.0)
                else:
                    msg = Target(header=head, step=5, s=s, p_y=z, p_z=s, v_y=z, v_z=z, a_y=z, a_z=z)
                w.write(conn.topic, stamp, ts.serialize_cdr(msg, conn.msgtype))
            w.write(conn.topic, stamp, raw)
            if conn.topic in ("/soft_arm/state", "/soft_arm/target") and stamp == 0:
                w.write(conn.topic, stamp, raw)   # state 0 offered again, as on a loaded machine
    w.close()

    d = read_bag(bag)
    assert d.p.shape == (201, 11, 2) and d.p_star.shape == (201, 11, 2)
    # State 0 offered again (lockstep start_retry, which a loaded machine may also have put in the
    # run's own bag, at step 0 or 1: ci33's had two targets for step 1) is set aside as a repeat;
    # the stranger's two messages are set aside by size. What the run's own bag sets aside is set
    # aside here too, and every message at step 0, written twice, adds one repeat.
    from collections import Counter

    sized = [(t, why) for t, _, why in d.set_aside if "21" in why]
    assert sorted(t for t, _ in sized) == ["/soft_arm/state", "/soft_arm/target"], d.set_aside
    own = Counter(read_bag(src).set_aside)
    added = Counter()
    for topic in ("/soft_arm/state", "/soft_arm/target"):
        key = (topic, 0, f"a second {topic} message for step 0 (the first one is used)")
        added[key] = own[key] + 1
    assert Counter(x for x in d.set_aside if "21" not in x[2]) == own + added, (d.set_aside, own)
    r = regression(bag)
    assert r["steps"] == 201 and r["passed"], r
    exe = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/soft_arm_bag"
    for verb in ("info", "analyze"):
        res = subprocess.run([str(exe), verb, str(bag)], capture_output=True, text=True, timeout=120)
        assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
        if verb == "info":
            assert f"set aside: {len(d.set_aside)} message(s)" in res.stdout, res.stdout


def test_the_axial_solver_runs_through_the_graph_and_replays_exactly(tmp_path):
    """solver "axial" in the node graph: every command carries n_c*, the inner loop's actuation
    applies it as n_c_3 (and the same m_c as in process), and replay --regression recomputes both."""
    import subprocess

    from rosbags.rosbag2 import Reader
    from soft_arm_bringup.bag.typestore import typestore_of
    from soft_arm_bringup.closed_loop import run_closed_loop
    from soft_arm_bringup.replay import regression
    from soft_arm_bringup.scenario import load_scenario

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "run"
    res = subprocess.run([str(root / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"),
                          "paper_damped", "--duration", "1.0", "--out", str(out), "--set",
                          "controller.outer.solver=axial"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    cmds, acts = {}, {}
    with Reader(out / "bag") as reader:
        ts = typestore_of(reader.connections)
        for conn, _, raw in reader.messages():
            if conn.topic in ("/soft_arm/outer_command", "/soft_arm/actuation"):
                m = ts.deserialize_cdr(bytes(raw), conn.msgtype)
                (cmds if conn.topic.endswith("command") else acts)[int(m.step)] = m
    ref = run_closed_loop(load_scenario(root / "ros2_ws/src/soft_arm_bringup/config/paper_damped.yaml",
                                        {"sim.duration": 1.0, "controller.outer.solver": "axial"}))
    assert len(acts) == 201 and all(k in cmds for k in acts)   # steps 0..200: the last state is answered too
    for k, act in acts.items():
        assert cmds[k].solver == "axial" and cmds[k].status == 0
        assert np.array_equal(np.asarray(act.n_c_3), np.asarray(cmds[k].n_c_star)) and len(act.n_c_3) == 10
        assert np.array_equal(np.asarray(act.m_c), ref.m_c[k])
    r = regression(out / "bag")
    print(f"\nregression over {r['steps']} steps: {r['max_abs_difference']}")
    assert r["passed"] and r["steps"] == 201
