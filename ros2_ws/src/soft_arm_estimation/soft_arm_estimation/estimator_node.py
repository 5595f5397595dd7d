"""Estimator node: the arm's state from the sensor model's markers, one estimate per control step.

  sub  /clock          rosgraph_msgs/Clock            the sim's control steps (only the sim's)
  sub  mocap           soft_arm_msgs/MocapMarkers     the samples (only the sensor model's)
  sub  actuation       soft_arm_msgs/Actuation        the commands sent (only the inner loop's): the
                                                      Cosserat EKF's model is driven by them
  pub  state_estimate  soft_arm_msgs/StateEstimate    the estimate for each step, predicted to its time (the
                                                      controllers' state with estimation.feedback)
  pub  events          soft_arm_msgs/SimEvent         rejected input, samples that did not come
Lockstep: the sensor's clock (soft_arm_sim.mocap.SampleClock, from the mocap.* parameters) says
which samples are delivered by step k, and the estimate of step k waits for exactly those, so the
same run gives the same estimates whatever the order in which /clock and the markers arrive; a
sample that does not come within estimation.wait [s] of wall time is given up, with an event. The
Cosserat EKF's estimate of step k waits likewise for the commands of the steps before k.
Parameters: rod.* (the controller's model), control_period, mocap.*, estimation.*,
estimation.shape_fit.*, estimation.cosserat_ekf.*, sim.* (the model's stepping), initial.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from rosgraph_msgs.msg import Clock
from soft_arm_common import names
from soft_arm_common.convert import InputError, actuation_fields, mocap_fields, stamp_to_ns, state_to_msg
from soft_arm_common.node import SoftArmNode
from soft_arm_common.spin import run_node
from soft_arm_common.timing import CONTROL_PERIOD
from soft_arm_control.node_sections import RESPONSE
from soft_arm_model.grid import Grid
from soft_arm_model.rod_params import ROD, rod_from_dict
from soft_arm_msgs.msg import Actuation, MocapMarkers, SimEvent, StateEstimate
from soft_arm_sim.mocap import MOCAP, SampleClock, mocap_settings

from .cosserat_ekf import COSSERAT_EKF, model_simulator
from .estimator import ESTIMATION, estimation_settings, estimator_of
from .node_sections import ESTIMATOR_NODE_SECTIONS, ESTIMATOR_OWN
from .shape_fit import SHAPE_FIT


class EstimatorNode(SoftArmNode):
    def __init__(self, **kwargs):
        super().__init__(names.ESTIMATOR_NODE, ESTIMATOR_NODE_SECTIONS, **kwargs)
        rod = rod_from_dict(self.values(ROD))
        self.grid = Grid(rod.length, rod.n_nodes)
        period = CONTROL_PERIOD.check(self.values(CONTROL_PERIOD))["control_period"]
        self.dt_ns = round(period * 1e9)
        sensor = mocap_settings(self.values(MOCAP))
        self.s_markers = sensor.marker_arc_lengths(rod.length)
        subs = {"shape_fit": self.values(SHAPE_FIT), "cosserat_ekf": self.values(COSSERAT_EKF)}
        own = estimation_settings({**self.values(ESTIMATION), **subs})
        self.method, self.wait = own["method"], own["wait"]
        model = None
        if self.method == "cosserat_ekf":
            model = model_simulator(self.values(ROD), period, self.values(RESPONSE),
                                    self.values(ESTIMATOR_OWN)["initial"])
        self.estimator = estimator_of(self.method, subs, self.grid.s_nodes, self.s_markers, model)
        self.needs_commands = getattr(self.estimator, "needs_commands", False)
        self.commanded = -1   # the last step whose command came (in step order)
        self.commands: dict[int, tuple] = {}
        self.schedule = SampleClock(sensor.rate, sensor.latency)
        self.expected: list[tuple[int, float]] = []   # (index, t taken) of samples not used yet
        self.samples: dict[int, tuple] = {}           # index -> (t, p, visible, noise), received
        self.ticks: list[tuple[int, float]] = []      # (t_ns, wall time it came) of steps to serve
        self.clock_ns, self.newest_sample, self.resets = -1, None, 0
        self.last_ns, self.last_msg = -1, None   # the last estimate published
        self.pub = self.publisher(StateEstimate, names.STATE_ESTIMATE)
        self.lockstep_input(Clock, names.CLOCK, self._on_clock, (names.SIM,))
        self.lockstep_input(MocapMarkers, names.MOCAP, self._on_mocap, (names.MOCAP_NODE,))
        self.lockstep_input(Actuation, names.ACTUATION, self._on_actuation, (names.INNER_LOOP,))
        self.create_timer(0.1, self._serve)

    def sim_time_ns(self) -> int:
        return max(self.clock_ns, 0)

    def _on_clock(self, msg: Clock):
        t_ns = stamp_to_ns(msg.clock)
        if t_ns <= self.clock_ns:
            # A step offered again (the simulator's start-up retry, or its pause policy after a
            # timeout): its estimate, if made, goes out again (a controller may have missed it).
            if t_ns == self.clock_ns and self.last_ns == t_ns:
                self.pub.publish(self.last_msg)
            return
        self.clock_ns = t_ns
        index = self.schedule.take(t_ns * 1e-9)
        if index is not None:
            self.expected.append((index, t_ns * 1e-9))
        self.ticks.append((t_ns, time.monotonic()))
        self._serve()

    def _on_mocap(self, msg: MocapMarkers):
        t_ns = stamp_to_ns(msg.header.stamp)
        try:
            s, p, visible, noise, _ = mocap_fields(msg)
            if s.shape != self.s_markers.shape or np.abs(s - self.s_markers).max() > 1e-9:
                raise InputError(f"MocapMarkers.s: markers at {np.round(s, 6).tolist()} m, not the sensor's "
                                 f"{np.round(self.s_markers, 6).tolist()} m (mocap.*)")
            if self.clock_ns >= 0 and t_ns > self.clock_ns:
                raise InputError(f"MocapMarkers.header.stamp = {t_ns} ns: ahead of sim time ({self.clock_ns} ns)")
        except InputError as e:
            self.reject(str(e), t_ns)
            return
        self.samples[int(msg.sample)] = (t_ns * 1e-9, p, visible, noise)
        self._serve()

    def _on_actuation(self, msg: Actuation):
        if not self.needs_commands:
            return
        t_ns = stamp_to_ns(msg.header.stamp)
        try:
            step = int(msg.step)
            if step * self.dt_ns != t_ns:
                raise InputError(f"Actuation.step = {step} does not match its stamp {t_ns} ns")
            m_c, n_c = actuation_fields(msg, self.grid.n_nodes)
        except InputError as e:
            self.reject(str(e), t_ns)
            return
        if step in self.commands or step <= self.commanded:
            return   # the same step's command again (a repeated state answered again)
        self.commands[step] = (m_c, n_c)
        while self.commanded + 1 in self.commands:
            self.commanded += 1
            self.estimator.apply(self.commanded, *self.commands.pop(self.commanded))
        self._serve()

    def _serve(self):
        """Estimate every step whose delivered samples have all come (or were waited for too long)."""
        while self.ticks:
            t_ns, since = self.ticks[0]
            due = [(i, ts) for i, ts in self.expected if self.schedule.delivered(ts, t_ns * 1e-9)]
            missing = [i for i, _ in due if i not in self.samples]
            behind = self.needs_commands and self.commanded < t_ns // self.dt_ns - 1
            if (missing or behind) and time.monotonic() - since < self.wait:
                return
            if behind:
                self.event(SimEvent.WARN, "commands_missing", f"the commands up to step {t_ns // self.dt_ns - 1} "
                           f"did not come within estimation.wait = {self.wait} s (the last: step "
                           f"{self.commanded}); step at {t_ns} ns estimated without them", t_ns)
            if missing:
                self.event(SimEvent.WARN, "samples_missing", f"samples {missing} of the sensor's clock did not "
                           f"come within estimation.wait = {self.wait} s; step at {t_ns} ns estimated without them",
                           t_ns)
            for i, _ in due:
                if i in self.samples:
                    t, p, visible, noise = self.samples.pop(i)
                    self.estimator.update(t, p, visible, noise)
                    self.newest_sample = t
            self.expected = self.expected[len(due):]
            self.ticks.pop(0)
            self.publish(t_ns)

    def publish(self, t_ns: int):
        e = self.estimator.estimate(t_ns * 1e-9)
        resets = getattr(self.estimator, "resets", 0)
        if resets > self.resets:   # the EKF's model blew up: it started again (CosseratEKF.reset)
            self.resets = resets
            self.event(SimEvent.WARN, "estimator_reset", f"the estimator's model blew up; the filter started "
                       f"again from its initial state at step {t_ns // self.dt_ns} ({resets} so far)", t_ns)
        msg = StateEstimate(method=self.method, tip_std=e.tip_std, samples=self.estimator.updates,
                            skipped=self.estimator.skipped)
        msg.sample_age = math.nan if self.newest_sample is None else t_ns * 1e-9 - self.newest_sample
        state_to_msg(msg.state, e, self.grid, t_ns // self.dt_ns, t_ns)
        self.last_ns, self.last_msg = t_ns, msg
        self.pub.publish(msg)


def main(argv=None):
    return run_node(EstimatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
