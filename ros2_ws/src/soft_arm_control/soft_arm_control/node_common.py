"""What the controller-side nodes share: rod parameters, QoS, events, the spin loop."""
from __future__ import annotations

import sys
from dataclasses import fields

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from soft_arm_msgs.msg import SimEvent
from soft_arm_sim.config import ROD_FIELDS, rod_from_dict
from soft_arm_sim.counting import counted, report
from soft_arm_sim.executors import init, make_executor, spin_until_stopped
from soft_arm_sim.params import ParameterError
from soft_arm_sim.ros_convert import InputError, set_time, stamp_to_ns
from soft_arm_sim.ros_params import declare_group, read_group

from .ros_convert import check_grid

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def dataclass_defaults(cls) -> dict:
    return {f.name: f.default for f in fields(cls)}


class ControllerNode(Node):
    """Declares rod.* and control_period; publishes SimEvents; rejects bad input loudly."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        declare_group(self, "rod", ROD_FIELDS)
        self.declare_parameter("control_period", 0.005)
        self.rod = rod_from_dict(read_group(self, "rod", ROD_FIELDS))
        self.control_period = float(self.get_parameter("control_period").value)
        if not self.control_period > 0:
            raise ParameterError(f"control_period = {self.control_period!r}: must be > 0")
        self.pub_events = counted(self, SimEvent, "/soft_arm/events", RELIABLE)
        self.add_on_set_parameters_callback(self._refuse_fixed)
        self.rejected = 0
        self.last_stamp = -1
        self.last_output = None   # the message published for last_stamp

    def _refuse_fixed(self, params):
        from rcl_interfaces.msg import SetParametersResult

        fixed = [p.name for p in params if p.name.startswith("rod.") or p.name == "control_period"]
        if fixed:
            return SetParametersResult(successful=False, reason=f"{', '.join(fixed)}: fixed once the node runs "
                                       "(restart the node with the new value)")
        return SetParametersResult(successful=True)

    def reject(self, text: str, stamp_ns: int = 0) -> None:
        self.rejected += 1
        self.get_logger().error(f"rejected input: {text}")
        ev = SimEvent(level=SimEvent.WARN, source=self.get_name(), code="invalid_input", text=text)
        set_time(ev.header.stamp, stamp_ns)
        self.pub_events.publish(ev)

    def step_matches(self, msg, stamp: int) -> bool:
        """A message's step must be its stamp divided by the control period (the graph's clock)."""
        dt_ns = round(self.control_period * 1e9)
        if int(msg.step) * dt_ns != stamp:
            self.reject(f"{type(msg).__name__}.step = {int(msg.step)} does not match its stamp {stamp} ns "
                        f"(control_period {self.control_period} s)", stamp)
            return False
        return True

    def on_pair_input(self, msg, side: str, convert) -> None:
        """Validate one input of a stamp-paired node and hand it to self.matcher; `convert(msg)` turns
        the message into core arrays (raising InputError). States must also be fresh (see fresh())."""
        stamp = stamp_to_ns(msg.header.stamp)
        if side == "left" and (not self.step_matches(msg, stamp) or not self.fresh(stamp, type(msg).__name__)):
            return
        try:
            check_grid(msg, self.grid.s_nodes)
            item = convert(msg)
        except InputError as e:
            self.reject(str(e), stamp)
            return
        (self.matcher.put_left if side == "left" else self.matcher.put_right)(stamp, item)
        pair = self.matcher.pop_pair(stamp)
        if pair is not None:
            self.last_stamp = stamp
            self.on_pair(stamp, *pair)

    def on_pair(self, stamp: int, left, right) -> None:
        raise NotImplementedError

    def fresh(self, stamp: int, what: str) -> bool:
        """True for a stamp newer than the last one acted on. The same stamp again (the simulator
        re-offers a state when a command went missing) gets the cached answer republished; older
        stamps are rejected as stale or out of order."""
        if stamp == self.last_stamp and self.last_output is not None:
            self.pub.publish(self.last_output)
            return False
        if stamp <= self.last_stamp:
            self.reject(f"{what} stamp {stamp} ns is older than the last processed {self.last_stamp} ns "
                        f"(stale or out of order)", stamp)
            return False
        return True


def spin(node_factory, argv=None) -> int:
    init(argv if argv is not None else sys.argv)
    try:
        node = node_factory()
    except ParameterError as e:
        print(f"invalid parameters: {e}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = make_executor()
    executor.add_node(node)
    try:
        spin_until_stopped(executor)
    finally:
        report(node)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
