"""Outer-loop node: RodState + Target (same stamp) -> OuterLoopCommand (theta*, K_v, residual).

  sub /soft_arm/state    soft_arm_msgs/RodState
  sub /soft_arm/target   soft_arm_msgs/Target
  pub /soft_arm/outer_command  soft_arm_msgs/OuterLoopCommand  (stamped with the state's stamp)
Parameters: rod.*, control_period, controller.outer.* (OuterLoopGains, solver, baseline_max_nfev),
controller.filter.bandwidth.
"""
from __future__ import annotations

import sys

from soft_arm_msgs.msg import OuterLoopCommand, RodState, Target
from soft_arm_sim.counting import counted
from soft_arm_sim.grid import Grid
from soft_arm_sim.ros_convert import msg_to_state
from soft_arm_sim.ros_params import declare_group, read_group, validating_callback

from .controller import OuterStage
from .gains import FilterParams, OuterLoopGains
from .matching import StampMatcher
from .node_common import RELIABLE, ControllerNode, dataclass_defaults, spin
from .ros_convert import command_to_msg, msg_to_target
from .setup_from_scenario import controller_settings

OUTER_DEFAULTS = {**dataclass_defaults(OuterLoopGains), "solver": "sweep", "baseline_max_nfev": 30}
FILTER_DEFAULTS = dataclass_defaults(FilterParams)


class OuterLoopNode(ControllerNode):
    def __init__(self, **kwargs):
        super().__init__("soft_arm_outer_loop", **kwargs)
        declare_group(self, "controller.outer", OUTER_DEFAULTS)
        declare_group(self, "controller.filter", FILTER_DEFAULTS)
        self.settings = self._settings({})
        self.grid = Grid(self.rod.length, self.rod.n_nodes)
        self.stage = OuterStage(self.rod, self.control_period, self.settings.outer, self.settings.filter,
                                self.settings.solver, self.settings.baseline_max_nfev)
        self.add_on_set_parameters_callback(validating_callback(self._settings, self._apply))
        self.matcher = StampMatcher()
        self.pub = counted(self, OuterLoopCommand, "/soft_arm/outer_command", RELIABLE)
        self.create_subscription(RodState, "/soft_arm/state", self._on_state, RELIABLE)
        self.create_subscription(Target, "/soft_arm/target", self._on_target, RELIABLE)
        self.get_logger().info(f"outer loop '{self.settings.solver}' for N={self.rod.n_nodes}")

    def _settings(self, overrides):
        outer = read_group(self, "controller.outer", OUTER_DEFAULTS, overrides)
        filt = read_group(self, "controller.filter", FILTER_DEFAULTS, overrides)
        return controller_settings({"outer": outer, "filter": filt})

    def _apply(self, settings):
        reason = None
        if settings.solver != self.settings.solver:
            reason = "controller.outer.solver is fixed once the node runs"
        if reason is None:
            self.settings = settings
            self.stage.solver.gains = settings.outer  # gains apply from the next step
        return reason

    def _on_state(self, msg: RodState):
        self.on_pair_input(msg, "left", lambda m: (m.step, msg_to_state(m, self.rod.n_nodes)))

    def _on_target(self, msg: Target):
        self.on_pair_input(msg, "right", lambda m: msg_to_target(m, self.rod.n_nodes))

    def on_pair(self, stamp: int, step_state, target):
        step, state = step_state
        cmd = self.stage.step(state, target)
        self.last_output = command_to_msg(OuterLoopCommand(), cmd, self.grid, step, stamp)
        self.pub.publish(self.last_output)


def main(argv=None):
    return spin(OuterLoopNode, argv)


if __name__ == "__main__":
    sys.exit(main())
