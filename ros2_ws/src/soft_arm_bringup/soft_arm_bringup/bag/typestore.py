"""A rosbags typestore for ROS 2 Jazzy plus soft_arm_msgs, from the .msg files themselves."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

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


@lru_cache(maxsize=1)
def typestore():
    ts = get_typestore(Stores.ROS2_JAZZY)  # pinned: Stores.LATEST moves
    types = {}
    for f in sorted(msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"soft_arm_msgs/msg/{f.stem}"))
    ts.register(types)
    return ts
