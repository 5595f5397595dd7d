"""Simulator node: advances the rod core and publishes its state in sim time.

Topics
  pub  /clock                 rosgraph_msgs/Clock            sim time, one tick per control period
  pub  /soft_arm/state        soft_arm_msgs/RodState         every control period
  pub  /soft_arm/markers      visualization_msgs/MarkerArray the rod every `marker_every` steps
  pub  /soft_arm/events       soft_arm_msgs/SimEvent         rejected inputs, stale commands, end of run
  sub  /soft_arm/actuation    soft_arm_msgs/Actuation        m_c (and n_c) for the stamped state
Modes
  lockstep (default): state k is published; the node advances only when the actuation stamped
    with state k's stamp arrives. Deterministic, as fast as the graph allows.
  realtime: a wall timer at control_period / rate_factor with a zero-order hold on the latest
    actuation; a period whose newest command answers a state older than the previous one is
    counted as stale.
"""
from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from soft_arm_msgs.msg import Actuation, RodState, SimEvent
from visualization_msgs.msg import MarkerArray

from .config import ROD_FIELDS, SIM_FIELDS, SimConfig, sim_config_from_dicts
from .counting import counted, report
from .markers import rod_markers
from .params import ParameterError
from .ros_convert import InputError, array, set_time, stamp_to_ns, state_to_msg
from .stepper import BlowUpError, Simulator

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def _ros_default(v):
    return "auto" if v == "auto" else v


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__("soft_arm_sim", **kwargs)
        for k, v in ROD_FIELDS.items():
            self.declare_parameter(f"rod.{k}", _ros_default(v))
        for k, v in SIM_FIELDS.items():
            self.declare_parameter(f"sim.{k}", str(v) if k == "substeps" else v)
        self.declare_parameter("marker_every", 10)  # markers at 20 Hz for a 5 ms period
        # Graph needed before step 0, as "topic:min_subscribers:min_publishers" (the loop's links and,
        # when recording, the recorder's subscriptions), so that no message of the run is lost.
        self.declare_parameter("wait_for", ["/soft_arm/state:1:1", "/soft_arm/actuation:1:1"])
        # [s] wall time after the sim's view of the graph is complete: the other nodes' views (who
        # matched whom) complete later, and a message sent before its reader is matched is lost.
        self.declare_parameter("settle_time", 1.0)
        self.declare_parameter("log_every", 2.0)  # [s] sim time between progress lines
        # [s] wall time after which state 0 is offered again if no actuation came back: a message
        # sent right after discovery can miss a reader that the sender has not matched yet.
        self.declare_parameter("start_retry", 0.5)
        self.declare_parameter("initial", "straight")  # "straight" (paper eq. (IC)) or "static" (equilibrium)
        self.config = self._config_from(self._param_dicts({}))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.sim = Simulator(self.config.rod, self.config.control_period, self.config.substeps, self.config.cfl)
        initial = self.get_parameter("initial").value
        if initial == "static":
            from .statics import solve_static

            self.sim.state = solve_static(self.config.rod)
        elif initial != "straight":
            raise ParameterError(f"initial = {initial!r}: must be 'straight' or 'static'")
        self.grid = self.sim.rod.grid
        self.n = self.config.rod.n_nodes
        self.dt_ns = round(self.config.control_period * 1e9)
        self.step = 0
        self.finished = False
        self.done = Future()  # completes when the run is over
        self.stale_commands = 0
        self.rejected = 0
        self._latest = None  # (step, m_c, n_c) of the newest valid actuation
        self._state_msg = RodState()
        self._wall0 = None
        self._ready_since = None

        self.pub_state = counted(self, RodState, "/soft_arm/state", RELIABLE)
        self.pub_clock = counted(self, Clock, "/clock", RELIABLE)
        self.pub_markers = counted(self, MarkerArray, "/soft_arm/markers", RELIABLE)
        self.pub_events = counted(self, SimEvent, "/soft_arm/events", RELIABLE)
        self.create_subscription(Actuation, "/soft_arm/actuation", self._on_actuation, RELIABLE)
        self._start_timer = self.create_timer(0.05, self._try_start)
        self.create_timer(0.05, self._watchdog)
        self.timeouts = 0
        self._awaiting_since = None   # wall time the current state was first offered (lockstep)
        self._last_offer = None       # wall time it was last offered
        self.start_retries = 0
        self.slow_steps = 0           # lockstep steps whose loop took longer than 50 ms of wall time
        self.slowest_step = 0.0       # [s] the longest one
        self._timed_out = False
        self._held = (None, None)     # last applied (m_c, n_c)
        self.exit_code = 0
        self._rt_timer = None
        self.get_logger().info(
            f"rod '{self.config.rod.name}' N={self.n}, control_period={self.config.control_period} s, "
            f"substeps={self.sim.substeps} (stability limit {self.sim.dt_limit:.3e} s), mode={self.config.mode}")

    # --- parameters -------------------------------------------------------------------------
    def _param_dicts(self, overrides: dict):
        rod, sim = {}, {}
        for name in list(ROD_FIELDS):
            rod[name] = overrides.get(f"rod.{name}", self.get_parameter(f"rod.{name}").value)
        for name in list(SIM_FIELDS):
            sim[name] = overrides.get(f"sim.{name}", self.get_parameter(f"sim.{name}").value)
        for k in ("gravity", "k3"):
            rod[k] = list(rod[k])
        return rod, sim

    @staticmethod
    def _config_from(dicts) -> SimConfig:
        return sim_config_from_dicts(*dicts)

    NODE_LIMITS = {"marker_every": (1, "an integer >= 1"), "log_every": (1e-9, "> 0"),
                   "settle_time": (0.0, ">= 0"), "start_retry": (1e-3, ">= 0.001")}

    def _on_set_parameters(self, params):
        overrides = {p.name: p.value for p in params}
        for name, (low, text) in self.NODE_LIMITS.items():
            v = overrides.get(name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= low):
                return SetParametersResult(successful=False, reason=f"{name} = {v!r}: must be {text}")
        try:
            cfg = self._config_from(self._param_dicts(overrides))
        except (ParameterError, TypeError, ValueError) as e:
            return SetParametersResult(successful=False, reason=str(e))
        if self.step > 0 and (cfg.rod != self.config.rod or cfg.control_period != self.config.control_period):
            return SetParametersResult(successful=False,
                                       reason="rod.* and sim.control_period cannot change during a run")
        self.config = cfg
        return SetParametersResult(successful=True)

    # --- run --------------------------------------------------------------------------------
    def _try_start(self):
        for item in self.get_parameter("wait_for").value:
            topic, subs, pubs = item.rsplit(":", 2)
            if self.count_subscribers(topic) < int(subs) or self.count_publishers(topic) < int(pubs):
                return
        if self._ready_since is None:
            self._ready_since = time.monotonic()
        if time.monotonic() - self._ready_since < self.get_parameter("settle_time").value:
            return
        self._start_timer.cancel()
        self._wall0 = time.monotonic()
        self._publish_state()
        if self.config.mode == "realtime":
            self._rt_timer = self.create_timer(self.config.control_period / self.config.rate_factor, self._rt_tick)

    def _watchdog(self):
        """Missing commands: after command_timeout apply the policy, log it and record an event."""
        if self._awaiting_since is None or self.finished or self.config.mode != "lockstep":
            return
        timeout, policy = self.config.command_timeout, self.config.timeout_policy
        now = time.monotonic()
        since_offer = now - self._last_offer
        if now - self._awaiting_since < timeout:
            if self.step == 0 and since_offer >= self.get_parameter("start_retry").value:
                # Re-offering state 0 costs no sim time; every node answers a repeated stamp from
                # its cache, so whichever start-up message was lost gets sent again.
                self.start_retries += 1
                text = f"no actuation for step 0 after {since_offer:.2f} s: state 0 offered again"
                self.get_logger().info(text)
                self._event(SimEvent.INFO, "start_retry", text)
                self._publish_state(republish=True)
            return
        just_timed_out = not self._timed_out
        if just_timed_out:
            self._timed_out = True
            self.timeouts += 1
            text = f"no actuation for step {self.step} within {timeout} s: policy '{policy}'"
            self.get_logger().warning(text)
            self._event(SimEvent.WARN, "command_timeout", text)
        if policy == "pause":
            if just_timed_out or since_offer >= timeout:
                # Offer the state again so that a restarted controller can pick the loop up.
                self._publish_state(republish=True)
        else:
            self._advance(*(self._held if policy == "hold" else (None, None)))

    def _publish_state(self, republish: bool = False):
        t_ns = self.step * self.dt_ns
        msg = state_to_msg(self._state_msg, self.sim.state, self.grid, self.step, t_ns,
                           energy=self.sim.energy()["total"])
        self.pub_state.publish(msg)  # first: the loop waits for it, nothing waits for the clock
        clock = Clock()
        set_time(clock.clock, t_ns)
        self.pub_clock.publish(clock)
        self._last_offer = time.monotonic()
        if republish:
            return
        self._awaiting_since = self._last_offer
        if self.step % max(1, self.get_parameter("marker_every").value) == 0:
            self.pub_markers.publish(rod_markers(msg.header, self.sim.state.p))
        self._log_progress()

    def _log_progress(self):
        every = max(1, round(self.get_parameter("log_every").value / self.config.control_period))
        if self.step % every == 0 and self.step > 0:
            t = self.step * self.config.control_period
            wall = time.monotonic() - self._wall0
            self.get_logger().info(f"t = {t:.2f} s sim, real-time factor {t / max(wall, 1e-9):.2f}, "
                                   f"stale={self.stale_commands} rejected={self.rejected}")

    def _advance(self, m_c, n_c):
        try:
            self.sim.step(m_c, n_c)
        except BlowUpError as e:
            self._event(SimEvent.ERROR, "blow_up", str(e))
            self.get_logger().error(f"stopping: {e}")
            self.exit_code = 3
            self._finish()
            return
        self._held = (m_c, n_c)
        if self.config.mode == "lockstep":  # state out -> actuation back, the graph's round trip
            loop_time = time.monotonic() - self._awaiting_since
            self.slowest_step = max(self.slowest_step, loop_time)
            self.slow_steps += loop_time > 0.05
        self.step += 1
        self._publish_state()
        if self.config.duration > 0 and self.step * self.dt_ns >= round(self.config.duration * 1e9):
            self._event(SimEvent.INFO, "end_of_run", f"reached duration {self.config.duration} s at step {self.step}")
            t = self.step * self.config.control_period
            rtf = t / max(time.monotonic() - self._wall0, 1e-9)
            self.get_logger().info(f"run complete: {self.step} steps, t = {t:g} s, real-time factor {rtf:.2f}; "
                                   f"slowest step {1e3 * self.slowest_step:.1f} ms wall, {self.slow_steps} over 50 ms, "
                                   f"{self.start_retries} start retries")
            self._finish()

    def _finish(self):
        self.finished = True
        if self._rt_timer is not None:
            self._rt_timer.cancel()
        if not self.done.done():
            self.done.set_result(self.step)

    def _on_actuation(self, msg: Actuation):
        if self.finished:
            return
        try:
            m_c = array(msg, "m_c", self.n - 1)
            n2 = array(msg, "n_c_2", self.n - 1, allow_empty=True)
            n3 = array(msg, "n_c_3", self.n - 1, allow_empty=True)
        except InputError as e:
            self._reject(str(e))
            return
        n_c = None if n2 is None and n3 is None else np.stack(
            [np.zeros(self.n - 1) if n2 is None else n2, np.zeros(self.n - 1) if n3 is None else n3], axis=1)
        stamp = stamp_to_ns(msg.header.stamp)
        if self.config.mode == "lockstep":
            if stamp != self.step * self.dt_ns or msg.step != self.step:
                self._reject(f"Actuation for step {msg.step} (stamp {stamp} ns) does not match the current state "
                             f"step {self.step} (stamp {self.step * self.dt_ns} ns)")
                return
            if self._timed_out:
                self._timed_out = False
                self._event(SimEvent.INFO, "command_resumed", f"actuation resumed at step {self.step}")
                self.get_logger().info(f"actuation resumed at step {self.step}")
            self._advance(m_c, n_c)
        else:
            if self._latest is not None and msg.step < self._latest[0]:
                self._reject(f"Actuation step {msg.step} is older than the held step {self._latest[0]}")
                return
            self._latest = (msg.step, m_c, n_c)

    def _rt_tick(self):
        if self.finished:
            return
        if self._latest is None:
            m_c = n_c = None
        else:
            k, m_c, n_c = self._latest
            # A command answers the state one period back at best (it is computed after that state
            # went out); anything older means the controller missed a period.
            if k < self.step - 1:
                self.stale_commands += 1
        self._advance(m_c, n_c)

    def _reject(self, text: str):
        self.rejected += 1
        self.get_logger().error(f"rejected input: {text}")
        self._event(SimEvent.WARN, "invalid_input", text)

    def _event(self, level: int, code: str, text: str):
        ev = SimEvent(level=level, source=self.get_name(), code=code, text=text)
        set_time(ev.header.stamp, self.step * self.dt_ns)
        self.pub_events.publish(ev)


def main(argv=None):
    from .executors import init, make_executor, spin_until_stopped

    init(argv if argv is not None else sys.argv)
    try:
        node = SimNode()
    except ParameterError as e:
        print(f"soft_arm_sim: invalid parameters: {e}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = make_executor()
    executor.add_node(node)
    try:
        if spin_until_stopped(executor, node.done) == "done":
            time.sleep(0.5)  # let DDS deliver the last messages before the participant goes
    finally:
        report(node)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return node.exit_code


if __name__ == "__main__":
    sys.exit(main())
