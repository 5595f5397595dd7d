"""The base class of every soft_arm node: parameters from the schema, validated in the on-set
callback and applied in the post-set one; counted publishers; events for rejected input.

A subclass passes its schema sections and implements two plain methods:
    configure(overrides) -> config   build and validate everything from the parameters (with the
                                     values being set in `overrides`); raise ParameterError
    apply(config)                    make the node use it (called after a successful set)
Read-only parameters are refused by rclpy itself (the descriptor says read_only).
"""
from __future__ import annotations

import json
from collections import Counter

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from soft_arm_msgs.msg import SimEvent

from . import names
from .convert import set_time
from .counting import CountingPublisher
from .errors import ParameterError
from .heartbeat import PERIOD, Heartbeat
from .qos import EVENTS_QOS, RELIABLE
from .report import write_report
from .schema import PARAMETER_SET, Section, parameter_set_text, plain, ros_value
from .sources import ACCEPT_FOREIGN, TWIN_SUFFIX, SourceCheck, announce


def descriptor(section: Section, key: str) -> ParameterDescriptor:
    p = section[key]
    unit = f" [{p.unit}]" if p.unit not in ("", "-") else ""
    return ParameterDescriptor(description=f"{p.doc}{unit}", read_only=not p.dynamic,
                               additional_constraints=p.rule, dynamic_typing=p.any_type)


def declare_section(node: Node, section: Section) -> None:
    for p in section:
        node.declare_parameter(section.label(p.name), ros_value(p.default), descriptor(section, p.name))


def read_section(node: Node, section: Section, overrides: dict | None = None) -> dict:
    """The section's current values (or the ones being set, in overrides), as plain Python values."""
    out = {}
    for p in section:
        name = section.label(p.name)
        v = (overrides or {}).get(name, node.get_parameter(name).value)
        if isinstance(v, (list, tuple)) or type(v).__name__ == "array":
            v = [x if isinstance(x, str) else float(x) for x in v]
        out[p.name] = v
    return out


def message_class(msgtype: str):
    """The Python class of 'pkg/msg/Type' (a raw subscription or publisher still needs the type)."""
    pkg, _, name = msgtype.split("/")
    module = __import__(f"{pkg}.msg", fromlist=[name])
    return getattr(module, name)


