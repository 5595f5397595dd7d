"""Test-session isolation: a ROS_DOMAIN_ID of our own and localhost-only discovery.

The domain id comes from domain_coordinator, which reserves it for the whole session (it
holds a local port per id), so two test runs on one machine never share a DDS domain.
"""
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

_domain_cm = None


def pytest_configure(config):
    global _domain_cm
    import domain_coordinator

    _domain_cm = domain_coordinator.domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(_domain_cm.__enter__())
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    # launch_graph's domain probe (soft_arm_bringup/domain.py) looks 0.5 s instead of 3.5 s: enough
    # for most probes and ~3 s less per run; the probe's own test sets the default back.
    os.environ.setdefault("SOFT_ARM_DOMAIN_PROBE", "0.5")


def pytest_unconfigure(config):
    if _domain_cm is not None:
        _domain_cm.__exit__(None, None, None)


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')} discovery=LOCALHOST"


@pytest.fixture
def ros_context():
    """A fresh rclpy context on the session's domain, shut down after the test."""
    import rclpy

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


@pytest.fixture(scope="session")
def graph_run(tmp_path_factory):
    """One short run of the main job (paper_damped, 1 s, recorder on), shared by the tests that
    inspect its bag: (run directory, CompletedProcess)."""
    import subprocess

    out = tmp_path_factory.mktemp("graph") / "run"
    exe = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"
    res = subprocess.run([str(exe), "paper_damped", "--duration", "1.0", "--out", str(out)], capture_output=True,
                         text=True, timeout=300)
    return out, res
