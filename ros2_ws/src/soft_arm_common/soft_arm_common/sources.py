"""Input from the graph's own nodes only: subscriptions that know which node sent each message.

A stranger on the domain can publish on any of our topics. Its states must not advance a
controller's clock (a flood of future states deadlocked the lockstep), and its actuation must
not drive the arm. Each lockstep input therefore names the node that publishes it in the graph
(`sources`), and a message from any other publisher is refused, named and counted.

How the sender is known: rmw hands every take an rmw_message_info_t with the publisher's GID,
but rclpy's message info leaves the GID out (Jazzy: timestamps and sequence numbers only), the
EventsExecutor takes in C++, and it fails on callbacks that ask for the message info at all
(SystemError in spin_once, rclpy 7.1 wheel). So the served subscription is raw (CDR bytes), and
a twin subscription on the same topic lives on a node that no executor serves: when the served
one delivers a message, the twin's copies are taken with `rcl_take_serialized_message`
(ctypes), whose info has the GID, and the delivered bytes are paired with an equal twin copy.
(Two publishers sending the very same bytes: the first copy's publisher is named; the content
is the same either way.) The GID is looked up in the graph (`get_publishers_info_by_topic`) to
the publishing node's namespace and name, and the message is deserialised for the callback.
A message whose twin copy never comes (the twin matched its publisher after the served one did)
is ours only if every publisher on the topic is one of our sources.

What this does not stop: a stranger that takes one of our node names in our namespace (ROS 2
names are not authenticated without SROS2, and the Fast DDS wheel has no security plugins).
"""
from __future__ import annotations

import ctypes
import time
from collections import Counter, OrderedDict

from .schema import Param, Section

ACCEPT_FOREIGN = Param(
    "accept_foreign", False,
    doc="take lockstep input from any publisher, not only the graph's node for it (a test harness; to swap in a "
        "node of your own, give it the graph's node name with -r __node:=...)")

# Every node with lockstep input declares it (ROS-free: the graph's parameter file is made from it).
SOURCES = Section("", (ACCEPT_FOREIGN,), "Who a node takes its lockstep input from (sources.py)")

TWIN_SUFFIX = "_sources"   # the name of a node's twins' node: <node>_sources
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"   # rmw's node name of an endpoint whose participant is not discovered yet
NAME_WAIT = 1.0       # [s] how long a new publisher's node name is waited for (once per GID)
RECHECK = 2.0         # [s] how often a GID without a node name is looked up again

PAIR_WAIT = 0.25      # [s] how long a delivered message waits for its twin copy (normally microseconds); a
                      # copy that does not come is judged by SourceCheck.unpaired_sender
KEEP = 20000          # twin copies kept unpaired at most (the oldest go first)
DEPTH = 5000          # the served subscription's queue: a stranger's flood must not push our messages out
                      # (1000 lost 4 of the sim's states to a 2 s flood of 2541 on a loaded machine)
TWIN_DEPTH = 25000    # deeper than DEPTH, so the twin holds every message the served queue still holds


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p), ("reallocate", ctypes.c_void_p),
                ("zero_allocate", ctypes.c_void_p), ("state", ctypes.c_void_p)]


class _Bytes(ctypes.Structure):   # rcutils_uint8_array_t (= rcl_serialized_message_t)
    _fields_ = [("buffer", ctypes.POINTER(ctypes.c_uint8)), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _Gid(ctypes.Structure):     # rmw_gid_t, RMW_GID_STORAGE_SIZE = 16 (Jazzy)
    _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * 16)]


class _Info(ctypes.Structure):    # rmw_message_info_t
    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64), ("reception_sequence_number", ctypes.c_uint64),
                ("publisher_gid", _Gid), ("from_intra_process", ctypes.c_bool)]


_LIBS = {}


def _libs():
    if not _LIBS:
        rcl, rcutils = ctypes.CDLL("librcl.so"), ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(_Bytes), ctypes.c_size_t,
                                                    ctypes.POINTER(_Allocator)]
        rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_Bytes)]
        rcl.rcl_take_serialized_message.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Bytes),
                                                     ctypes.POINTER(_Info), ctypes.c_void_p]
        _LIBS.update(rcl=rcl, rcutils=rcutils)
    return _LIBS["rcl"], _LIBS["rcutils"]


class TwinTaker:
    """Takes a subscription that no executor serves, with the publisher's GID of each message."""

    def __init__(self, subscription):
        self.sub = subscription
        rcl, rcutils = _libs()
        self._rcl, self._rcutils = rcl, rcutils
        self._buf = _Bytes()
        alloc = rcutils.rcutils_get_default_allocator()
        if rcutils.rcutils_uint8_array_init(ctypes.byref(self._buf), 1024, ctypes.byref(alloc)) != 0:
            raise MemoryError("rcutils_uint8_array_init failed")

    def take(self):
        """Every queued message as (CDR bytes, publisher GID bytes)."""
        out = []
        info = _Info()
        with self.sub.handle:
            ptr = self.sub.handle.pointer
            while self._rcl.rcl_take_serialized_message(ptr, ctypes.byref(self._buf), ctypes.byref(info), None) == 0:
                out.append((ctypes.string_at(self._buf.buffer, self._buf.buffer_length),
                            bytes(info.publisher_gid.data)))
        return out

    def close(self) -> None:
        if self._buf.buffer:
            self._rcutils.rcutils_uint8_array_fini(ctypes.byref(self._buf))


