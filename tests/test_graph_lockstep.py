"""The node graph (four processes over DDS, lockstep) reproduces the in-process closed loop."""
import time
from pathlib import Path

import numpy as np
import pytest
from soft_arm_bringup.launcher import Launcher
from soft_arm_control.closed_loop import run_closed_loop
from soft_arm_sim.scenario import load_scenario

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

    probe = rclpy.create_node("probe", context=ros_context)
    states, actuations = {}, {}
    probe.create_subscription(RodState, "/soft_arm/state", lambda m: states.setdefault(m.step, m), 100)
    probe.create_subscription(Actuation, "/soft_arm/actuation", lambda m: actuations.setdefault(m.step, m), 100)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    # The probe is a subscriber of state and actuation: the simulator waits for it on both.
    from soft_arm_bringup.graph_params import wait_for
    links = [w.replace("/soft_arm/actuation:1:", "/soft_arm/actuation:2:") for w in wait_for(False, 1)]
    launcher = Launcher(sc, tmp_path, nodes=("soft_arm_target", "soft_arm_outer_loop", "soft_arm_inner_loop",
                                             "soft_arm_sim"), extra_state_subscribers=1, echo=False,
                        extra_params={"soft_arm_sim": {"wait_for": links}})
    launcher.start()
    try:
        t0 = time.monotonic()
        while len(states) < n_steps + 1 and time.monotonic() - t0 < 120:
            ex.spin_once(timeout_sec=0.05)
            if not all(launcher.alive().values()) and len(states) < n_steps + 1:
                break
        wall = time.monotonic() - t0
        reason = launcher.wait(timeout=30)
    finally:
        codes = launcher.stop()
        ex.shutdown()
        probe.destroy_node()
    assert reason == "finished", (reason, (tmp_path / "logs").iterdir())
    assert sorted(states) == list(range(n_steps + 1))
    p_graph = np.array([np.stack([states[k].p_y, states[k].p_z], axis=1) for k in range(n_steps + 1)])
    th_graph = np.array([states[k].theta for k in range(n_steps + 1)])
    # The probe sees every state: the sim waits until its state writer has matched the probe. The
    # inner loop's writer may match the probe later (discovery is not symmetric; once it took the
    # whole 1.5 s run), so the probe can miss actuations. The states cannot be missed, and they
    # depend bit for bit on every actuation the sim applied, so they carry the check; the
    # actuations the probe did see are compared as well.
    got = [k for k in range(n_steps) if k in actuations]
    print(f"\nthe probe saw {len(got)} of {n_steps} actuations")
    m_graph = np.array([actuations[k].m_c for k in got]).reshape(len(got), -1)
    gap = max(np.abs(p_graph - ref.p).max(), np.abs(th_graph - ref.theta).max())
    gap_m = np.abs(m_graph - ref.m_c[got]).max() if got else 0.0
    print(f"\ngraph vs in-process over {n_steps} steps: max |p, theta gap| = {gap:.1e}, max |m_c gap| = {gap_m:.1e}; "
          f"{n_steps * 0.005 / wall:.2f}x real time through the graph")
    assert gap <= 1e-9 and gap_m <= 1e-9
    assert all(c == 0 for c in codes.values()), codes
