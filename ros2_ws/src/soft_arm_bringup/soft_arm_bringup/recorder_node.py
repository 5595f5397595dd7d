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
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from soft_arm_common import names
from soft_arm_common.errors import ParameterError
from soft_arm_common.node import declare_section, message_class, read_section
from soft_arm_common.spin import run_node

from .bag.errors import BagError, write_error
from .bag.writer import BagWriter, qos_from_rclpy, stamp_of
from .graph import RECORDER

# A message stamped further than this ahead of the newest sim time seen is not taken at its word:
# lockstep nodes stamp at most one control period ahead (the target node).
STAMP_HORIZON_NS = 10 * 1_000_000_000


def wanted(topic: str, topics: list[str], namespace: str) -> bool:
    """Whether to record `topic`: ["all"] is every topic in the graph's namespace and /clock."""
    if topics == ["all"]:
        return topic.startswith(namespace.rstrip("/") + "/") or topic == names.CLOCK
    return topic in topics


QUIET, DRAIN = 0.3, 3.0   # [s] on a stop: drain until nothing arrived for QUIET, at most DRAIN


class RecorderNode(Node):
    """Not a SoftArmNode: it publishes nothing (a publisher of its own would show in the bag's
    offered QoS). Every parameter is read-only (RECORDER): start a new recording to change one."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", names.NAMESPACE)
        super().__init__(names.RECORDER, **kwargs)
        declare_section(self, RECORDER)
        p = RECORDER.check(read_section(self, RECORDER))
        self.wanted = list(p["topics"])
        self.bag = BagWriter(p["output"])
        if p["params_file"]:
            # The graph's parameter file in the bag's metadata (custom_data "soft_arm.graph_params"):
            # the bag alone says how the graph was configured (replay --regression uses it).
            self.bag.set_custom_data("soft_arm.graph_params", Path(p["params_file"]).read_text())
        self.subs = {}
        self.done = Future()      # completes when the bag cannot be written any more
        self.exit_code = 0
        self.received = 0
        self.last_stamp = 0
        self.out_of_envelope = 0
        # take_period > 0: the subscriptions live on a second node that no executor serves, and a
        # timer takes everything queued every take_period. That halves the recorder's CPU, but in
        # 2 of 17 SIGINT runs the bag then missed the last messages the stopping nodes sent (0 of
        # 8 with a callback per message; cause not found), so it is opt-in. 0 (default): one
        # executor callback per message.
        self.take_period = float(p["take_period"])
        self.reader = Node("soft_arm_recorder_reader", context=self.context) if self.take_period > 0 else self
        self._discover()
        self.create_timer(float(p["discovery_period"]), self._discover)
        if self.take_period > 0:
            self.create_timer(self.take_period, self.take_all)
        self.create_timer(float(p["flush_period"]), self.flush)
        self.get_logger().info(f"recording {self.wanted} to {self.bag.path}")

    def _discover(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or not wanted(topic, self.wanted, self.get_namespace()) or not types:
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
            sub = self.reader.create_subscription(message_class(msgtype), topic, on_message, qos, raw=True)
            self.subs[topic] = (sub, on_message)
            self.get_logger().info(f"recording {topic} [{msgtype}]")

    def _callback(self, topic, stamp):
        def on_message(data):
            self.received += 1
            if not self.done.done():
                self.bag.write(topic, self.log_time(stamp(data), topic), data)
        return on_message

    def failed(self, e: OSError) -> None:
        """The bag cannot be written (e.g. the disk is full): say so in one line on stderr (the log
        may sit on the same full disk), stop recording and exit with the OS error's code (28 for
        ENOSPC), so that the launcher can name it. What was flushed before stays recoverable."""
        err = write_error(self.bag.path, e)
        self.exit_code = err.errno or 1
        text = (f"{err}: recording stopped; the chunks flushed before are on disk: "
                f"`soft_arm_bag recover {self.bag.path} --out <a folder on another disk>`")
        print(f"soft_arm_recorder: {text}", file=sys.stderr, flush=True)
        try:
            self.get_logger().error(text)
        except OSError:
            pass
        if not self.done.done():
            self.done.set_result(err)

    def log_time(self, ts: int | None, topic: str) -> int:
        """The bag timestamp [ns] of a message with header stamp ts (None: it has none). Every
        message is recorded, whatever its stamp: one with no stamp, a negative one, or one more
        than STAMP_HORIZON ahead of the newest sim time seen (a stranger on the domain, a clock
        jump) gets the newest sim time instead, and the recorder says so in its log."""
        if ts is None:
            return self.last_stamp
        if ts < 0 or ts > self.last_stamp + STAMP_HORIZON_NS:
            self.out_of_envelope += 1
            if self.out_of_envelope <= 10 or self.out_of_envelope % 1000 == 0:
                self.get_logger().warning(
                    f"{topic}: header stamp {ts} ns is outside [0, {self.last_stamp + STAMP_HORIZON_NS}] ns (the "
                    f"newest sim time seen + {STAMP_HORIZON_NS / 1e9:g} s): recorded at {self.last_stamp} ns "
                    f"({self.out_of_envelope} so far)")
            return self.last_stamp
        self.last_stamp = max(self.last_stamp, ts)
        return ts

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
        if self.done.done():
            return
        if self.take_period > 0:
            self.take_all()  # what DDS delivered so far goes into this chunk
        try:
            self.bag.flush()
        except OSError as e:
            self.failed(e)

    def destroy_node(self):
        reader = getattr(self, "reader", self)
        if reader is not self:
            reader.destroy_node()
        return super().destroy_node()

    def on_stopped(self, executor, _why: str) -> None:
        """Stopped by a signal between callbacks: take what is queued and what is still in flight
        (the launcher stops the recorder last, so the others' last messages may be on their way):
        spin until nothing arrived for QUIET s, at most DRAIN s."""
        import time

        end = time.monotonic() + DRAIN
        quiet_until = time.monotonic() + QUIET
        while time.monotonic() < min(end, quiet_until):
            before = self.received
            executor.spin_once(timeout_sec=0.02)
            if self.received != before:
                quiet_until = time.monotonic() + QUIET

    def close(self) -> dict:
        """Write everything and close the bag (after the executor is down)."""
        if self.take_period > 0 and not self.done.done():
            self.take_all()
        try:
            counts = self.bag.close()
        except OSError as e:
            if not self.done.done():
                self.failed(e)
            return {}
        self.get_logger().info(f"bag closed: {self.bag.path}; recorded counts: {json.dumps(counts)}")
        return counts


def main(argv=None):
    return run_node(RecorderNode, argv, refused=(ParameterError, BagError))


if __name__ == "__main__":
    sys.exit(main())
