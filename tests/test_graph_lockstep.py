"""The node graph (four processes over DDS, lockstep) reproduces the in-process closed loop."""
import time
from pathlib import Path

import numpy as np
import pytest
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.launcher import Launcher
from soft_arm_bringup.scenario import load_scenario

pytestmark = pytest.mark.ros
CONFIG = Path(__file__).resolve().parents[1] / "ros2_ws/src/soft_arm_bringup/config"


def test_graph_matches_in_process_run(tmp_path, ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from soft_arm_msgs.msg import Actuation, RodState

    duration = 1.0
    sc = load_scenario(CONFIG / "paper_damped.yaml", {"sim.duration": duration})
    ref = run_closed_loop(sc)
    n_steps = round(duration / 0.005)

    # The probe is a subscriber of state and actuation: the simulator waits for it on both.
    from soft_arm_bringup.graph import wait_for
    links = [w.replace("actuation:1:", "actuation:2:") for w in wait_for(False, 1)]
    launcher = Launcher(sc, tmp_path, nodes=("soft_arm_target", "soft_arm_outer_loop", "soft_arm_inner_loop",
                                             "soft_arm_sim"), extra_state_subscribers=1, echo=False,
                        extra_params={"soft_arm_sim": {"wait_for": links}})
    launcher.start()
    probe_ctx = rclpy.context.Context()
    try:
        # The probe joins once the nodes' participants are up, with a participant of its own, so
        # that its initial discovery announcements reach every node. A participant created
        # before them relies on their announcements and its answers; the inner loop's writer then
        # sometimes matched it only after the whole run (the sim, which waits for the probe,
        # had seen it: discovery here is not symmetric).
        watcher = rclpy.create_node("graph_watcher", context=ros_context)
        t0 = time.monotonic()
        while not (watcher.count_publishers("/soft_arm/actuation") and watcher.count_publishers("/soft_arm/state")):
            assert time.monotonic() - t0 < 60, "the nodes did not come up"
            time.sleep(0.05)
        watcher.destroy_node()
        rclpy.init(context=probe_ctx)
        probe = rclpy.create_node("probe", context=probe_ctx)
        states, actuations = {}, {}
        probe.create_subscription(RodState, "/soft_arm/state", lambda m: states.setdefault(m.step, m), 100)
        probe.create_subscription(Actuation, "/soft_arm/actuation", lambda m: actuations.setdefault(m.step, m), 100)
        ex = SingleThreadedExecutor(context=probe_ctx)
        ex.add_node(probe)
        t0 = time.monotonic()
        while len(states) < n_steps + 1 and time.monotonic() - t0 < 120:
            ex.spin_once(timeout_sec=0.05)
            if not all(launcher.alive().values()) and len(states) < n_steps + 1:
                break
        wall = time.monotonic() - t0
        reason = launcher.wait(timeout=30)
    finally:
        codes = launcher.stop()
        probe_ctx.try_shutdown()
    assert reason == "finished", (reason, (tmp_path / "logs").iterdir())
    assert sorted(states) == list(range(n_steps + 1))
    p_graph = np.array([np.stack([states[k].p_y, states[k].p_z], axis=1) for k in range(n_steps + 1)])
    th_graph = np.array([states[k].theta for k in range(n_steps + 1)])
    # The probe sees every state: the sim waits until its state writer has matched the probe. The
    # inner loop's writer may still match the probe a step late (10 runs: 200, 200, 199, ... of
    # 200), so the actuations it saw are compared, and they must be most of them. The states carry
    # the full check: they depend bit for bit on every actuation the sim applied.
    got = [k for k in range(n_steps) if k in actuations]
    print(f"\nthe probe saw {len(got)} of {n_steps} actuations")
    gap = max(np.abs(p_graph - ref.p).max(), np.abs(th_graph - ref.theta).max())
    gap_m = max((np.abs(np.asarray(actuations[k].m_c) - ref.m_c[k].ravel()).max() for k in got), default=0.0)
    print(f"\ngraph vs in-process over {n_steps} steps: max |p, theta gap| = {gap:.1e}, max |m_c gap| = {gap_m:.1e}; "
          f"{n_steps * 0.005 / wall:.2f}x real time through the graph")
    assert gap <= 1e-9 and gap_m <= 1e-9
    assert len(got) >= n_steps // 2
    assert all(c == 0 for c in codes.values()), codes
