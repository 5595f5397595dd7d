"""The schema sections each controller-side node declares (ROS-free, so that the graph's
parameter file and docs/parameters.md are made without importing a node)."""
from __future__ import annotations

from soft_arm_common.schema import Section
from soft_arm_common.timing import CONTROL_PERIOD, MARKER_EVERY
from soft_arm_model.rod_params import ROD

from .allocation import ALLOCATION
from .gains import FILTER, INNER, LAWS, OUTER
from .physical import PHYSICAL
from .targets import TARGET

TARGET_MARKERS = Section("", (MARKER_EVERY,), "The target node's marker rate (as the simulator's)")
# The target node takes the true arm (the scenario's rod) and its chambers (pressure_* targets);
# the controllers take the controller's own rod model (the scenario's rod with controller.model).
TARGET_NODE_SECTIONS = (ROD, CONTROL_PERIOD, TARGET, TARGET_MARKERS, ALLOCATION)
OUTER_NODE_SECTIONS = (ROD, CONTROL_PERIOD, LAWS, OUTER, FILTER, PHYSICAL)
INNER_NODE_SECTIONS = (ROD, CONTROL_PERIOD, LAWS, INNER, PHYSICAL, ALLOCATION)