class SourceCheck:
    """One input: `callback(msg)` for messages of the graph's `sources` (node names in the node's
    namespace); any other publisher's are refused through `refuse(topic, who, n, data)` (who:
    'namespace/name', n: how many of its messages were refused so far on this topic, data: the
    CDR bytes). raw: the callback gets the CDR bytes (the recorder)."""

    def __init__(self, node, reader, msg_type, topic: str, callback, qos, sources: tuple, refuse,
                 raw: bool = False):
        from rclpy.qos import HistoryPolicy, QoSProfile
        from rclpy.serialization import deserialize_message  # here: SOURCES stays importable without ROS

        self.node, self.callback, self.sources, self.refuse = node, callback, tuple(sources), refuse
        self.msg_type, self.raw, self.deserialize = msg_type, raw, deserialize_message
        served, twin_qos = (QoSProfile(depth=depth, reliability=qos.reliability, durability=qos.durability,
                                       history=HistoryPolicy.KEEP_LAST)
                            for depth in (max(qos.depth, DEPTH), TWIN_DEPTH))
        # the twin first: each subscription matches a publisher on its own, and a twin that matches it
        # later than the served one misses its first messages (see unpaired_sender)
        twin = reader.create_subscription(msg_type, topic, lambda _msg: None, twin_qos, raw=True)
        self.twin = TwinTaker(twin)
        self.sub = node.create_subscription(msg_type, topic, self._on_message, served, raw=True)
        self.topic = self.sub.topic_name
        self.unpaired: OrderedDict = OrderedDict()
        self.verdicts: dict[bytes, tuple[str, bool]] = {}
        self.unnamed: dict[bytes, float] = {}   # GID -> when it was last looked up without a name
        self.refused: Counter = Counter()

    def _sender(self, data: bytes) -> bytes | None:
        """The GID of the twin copy equal to `data` (waiting up to PAIR_WAIT for it)."""
        end = None
        while True:
            for copy, gid in self.twin.take():
                self.unpaired.setdefault(copy, []).append(gid)
            while len(self.unpaired) > KEEP:
                self.unpaired.popitem(last=False)
            gids = self.unpaired.get(data)
            if gids:
                gid = gids.pop(0)
                if not gids:
                    del self.unpaired[data]
                return gid
            end = end or time.monotonic() + PAIR_WAIT
            if time.monotonic() > end:
                return None
            time.sleep(0.0002)

    def who(self, gid: bytes | None) -> tuple[str, bool]:
        """('namespace/name' of the publisher with this GID, whether it is one of our sources). A
        GID seen for the first time is looked up in the graph, waiting up to NAME_WAIT for its
        node's name (discovery may know the endpoint before its participant's node names). A GID
        that still has no name (e.g. a plain DDS writer) is refused without waiting again, and
        looked up again at most every RECHECK seconds."""
        if gid is None:
            return "an unidentified publisher (no GID paired)", False
        if gid in self.verdicts:
            return self.verdicts[gid]
        now = time.monotonic()
        if gid in self.unnamed and now - self.unnamed[gid] < RECHECK:
            return f"a publisher whose node is not discovered (GID {gid.hex()})", False
        end = now + (NAME_WAIT if gid not in self.unnamed else 0.0)
        while True:
            ns = self.node.get_namespace()
            for info in self.node.get_publishers_info_by_topic(self.topic):
                if info.node_name != UNKNOWN_NODE:
                    name = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                    ours = info.node_namespace == ns and info.node_name in self.sources
                    self.verdicts[bytes(info.endpoint_gid[:16])] = (name, ours)
            if gid in self.verdicts:
                self.unnamed.pop(gid, None)
                return self.verdicts[gid]
            if time.monotonic() >= end:
                self.unnamed[gid] = time.monotonic()
                return f"a publisher whose node is not discovered (GID {gid.hex()})", False
            time.sleep(0.01)

    def unpaired_sender(self) -> tuple[str, bool]:
        """Who sent a delivered message whose twin copy did not come within PAIR_WAIT. The served
        subscription and its twin match each publisher separately, so the served one can take a
        publisher's first messages before the twin has matched it, and those copies never come to the
        twin (ci27 and the next run, on a loaded machine: the first /soft_arm/target message, refused,
        and the run exited 5). Such a message is ours only if every publisher that the graph knows on
        the topic is one of our sources, each named (waiting up to NAME_WAIT for the names). A stranger
        on the topic, or a publisher whose node has no name, leaves it refused as unidentified."""
        end = time.monotonic() + NAME_WAIT
        ns = self.node.get_namespace()
        while True:
            infos = self.node.get_publishers_info_by_topic(self.topic)
            if not any(i.node_name == UNKNOWN_NODE for i in infos) or time.monotonic() >= end:
                break
            time.sleep(0.01)
        if infos and all(i.node_name != UNKNOWN_NODE and i.node_namespace == ns and i.node_name in self.sources
                         for i in infos):
            names = sorted({f"{ns.rstrip('/')}/{i.node_name}" for i in infos})
            return " or ".join(names), True
        return self.who(None)

    def _on_message(self, data: bytes) -> None:
        gid = self._sender(bytes(data))
        who, ours = self.who(gid) if gid is not None else self.unpaired_sender()
        if ours:
            self.callback(data if self.raw else self.deserialize(data, self.msg_type))
            return
        self.refused[who] += 1
        self.refuse(self.topic, who, self.refused[who], data)


def subscriber_nodes(node, topic: str) -> int:
    """How many nodes subscribe to `topic`, the twins' nodes not counted (a start condition counts
    the graph's readers, and a node with a twin has two subscriptions)."""
    return len({(i.node_namespace, i.node_name) for i in node.get_subscriptions_info_by_topic(topic)
                if not i.node_name.endswith(TWIN_SUFFIX)})


def announce(n: int) -> bool:
    """Whether the n-th refusal from one publisher is logged: the first 3, then 10, 100, 1000, ..."""
    return n <= 3 or (n >= 10 and str(n).rstrip("0") == "1")
