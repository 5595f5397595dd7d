"""QoS profiles of the graph. Every link is reliable: lockstep waits for each message."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# Events are few and must all reach the bag, also those a node raises before the recorder has
# matched it (a stranger refused at start-up): the last 1000 are kept for late readers.
EVENTS_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
