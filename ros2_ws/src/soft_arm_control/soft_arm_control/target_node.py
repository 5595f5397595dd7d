"""Target node: publishes p*, p*_t, p*_tt on /soft_arm/target for every control step, so that the
target is recorded. In lockstep it runs one step ahead of the state it sees (the target is a
function of time only), which keeps it off the critical path of the loop.

  sub /soft_arm/state   soft_arm_msgs/RodState   (to follow the steps)
  pub /soft_arm/target  soft_arm_msgs/Target
Parameters: rod.*, control_period, target.{type, curvature, u0, u1, frequency}.
"""
from __future__ import annotations

import sys

from soft_arm_msgs.msg import RodState, Target
from soft_arm_sim.counting import counted
from soft_arm_sim.grid import Grid
from soft_arm_sim.ros_convert import stamp_to_ns
from soft_arm_sim.ros_params import declare_group, read_group, validating_callback

from .node_common import RELIABLE, ControllerNode, spin
from .ros_convert import target_to_msg
from .setup_from_scenario import build_target

TARGET_DEFAULTS = {"type": "static_shape", "curvature": 2.0, "u0": 2.0, "u1": 1.0, "frequency": 0.2}


def _section(d: dict) -> dict:
    keys = {"static_shape": ("type", "curvature"), "arc_sweep": ("type", "u0", "u1", "frequency")}
    return {k: d[k] for k in keys.get(d["type"], d)}


class TargetNode(ControllerNode):
    def __init__(self, **kwargs):
        super().__init__("soft_arm_target", **kwargs)
        declare_group(self, "target", TARGET_DEFAULTS)
        self.grid = Grid(self.rod.length, self.rod.n_nodes)
        self.target = self._build({})
        self.add_on_set_parameters_callback(validating_callback(self._build, self._apply))
        self.pub = counted(self, Target, "/soft_arm/target", RELIABLE)
        self.create_subscription(RodState, "/soft_arm/state", self._on_state, RELIABLE)
        self.next_step = 0
        self.dt_ns = round(self.control_period * 1e9)

    def _build(self, overrides):
        return build_target(_section(read_group(self, "target", TARGET_DEFAULTS, overrides)), self.rod)

    def _apply(self, target):
        self.target = target

    def publish_step(self, k: int):
        msg = target_to_msg(Target(), self.target(k * self.control_period), self.grid.s_nodes, k, k * self.dt_ns)
        self.pub.publish(msg)

    def _on_state(self, msg: RodState):
        k = int(msg.step)
        if not self.step_matches(msg, stamp_to_ns(msg.header.stamp)):
            return
        if k > self.next_step + 1:
            # The run jumped ahead (e.g. this node restarted mid-run): serve the present, not the past.
            self.next_step = k
        if k < self.next_step - 1:
            # A state offered again (the simulator re-offers it when a controller was missing, e.g.
            # restarted): send its target again for whoever joined since.
            self.publish_step(k)
            self.publish_step(k + 1)
            return
        while self.next_step <= k + 1:  # this step (if not sent yet) and the next one
            self.publish_step(self.next_step)
            self.next_step += 1


def main(argv=None):
    return spin(TargetNode, argv)


if __name__ == "__main__":
    sys.exit(main())
