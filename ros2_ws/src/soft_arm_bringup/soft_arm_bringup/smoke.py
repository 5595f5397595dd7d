"""Smoke run of the graph's transport: one process publishes /clock and a straight-rod RodState,
this process receives them over DDS and reports what arrived.

Placeholder for the main job until the simulator and controller nodes land (README says so).
"""
import subprocess
import sys
import time

import numpy as np


def publish(duration: float, rate_hz: float = 50.0) -> None:
    import rclpy
    from rosgraph_msgs.msg import Clock
    from soft_arm_msgs.msg import RodState

    rclpy.init()
    node = rclpy.create_node("smoke_publisher")
    clock_pub = node.create_publisher(Clock, "/clock", 10)
    state_pub = node.create_publisher(RodState, "/soft_arm/state", 10)
    s = np.linspace(0.0, 0.5, 11)
    msg = RodState(s=s, p_y=np.zeros_like(s), p_z=s, theta=np.zeros_like(s),
                   v_y=np.zeros_like(s), v_z=np.zeros_like(s), omega=np.zeros_like(s), energy=0.0)
    k, end = 0, time.monotonic() + duration
    while time.monotonic() < end:
        t_ns = int(k * 1e9 / rate_hz)
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(t_ns, 10**9)
        msg.header.stamp = clock.clock
        msg.step = k
        clock_pub.publish(clock)
        state_pub.publish(msg)
        k += 1
        time.sleep(1.0 / rate_hz)
    node.destroy_node()
    rclpy.shutdown()


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--publish"]:
        publish(float(argv[1]))
        return 0
    import rclpy
    from rosgraph_msgs.msg import Clock
    from soft_arm_msgs.msg import RodState

    rclpy.init()
    node = rclpy.create_node("smoke_listener")
    counts = {"/clock": 0, "/soft_arm/state": 0}
    last = {}

    def on_state(m):
        counts["/soft_arm/state"] += 1
        last["state"] = m

    node.create_subscription(Clock, "/clock", lambda m: counts.__setitem__("/clock", counts["/clock"] + 1), 10)
    node.create_subscription(RodState, "/soft_arm/state", on_state, 10)
    proc = subprocess.Popen([sys.executable, "-m", "soft_arm_bringup.smoke", "--publish", "3.0"])
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < 30:
        rclpy.spin_once(node, timeout_sec=0.1)
    proc.wait(timeout=10)
    node.destroy_node()
    rclpy.shutdown()
    print(f"smoke run: received {counts} from a separate process over DDS")
    if "state" in last:
        print(f"last state: step={last['state'].step} N={len(last['state'].s)} tip p_z={last['state'].p_z[-1]:.3f} m")
    return 0 if all(counts.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
