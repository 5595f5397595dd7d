"""The launcher's signal forwarding, without ROS: a handler that only records the signal."""
import os
import signal
import subprocess
import sys
import time

import pytest


@pytest.fixture
def launcher(tmp_path):
    """A Launcher watching one stand-in node process (a sleeping Python), killed afterwards."""
    from soft_arm_bringup.launcher import Launcher, Proc
    launcher = Launcher(scenario=None, out_dir=tmp_path, echo=False)
    # SIGINT at its default (a suite started in the background runs with SIGINT ignored)
    child = subprocess.Popen([sys.executable, "-c", "import time; print('ready', flush=True); time.sleep(60)"],
                             start_new_session=True, stdout=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # Up and sleeping before the test signals it: a SIGINT during the interpreter's start-up ends it
    # with "Fatal Python error" and code 1, not as a node killed by SIGINT (a loaded machine did that)
    assert child.stdout.readline() == "ready\n"
    launcher.procs.append(Proc("soft_arm_sim", child))
    yield launcher
    if child.poll() is None:
        child.kill()
        child.wait()


def test_a_forwarded_signal_only_ends_wait_and_the_caller_stops_the_graph(launcher):
    from soft_arm_bringup.launcher import forward_signals
    child = launcher.procs[0].popen
    before = signal.getsignal(signal.SIGINT)
    with forward_signals(launcher):
        os.kill(os.getpid(), signal.SIGINT)
        # The handler did no work: the node still runs (stopping it from inside the handler
        # could deadlock on Popen's waitpid lock), and nothing was raised.
        assert launcher.stop_signal == signal.SIGINT
        assert child.poll() is None
        t0 = time.monotonic()
        assert launcher.wait(timeout=30) == "signal 2"
        assert time.monotonic() - t0 < 5.0
        codes = launcher.stop(grace=5.0)
    assert codes == {"soft_arm_sim": -signal.SIGINT}
    # Outside the block, the previous handler is back (Python's KeyboardInterrupt here).
    assert signal.getsignal(signal.SIGINT) is before
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1.0)


def test_sigterm_is_forwarded_too(launcher):
    from soft_arm_bringup.launcher import forward_signals
    before = signal.getsignal(signal.SIGTERM)
    with forward_signals(launcher):
        os.kill(os.getpid(), signal.SIGTERM)
        assert launcher.wait(timeout=30) == f"signal {int(signal.SIGTERM)}"
        launcher.stop(grace=5.0)
    assert launcher.procs[0].popen.returncode is not None
    assert signal.getsignal(signal.SIGTERM) is before


def test_a_killed_node_leaves_its_topics_uncounted_not_negative(tmp_path):
    """A killed node's counts are unknown, not zero: the simulator SIGKILLed writes no report
    (soft_arm_common/report.py). Its topics (state, clock, and the markers and events it shares
    with others) are then left out of the comparison with the bag, instead of giving negative
    MISSING counts; the node is named."""
    import json

    from soft_arm_bringup.launch_graph import published_counts

    logs = tmp_path / "logs"
    logs.mkdir()
    counts = {"soft_arm_target": {"/soft_arm/target": 12, "/soft_arm/markers": 2, "/soft_arm/events": 0},
              "soft_arm_outer_loop": {"/soft_arm/outer_command": 11, "/soft_arm/events": 1},
              "soft_arm_inner_loop": {"/soft_arm/actuation": 11, "/soft_arm/events": 0}}
    for node, c in counts.items():
        (logs / f"{node}.json").write_text(json.dumps({"node": node, "published": c, "rejected": 0}))
    (logs / "soft_arm_sim.log").write_text("[INFO] [1.0] [soft_arm_sim]: t = 0.05 s sim\n")   # killed: no report
    published, silent = published_counts(logs)
    assert silent == ["soft_arm_sim"]
    assert published == {"/soft_arm/target": 12, "/soft_arm/outer_command": 11, "/soft_arm/actuation": 11}
