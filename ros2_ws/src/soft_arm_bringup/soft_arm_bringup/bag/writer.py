"""rosbag2 bag writer (metadata version 9, MCAP storage) on top of rosbags.

- Complete ros2msg schemas (dependencies appended) come from the typestore.
- offered_qos_profiles are recorded per topic from the publishers' endpoint info.
- Messages are buffered briefly and written sorted by (timestamp, topic, arrival), so that the
  same run gives the same bag even when DDS delivers topics in another order.
- flush() closes the open MCAP chunk and flushes the file: after a hard kill everything up to
  the last flush can be recovered (see recover.py).
"""
from __future__ import annotations

import bisect
import os
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer

from .errors import BagExistsError
from .typestore import typestore

_INF = QosTime(2147483647, 4294967295)


def qos_from_rclpy(profile) -> Qos:
    """rclpy QoSProfile -> rosbags Qos (what rosbag2 stores as offered_qos_profiles)."""
    def t(d):
        ns = int(d.nanoseconds) if hasattr(d, "nanoseconds") else 0
        return _INF if ns <= 0 or ns >= 2**62 else QosTime(ns // 10**9, ns % 10**9)
    return Qos(history=QosHistory(int(profile.history)), depth=int(profile.depth),
               reliability=QosReliability(int(profile.reliability)), durability=QosDurability(int(profile.durability)),
               deadline=t(profile.deadline), lifespan=t(profile.lifespan),
               liveliness=QosLiveliness(int(profile.liveliness)),
               liveliness_lease_duration=t(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def header_stamp_ns(data: bytes, offset: int = 4) -> int:
    """Stamp of a CDR message with a builtin_interfaces/Time at `offset` (4: a Header or Clock first)."""
    order = "little" if data[1] == 1 else "big"
    sec = int.from_bytes(data[offset:offset + 4], order, signed=True)
    nsec = int.from_bytes(data[offset + 4:offset + 8], order)
    return sec * 1_000_000_000 + nsec


# Where the time stamp sits in each recorded type's CDR (after the 4-byte encapsulation header).
STAMP_OFFSETS = {"visualization_msgs/msg/MarkerArray": 8}   # uint32 length, then markers[0].header


def stamp_of(msgtype: str):
    """fn(data) -> stamp [ns] or None when the message carries none we can read."""
    offset = STAMP_OFFSETS.get(msgtype, 4)
    has_time_first = msgtype.startswith("soft_arm_msgs/") or msgtype in (
        "rosgraph_msgs/msg/Clock", "visualization_msgs/msg/MarkerArray")

    def fn(data: bytes):
        if not has_time_first or len(data) < offset + 8:
            return None
        return header_stamp_ns(data, offset)
    return fn


class BagWriter:
    def __init__(self, path: Path):
        self.path = Path(path)
        if self.path.exists():
            raise BagExistsError(f"bag path {self.path} exists: rosbag2 bags are written to a new directory")
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections = {}
        self.counts: dict[str, int] = {}
        self.pending: list[tuple[int, str, int, bytes]] = []
        self._arrival = 0
        self.closed = False

    def set_custom_data(self, key: str, value: str) -> None:
        """A string in metadata.yaml's custom_data (rosbag2 keeps it with the bag)."""
        self.writer.set_custom_data(key, value)

    def add_topic(self, topic: str, msgtype: str, qos_profiles=()) -> None:
        """msgtype as 'pkg/msg/Type'."""
        self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=typestore(),
                                                             offered_qos_profiles=list(qos_profiles))
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        self.pending.append((timestamp_ns, topic, self._arrival, bytes(data)))
        self._arrival += 1
        self.counts[topic] += 1

    def _drain(self, keep_stamps: int) -> None:
        """Write the pending messages sorted, all but those of the `keep_stamps` newest stamps: a
        lockstep step's last messages (command, actuation) may still be in flight when its state
        is here, and holding them back keeps the file in time order across chunks."""
        if not self.pending:
            return
        self.pending.sort()
        n = len(self.pending)
        if keep_stamps > 0:
            stamps = sorted({m[0] for m in self.pending})
            n = 0 if len(stamps) <= keep_stamps else bisect.bisect_left(self.pending, (stamps[-keep_stamps],))
        for ts, topic, _, data in self.pending[:n]:
            self.writer.write(self.connections[topic], ts, data)
        self.pending = self.pending[n:]

    def flush(self) -> None:
        """Write buffered messages (all but those of the 3 newest stamps), close the chunk, flush the file."""
        self._drain(keep_stamps=3)
        sync_chunk(self.writer)

    def close(self) -> dict:
        """Write everything, the MCAP summary and metadata.yaml. Returns message counts per topic."""
        if not self.closed:
            self._drain(keep_stamps=0)
            self.writer.close()
            self.closed = True
        return dict(self.counts)


def sync_chunk(writer: Writer) -> bool:
    """Close the open MCAP chunk of a rosbags Writer and fsync the file, so that everything written
    so far survives a hard kill (recover.py reads it back). Returns whether a chunk was closed.

    rosbags has no public call for this: it is the one place that touches its MCAP storage's
    internals (`storage.chunk`, `close_chunk()`, `bio`), checked against the pinned rosbags by
    tests/test_bag.py. Raises AttributeError naming what changed if a rosbags update moves them.
    """
    storage = writer.storage
    if storage is None:
        return False
    for attr in ("chunk", "close_chunk", "bio"):
        if not hasattr(storage, attr):
            raise AttributeError(f"rosbags MCAP storage has no '{attr}': sync_chunk needs updating for this rosbags")
    closed = storage.chunk is not None and bool(storage.chunk.msgs)
    if closed:
        storage.close_chunk()
    storage.bio.flush()
    os.fsync(storage.bio.fileno())
    return closed
