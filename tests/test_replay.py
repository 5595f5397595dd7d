"""Replay: republishing with the original timing and a rate factor, and the regression mode."""
import shutil
import subprocess
import sys
import time

import pytest
import yaml

pytestmark = pytest.mark.ros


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
