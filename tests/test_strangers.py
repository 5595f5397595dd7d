"""A stranger on the run's domain (tests/stranger.py, a process outside the graph): a topic of a
type only it knows, a start-up flood of states, actuation that answers before the inner loop, and
1 MB images. The run finishes, the bag holds every message of the run's own, and the summary and
the exit code say what the stranger did (Step 15, items 1, 2, 6 and 7)."""
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"
STRANGER = ROOT / "tests/stranger.py"


@pytest.fixture(scope="module")
def probe_env(tmp_path_factory):
    """probe_msgs (tests/data/probe_msgs) built with colcon into a folder of the test's own: the
    environment of a process that has it. Nothing of the graph's sees that folder."""
    ws = tmp_path_factory.mktemp("probe_ws")
    (ws / "src").mkdir()
    subprocess.run(["cp", "-r", str(ROOT / "tests/data/probe_msgs"), str(ws / "src")], check=True)
    venv = Path(sys.prefix)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(venv), CMAKE_PREFIX_PATH=str(venv))
    res = subprocess.run([str(venv / "bin/colcon"), "--log-base", "log", "build", "--event-handlers",
                          "console_cohesion-", "--cmake-args", "-DBUILD_TESTING=OFF",
                          f"-DPython3_EXECUTABLE={sys.executable}"], cwd=ws, env=env, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    prefix = ws / "install/probe_msgs"
    site = next(prefix.glob("lib/python*/site-packages"))
    return {"PYTHONPATH": f"{site}:{os.environ.get('PYTHONPATH', '')}",
            "LD_LIBRARY_PATH": f"{prefix / 'lib'}:{os.environ.get('LD_LIBRARY_PATH', '')}",
            "AMENT_PREFIX_PATH": f"{prefix}:{os.environ.get('AMENT_PREFIX_PATH', '')}"}


def run_beside(tmp_path, mode, seconds, args=(), stranger_env=None, timeout=400):
    """launch_graph paper_damped with a stranger of `mode` on its domain (the domain the launcher
    prints). Returns (exit code, launch_graph's output, run folder, the stranger's output)."""
    out = tmp_path / "run"
    lg = subprocess.Popen([str(LAUNCH), "paper_damped", "--out", str(out), *args], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    lines = []
    domain = None
    for line in lg.stdout:
        lines.append(line)
        # the domain the run takes ("[main] scenario ..., ROS_DOMAIN_ID=5, ..."), not one it skipped
        # ("[main] ROS_DOMAIN_ID=4 skipped: 2 node(s) alive there", a run beside this one: ci36 sent
        # the stranger there, and it flooded that run instead of this one)
        if line.startswith("[main] scenario ") and "ROS_DOMAIN_ID=" in line:
            domain = line.split("ROS_DOMAIN_ID=")[1].split(",")[0]
            break
    assert domain is not None, "".join(lines)
    rest = threading.Thread(target=lambda: lines.extend(lg.stdout), daemon=True)
    rest.start()
    env = dict(os.environ, ROS_DOMAIN_ID=domain, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", **(stranger_env or {}))
    stranger = subprocess.Popen([sys.executable, str(STRANGER), mode, str(seconds)], env=env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        rc = lg.wait(timeout=timeout)
    finally:
        if lg.poll() is None:
            lg.terminate()
            lg.wait(30)
        stranger.terminate()
        said, _ = stranger.communicate(timeout=30)
    rest.join(10)
    return rc, "".join(lines), out, said


def _bag(out):
    from soft_arm_bringup.bag.read import read_bag
    return read_bag(out / "bag")


def _every_state_once(bag, steps=601):
    """Each of the run's steps has its state in the bag, and the only extra states are state 0
    offered again (the simulator's start_retry on a loaded machine, by design: one event each)."""
    retries = sum(code == "start_retry" for _, _, _, code, _ in bag.events)
    return len(bag.t) == steps and bag.counts["/soft_arm/state"] == steps + retries


def test_a_topic_of_a_type_the_recorder_does_not_know_is_set_aside_and_the_run_is_complete(tmp_path, probe_env):
    rc, said, out, stranger = run_beside(tmp_path, "blob", 60, ("--duration", "3"), probe_env)
    print(said[-2500:], stranger[-500:])
    assert rc == 0, said
    assert "MISSING" not in said
    m = json.loads((out / "metrics.json").read_text())
    assert "probe_msgs/msg/Blob" in m["set_aside"]["/soft_arm/probe"], m["set_aside"]
    assert "not recorded                        /soft_arm/probe: [probe_msgs/msg/Blob]" in said
    bag = _bag(out)
    assert _every_state_once(bag) and "/soft_arm/probe" not in bag.counts, bag.counts
    aside = [text for _, _, source, code, text in bag.events if code == "topic_set_aside"]
    assert len(aside) == 1 and "/soft_arm/probe [probe_msgs/msg/Blob]" in aside[0] and "/stranger" in aside[0]
    assert int(stranger.split("published ")[-1]) > 50   # it did publish during the run


def test_a_start_up_flood_of_states_is_refused_and_the_loop_goes_on(tmp_path):
    t0 = time.monotonic()
    rc, said, out, stranger = run_beside(tmp_path, "flood", 2.0, ("--duration", "3"))
    print(said[-2500:], stranger[-300:], f"{time.monotonic() - t0:.0f} s")
    flooded = int(stranger.split("published ")[-1])
    assert flooded > 300
    assert rc == 5, said   # finished, with input refused
    m = json.loads((out / "metrics.json").read_text())
    assert m["run_status"] == "finished" and m["steps"] == 601
    refused = {(node, topic): n for node, topic, who, n in m["refused_input"] if who == "/stranger"}
    assert refused[("soft_arm_outer_loop", "/soft_arm/state")] > 0
    assert refused[("soft_arm_inner_loop", "/soft_arm/state")] > 0
    assert "REFUSED input" in said and "from /stranger, refused by soft_arm_inner_loop" in said


def test_a_strangers_actuation_is_refused_named_and_the_exit_code_says_so(tmp_path):
    rc, said, out, stranger = run_beside(tmp_path, "actuation", 60, ("--duration", "3"))
    print(said[-2500:], stranger[-300:])
    assert rc == 5, said
    m = json.loads((out / "metrics.json").read_text())
    refused = {(node, topic): n for node, topic, who, n in m["refused_input"] if who == "/stranger"}
    assert refused[("soft_arm_sim", "/soft_arm/actuation")] >= 300
    assert "on /soft_arm/actuation from /stranger, refused by soft_arm_sim" in said
    # The arm followed the graph's controller, not the stranger's constant m_c: paper_damped's
    # ratio at 3 s, 2.8 % at 4 s alone (the stranger drove it to 444 % before).
    assert m["p_err_ratio"] < 0.1, m["p_err_ratio"]
    assert m["clipped_steps"] == 0


def test_a_foreign_topic_is_bounded_recorded_up_to_its_bound_and_named(tmp_path):
    rc, said, out, stranger = run_beside(tmp_path, "image", 60, ("--duration", "3", "--set",
                                                                 "recording.foreign_max_bytes=5000000"))
    print(said[-2500:], stranger[-300:])
    assert rc == 0, said
    m = json.loads((out / "metrics.json").read_text())
    cam = m["foreign_topics"]["/soft_arm/camera"]
    assert cam["type"] == "sensor_msgs/msg/Image" and cam["publishers"] == ["/stranger"]
    assert cam["bytes"] <= 5_000_000 and cam["messages"] == 4 and "capped at 4 messages" in cam["capped"]
    bag = _bag(out)
    assert bag.counts["/soft_arm/camera"] == 4 and _every_state_once(bag), bag.counts
    capped = [text for _, _, _, code, text in bag.events if code == "foreign_topic_capped"]
    assert len(capped) == 1 and "/soft_arm/camera [sensor_msgs/msg/Image] from /stranger" in capped[0]
    assert "foreign topic                       /soft_arm/camera [sensor_msgs/msg/Image] from /stranger" in said
    assert (out / "bag").stat().st_size < 10_000_000 or sum(f.stat().st_size for f in (out / "bag").iterdir()) < 12e6


def test_stamps_that_walk_past_the_horizon_one_step_at_a_time_do_not_stretch_the_bag(tmp_path):
    """A stranger's events, each stamped 9.9 s after the last (inside the recorder's 10 s horizon
    each time): a 3 s run's bag said 267 s. Only the graph's own messages move the recorder's sim
    time on; the stranger's are recorded apart, every one, at most 10 s ahead."""
    rc, said, out, stranger = run_beside(tmp_path, "walk", 60, ("--duration", "3"))
    print(said[-1500:], stranger[-200:])
    assert rc == 0, said
    import yaml
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["duration"]["nanoseconds"] <= 13_000_000_000, meta["duration"]
    bag = _bag(out)
    assert bag.counts["/soft_arm/foreign/events"] >= 20
    assert "/soft_arm/events" in said or "/soft_arm/foreign/events" in said


def test_many_foreign_topics_are_bounded_in_number_and_each_set_aside_is_named(tmp_path):
    """30 foreign topics with recording.foreign_max_topics = 5 (300 of them lost 52 markers
    before): 5 are recorded, 25 set aside by name, and the run's own topics are complete."""
    rc, said, out, stranger = run_beside(tmp_path, "many", 60, ("--duration", "3", "--set",
                                                                "recording.foreign_max_topics=5"))
    print(said[-2500:])
    assert rc == 0, said
    m = json.loads((out / "metrics.json").read_text())
    probes = {t for t in m["foreign_topics"] if t.startswith("/soft_arm/probe_")}
    aside = {t for t, why in m["set_aside"].items() if "foreign_max_topics = 5" in why}
    assert len(probes) == 5 and len(probes | aside) == 30 and not probes & aside, (probes, aside)
    assert "MISSING" not in said


def test_a_mid_run_flood_of_states_is_refused_and_named_and_nothing_of_the_run_is_lost(tmp_path):
    """A flood 3 s into the run (it gave rc 4, MISSING {'/soft_arm/outer_command': 120, ...},
    with no word of the cause): refused by both loops, named in the summary, exit 5."""
    rc, said, out, stranger = run_beside(tmp_path, "flood_mid", 2.0, ("--duration", "6"))
    print(said[-2500:], stranger[-200:])
    assert int(stranger.split("published ")[-1]) > 300
    assert rc == 5, said
    assert "MISSING" not in said
    m = json.loads((out / "metrics.json").read_text())
    assert m["steps"] == 1201
    refused = {(node, topic) for node, topic, who, n in m["refused_input"] if who == "/stranger"}
    assert {("soft_arm_outer_loop", "/soft_arm/state"), ("soft_arm_inner_loop", "/soft_arm/state")} <= refused
    assert "foreign topic                       /soft_arm/foreign/state" in said
