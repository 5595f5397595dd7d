"""rosbag2 bag writer (metadata version 9, MCAP storage), as Jazzy's writer makes it: the MCAP file
by the `mcap` library's writer (chunk, data-section and summary CRCs), the rosbag2 metadata in
metadata.yaml and in the file's "rosbag2" metadata record, ros_distro jazzy.

- Complete ros2msg schemas (dependencies appended) come from the typestore, with their RIHS01 type
  hash (type_description_hash in metadata.yaml, topic_type_hash in the channel metadata).
- offered_qos_profiles are recorded per topic from the publishers' endpoint info.
- The CDR encapsulation header declares the padding after a message's last field (the options'
  two low bits, DDS-XTypes 7.6.3.1.2), which the DDS serializer leaves undeclared.
- Messages are buffered briefly and written sorted by (timestamp, topic, arrival), so that the
  same run gives the same bag even when DDS delivers topics in another order.
- flush() closes the open MCAP chunk and flushes the file: after a hard kill everything up to
  the last flush can be recovered (see recover.py).
"""
from __future__ import annotations

import bisect
import os
from io import StringIO
from pathlib import Path

import yaml
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.writer import dump_qos_v9

from .errors import BagExistsError
from .typestore import store_with, typestore

ROS_DISTRO = "jazzy"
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


def declare_padding(data: bytes, msgtype: str) -> bytes:
    """The CDR message with its trailing padding (the bytes after the last field, 0 to 3) declared
    in the encapsulation options; bytes that do not decode as msgtype are returned as they are."""
    ts = typestore()
    try:
        exact = len(ts.serialize_cdr(ts.deserialize_cdr(bytes(data), msgtype), msgtype))
    except Exception:  # noqa: BLE001 (a stranger's bytes: recorded as received)
        return bytes(data)
    pad = len(data) - exact
    if not 0 <= pad <= 3 or len(data) < 4 or (data[3] & 3) == pad:
        return bytes(data)
    out = bytearray(data)
    out[3] = (out[3] & ~3) | pad
    return bytes(out)


def _dump_qos(profiles) -> tuple[object, str]:
    """offered_qos_profiles as rosbag2 v9 writes them: (the list for metadata.yaml, the same list
    as YAML text for the MCAP channel metadata)."""
    dumped = dump_qos_v9(list(profiles))
    if isinstance(dumped, str):
        return dumped, dumped
    out = StringIO()
    yaml.safe_dump(dumped, out, default_flow_style=False)
    return dumped, out.getvalue().strip()


class BagWriter:
    """A rosbag2 bag (MCAP) written to a new directory. A context manager: leaving the `with`
    block closes the bag (also on an exception, so that what was written stays readable).

        with BagWriter(path) as bag:
            bag.add_topic("/soft_arm/state", "soft_arm_msgs/msg/RodState")
            bag.write("/soft_arm/state", stamp_ns, cdr_bytes)
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        if self.path.exists():
            raise BagExistsError(f"bag path {self.path} exists: rosbag2 bags are written to a new directory")
        self.path.mkdir(parents=True)
        self.file_name = f"{self.path.name}.mcap"
        self.stream = open(self.path / self.file_name, "xb")  # noqa: SIM115 (closed in close())
        self.mcap = McapWriter(self.stream, compression=CompressionType.NONE, enable_crcs=True, enable_data_crcs=True)
        from importlib.metadata import version
        self.mcap.start(profile="ros2", library=f"soft_arm (mcap {version('mcap')})")
        self.topics: dict[str, dict] = {}
        self.schemas: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.custom_data: dict[str, str] = {}
        self.pending: list[tuple[int, str, int, bytes]] = []
        self._arrival = 0
        self.first = self.last = None
        self.closed = False

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def set_custom_data(self, key: str, value: str) -> None:
        """A string in metadata.yaml's custom_data (rosbag2 keeps it with the bag)."""
        self.custom_data[key] = value

    def add_topic(self, topic: str, msgtype: str, qos_profiles=(), schema: str | None = None) -> None:
        """msgtype as 'pkg/msg/Type'; schema: a recorded ros2msg definition to keep (recover copies a
        bag that an older .msg wrote), else the current one."""
        ts = typestore() if schema is None else store_with({msgtype: schema})
        rihs01 = ts.hash_rihs01(msgtype)
        if msgtype not in self.schemas:
            msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
            self.schemas[msgtype] = self.mcap.register_schema(msgtype, "ros2msg", msgdef.encode())
        qos, qos_text = _dump_qos(qos_profiles)
        channel = self.mcap.register_channel(topic, "cdr", self.schemas[msgtype],
                                             {"offered_qos_profiles": qos_text, "topic_type_hash": rihs01})
        self.topics[topic] = {"id": channel, "type": msgtype, "qos": qos, "hash": rihs01}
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
            t = self.topics[topic]
            self.mcap.add_message(t["id"], log_time=ts, data=declare_padding(data, t["type"]), publish_time=ts)
            self.first = ts if self.first is None else min(self.first, ts)
            self.last = ts if self.last is None else max(self.last, ts)
        self.pending = self.pending[n:]

    def flush(self) -> None:
        """Write buffered messages (all but those of the 3 newest stamps), close the chunk, flush the file."""
        self._drain(keep_stamps=3)
        self.mcap.flush()
        os.fsync(self.stream.fileno())

    def metadata(self) -> dict:
        """rosbag2_bagfile_information (version 9), as Jazzy writes it."""
        start = self.first or 0
        duration = max(0, (self.last or 0) - start)
        count = sum(self.counts.values())
        return {
            "version": 9, "storage_identifier": "mcap", "relative_file_paths": [self.file_name],
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": topic, "type": t["type"], "serialization_format": "cdr",
                                    "offered_qos_profiles": t["qos"], "type_description_hash": t["hash"]},
                 "message_count": self.counts[topic]} for topic, t in self.topics.items()],
            "compression_format": "", "compression_mode": "",
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": self.custom_data or None, "ros_distro": ROS_DISTRO,
        }

    def close(self) -> dict:
        """Write everything, the MCAP summary and metadata.yaml. Returns message counts per topic."""
        if not self.closed:
            self._drain(keep_stamps=0)
            info = self.metadata()
            self.mcap.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False).strip()})
            self.mcap.finish()
            self.stream.close()
            tmp = self.path / "metadata.yaml.tmp"
            tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
            tmp.replace(self.path / "metadata.yaml")
            self.closed = True
        return dict(self.counts)


