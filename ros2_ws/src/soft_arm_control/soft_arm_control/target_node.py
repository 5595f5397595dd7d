"""Target node: publishes p*, p*_t, p*_tt for every control step, so that the target is recorded,
and the desired shape as a marker. It follows sim time on /clock and runs one step ahead (the
target is a function of time only), which keeps it off the critical path of the loop: when the
clock reaches step k, the targets of k (if not sent yet) and k+1 go out. A clock that jumps ahead
once the run is under way is refused with an event (the simulator's clock moves one period at a
time), so a stranger's /clock cannot fill the bag with future targets.

  sub /clock   rosgraph_msgs/Clock              sim time, one tick per control period
  pub target   soft_arm_msgs/Target
  pub markers  visualization_msgs/MarkerArray   namespace "target", every marker_every steps
Parameters: rod.*, control_period, target.* (targets.py), marker_every, and for a pressure_program
(the arm's response, which it computes as the simulator would) initial and sim.substeps, cfl, actuator_tau.
"""
from __future__ import annotations

import sys

from rosgraph_msgs.msg import Clock
from soft_arm_common import names
from soft_arm_common.convert import stamp_to_ns, target_to_msg
from soft_arm_common.markers import target_markers
from soft_arm_common.spin import run_node
from soft_arm_model.rod_params import ROD
from soft_arm_msgs.msg import Target
from visualization_msgs.msg import MarkerArray

from .allocation import geometry_from_section
from .controller_node import ControllerNode
from .node_sections import CHAMBERS, RESPONSE, TARGET_NODE_SECTIONS, TARGET_OWN
from .targets import TARGET, build_target, target_of_type


class TargetNode(ControllerNode):
    def __init__(self, **kwargs):
        super().__init__(names.TARGET_NODE, TARGET_NODE_SECTIONS, **kwargs)
        self.apply(self.configure({}))
        self.pub = self.publisher(Target, names.TARGET)
        self.pub_markers = self.publisher(MarkerArray, names.MARKERS)
        self.lockstep_input(Clock, names.CLOCK, self._on_clock, (names.SIM,))
        self.next_step = 0
        self.clock_ns = 0   # the newest sim time seen on /clock [ns]

    def configure(self, overrides):
        geometry = geometry_from_section(self.values(CHAMBERS, overrides), self.rod.length)
        own = TARGET_OWN.check(self.values(TARGET_OWN, overrides))
        values = target_of_type(self.values(TARGET, overrides))
        response = None
        if values["type"] == "pressure_program":   # the arm's response: the simulator's, as the sim steps it
            from soft_arm_sim.config import sim_config_from_dicts
            from soft_arm_sim.response import OpenLoopResponse

            sim = {**self.values(RESPONSE, overrides), "control_period": self.control_period}
            config = sim_config_from_dicts(self.values(ROD), sim, self.values(CHAMBERS, overrides))
            response = OpenLoopResponse(config, own["initial"])
        return build_target(values, self.rod, geometry, response), own["marker_every"]

    def apply(self, configured):
        self.target, self.marker_every = configured

    def sim_time_ns(self) -> int:
        """The newest sim time on /clock (a change applies to targets sent after it: from 2 steps on)."""
        return self.clock_ns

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
        self.clock_ns = max(self.clock_ns, t_ns)
        if k > self.next_step + 1:
            if self.next_step > 0:
                # The graph's clock moves one control period at a time: a jump ahead once the run is
                # under way is not the simulator's (e.g. a stranger's /clock) and gets no targets.
                self.reject(f"Clock.clock = {t_ns} ns jumps {k - self.next_step + 1} steps ahead of the run "
                            f"(step {self.next_step - 1} served last); no targets sent for it", t_ns)
                return
            # This node started mid-run (e.g. restarted): serve the present, not the past.
            self.next_step = k
        if k < self.next_step - 1:
            # A step offered again (the simulator re-offers it when a controller was missing, e.g.
            # restarted) or a clock that went back: send its targets again; the run goes on from
            # the newest step served.
            self.publish_step(k)
            self.publish_step(k + 1)
            return
        while self.next_step <= k + 1:  # this step (if not sent yet) and the next one
            self.publish_step(self.next_step)
            self.next_step += 1


def main(argv=None):
    return run_node(TargetNode, argv)


if __name__ == "__main__":
    sys.exit(main())
