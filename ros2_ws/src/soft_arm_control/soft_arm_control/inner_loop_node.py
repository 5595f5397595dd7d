"""Inner-loop node: RodState + OuterLoopCommand (same stamp) -> Actuation (m_c, eq. (m_c), and
chamber pressures when allocation is enabled).

  sub state          soft_arm_msgs/RodState   (or state_estimate, StateEstimate: state_source)
  sub outer_command  soft_arm_msgs/OuterLoopCommand
  pub actuation      soft_arm_msgs/Actuation  (stamped with the state's stamp)
Parameters: rod.*, control_period, controller.inner.* (gains.py), allocation.* (allocation.py).
"""
from __future__ import annotations

import sys

from soft_arm_common import names
from soft_arm_common.convert import InputError, actuation_to_msg, command_n_c
from soft_arm_common.spin import run_node
from soft_arm_msgs.msg import Actuation, OuterLoopCommand, RodState

from .allocation import ALLOCATION, allocation_geometry
from .controller import AXIAL_NEEDS_DESIGN, InnerStage, OuterCommand, controller_settings
from .controller_node import ControllerNode
from .gains import INNER, LAWS
from .node_sections import INNER_NODE_SECTIONS, PHYSICAL_INNER


class InnerLoopNode(ControllerNode):
    def __init__(self, **kwargs):
        super().__init__(names.INNER_LOOP, INNER_NODE_SECTIONS, **kwargs)
        self.apply(self.configure({}))
        self.pub = self.publisher(Actuation, names.ACTUATION)
        self.state_input(self._on_state)
        self.lockstep_input(OuterLoopCommand, names.OUTER_COMMAND, self._on_command, (names.OUTER_LOOP,))

    def configure(self, overrides):
        settings = controller_settings({**self.values(LAWS, overrides), "inner": self.values(INNER, overrides),
                                        "physical": self.values(PHYSICAL_INNER, overrides)})
        geometry = allocation_geometry(self.values(ALLOCATION, overrides), self.rod.length)
        return InnerStage.from_settings(self.rod, self.control_period, settings, geometry)

    def apply(self, stage: InnerStage):
        self.stage = stage.keep_learnt(getattr(self, "stage", None))

    def _on_state(self, msg: RodState):
        self.on_pair_input(msg, "left", self.state_of)

    def _on_command(self, msg: OuterLoopCommand):
        self.on_pair_input(msg, "right", self.outer_command)

    def outer_command(self, msg: OuterLoopCommand) -> OuterCommand:
        n_c_star = command_n_c(msg, self.rod.n_nodes)
        if n_c_star is not None and not self.stage.takes_n_c:
            raise InputError(f"OuterLoopCommand.n_c_star: given (solver {msg.solver!r}), but {AXIAL_NEEDS_DESIGN}")
        return OuterCommand(None, *self.command_of(msg), n_c_star)

    def on_pair(self, stamp: int, step_state, command):
        step, state = step_state
        self.last_output = actuation_to_msg(Actuation(), self.stage.step(state, command), self.grid, step, stamp)
        self.pub.publish(self.last_output)


def main(argv=None):
    return run_node(InnerLoopNode, argv)


if __name__ == "__main__":
    sys.exit(main())