class SoftArmNode(Node):
    def __init__(self, name: str, sections=(), **kwargs):
        """kwargs go to rclpy's Node; the namespace defaults to names.NAMESPACE (a launcher's
        `-r __ns:=...` still moves the node), so relative topics resolve to /soft_arm/..."""
        kwargs.setdefault("namespace", names.NAMESPACE)
        super().__init__(name, **kwargs)
        self.published: Counter = Counter()
        self.heartbeat = Heartbeat(self.get_name())   # for the launcher's watchdog (heartbeat.py)
        if self.heartbeat.enabled:
            from rclpy.clock import Clock, ClockType
            self.create_timer(PERIOD, self.heartbeat.write, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.rejected = 0
        self.foreign: dict[str, dict[str, int]] = {}   # topic -> {publisher: messages refused}
        self._source_reader = None
        self.sections = tuple(sections)
        for section in self.sections:
            declare_section(self, section)
        self.pub_events = self.publisher(SimEvent, names.EVENTS, EVENTS_QOS)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._post_set)

    # --- parameters -----------------------------------------------------------------------------
    def values(self, section: Section, overrides: dict | None = None) -> dict:
        return read_section(self, section, overrides)

    def configure(self, overrides: dict):
        """Build the node's configuration from its parameters (overrides: the values being set)."""
        return None

    def apply(self, config) -> None:
        """Use a configuration that configure() accepted."""

    def _on_set(self, params):
        try:
            self.configure({p.name: p.value for p in params})
        except (ParameterError, TypeError, ValueError) as e:
            return SetParametersResult(successful=False, reason=str(e))
        self._changes = [(p.name, plain(self.get_parameter(p.name).value) if self.has_parameter(p.name) else None,
                          plain(p.value)) for p in params]
        return SetParametersResult(successful=True)

    def _post_set(self, _params) -> None:
        self.apply(self.configure({}))
        for name, old, new in getattr(self, "_changes", ()):
            if old != new:
                self.parameter_changed(name, old, new)
        self._changes = []

    def parameter_changed(self, name: str, old, new) -> None:
        """An accepted run-time change: a log line and a `parameter_set` event at the node's sim
        time, whose text `name = NEW (was OLD)` (JSON values) replay --regression applies."""
        text = parameter_set_text(name, old, new)
        self.get_logger().info(f"parameter set at t = {self.sim_time_ns() * 1e-9:.3f} s sim: {text}")
        self.event(SimEvent.INFO, PARAMETER_SET, text, self.sim_time_ns())

    # --- publishing -----------------------------------------------------------------------------
    def publisher(self, msg_type, topic: str, qos=RELIABLE) -> CountingPublisher:
        """A publisher whose messages are counted per topic (reported when the node stops)."""
        return CountingPublisher(self.create_publisher(msg_type, topic, qos), self.published, self.heartbeat)

    def lockstep_input(self, msg_type, topic: str, callback, sources: tuple, qos=RELIABLE):
        """A subscription whose callback gets only the messages that the graph's node(s) `sources`
        publish (sources.py); with accept_foreign (SOURCES) every publisher's."""
        if self.get_parameter(ACCEPT_FOREIGN.name).value:
            return self.create_subscription(msg_type, topic, callback, qos)
        if self._source_reader is None:   # the twins' node: no executor serves it
            self._source_reader = Node(f"{self.get_name()}{TWIN_SUFFIX}", namespace=self.get_namespace(),
                                       context=self.context, start_parameter_services=False, enable_rosout=False)
        return SourceCheck(self, self._source_reader, msg_type, topic, callback, qos, sources, self.refuse_foreign)

    def sim_time_ns(self) -> int:
        """The newest sim time the node knows [ns] (events of a node that knows none stamp 0)."""
        return 0

    def refuse_foreign(self, topic: str, who: str, n: int, _data: bytes = b"") -> None:
        """A message on `topic` from `who`, not the graph's publisher of it: counted (the report
        names every such publisher), logged and recorded as a `foreign_input` event the first
        times and then at 10, 100, 1000, ... messages."""
        self.foreign.setdefault(topic, {})[who] = n
        if announce(n):
            text = (f"{topic}: refused {n} message{'s' if n > 1 else ''} from {who}, which is not the graph's "
                    f"publisher of this topic (to swap in a node of your own, give it the graph's node name, "
                    f"or set accept_foreign)")
            self.get_logger().error(text)
            self.event(SimEvent.WARN, "foreign_input", text, self.sim_time_ns())

    def destroy_node(self):
        if self._source_reader is not None:
            self._source_reader.destroy_node()
            self._source_reader = None
        return super().destroy_node()

    def event(self, level: int, code: str, text: str, stamp_ns: int) -> None:
        ev = SimEvent(level=level, source=self.get_name(), code=code, text=text)
        set_time(ev.header.stamp, stamp_ns)
        self.pub_events.publish(ev)

    def reject(self, text: str, stamp_ns: int = 0) -> None:
        """Log and record rejected input; the node goes on."""
        self.rejected += 1
        self.get_logger().error(f"rejected input: {text}")
        self.event(SimEvent.WARN, "invalid_input", text, stamp_ns)

    def close(self) -> None:
        """Called by spin.run_node when the node stops: report what it published (a JSON file for
        the launcher, report.py, and a log line for a person)."""
        write_report(self.get_name(), self.report())
        self.get_logger().info(f"published counts: {json.dumps(dict(self.published))}")

    def report(self) -> dict:
        """The node's end-of-run report (JSON): what it published and how much input it rejected."""
        return {"node": self.get_name(), "published": dict(self.published), "rejected": self.rejected,
                "foreign": self.foreign}
