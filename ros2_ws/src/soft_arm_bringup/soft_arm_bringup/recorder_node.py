"""Recorder node: every soft_arm topic and /clock into a rosbag2 bag (metadata v9, MCAP).

Raw subscriptions hand over CDR bytes, which go to the bag without deserialisation. Topics are
discovered from the graph ("all": every /soft_arm/* topic and /clock; or an explicit list).
Timestamps are the messages' own header stamps (sim time), so a rerun gives the same bag.
The bag is closed cleanly at the end of the run and on SIGINT or SIGTERM; every `flush_period`
seconds the open chunk is written and flushed, which bounds what a SIGKILL can lose.

Parameters: output (bag directory, must not exist), topics (["all"] or names), flush_period [s],
discovery_period [s], take_period [s] (how often queued messages are taken; 0: on arrival).
"""
from __future__ import annotations

import json
import sys

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from soft_arm_sim.params import ParameterError

from .bag.writer import BagWriter, qos_from_rclpy, stamp_of


def _interesting(topic: str, wanted) -> bool:
    if wanted == ["all"]:
        return topic.startswith("/soft_arm/") or topic == "/clock"
    return topic in wanted


# Periods [s]: (lowest valid value, how the error says it). Read once at start-up.
PERIOD_LIMITS = {"flush_period": (1e-3, ">= 0.001"), "discovery_period": (1e-3, ">= 0.001"),
                 "take_period": (0.0, ">= 0 (0: a callback per message)")}


def check_periods(values: dict) -> dict:
    """The recorder's periods as floats; ParameterError naming the first invalid one."""
    out = {}
    for name, (low, text) in PERIOD_LIMITS.items():
        v = values[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= low:
            raise ParameterError(f"{name} = {v!r}: must be {text}")
        out[name] = float(v)
    return out


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("soft_arm_recorder", **kwargs)
        self.declare_parameter("output", "soft_arm_bag")
        self.declare_parameter("topics", ["all"])
        # Dynamically typed, so that `flush_period:=1` is accepted and 'often' gets our error.
        for name, default in (("flush_period", 1.0), ("discovery_period", 0.2), ("take_period", 0.0)):
            self.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True))
        # A parameter file to store in the bag's metadata (custom_data "soft_arm.graph_params"), so
        # that the bag alone says how the graph was configured (replay --regression uses it).
        self.declare_parameter("params_file", "")
        periods = check_periods({name: self.get_parameter(name).value for name in PERIOD_LIMITS})
        self.add_on_set_parameters_callback(self._refuse_changes)
        self.wanted = list(self.get_parameter("topics").value)
        self.bag = BagWriter(self.get_parameter("output").value)
        pfile = self.get_parameter("params_file").value
        if pfile:
            from pathlib import Path

            self.bag.writer.set_custom_data("soft_arm.graph_params", Path(pfile).read_text())
        self.subs = {}
        self.last_stamp = 0
        # take_period > 0: the subscriptions live on a second node that no executor serves, and a
        # timer takes everything queued every take_period. That halves the recorder's CPU, but in
        # 2 of 17 SIGINT runs the bag then missed the last messages the stopping nodes sent (0 of
        # 8 with a callback per message; cause not found), so it is opt-in. 0 (default): one
        # executor callback per message.
        self.take_period = periods["take_period"]
        self.reader = Node("soft_arm_recorder_reader", context=self.context) if self.take_period > 0 else self
        self._discover()
        self.create_timer(periods["discovery_period"], self._discover)
        if self.take_period > 0:
            self.create_timer(self.take_period, self.take_all)
        self.create_timer(periods["flush_period"], self.flush)
        self.get_logger().info(f"recording {self.wanted} to {self.bag.path}")

    def _refuse_changes(self, params):
        from rcl_interfaces.msg import SetParametersResult

        names = ", ".join(p.name for p in params)
        return SetParametersResult(successful=False, reason=f"{names}: fixed once the recorder runs "
                                   "(start a new recording with the new value)")

    def _discover(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or not _interesting(topic, self.wanted) or not types:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = types[0]
            self.bag.add_topic(topic, msgtype, [qos_from_rclpy(i.qos_profile) for i in infos])
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT)
            on_message = self._callback(topic, stamp_of(msgtype))
            sub = self.reader.create_subscription(_type_class(msgtype), topic, on_message, qos, raw=True)
            self.subs[topic] = (sub, on_message)
            self.get_logger().info(f"recording {topic} [{msgtype}]")

    def _callback(self, topic, stamp):
        def on_message(data):
            ts = stamp(data)
            if ts is None:
                ts = self.last_stamp  # no stamp in the message: the newest sim time seen
            else:
                self.last_stamp = max(self.last_stamp, ts)
            self.bag.write(topic, ts, data)
        return on_message

    def take_all(self) -> int:
        """Take every message queued on every subscription (in the order DDS delivered each topic)."""
        n = 0
        for sub, on_message in self.subs.values():
            with sub.handle:
                while (got := sub.handle.take_message(sub.msg_type, True)) is not None:
                    on_message(got[0])
                    n += 1
        return n

    def flush(self) -> None:
        if self.take_period > 0:
            self.take_all()  # what DDS delivered so far goes into this chunk
        self.bag.flush()

    def destroy_node(self):
        reader = getattr(self, "reader", self)
        if reader is not self:
            reader.destroy_node()
        return super().destroy_node()

    def close(self) -> dict:
        if self.take_period > 0:
            self.take_all()
        counts = self.bag.close()
        self.get_logger().info(f"bag closed: {self.bag.path}; recorded counts: {json.dumps(counts)}")
        return counts


def _type_class(msgtype: str):
    """Import the Python class of 'pkg/msg/Type' (a raw subscription still needs the type)."""
    pkg, _, name = msgtype.split("/")
    module = __import__(f"{pkg}.msg", fromlist=[name])
    return getattr(module, name)


def main(argv=None):
    from soft_arm_sim.executors import init, make_executor, spin_until_stopped

    init(argv if argv is not None else sys.argv)
    try:
        node = RecorderNode()
    except (ParameterError, FileExistsError) as e:
        print(f"invalid parameters: {e}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = make_executor()
    executor.add_node(node)
    try:
        spin_until_stopped(executor)
        # Stopped by a signal between callbacks: take what is already queued, then close the bag.
        for _ in range(200):
            executor.spin_once(timeout_sec=0.0)
    finally:
        executor.shutdown()
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
