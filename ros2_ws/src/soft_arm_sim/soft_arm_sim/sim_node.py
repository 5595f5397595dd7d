"""Simulator node: the rod core (stepper.Simulator) run by the lockstep driver (lockstep.py),
publishing its state in sim time.

  pub  clock        rosgraph_msgs/Clock             sim time, one tick per control period
  pub  state        soft_arm_msgs/RodState          every control period
  pub  markers      visualization_msgs/MarkerArray  the rod every `marker_every` steps
  pub  events       soft_arm_msgs/SimEvent          rejected inputs, timeouts, blow-up, end of run
  sub  actuation    soft_arm_msgs/Actuation         m_c (and n_c) for the stamped state
Parameters: rod.*, sim.* (config.py), the chambers the valves' slew limit acts on (allocation.*:
config.VALVES, read with sim.actuator_slew > 0) and the node's own (lockstep.LOCKSTEP);
docs/parameters.md lists them all.
"""
from __future__ import annotations

import sys
import time

from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from soft_arm_common import names
from soft_arm_common.convert import InputError, actuation_fields, set_time, stamp_to_ns, state_to_msg
from soft_arm_common.errors import ParameterError
from soft_arm_common.markers import rod_markers
from soft_arm_common.node import SoftArmNode
from soft_arm_common.sources import subscriber_nodes
from soft_arm_common.spin import run_node
from soft_arm_model.rod_params import ROD
from soft_arm_msgs.msg import Actuation, RodState, SimEvent
from visualization_msgs.msg import MarkerArray

from .config import SIM, VALVES, sim_config_from_dicts
from .lockstep import LOCKSTEP, SIM_NODE_SECTIONS, LockstepDriver, Timing
from .safety import SAFETY, Envelope
from .stepper import Simulator

LEVELS = {"info": SimEvent.INFO, "warn": SimEvent.WARN, "error": SimEvent.ERROR}


class SimNode(SoftArmNode):
    def __init__(self, **kwargs):
        super().__init__(names.SIM, SIM_NODE_SECTIONS, **kwargs)
        config, timing, node, envelope = self.configure({})
        sim = Simulator.from_config(config, node["initial"])
        self.driver = LockstepDriver(sim, config, self, timing, envelope=envelope)
        self.apply((config, timing, node, envelope))
        self.done = Future()  # completes when the run is over
        self._state_msg = RodState()
        self.pub_state = self.publisher(RodState, names.STATE)
        self.pub_clock = self.publisher(Clock, names.CLOCK)
        self.pub_markers = self.publisher(MarkerArray, names.MARKERS)
        self.lockstep_input(Actuation, names.ACTUATION, self._on_actuation, (names.INNER_LOOP,))
        self._start_timer = self.create_timer(0.05, self._try_start)
        self._rt_timer = None
        self.create_timer(0.05, self.driver.watchdog)
        self.get_logger().info(
            f"rod '{config.rod.name}' N={config.rod.n_nodes}, control_period={config.control_period} s, "
            f"integrator={sim.integrator}, substeps={sim.substeps} (Verlet's stability limit {sim.dt_limit:.3e} s), "
            f"mode={config.mode}")

    def configure(self, overrides):
        config = sim_config_from_dicts(self.values(ROD, overrides), self.values(SIM, overrides),
                                       self.values(VALVES, overrides))
        started = getattr(self, "driver", None)
        if started is not None and started.config.duration > 0 and not config.duration > 0:
            raise ParameterError(f"sim.duration = {config.duration!r}: this run was started with a finite duration "
                                 f"({started.config.duration:g} s); at run time it takes a finite duration > 0 [s]")
        node = LOCKSTEP.check(self.values(LOCKSTEP, overrides))
        return config, Timing.of(node), node, Envelope.of(self.values(SAFETY, overrides), config.rod)

    def apply(self, configured):
        self.driver.config, self.driver.timing, self.node_params, self.driver.envelope = configured

    def sim_time_ns(self) -> int:
        return self.driver.stamp_ns()

    def _try_start(self):
        ready = all(subscriber_nodes(self, self.resolve_topic_name(topic)) >= int(subs)
                    and self.count_publishers(topic) >= int(pubs)
                    for topic, subs, pubs in (w.rsplit(":", 2) for w in self.node_params["wait_for"]))
        if self.driver.try_start(ready):
            self._start_timer.cancel()
            if not self.driver.lockstep:
                cfg = self.driver.config
                self._rt_timer = self.create_timer(cfg.control_period / cfg.rate_factor, self.driver.realtime_tick)

    def _on_actuation(self, msg: Actuation):
        if self.driver.finished:
            return
        try:
            m_c, n_c = actuation_fields(msg, self.driver.sim.params.n_nodes)
            pressures = None
            if len(msg.pressures):
                self.driver.envelope.check_pressures(msg.pressures)
                pressures = msg.pressures
            refused = self.driver.on_actuation(int(msg.step), stamp_to_ns(msg.header.stamp), m_c, n_c, pressures)
        except InputError as e:
            refused = str(e)
        if refused:
            self.reject(refused, self.driver.stamp_ns())

    # --- the driver's outputs -------------------------------------------------------------------
    def offer(self, step: int, republish: bool):
        sim, t_ns = self.driver.sim, self.driver.stamp_ns(step)
        msg = state_to_msg(self._state_msg, sim.state, sim.rod.grid, step, t_ns, energy=sim.energy()["total"])
        self.pub_state.publish(msg)  # first: the loop waits for it, nothing waits for the clock
        clock = Clock()
        set_time(clock.clock, t_ns)
        self.pub_clock.publish(clock)
        if not republish and step % self.node_params["marker_every"] == 0:
            self.pub_markers.publish(rod_markers(msg.header, sim.state.p))

    def record(self, level: str, code: str, text: str):
        self.event(LEVELS[level], code, text, self.driver.stamp_ns())

    def log(self, level: str, text: str):
        logger = self.get_logger()  # one call site per severity: rclpy refuses to change it at one site
        if level == "error":
            logger.error(text)
        elif level == "warn":
            logger.warning(text)
        else:
            logger.info(text)

    def finish(self):
        self.heartbeat.finish()   # the run is over: not a stall while the node shuts down
        if self._rt_timer is not None:
            self._rt_timer.cancel()
        if not self.done.done():
            self.done.set_result(self.driver.step)

    # --- end of the process (spin.run_node) -----------------------------------------------------
    @property
    def exit_code(self) -> int:
        return self.driver.exit_code

    def report(self) -> dict:
        return {**super().report(), "run": self.driver.summary()}

    def on_stopped(self, _executor, why: str):
        if why == "done":
            time.sleep(0.5)  # let DDS deliver the last messages before the participant goes


def main(argv=None):
    return run_node(SimNode, argv)


if __name__ == "__main__":
    sys.exit(main())
