"""The graph's shared timing parameters: one declaration each, taken by the simulator's `sim:`
section and by the controller-side nodes (ROS-free).

    control_period [s]   the period of states, targets, commands and actuation (the paper's dt)
    marker_every   [-]   the shape markers' rate (the simulator's rod, the target node's target)
"""
from __future__ import annotations

from .schema import Param, Section

CONTROL_PERIOD_PARAM = Param("control_period", 0.005, "s", "period of states and actuation (the paper's dt)",
                             low=0.0, low_open=True)
# The controller-side nodes take the graph's control period at the top level.
CONTROL_PERIOD = Section("", (CONTROL_PERIOD_PARAM,), "The graph's control period")
# Both sources of markers (the sim: the rod; the target node: the desired shape) take this one.
MARKER_EVERY = Param("marker_every", 10, doc="publish the shape marker every this many steps (10: 20 Hz at 5 ms)",
                     integer=True, low=1, dynamic=True)
