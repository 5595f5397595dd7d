"""Outer-loop node: RodState + Target (same stamp) -> OuterLoopCommand (theta*, K_v, residual).

  sub state          soft_arm_msgs/RodState   (or state_estimate, StateEstimate: state_source)
  sub target         soft_arm_msgs/Target
  pub outer_command  soft_arm_msgs/OuterLoopCommand  (stamped with the state's stamp)
Parameters: rod.*, control_period, controller.outer.*, controller.filter.* (gains.py).
"""
from __future__ import annotations

import sys

from soft_arm_common import names
from soft_arm_common.convert import command_to_msg
from soft_arm_common.spin import run_node
from soft_arm_msgs.msg import OuterLoopCommand, RodState, Target

from .controller import OuterStage, controller_settings
from .controller_node import ControllerNode
from .gains import FILTER, LAWS, OUTER
from .node_sections import OUTER_NODE_SECTIONS, PHYSICAL_OUTER
from .outer_loop import text_on_change


class OuterLoopNode(ControllerNode):
    def __init__(self, **kwargs):
        super().__init__(names.OUTER_LOOP, OUTER_NODE_SECTIONS, **kwargs)
        self.stage = OuterStage.from_settings(self.rod, self.control_period, self.configure({}))
        self.pub = self.publisher(OuterLoopCommand, names.OUTER_COMMAND)
        self.status = None   # the last step's outer-loop status: its message goes out when it changes
        self.state_input(self._on_state)
        self.lockstep_input(Target, names.TARGET, self._on_target, (names.TARGET_NODE,))
        self.get_logger().info(f"outer loop '{type(self.stage.solver).__name__}' for N={self.rod.n_nodes}")

    def configure(self, overrides):
        return controller_settings({**self.values(LAWS, overrides), "outer": self.values(OUTER, overrides),
                                    "filter": self.values(FILTER, overrides),
                                    "physical": self.values(PHYSICAL_OUTER, overrides)})

    def apply(self, settings):
        self.stage.retune(settings)

    def _on_state(self, msg: RodState):
        self.on_pair_input(msg, "left", self.state_of)

    def _on_target(self, msg: Target):
        self.on_pair_input(msg, "right", self.target_of)

    def on_pair(self, stamp: int, step_state, target):
        step, state = step_state
        cmd = self.stage.step(state, target)
        text = text_on_change(cmd.result, self.status)
        self.status = cmd.result.status
        self.last_output = command_to_msg(OuterLoopCommand(), cmd, self.grid, step, stamp, text)
        self.pub.publish(self.last_output)


def main(argv=None):
    return run_node(OuterLoopNode, argv)


if __name__ == "__main__":
    sys.exit(main())
