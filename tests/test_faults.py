"""Faults with real processes: a controller killed mid-run (and restarted), a numerical blow-up,
SIGINT on the launcher, and two concurrent runs on one machine."""
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config"
LAUNCH = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"


def _events(bag):
    from soft_arm_bringup.bag.read import read_bag
    return [(code, text) for _, _, _, code, text in read_bag(bag).events]


def _processes_of(run_dir) -> list[str]:
    """Command lines of the processes whose arguments name the run directory. `ps -ww`: without
    it ps cuts lines at the terminal width (80 under pytest), and a match could never be found."""
    ps = subprocess.run(["ps", "-ww", "-eo", "args"], capture_output=True, text=True).stdout
    return [line for line in ps.splitlines() if str(run_dir) in line]


def _wait_running(launcher, timeout=60.0):
    """Until the simulator has logged progress (the run is under way)."""
    log = launcher.out_dir / "logs" / "soft_arm_sim.log"
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if log.exists() and "real-time factor" in log.read_text():
            return
        time.sleep(0.05)
    raise AssertionError("the run did not start")


def test_killed_outer_loop_pauses_the_run_and_a_restart_resumes_it(tmp_path):
    from soft_arm_bringup.graph import OUTER_NODE
    from soft_arm_bringup.launcher import Launcher, executable
    from soft_arm_bringup.scenario import load_scenario

    sc = load_scenario(CONFIG / "paper_damped.yaml", {"sim.duration": 8.0, "sim.command_timeout": 0.5,
                                                      "sim.timeout_policy": "pause"})
    launcher = Launcher(sc, tmp_path / "run", echo=False)
    launcher.start()
    try:
        _wait_running(launcher)
        outer = next(p for p in launcher.procs if p.name == "soft_arm_outer_loop")
        outer.popen.send_signal(signal.SIGKILL)
        outer.popen.wait()
        time.sleep(2.0)  # the simulator waits; its watchdog fires and re-offers the state
        exe = executable(OUTER_NODE.package, OUTER_NODE.executable)
        restarted = subprocess.Popen([str(exe), "--ros-args", "--params-file",
                                      str(launcher.out_dir / "graph_params.yaml")],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        launcher.procs.remove(outer)
        from soft_arm_bringup.launcher import Proc
        launcher.procs.append(Proc("soft_arm_outer_loop", restarted))
        reason = launcher.wait(timeout=60)
    finally:
        launcher.stop()
    assert reason == "finished"
    codes = [c for c, _ in _events(launcher.bag_path)]
    print(f"\nevents in the bag: {codes}")
    assert "command_timeout" in codes and "command_resumed" in codes and codes[-1] == "end_of_run"
    from soft_arm_bringup.bag.read import read_bag
    d = read_bag(launcher.bag_path)
    assert len(d.t) == 1601  # every step of the 8 s run is there once (re-offers share their step)


def test_zero_policy_keeps_the_simulation_running_without_the_inner_loop(tmp_path):
    from soft_arm_bringup.launcher import Launcher
    from soft_arm_bringup.scenario import load_scenario

    sc = load_scenario(CONFIG / "paper_damped.yaml", {"sim.duration": 6.0, "sim.command_timeout": 0.02,
                                                      "sim.timeout_policy": "zero"})
    launcher = Launcher(sc, tmp_path / "run", echo=False)
    launcher.start()
    try:
        _wait_running(launcher)
        inner = next(p for p in launcher.procs if p.name == "soft_arm_inner_loop")
        inner.popen.send_signal(signal.SIGKILL)
        inner.popen.wait()
        launcher.procs.remove(inner)
        reason = launcher.wait(timeout=600)
    finally:
        launcher.stop()
    assert reason == "finished"
    codes = [c for c, _ in _events(launcher.bag_path)]
    assert codes.count("command_timeout") >= 1 and codes[-1] == "end_of_run"


def test_blow_up_stops_the_simulator_with_a_clear_message_and_a_closed_bag(tmp_path, ros_context):
    """A controller that commands absurd (finite) moments: the rod blows up; the simulator stops with
    exit code 3 and says why; the bag up to that point is complete and closed. (With the safety
    envelope off: its default clips such moments, test_safety.py.)"""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from soft_arm_bringup.launcher import Launcher
    from soft_arm_bringup.scenario import load_scenario
    from soft_arm_msgs.msg import Actuation, RodState

    sc = load_scenario(CONFIG / "paper_damped.yaml", {"sim.duration": 100.0, "safety.m_c_max": "unlimited",
                                                      "safety.m_c_rate_max": "unlimited"})
    launcher = Launcher(sc, tmp_path / "run", nodes=("soft_arm_recorder", "soft_arm_sim"), echo=False,
                        extra_params={"soft_arm_sim": {"wait_for": ["/soft_arm/state:2:1", "/soft_arm/actuation:2:1",
                                                                    "/clock:1:1", "/soft_arm/events:1:1",
                                                                    "/soft_arm/markers:1:1"],
                                                       "accept_foreign": True}})   # the wild controller
    node = rclpy.create_node("wild_controller", context=ros_context)
    pub = node.create_publisher(Actuation, "/soft_arm/actuation", 100)

    def answer(msg):
        out = Actuation(step=msg.step, m_c=[1e4 * (-1) ** i for i in range(10)])
        out.header.stamp = msg.header.stamp
        pub.publish(out)
    node.create_subscription(RodState, "/soft_arm/state", answer, 100)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    launcher.start()
    try:
        end = time.monotonic() + 120
        reason = "timeout"
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
            sim = next(p for p in launcher.procs if p.name == "soft_arm_sim")
            if sim.popen.poll() is not None:
                reason = sim.popen.returncode
                break
    finally:
        codes = launcher.stop()
        ex.shutdown()
        node.destroy_node()
    assert reason == 3 and codes["soft_arm_recorder"] == 0
    log = (launcher.out_dir / "logs" / "soft_arm_sim.log").read_text()
    assert "stopping:" in log and ("non-finite state" in log or "element stretch" in log)
    assert (launcher.bag_path / "metadata.yaml").exists()
    ev = _events(launcher.bag_path)
    assert ev[-1][0] == "blow_up"
    print(f"\nblow-up event in the bag: {ev[-1][1]}")


def test_sigint_on_the_launcher_stops_every_node_and_closes_the_bag(tmp_path):
    out = tmp_path / "run"
    console = tmp_path / "console.txt"
    with open(console, "w") as f:  # a file, not a pipe: a full pipe would block the launcher
        proc = subprocess.Popen([str(LAUNCH), "paper_damped", "--duration", "60", "--out", str(out)],
                                stdout=f, stderr=subprocess.STDOUT, text=True)
    t0 = time.monotonic()
    log = out / "logs" / "soft_arm_sim.log"
    while time.monotonic() - t0 < 60 and not (log.exists() and "real-time factor" in log.read_text()):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    try:
        rc = proc.wait(timeout=60)  # stop() escalates to SIGKILL within about 20 s
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGUSR1)  # the launcher's faulthandler dumps its stack to the console
        time.sleep(1.0)
        proc.kill()
        proc.wait()
        pytest.fail("the launcher did not exit 60 s after SIGINT:\n" + console.read_text()[-5000:])
    text = console.read_text()
    assert rc == 128 + signal.SIGINT, text[-3000:]
    assert "stopped by signal 2" in text, text[-3000:]
    assert not _processes_of(out)  # no orphaned node
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    n_states = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert n_states["/soft_arm/state"] > 50
    from soft_arm_bringup.bag.read import read_bag
    from soft_arm_common.report import read_report
    d = read_bag(out / "bag")
    # The summary agrees with what is in the file; read_bag keeps one state per step, and each
    # start-up retry re-offered state 0 once more.
    retries = sum(1 for _, _, _, code, _ in d.events if code == "start_retry")
    assert len(d.t) + retries == n_states["/soft_arm/state"]
    published = read_report(out / "logs", "soft_arm_sim")["published"]
    print(f"\nSIGINT: sim published {published}, bag holds {n_states}")
    for topic in ("/soft_arm/state", "/clock"):
        assert n_states[topic] == published[topic], topic  # complete: nothing published was lost


