"""Topic and node names of the soft_arm graph: one constant each.

Topics are relative: a node resolves them in its namespace, so a launcher can namespace or remap
the whole graph. The launchers put every node in NAMESPACE, which gives the recorded names
/soft_arm/state, ... /clock is global by ROS convention (sim time).
"""
from __future__ import annotations

NAMESPACE = "/soft_arm"

STATE = "state"                   # soft_arm_msgs/RodState, every control period
TARGET = "target"                 # soft_arm_msgs/Target
OUTER_COMMAND = "outer_command"   # soft_arm_msgs/OuterLoopCommand
ACTUATION = "actuation"           # soft_arm_msgs/Actuation
MARKERS = "markers"               # visualization_msgs/MarkerArray
EVENTS = "events"                 # soft_arm_msgs/SimEvent
MOCAP = "mocap"                   # soft_arm_msgs/MocapMarkers: the sensor model's markers (mocap_node)
STATE_ESTIMATE = "state_estimate" # soft_arm_msgs/StateEstimate: the estimator's, every control step
CLOCK = "/clock"                  # rosgraph_msgs/Clock (global)

SIM = "soft_arm_sim"
TARGET_NODE = "soft_arm_target"
OUTER_LOOP = "soft_arm_outer_loop"
INNER_LOOP = "soft_arm_inner_loop"
RECORDER = "soft_arm_recorder"
LIVE_VIEW = "soft_arm_live_view"   # optional: launch_graph --live
MOCAP_NODE = "soft_arm_mocap"      # the sensor model (mocap_node)
ESTIMATOR_NODE = "soft_arm_estimator"   # the state estimator (estimator_node)

FRAME_ID = "base"                 # the arm's base frame, header.frame_id of every message


def resolved(topic: str, namespace: str = NAMESPACE) -> str:
    """The absolute name a relative topic gets in `namespace` (what the bag records)."""
    return topic if topic.startswith("/") else f"{namespace.rstrip('/')}/{topic}"
