"""Target node: publishes p*, p*_t, p*_tt on /soft_arm/target for every control step, so that the
target is recorded, and the desired shape as a marker. It follows sim time on /clock and runs one
step ahead (the target is a function of time only), which keeps it off the critical path of the
loop: when the clock reaches step k, the targets of k (if not sent yet) and k+1 go out.

  sub /clock            rosgraph_msgs/Clock       (sim time, one tick per control period)
  pub /soft_arm/target  soft_arm_msgs/Target
  pub /soft_arm/markers visualization_msgs/MarkerArray  (namespace "target", every marker_every steps)
Parameters: rod.*, control_period, marker_every, target.{type, curvature, u0, u1, frequency}.
"""
from __future__ import annotations

import sys

from rosgraph_msgs.msg import Clock
from soft_arm_msgs.msg import Target
from soft_arm_sim.counting import counted
from soft_arm_sim.grid import Grid
from soft_arm_sim.markers import target_markers
from soft_arm_sim.params import ParameterError
from soft_arm_sim.ros_convert import stamp_to_ns
from soft_arm_sim.ros_params import declare_group, read_group, validating_callback
from visualization_msgs.msg import MarkerArray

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
        self.declare_parameter("marker_every", 10)  # as the sim's, so both shapes show at 20 Hz
        self.grid = Grid(self.rod.length, self.rod.n_nodes)
        self.target = self._build({})
        self.marker_every = self._marker_every({})
        self.add_on_set_parameters_callback(validating_callback(self._build, self._apply))
        self.add_on_set_parameters_callback(validating_callback(self._marker_every, self._apply_marker_every))
        self.pub = counted(self, Target, "/soft_arm/target", RELIABLE)
        self.pub_markers = counted(self, MarkerArray, "/soft_arm/markers", RELIABLE)
        self.create_subscription(Clock, "/clock", self._on_clock, RELIABLE)
        self.next_step = 0
        self.dt_ns = round(self.control_period * 1e9)

    def _build(self, overrides):
        return build_target(_section(read_group(self, "target", TARGET_DEFAULTS, overrides)), self.rod)

    def _apply(self, target):
        self.target = target

    def _marker_every(self, overrides) -> int:
        v = overrides.get("marker_every", self.get_parameter("marker_every").value)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ParameterError(f"marker_every = {v!r}: must be an integer >= 1")
        return v

    def _apply_marker_every(self, v: int):
        self.marker_every = v

    def publish_step(self, k: int):
        sample = self.target(k * self.control_period)
        msg = target_to_msg(Target(), sample, self.grid.s_nodes, k, k * self.dt_ns)
        self.pub.publish(msg)
        if k % self.marker_every == 0:
            self.pub_markers.publish(target_markers(msg.header, sample.p))

    def _on_clock(self, msg: Clock):
        t_ns = stamp_to_ns(msg.clock)
        if t_ns % self.dt_ns:
            self.reject(f"Clock.clock = {t_ns} ns is not a whole number of control periods "
                        f"({self.control_period} s)", t_ns)
            return
        k = t_ns // self.dt_ns
        if k > self.next_step + 1:
            # The run jumped ahead (e.g. this node restarted mid-run): serve the present, not the past.
            self.next_step = k
        if k < self.next_step - 1:
            # A step offered again (the simulator re-offers it when a controller was missing, e.g.
            # restarted) or the clock went back: send its targets again and go on from there.
            self.publish_step(k)
            self.publish_step(k + 1)
            self.next_step = k + 2
            return
        while self.next_step <= k + 1:  # this step (if not sent yet) and the next one
            self.publish_step(self.next_step)
            self.next_step += 1


def main(argv=None):
    return spin(TargetNode, argv)


if __name__ == "__main__":
    sys.exit(main())
