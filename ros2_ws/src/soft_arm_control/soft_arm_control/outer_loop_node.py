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
from soft_arm_sim.ros_convert import InputError, msg_to_state, stamp_to_ns
from soft_arm_sim.ros_params import declare_group, read_group, validating_callback

from .controller import OuterStage
from .gains import FilterParams, OuterLoopGains
from .matching import StampMatcher
from .node_common import RELIABLE, ControllerNode, dataclass_defaults, spin
from .ros_convert import check_grid, command_to_msg, msg_to_target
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
        stamp = stamp_to_ns(msg.header.stamp)
        if not self.step_matches(msg, stamp) or not self.fresh(stamp, "RodState"):
            return
        try:
            check_grid(msg, self.grid.s_nodes)
            state = msg_to_state(msg, self.rod.n_nodes)
        except InputError as e:
            self.reject(str(e), stamp)
            return
        self.matcher.put_left(stamp, (msg.step, state))
        self._try(stamp)

    def _on_target(self, msg: Target):
        stamp = stamp_to_ns(msg.header.stamp)
        try:
            check_grid(msg, self.grid.s_nodes)
            target = msg_to_target(msg, self.rod.n_nodes)
        except InputError as e:
            self.reject(str(e), stamp)
            return
        self.matcher.put_right(stamp, target)
        self._try(stamp)

    def _try(self, stamp: int):
        pair = self.matcher.pop_pair(stamp)
        if pair is None:
            return
        (step, state), target = pair
        self.last_stamp = stamp
        cmd = self.stage.step(state, target)
        self.last_output = command_to_msg(OuterLoopCommand(), cmd, self.grid, step, stamp)
        self.pub.publish(self.last_output)


def main(argv=None):
    return spin(OuterLoopNode, argv)


if __name__ == "__main__":
    sys.exit(main())
