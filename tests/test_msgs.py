"""soft_arm_msgs: CDR round trips, transport between processes over DDS, and domain isolation."""
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from msg_factory import N_NODES, assert_equal, make, message_types

HELPER = Path(__file__).parent / "helpers" / "publish_all.py"


@pytest.mark.parametrize("msg_type", message_types(), ids=lambda t: t.__name__)
def test_cdr_round_trip(msg_type):
    from rclpy.serialization import deserialize_message, serialize_message

    msg = make(msg_type, seed=7)
    data = serialize_message(msg)
    if hasattr(msg, "p_y"):
        assert len(data) > 8 * N_NODES  # realistic sizes really went into the bytes
    assert_equal(msg, deserialize_message(data, msg_type))


def _start_publisher(domain_id, seed, duration=20.0):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    return subprocess.Popen([sys.executable, str(HELPER), str(seed), str(duration)], env=env)


def _collect(context, timeout):
    """Subscribe to every /test/<Type> topic in `context`; return {type: first message}."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    node = rclpy.create_node("collect", context=context)
    got = {}
    for t in message_types():
        node.create_subscription(t, f"/test/{t.__name__}", lambda m, t=t: got.setdefault(t, m), 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    end = time.monotonic() + timeout
    while time.monotonic() < end and len(got) < len(message_types()):
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    node.destroy_node()
    return got


@pytest.mark.ros
@pytest.mark.ros
def test_every_type_crosses_processes(ros_context):
    proc = _start_publisher(os.environ["ROS_DOMAIN_ID"], seed=11)
    try:
        got = _collect(ros_context, timeout=20.0)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert set(got) == set(message_types()), f"missing: {set(message_types()) - set(got)}"
    for t, m in got.items():
        assert_equal(make(t, seed=11), m)


@pytest.mark.ros
@pytest.mark.ros
def test_runs_on_other_domains_are_invisible():
    """A publisher on another domain id is never seen here; on its own domain it is."""
    import domain_coordinator
    import rclpy

    with domain_coordinator.domain_id() as other:
        assert str(other) != os.environ["ROS_DOMAIN_ID"]
        proc = _start_publisher(other, seed=3, duration=15.0)
        ours, theirs = rclpy.context.Context(), rclpy.context.Context()
        rclpy.init(context=ours)
        rclpy.init(context=theirs, domain_id=other)
        try:
            seen_on_theirs = _collect(theirs, timeout=10.0)
            seen_on_ours = _collect(ours, timeout=3.0)
        finally:
            proc.terminate()
            proc.wait(timeout=10)
            ours.try_shutdown()
            theirs.try_shutdown()
    assert len(seen_on_theirs) == len(message_types())
    assert seen_on_ours == {}