def test_sigkill_of_the_launcher_leaves_no_node_behind_and_closes_the_bag(tmp_path):
    """The nodes die with their launcher (PR_SET_PDEATHSIG: SIGTERM), even when it is SIGKILLed,
    so no orphan keeps the bag open or talks to the next run on the same domain."""
    out = tmp_path / "run"
    with open(tmp_path / "console.txt", "w") as f:
        proc = subprocess.Popen([str(LAUNCH), "paper_damped", "--duration", "60", "--out", str(out)],
                                stdout=f, stderr=subprocess.STDOUT)
    log = out / "logs" / "soft_arm_sim.log"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and not (log.exists() and "real-time factor" in log.read_text()):
        time.sleep(0.2)
    ours = [line for line in _processes_of(out) if "--ros-args" in line]
    assert len(ours) == 5, ours  # the five nodes were running
    proc.kill()
    proc.wait()
    end, left = time.monotonic() + 5.0, ours
    while time.monotonic() < end and left:
        time.sleep(0.1)
        left = _processes_of(out)
    print(f"\nSIGKILL of the launcher: {len(ours)} nodes running before, {len(left)} left after 5 s")
    assert not left, left
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] > 100  # the recorder closed a complete bag on its SIGTERM


def test_two_concurrent_runs_do_not_cross_talk(tmp_path):
    runs = [tmp_path / "a", tmp_path / "b"]
    env = dict(os.environ)
    procs = [subprocess.Popen([str(LAUNCH), name, "--duration", "1.0", "--out", str(out)], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, env=env)
             for name, out in zip(("paper_damped", "sweep"), runs, strict=True)]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    for p, text in zip(procs, outs, strict=True):
        assert p.returncode == 0, text[-3000:]
    domains = [json.loads((r / "metrics.json").read_text()) for r in runs]
    for m in domains:
        # Complete bags: every published message recorded (a loaded machine may add a re-offered state).
        assert m["steps"] == 201 and m["counts"] == {t: m["published"][t] for t in m["counts"]}
    # Different targets went into different bags: no cross-talk.
    from soft_arm_bringup.bag.read import read_bag
    a, b = read_bag(runs[0] / "bag"), read_bag(runs[1] / "bag")
    assert abs(a.p_star[0] - b.p_star[0]).max() > 1e-3
    # Each run on a domain of its own: the domain its scenario line names (a launcher may also say
    # "[main] ROS_DOMAIN_ID=4 skipped: 1 node(s) alive there", of another test's node).
    ids = [re.search(r"^\[main\] scenario .*ROS_DOMAIN_ID=(\d+),", text, re.M).group(1) for text in outs]
    assert len(set(ids)) == 2, ids



