"""The graph's shared timing parameters: one declaration each, taken by the simulator's `sim:`
section and by the controller-side nodes (ROS-free).

    control_period [s]   the period of states, targets, commands and actuation (the paper's dt)
    marker_every   [-]   the shape markers' rate (the simulator's rod, the target node's target)
    substeps, cfl, actuator_tau, actuator_dead_time, actuator_slew, initial
                         how the simulator steps the arm and from where: the sim's, and the target
                         node's for a pressure_program (the arm's response)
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
# The simulator's stepping, lag and initial state (soft_arm_sim: config.SIM, lockstep.LOCKSTEP), which
# the target node takes too: a pressure_program target is the simulator's response (targets.py).
SUBSTEPS_PARAM = Param("substeps", "auto", doc="sub-steps per control period (auto: Verlet's from the stability "
                       "limit, sdirk2's from the bending motion)", either=("auto",), integer=True, low=1)
INTEGRATOR_PARAM = Param("integrator", "verlet", doc="verlet: explicit velocity Verlet (sub-steps set by the stability "
                         "limit); sdirk2: the stiff stepper, L-stable, second order (sub-steps set by the bending "
                         "motion; soft_arm_sim/implicit.py)", choices=("verlet", "sdirk2"))
CFL_PARAM = Param("cfl", 0.8, "-", "safety factor on the stability limit (substeps auto)", low=0.0, low_open=True,
                  high=1.0)
ACTUATOR_TAU_PARAM = Param("actuator_tau", 0.03, "s", "first-order lag of every chamber's pressure (actuator.py); "
                           "0: ideal", low=0.0)
ACTUATOR_DEAD_TIME_PARAM = Param("actuator_dead_time", 0.0, "s", "valve dead time: each command reaches the "
                                 "chambers (their lag) this long after it is sent (actuator.py); 0: none", low=0.0,
                                 high=1.0)
ACTUATOR_SLEW_PARAM = Param("actuator_slew", 0.0, "Pa/s", "valve slew limit: each control period, every chamber's "
                             "pressure command moves at most actuator_slew * control_period toward the one sent "
                             "(actuator.py; needs the chambers: an allocation: section); 0: none", low=0.0)
INITIAL_PARAM = Param("initial", "straight", doc="straight (paper eq. (IC)) or static (equilibrium under gravity)",
                      choices=("straight", "static"))
