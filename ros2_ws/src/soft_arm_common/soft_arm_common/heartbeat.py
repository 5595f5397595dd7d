"""A node's heartbeat, for the launcher's watchdog (launcher.Launcher.wait): what the node published
last, per topic (how many, and the newest message's sim-time stamp), written with the wall time to
$SOFT_ARM_REPORT_DIR/<node>.beat.json every PERIOD seconds of wall time by a timer on the node's
executor. So the file's age says whether the node still spins (a node stuck in a callback stops
beating), and its stamps say how far the node got: the run progresses while the simulator's
newest state stamp grows, and when it stalls the first node of the loop whose newest answer is
behind that state is the one that stopped. Without $SOFT_ARM_REPORT_DIR (a node run by hand) no
file is written.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

from .report import REPORT_DIR

PERIOD = 0.5   # [s] wall time between two writes
SUFFIX = ".beat.json"


def stamp_ns(msg) -> int | None:
    """The sim time [ns] a message is for: its header's stamp (or a Clock's clock); None without."""
    stamp = getattr(getattr(msg, "header", None), "stamp", None) or getattr(msg, "clock", None)
    return None if stamp is None else int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class Heartbeat:
    """The node's side: published() on every publish (a dict update), write() on the timer."""

    def __init__(self, node_name: str, folder: str | None = None):
        folder = os.environ.get(REPORT_DIR) if folder is None else folder
        self.path = Path(folder) / f"{node_name}{SUFFIX}" if folder else None
        self.node = node_name
        self.topics: dict[str, list] = {}   # topic -> [count, newest stamp ns or None]
        self.finished = False

    @property
    def enabled(self) -> bool:
        return self.path is not None

    def published(self, topic: str, msg, count: int) -> None:
        entry = self.topics.get(topic)
        if entry is None:
            entry = self.topics[topic] = [0, None]
        entry[0] = count
        s = stamp_ns(msg)
        if s is not None and (entry[1] is None or s > entry[1]):
            entry[1] = s

    def finish(self) -> None:
        """The node's work is done (the simulator's run is over): said at once, since the node's
        shutdown (its last messages let out) keeps the timer from beating."""
        self.finished = True
        self.write()

    def write(self) -> None:
        if self.path is None:
            return
        data = {"node": self.node, "wall": time.time(), "finished": self.finished,
                "topics": {t: {"count": c, "stamp_ns": s} for t, (c, s) in self.topics.items()}}
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            tmp.write_text(json.dumps(data, sort_keys=True))
            tmp.replace(self.path)
        except OSError:   # a full disk: the watchdog then sees an old beat, the run itself goes on
            pass


def read_beat(folder: Path, node_name: str) -> dict | None:
    """The newest heartbeat node_name wrote in folder, or None (none yet, or unreadable)."""
    try:
        return json.loads((Path(folder) / f"{node_name}{SUFFIX}").read_text())
    except (OSError, ValueError):
        return None


def finished(beat: dict | None) -> bool:
    """Whether the beat's node said its work is done (Heartbeat.finish)."""
    return bool(beat and beat.get("finished"))


def newest_stamp(beat: dict | None, topic: str) -> int | None:
    """[ns] the newest stamp the beat's node published on `topic` (a resolved name, or a relative
    one matched at the end), or None."""
    if not beat:
        return None
    for name, entry in beat.get("topics", {}).items():
        if name == topic or name.endswith("/" + topic):
            return entry.get("stamp_ns")
    return None
