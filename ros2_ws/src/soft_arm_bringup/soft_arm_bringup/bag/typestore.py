"""A rosbags typestore for ROS 2 Jazzy plus soft_arm_msgs, from the .msg files themselves, and the
one that decodes a given bag as it was recorded (typestore_of)."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from rosbags.interfaces import MessageDefinitionFormat
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

SOURCE_MSG_DIR = Path(__file__).resolve().parents[3] / "soft_arm_msgs" / "msg"


def msg_dir() -> Path:
    """The installed soft_arm_msgs/msg (or the source tree's when not installed)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        d = Path(get_package_share_directory("soft_arm_msgs")) / "msg"
        if d.is_dir():
            return d
    except Exception:  # noqa: BLE001 (no ament index: offline analysis on a machine without the workspace)
        pass
    return SOURCE_MSG_DIR


def _our_types() -> dict:
    types = {}
    for f in sorted(msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"soft_arm_msgs/msg/{f.stem}"))
    return types


@lru_cache(maxsize=1)
def typestore():
    ts = get_typestore(Stores.ROS2_JAZZY)  # pinned: Stores.LATEST moves
    ts.register(_our_types())
    return ts


def typestore_of(connections):
    """The typestore that decodes a bag's connections as they were written (store_with their
    recorded ros2msg schemas)."""
    return store_with({c.msgtype: c.msgdef.data for c in connections
                       if c.msgdef.format == MessageDefinitionFormat.MSG})


def store_with(definitions: dict):
    """Ours, except that a soft_arm_msgs type whose recorded definition differs from the current
    .msg file (e.g. a bag from before a field was added) takes the recorded one. definitions:
    msgtype -> ros2msg schema text (dependencies appended), as a bag stores it."""
    ours = _our_types()
    recorded = {}
    for msgtype, text in definitions.items():
        if not msgtype.startswith("soft_arm_msgs/"):
            continue
        for name, fields in get_types_from_msg(text, msgtype).items():
            if name.startswith("soft_arm_msgs/") and ours.get(name) != fields:
                recorded[name] = fields
    if not recorded:
        return typestore()
    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register({**ours, **recorded})
    return ts
