"""Recorder node: every soft_arm topic and /clock into a rosbag2 bag (metadata v9, MCAP).

Raw subscriptions hand over CDR bytes, which go to the bag without deserialisation. Topics are
discovered from the graph ("all": every /soft_arm/* topic and /clock; or an explicit list).
Timestamps are the messages' own header stamps (sim time), so a rerun gives the same bag.
The bag is closed cleanly at the end of the run and on SIGINT or SIGTERM; every `flush_period`
seconds the open chunk is written and flushed, which bounds what a SIGKILL can lose.

Parameters: output (bag directory, must not exist), topics (["all"] or names), flush_period [s],
discovery_period [s], take_period [s] (how often queued messages are taken; 0: on arrival), and
the bounds on foreign topics (foreign_max_topics, foreign_max_messages, foreign_max_bytes).

What the domain offers never stops the recording:
- a topic whose type this process does not know (a stranger's own message package) is set aside:
  not recorded, with a `topic_set_aside` event naming the topic and the type;
- a foreign topic (one the graph does not publish) is recorded within its bounds; past them its
  subscription goes, with a `foreign_topic_capped` event. The report (logs/soft_arm_recorder.json)
  names every foreign topic with its publishers, messages and bytes, and launch_graph's summary
  prints them.
The recorder's own events go into the bag on the events topic, stamped with the newest sim time.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from soft_arm_common import names
from soft_arm_common.errors import ParameterError
from soft_arm_common.node import declare_section, message_class, read_section
from soft_arm_common.qos import EVENTS_QOS
from soft_arm_common.report import write_report
from soft_arm_common.sources import TWIN_SUFFIX, UNKNOWN_NODE, SourceCheck
from soft_arm_common.spin import run_node

from .bag.errors import BagError, write_error
from .bag.writer import BagWriter, qos_from_rclpy, stamp_of
from .graph import BY_NAME, RECORDER

EVENT_TYPE = "soft_arm_msgs/msg/SimEvent"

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
        self.bounds = {k: p[f"foreign_max_{k}"] for k in ("topics", "messages", "bytes")}
        ns = self.get_namespace()
        # Each graph topic and the graph's nodes that publish it (the recorder's own events aside),
        # the optional ones' too (the sensor model and the estimator: not capped as foreign topics).
        self.graph_topics: dict[str, tuple] = {}
        for n in BY_NAME.values():
            for t in n.publishes:
                self.graph_topics[names.resolved(t, ns)] = (*self.graph_topics.get(names.resolved(t, ns), ()), n.name)
        self.foreign: dict[str, dict] = {}     # foreign topic -> {type, publishers, messages, bytes, capped}
        self.set_aside: dict[str, str] = {}    # topic -> why it is not recorded
        self.own_events = 0
        self.subs_apart: dict = {}             # <ns>/foreign/<topic> -> its writer callback
        self.extra: list = []                  # second readers of latched topics, for volatile strangers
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
        # With a callback per message, a graph topic's messages from a publisher outside the graph
        # (sources.py tells them apart) are recorded apart, on <namespace>/foreign/<topic>, so that
        # the run's own topics hold the run's messages only.
        self.twins = (Node(f"{names.RECORDER}{TWIN_SUFFIX}", context=self.context, start_parameter_services=False,
                           enable_rosout=False) if self.take_period == 0 and p["graph_sources"] else None)
        self._discover()
        self.create_timer(float(p["discovery_period"]), self._discover)
        if self.take_period > 0:
            self.create_timer(self.take_period, self.take_all)
        self.create_timer(float(p["flush_period"]), self.flush)
        self.get_logger().info(f"recording {self.wanted} to {self.bag.path}")

    def _discover(self):
        for topic, types in self.get_topic_names_and_types():
            known = topic in self.subs or topic in self.set_aside or topic in self.foreign
            if known or not types or not wanted(topic, self.wanted, self.get_namespace()):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            msgtype = types[0]
            foreign = topic not in self.graph_topics
            publishers = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos})
            if foreign and any(i.node_name == UNKNOWN_NODE for i in infos):
                continue   # discovery has the endpoint but not yet its node's name: at the next pass
            if foreign and len(self.foreign) >= self.bounds["topics"]:
                self.aside(topic, f"[{msgtype}] from {', '.join(publishers)}: a foreign topic past foreign_max_topics "
                                  f"= {self.bounds['topics']}")
                continue
            try:
                cls = message_class(msgtype)
                self.add_topic(topic, msgtype, [qos_from_rclpy(i.qos_profile) for i in infos])
            except (ImportError, AttributeError, KeyError, ValueError) as e:
                self.aside(topic, f"[{msgtype}] from {', '.join(publishers)}: its type is not known to the recorder "
                                  f"({type(e).__name__}: {e}), so it cannot be subscribed or described in the bag")
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            # transient local where every publisher keeps its history for late readers (events)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            if foreign:
                self.foreign[topic] = {"type": msgtype, "publishers": publishers, "messages": 0, "bytes": 0,
                                       "capped": ""}
            on_message = self._callback(topic, stamp_of(msgtype), self.foreign.get(topic))
            if not foreign and self.twins is not None:
                sources = self.graph_topics[topic]
                sub = SourceCheck(self, self.twins, cls, topic, on_message, qos, sources, self.foreign_message,
                                  raw=True).sub
                if latched:   # a volatile publisher (a stranger's) cannot match a transient-local reader:
                    volatile = QoSProfile(depth=1000, reliability=qos.reliability, durability=DurabilityPolicy.VOLATILE)
                    self.extra.append(SourceCheck(self, self.twins, cls, topic, lambda _data: None, volatile, sources,
                                                  self.foreign_message, raw=True))   # ours come on the first
            else:
                sub = self.reader.create_subscription(cls, topic, on_message, qos, raw=True)
            self.subs[topic] = (sub, on_message)
            self.get_logger().info(f"recording {topic} [{msgtype}]" + (f", a foreign topic from "
                                                                       f"{', '.join(publishers)}" if foreign else ""))

    def add_topic(self, topic: str, msgtype: str, qos) -> None:
        """The topic in the bag. The events topic may be there already, with the recorder's own QoS
        (its own event, e.g. a foreign topic capped, came before the graph's events were
        discovered): it keeps that QoS. The MCAP channel carries it from its first message, and a
        reader (rosbags) takes a topic's messages only from the channel whose QoS metadata.yaml
        gives, so the two must agree: a later change in metadata.yaml alone lost those events."""
        if topic in self.bag.topics:
            return
        self.bag.add_topic(topic, msgtype, qos)

    def own_event(self, level: int, code: str, text: str) -> None:
        """An event of the recorder's, written into the bag on the events topic (it publishes nothing)."""
        from rclpy.serialization import serialize_message
        from soft_arm_common.convert import set_time
        from soft_arm_msgs.msg import SimEvent

        topic = names.resolved(names.EVENTS, self.get_namespace())
        if topic not in self.bag.topics:
            self.bag.add_topic(topic, EVENT_TYPE, [qos_from_rclpy(EVENTS_QOS)])
        ev = SimEvent(level=level, source=self.get_name(), code=code, text=text[:1000])
        set_time(ev.header.stamp, self.last_stamp)
        if not self.done.done():
            self.bag.write(topic, self.last_stamp, serialize_message(ev))
            self.own_events += 1

    def aside(self, topic: str, why: str) -> None:
        """Do not record `topic`: say why in the log, in an event in the bag and in the report."""
        self.set_aside[topic] = why
        self.get_logger().warning(f"not recording {topic} {why}")
        self.own_event(1, "topic_set_aside", f"{topic} {why}")

    def _callback(self, topic, stamp, budget=None):
        def on_message(data):
            self.received += 1
            if self.done.done():
                return
            if budget is not None:
                if budget["capped"]:
                    return
                if (budget["messages"] + 1 > self.bounds["messages"]
                        or budget["bytes"] + len(data) > self.bounds["bytes"]):
                    self.cap(topic, budget)
                    return
                budget["messages"] += 1
                budget["bytes"] += len(data)
            # a foreign message is placed in time, but never moves the recorder's sim time on
            self.bag.write(topic, self.log_time(stamp(data), topic, advance=budget is None), data)
        return on_message

    def foreign_message(self, topic: str, who: str, _n: int, data: bytes) -> None:
        """A message on a graph topic from a publisher outside the graph: recorded apart, on
        <namespace>/foreign/<topic> (within the foreign bounds), with a `foreign_publisher` event
        the first time each publisher is seen there."""
        ns = self.get_namespace().rstrip("/")
        rel = topic[len(ns) + 1:] if topic.startswith(ns + "/") else topic.lstrip("/")
        apart = f"{ns}/foreign/{rel}"
        if apart in self.set_aside:
            return
        budget = self.foreign.get(apart)
        if budget is None:
            msgtype = self.bag.topics[topic]["type"]
            if len(self.foreign) >= self.bounds["topics"]:
                self.aside(apart, f"[{msgtype}] from {who}: a foreign topic past foreign_max_topics "
                                  f"= {self.bounds['topics']}")
                return
            self.bag.add_topic(apart, msgtype, [])
            budget = self.foreign[apart] = {"type": msgtype, "publishers": [], "messages": 0, "bytes": 0,
                                            "capped": ""}
            self.subs_apart[apart] = self._callback(apart, stamp_of(msgtype), budget)
        if who not in budget["publishers"]:
            budget["publishers"].append(who)
            text = (f"{topic}: messages from {who}, which is not the graph's publisher of it, are recorded "
                    f"apart on {apart}")
            self.get_logger().warning(text)
            self.own_event(1, "foreign_publisher", text)
        self.subs_apart[apart](data)

    def cap(self, topic: str, budget: dict) -> None:
        """A foreign topic reached its bounds: what it sent so far stays in the bag; no more is taken."""
        budget["capped"] = (f"capped at {budget['messages']} messages / {budget['bytes']} bytes "
                            f"(foreign_max_messages = {self.bounds['messages']}, foreign_max_bytes = "
                            f"{self.bounds['bytes']})")
        self.get_logger().warning(f"{topic}: foreign topic {budget['capped']}")
        self.own_event(1, "foreign_topic_capped", f"{topic} [{budget['type']}] from "
                                                  f"{', '.join(budget['publishers'])}: {budget['capped']}")
        if topic in self.subs:   # a foreign topic of its own (one recorded apart has none)
            sub, _ = self.subs.pop(topic)
            self.reader.destroy_subscription(sub)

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

    def log_time(self, ts: int | None, topic: str, advance: bool = True) -> int:
        """The bag timestamp [ns] of a message with header stamp ts (None: it has none). Every
        message is recorded, whatever its stamp: one with no stamp, a negative one, or one more
        than STAMP_HORIZON ahead of the newest sim time seen (a stranger on the domain, a clock
        jump) gets the newest sim time instead, and the recorder says so in its log. advance:
        whether the message may move the newest sim time on (the graph's own messages only, so
        that stamps walking 9.9 s past the last cannot carry the horizon away)."""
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
        if advance:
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
        if getattr(self, "twins", None) is not None:
            self.twins.destroy_node()
        return super().destroy_node()

    def on_stopped(self, executor, _why: str) -> None:
        """Stopped by a signal between callbacks: take what is queued and what is still in flight
        (the launcher stops the recorder last, so the others' last messages may be on their way):
        spin until nothing arrived for QUIET s, at most DRAIN s. The last spin comes after the quiet
        time: a recorder not scheduled for longer than QUIET (a loaded machine) still takes what
        arrived meanwhile."""
        import time

        end = time.monotonic() + DRAIN
        quiet_until = time.monotonic() + QUIET
        while True:
            before, started = self.received, time.monotonic()
            executor.spin_once(timeout_sec=0.02)
            if self.received != before:
                quiet_until = time.monotonic() + QUIET
            elif started >= quiet_until:
                break
            if time.monotonic() >= end:
                break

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
        write_report(self.get_name(), {"node": self.get_name(), "recorded": counts, "foreign_topics": self.foreign,
                                       "set_aside": self.set_aside,
                                       "published": {names.resolved(names.EVENTS, self.get_namespace()):
                                                     self.own_events}})
        return counts


def main(argv=None):
    return run_node(RecorderNode, argv, refused=(ParameterError, BagError))


if __name__ == "__main__":
    sys.exit(main())
