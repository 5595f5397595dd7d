"""QoS profiles of the graph. Every link is reliable: lockstep waits for each message."""
from __future__ import annotations

from rclpy.qos import QoSProfile, ReliabilityPolicy

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