def test_a_full_disk_is_named_and_what_was_flushed_is_recoverable_elsewhere(tmp_path):
    """A full disk: --out on a 2 MB tmpfs. The launcher warns before the start, names the full
    disk when the recorder stops (exit 3), `info` points to `recover`, `recover` on the same disk
    fails in one line and leaves nothing, and `recover --out` elsewhere gets the flushed steps."""
    import subprocess

    disk = tmp_path / "small"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        bindir = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup"
        res = subprocess.run([str(bindir / "launch_graph"), "paper_damped", "--out", str(disk / "run")],
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 3, (res.returncode, res.stderr[-3000:])
        assert "launch_graph: warning: --out" in res.stderr and "MB free" in res.stderr
        assert f"soft_arm_recorder exited with code 28: no space left on {disk / 'run'}" in res.stderr, res.stderr
        assert "Traceback" not in res.stderr
        bag = disk / "run" / "bag"
        info = subprocess.run([str(bindir / "soft_arm_bag"), "info", str(bag)], capture_output=True, text=True)
        assert info.returncode == 2 and f"soft_arm_bag recover {bag}" in info.stderr, info.stderr
        same = subprocess.run([str(bindir / "soft_arm_bag"), "recover", str(bag)], capture_output=True, text=True)
        assert same.returncode == 2 and "no space left on" in same.stderr and "Traceback" not in same.stderr
        assert not (disk / "run" / "bag_recovered").exists()
        elsewhere = subprocess.run([str(bindir / "soft_arm_bag"), "recover", str(bag), "--out",
                                    str(tmp_path / "recovered")], capture_output=True, text=True)
        assert elsewhere.returncode == 0, elsewhere.stderr
        from soft_arm_bringup.bag.read import read_bag
        d = read_bag(tmp_path / "recovered")
        print(f"\nrecovered {len(d.t)} states up to t = {d.t[-1]:.3f} s from the full disk")
        assert len(d.t) > 100 and np.all(np.diff(d.t) > 0)
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def test_the_run_never_shares_a_domain_with_live_participants(tmp_path):
    """Domain isolation: a node left alive in the domain the launcher would take next
    (as an orphan of a killed run would be) makes it skip that domain, say so, and run clean."""
    import sys

    from soft_arm_bringup.domain import reserved

    script = tmp_path / "orphan.py"
    script.write_text("import rclpy, time\nrclpy.init()\nn = rclpy.create_node('soft_arm_sim', namespace='/soft_arm')\n"
                      "print('up', flush=True)\ntime.sleep(120)\n")
    first = next(d for d in range(1, 101) if not reserved(d))
    env = dict(os.environ, ROS_DOMAIN_ID=str(first), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    orphan = subprocess.Popen([sys.executable, str(script)], env=env, stdout=subprocess.PIPE, text=True)
    exe = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"
    try:
        assert orphan.stdout.readline().strip() == "up"
        # Beside another run of the project, a domain below `first` may come free meanwhile (that
        # run ended), and the launcher takes it before it reaches the orphan's: then try again.
        for attempt in range(4):
            res = subprocess.run([str(exe), "paper_damped", "--duration", "0.5", "--out",
                                  str(tmp_path / f"run{attempt}")], capture_output=True, text=True, timeout=300,
                                 env=dict(os.environ, SOFT_ARM_DOMAIN_PROBE="3.5"))   # the default probe time
            said = res.stdout.split("ROS_DOMAIN_ID=")
            taken = int(said[1].split(",")[0]) if len(said) > 1 else None
            if taken is None or taken >= first:
                break
    finally:
        orphan.kill()
        orphan.wait()
    assert res.returncode == 0, res.stderr[-3000:]
    assert taken != first and taken > first, (taken, first)
    assert f"ROS_DOMAIN_ID={first} skipped: 1 node(s) alive there (/soft_arm/soft_arm_sim)" in res.stderr
    assert "MISSING" not in res.stdout


def _recorder_pid(out, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ps = subprocess.run(["ps", "-ww", "-eo", "pid,args"], capture_output=True, text=True).stdout
        for line in ps.splitlines():
            if "recorder_node" in line and str(out) in line:
                return int(line.split()[0])
        time.sleep(0.1)
    raise AssertionError("no recorder process")


def test_a_recorder_that_hangs_for_10_s_is_waited_for_and_closes_its_bag(tmp_path):
    """SIGSTOP on the recorder for 10 s mid-run, then SIGCONT: the launcher waits for it (it used
    to SIGKILL it, and analyze then raised BagNotFoundError with exit 1); the bag is closed, and
    the exit code is a documented one (0, or 4 if DDS dropped what the stopped reader could not
    take)."""
    out = tmp_path / "run"
    proc = subprocess.Popen([str(LAUNCH), "paper_damped", "--duration", "3", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    pid = _recorder_pid(out)
    log = out / "logs" / "soft_arm_sim.log"
    end = time.monotonic() + 120
    while time.monotonic() < end and not (log.exists() and "real-time factor" in log.read_text()):
        time.sleep(0.1)
    os.kill(pid, signal.SIGSTOP)
    time.sleep(10.0)
    os.kill(pid, signal.SIGCONT)
    said, _ = proc.communicate(timeout=240)
    print(said[-2000:])
    assert proc.returncode in (0, 4), said
    assert "Traceback" not in said and "[main] summary" in said
    assert (out / "bag" / "metadata.yaml").exists()
    assert "real-time factor" in said


def test_a_recorder_killed_mid_run_ends_the_run_with_3_and_its_flushed_chunks_are_recovered(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([str(LAUNCH), "paper_damped", "--duration", "30", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    pid = _recorder_pid(out)
    log = out / "logs" / "soft_arm_sim.log"
    end = time.monotonic() + 120
    while time.monotonic() < end and not (log.exists() and log.read_text().count("real-time factor") >= 1):
        time.sleep(0.1)
    time.sleep(3.0)   # a few flushes (flush_period 1 s)
    os.kill(pid, signal.SIGKILL)
    said, _ = proc.communicate(timeout=240)
    print(said[-2000:])
    assert proc.returncode == 3, said
    assert "Traceback" not in said
    assert "soft_arm_recorder exited with code -9" in said and "were recovered into" in said, said
    from soft_arm_bringup.bag.read import read_bag
    d = read_bag(out / "bag_recovered")
    assert len(d.t) > 100, len(d.t)


def _set_remote(node, ex, fqn, name, value):
    """Set a parameter of the node `fqn` from this process (rclpy's parameter client, as ros2
    param set does): (successful, reason)."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, fqn)
    assert client.wait_for_services(timeout_sec=30.0), fqn
    future = client.set_parameters([Parameter(name, value=value)])
    end = time.monotonic() + 30
    while not future.done() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    result = future.result().results[0]
    return result.successful, result.reason


def test_run_time_changes_are_events_replay_applies_them_and_the_duration_stays_finite(tmp_path, ros_context):
    """Another process sets controller.outer.k_p, controller.inner.k_w and target.curvature during
    a run: each is an event (node, name, old and new value, sim time), and replay --regression
    applies them at their stamps and passes bitwise (it reported FAILED, k_v off by 1e3, with no
    hint why). sim.duration = 0 set at run time is refused by name (it ran past 90 s of a 4 s run)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from soft_arm_bringup.launcher import Launcher
    from soft_arm_bringup.replay import regression
    from soft_arm_bringup.scenario import load_scenario

    sc = load_scenario(CONFIG / "paper_damped.yaml", {"sim.duration": 4.0})
    launcher = Launcher(sc, tmp_path / "run", echo=False)
    node = rclpy.create_node("param_setter", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    launcher.start()
    try:
        _wait_running(launcher)
        ok = [_set_remote(node, ex, "/soft_arm/soft_arm_outer_loop", "controller.outer.k_p", [8.0, 8.0]),
              _set_remote(node, ex, "/soft_arm/soft_arm_inner_loop", "controller.inner.k_w", 3.0),
              _set_remote(node, ex, "/soft_arm/soft_arm_target", "target.curvature", 0.5)]
        refused = _set_remote(node, ex, "/soft_arm/soft_arm_sim", "sim.duration", 0.0)
        reason = launcher.wait(timeout=120)
    finally:
        launcher.stop()
        ex.shutdown()
        node.destroy_node()
    assert all(s for s, _ in ok), ok
    assert not refused[0] and "sim.duration = 0.0" in refused[1] and "finite duration" in refused[1], refused
    assert reason == "finished"
    from soft_arm_bringup.bag.read import read_bag
    d = read_bag(launcher.bag_path)
    sets = {(source, text.split(" = ")[0]): (stamp, text) for stamp, _, source, code, text in d.events
            if code == "parameter_set"}
    print("\n" + "\n".join(f"{k}: {v}" for k, v in sets.items()))
    k_p = "controller.outer.k_p"
    assert sets[("soft_arm_outer_loop", k_p)][1] == f"{k_p} = [8.0, 8.0] (was [4.0, 4.0])"
    assert sets[("soft_arm_inner_loop", "controller.inner.k_w")][1].startswith("controller.inner.k_w = 3.0 (was ")
    assert sets[("soft_arm_target", "target.curvature")][1].startswith("target.curvature = 0.5 (was ")
    assert all(0 < stamp < 4e9 for stamp, _ in sets.values())   # at the sim time of the change
    assert d.t[-1] == pytest.approx(4.0)   # the run ended at its duration
    r = regression(launcher.bag_path)
    assert r["passed"], r
    assert {(s, n) for s, n, _ in r["changes"]} == {("soft_arm_outer_loop", "controller.outer.k_p"),
                                                    ("soft_arm_inner_loop", "controller.inner.k_w")}


def test_a_home_that_cannot_be_written_does_not_stop_the_run(tmp_path):
    """HOME is a file (root ignores permission bits, so a read-only folder cannot be made here):
    rcl could not make ~/.ros/log and every process stopped in rclpy.init (rc 3, cut off). rcl's
    log files now go to <run>/logs/ros."""
    home = tmp_path / "home-is-a-file"
    home.write_text("")
    out = tmp_path / "run"
    res = subprocess.run([str(LAUNCH), "paper_damped", "--duration", "1", "--out", str(out)], capture_output=True,
                         text=True, timeout=300, env=dict(os.environ, HOME=str(home)))
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "Traceback" not in res.stderr
    assert any((out / "logs" / "ros").glob("*.log"))
