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
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], start_new_session=True)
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
