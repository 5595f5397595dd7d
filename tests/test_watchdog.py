"""The launcher's watchdog (launcher.Launcher.wait, heartbeat.py): a run that stalls is stopped
and the node that stopped is named, with the last sim time; a slow run that progresses is never
stopped, however long it takes; launch_graph's --stall-timeout and --timeout are checked."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config"


def _wait_running(launcher, timeout=90.0):
    """Until the simulator's heartbeat shows a state after state 0 (the loop runs)."""
    from soft_arm_common.heartbeat import newest_stamp, read_beat

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if (newest_stamp(read_beat(launcher.out_dir / "logs", "soft_arm_sim"), "state") or 0) > 0:
            return
        time.sleep(0.05)
    raise AssertionError("the run did not start")


@pytest.mark.parametrize("frozen", ["soft_arm_outer_loop", "soft_arm_inner_loop"])
def test_a_frozen_node_stalls_the_run_and_is_named(tmp_path, frozen):
    """SIGSTOP on one loop node mid-run (its process alive, its executor frozen): the simulator
    waits and re-offers its state (timeout_policy pause), no state is newer, and after 4 s without
    progress wait() returns 'stalled', naming that node (not the other) and the sim time."""
    from soft_arm_bringup.launcher import Launcher
    from soft_arm_bringup.scenario import load_scenario

    sc = load_scenario(CONFIG / "paper_damped.yaml", {"sim.duration": 60.0})
    launcher = Launcher(sc, tmp_path / "run", echo=False)
    launcher.start()
    proc = None
    try:
        _wait_running(launcher)
        proc = next(p for p in launcher.procs if p.name == frozen).popen
        proc.send_signal(signal.SIGSTOP)
        t0 = time.monotonic()
        reason = launcher.wait(timeout=240, stall=4.0)
        waited = time.monotonic() - t0
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGCONT)
        launcher.stop()
    print(f"\n{frozen} frozen: after {waited:.1f} s: {reason}")
    assert reason.startswith("stalled: no progress for 4 s of wall time at t = ")
    assert f"{frozen} stopped" in reason and "stuck in a callback, or frozen" in reason
    other = {"soft_arm_outer_loop", "soft_arm_inner_loop"} - {frozen}
    assert not any(f"{o} stopped" in reason for o in other)
    assert 4.0 <= waited < 60.0


def test_a_slow_run_that_progresses_is_not_stopped(tmp_path):
    """The least-squares outer loop (tens of ms a step) runs 2 s of paper_damped, many times the
    stall limit of 3 s in all (a fixed limit of 3 s would have stopped it), and finishes."""
    from soft_arm_bringup.launcher import Launcher
    from soft_arm_bringup.scenario import load_scenario

    sc = load_scenario(CONFIG / "paper_damped.yaml",
                       {"sim.duration": 2.0, "controller.outer.solver": "least_squares_baseline"})
    launcher = Launcher(sc, tmp_path / "run", echo=False)
    launcher.start()
    try:
        _wait_running(launcher)   # start-up (discovery, compiling) is not the run's progress
        t0 = time.monotonic()
        reason = launcher.wait(timeout=600, stall=3.0)
        waited = time.monotonic() - t0
    finally:
        launcher.stop()
    print(f"\nslow run: {reason} after {waited:.1f} s of wall time with a stall limit of 3 s")
    assert reason == "finished"
    assert waited > 3 * 3.0


@pytest.mark.parametrize("flag, value, said", [
    ("--stall-timeout", "0", "--stall-timeout: '0': must be a finite number of seconds > 0"),
    ("--timeout", "soon", "--timeout: 'soon' is not a number of seconds"),
    ("--stall-timeout", "inf", "--stall-timeout: 'inf': must be a finite number of seconds > 0"),
])
def test_launch_graph_refuses_a_bad_limit_by_name(flag, value, said):
    out = subprocess.run([sys.executable, "-m", "soft_arm_bringup.launch_graph", "paper_damped", flag, value],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and said in out.stderr, out.stderr
