"""The schema sections each controller-side node declares (ROS-free, so that the graph's
parameter file and docs/parameters.md are made without importing a node)."""
from __future__ import annotations

from soft_arm_common.schema import Param, Section
from soft_arm_common.sources import SOURCES
from soft_arm_common.timing import (
                                   ACTUATOR_DEAD_TIME_PARAM,
                                   ACTUATOR_SLEW_PARAM,
                                   ACTUATOR_TAU_PARAM,
                                   CFL_PARAM,
                                   CONTROL_PERIOD,
                                   INITIAL_PARAM,
                                   INTEGRATOR_PARAM,
                                   MARKER_EVERY,
                                   SUBSTEPS_PARAM,
)
from soft_arm_model.chambers import GEOMETRY_FIELDS
from soft_arm_model.rod_params import ROD

from .allocation import ALLOCATION
from .gains import FILTER, INNER, LAWS, OUTER
from .physical import PHYSICAL
from .targets import TARGET

# A pressure_program target is the simulator's response: the target node steps its own copy of the
# arm as the simulator does (its sub-steps, lag, dead time, valves' slew limit and initial state).
RESPONSE = Section("sim", (SUBSTEPS_PARAM, CFL_PARAM, INTEGRATOR_PARAM, ACTUATOR_TAU_PARAM, ACTUATOR_DEAD_TIME_PARAM,
                           ACTUATOR_SLEW_PARAM),
                   "The simulator's stepping, for a pressure_program target (the arm's response)")
TARGET_OWN = Section("", (MARKER_EVERY, INITIAL_PARAM), "The target node's marker rate (as the simulator's) and, "
                     "for a pressure_program target, the arm's initial state (as the simulator's)")
# Each node declares only what it applies (a test sets every parameter at run time):
# - the target node takes the true arm (the scenario's rod) and the chambers' geometry, which the
#   pressure_* targets are made of (not the allocation's settings, which shape no target);
# - the controllers take the controller's own rod model (the scenario's rod with controller.model);
#   of the physical law, the outer loop applies the ramp (and its rates) and the n_c* design, the
#   inner loop the rest and reads axial too (anti_windup: auto acts with the axial design).
CHAMBERS = ALLOCATION.only(GEOMETRY_FIELDS,
                           "The chambers a pressure_* target is made of (allocation's geometry)")
PHYSICAL_OUTER = PHYSICAL.only(("ramp", "ramp_rates", "axial"),
                               "The physical law's theta* ramp and n_c* design (physical.py)")
PHYSICAL_INNER = PHYSICAL.only(tuple(n for n in PHYSICAL.names() if n not in ("ramp", "ramp_rates")),
                               "The physical law's inner loop (physical.py)")
# Where the outer and inner loops read the arm's state (Step 18): the simulator's true state, or the
# estimator's estimate (the graph sets it from estimation.enabled and estimation.feedback).
STATE_SOURCES = {"sim": "state", "estimator": "state_estimate"}
STATE_INPUT = Section("", (
    Param("state_source", "sim", doc="sim: the simulator's true state (state); estimator: the estimator's "
          "estimate (state_estimate, soft_arm_msgs/StateEstimate)", choices=tuple(STATE_SOURCES)),
), "Which state the controllers read (the graph sets it from the scenario's estimation: section)")
TARGET_NODE_SECTIONS = (ROD, CONTROL_PERIOD, TARGET, TARGET_OWN, RESPONSE, CHAMBERS, SOURCES)
OUTER_NODE_SECTIONS = (ROD, CONTROL_PERIOD, LAWS, OUTER, FILTER, PHYSICAL_OUTER, SOURCES, STATE_INPUT)
INNER_NODE_SECTIONS = (ROD, CONTROL_PERIOD, LAWS, INNER, PHYSICAL_INNER, ALLOCATION, SOURCES,
                       STATE_INPUT)
