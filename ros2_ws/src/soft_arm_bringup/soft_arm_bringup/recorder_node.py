"""Recorder node: every soft_arm topic and /clock into a rosbag2 bag (metadata v9, MCAP).

Raw subscriptions hand over CDR bytes, which go to the bag without deserialisation. Topics are
discovered from the graph ("all": every /soft_arm/* topic and /clock; or an explicit list).
Timestamps are the messages' own header stamps (sim time), so a rerun gives the same bag.
The bag is closed cleanly at the end of the run and on SIGINT or SIGTERM; every `flush_period`
seconds the open chunk is written and flushed, which bounds what a SIGKILL can lose.

Parameters: output (bag directory, must not exist), topics (["all"] or names), flush_period [s],
discovery_period [s].
"""
from __future__ import annotations

import json
import sys

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from .bag.writer import BagWriter, qos_from_rclpy, stamp_of


def _interesting(topic: str, wanted) -> bool:
    if wanted == ["all"]:
        return topic.startswith("/soft_arm/") or topic == "/clock"
    return topic in wanted


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("soft_arm_recorder", **kwargs)
        self.declare_parameter("output", "soft_arm_bag")
        self.declare_parameter("topics", ["all"])
        self.declare_parameter("flush_period", 1.0)
        self.declare_parameter("discovery_period", 0.2)
        # A parameter file to store in the bag's metadata (custom_data "soft_arm.graph_params"), so
        # that the bag alone says how the graph was configured (replay --regression uses it).
        self.declare_parameter("params_file", "")
        self.wanted = list(self.get_parameter("topics").value)
        self.bag = BagWriter(self.get_parameter("output").value)
        pfile = self.get_parameter("params_file").value
        if pfile:
            from pathlib import Path

            self.bag.writer.set_custom_data("soft_arm.graph_params", Path(pfile).read_text())
        self.subs = {}
        self.last_stamp = 0
        self._discover()
        self.create_timer(self.get_parameter("discovery_period").value, self._discover)
        self.create_timer(self.get_parameter("flush_period").value, self.bag.flush)
        self.get_logger().info(f"recording {self.wanted} to {self.bag.path}")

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
            self.subs[topic] = self.create_subscription(
                _type_class(msgtype), topic, self._callback(topic, stamp_of(msgtype)), qos, raw=True)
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

    def close(self) -> dict:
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
    node = RecorderNode()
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
