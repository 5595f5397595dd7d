"""Sensor model node: what a motion-capture system gives of the simulated arm (mocap.py's
MocapSensor on the simulator's true state), on the sensor's own clock and after its latency.

  sub  state    soft_arm_msgs/RodState        the simulator's true state (only the sim's: sources.py)
  pub  mocap    soft_arm_msgs/MocapMarkers    each sample, at the first state `latency` after it
  pub  events   soft_arm_msgs/SimEvent        rejected input
Parameters: mocap.* (mocap.py's MocapSettings, with their units and rules; read-only: the sensor
is built once, on the first state, whose grid it keeps); docs/parameters.md lists them. The
launcher starts it when the scenario says `mocap: {enabled: true}` (or `--set mocap.enabled=true`).
"""
from __future__ import annotations

import sys

import numpy as np
from soft_arm_common import names
from soft_arm_common.convert import InputError, check_grid, mocap_to_msg, pair, stamp_to_ns
from soft_arm_common.node import SoftArmNode
from soft_arm_common.spin import run_node
from soft_arm_msgs.msg import MocapMarkers, RodState

from .mocap import MOCAP, MOCAP_NODE_SECTIONS, MocapSensor, mocap_settings


class MocapNode(SoftArmNode):
    def __init__(self, **kwargs):
        super().__init__(names.MOCAP_NODE, MOCAP_NODE_SECTIONS, **kwargs)
        self.apply(self.configure({}))
        self.pub = self.publisher(MocapMarkers, names.MOCAP)
        self.lockstep_input(RodState, names.STATE, self._on_state, (names.SIM,))
        self.sensor = None   # built on the first state (its grid)
        self.clock_ns = 0

    def configure(self, overrides):
        return mocap_settings(self.values(MOCAP, overrides))

    def apply(self, settings):
        self.settings = settings

    def sim_time_ns(self) -> int:
        return self.clock_ns

    def _on_state(self, msg: RodState):
        t_ns = stamp_to_ns(msg.header.stamp)
        try:
            if self.sensor is None:
                s = np.asarray(msg.s, dtype=float)
                if s.size < 2 or not np.all(np.isfinite(s)) or np.any(np.diff(s) <= 0) or s[0] != 0.0:
                    raise InputError(f"RodState.s: {s.size} arc lengths from {s[0] if s.size else 'none'}: must "
                                     f"be at least 2, finite and increasing from 0")
                self.sensor = MocapSensor(self.settings, s)
            else:
                check_grid(msg, self.sensor.s_nodes)
            p = pair(msg, "p_y", "p_z", self.sensor.s_nodes.size)
        except InputError as e:
            self.reject(str(e), t_ns)
            return
        if t_ns < self.clock_ns:
            return   # a state offered again (the simulator's start-up retry): sampled already
        self.clock_ns = t_ns
        self.sensor.sample(t_ns * 1e-9, p)
        for sample in self.sensor.ready(t_ns * 1e-9):
            self.pub.publish(mocap_to_msg(MocapMarkers(), sample, sample.index, round(sample.t * 1e9)))


def main(argv=None):
    return run_node(MocapNode, argv)


if __name__ == "__main__":
    sys.exit(main())
