"""Publish one factory message of every soft_arm_msgs type on /test/<Type>, repeatedly.

Run as a separate process by the DDS tests:  python publish_all.py SEED DURATION_S
The domain comes from ROS_DOMAIN_ID in the environment.
"""
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rclpy  # noqa: E402
from msg_factory import make, message_types  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402


def main():
    seed, duration = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("publish_all")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [(node.create_publisher(t, f"/test/{t.__name__}", qos), make(t, seed)) for t in message_types()]
    end = time.monotonic() + duration
    while time.monotonic() < end:
        for pub, msg in pubs:
            pub.publish(msg)
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
