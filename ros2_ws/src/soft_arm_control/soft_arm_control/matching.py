"""Pair messages from two topics by stamp (ROS-free): the controllers act on a state only with
the target or command that carries the same stamp."""
from __future__ import annotations


class StampMatcher:
    """Buffers up to `depth` items per side keyed by stamp [ns]; pop_pair(stamp) when both exist.

    When a side is full the newest stamp goes: the loop pairs stamps in increasing order, so the
    items it needs next are the oldest ones, and a burst of far-future stamps (a stray publisher,
    a clock jump) must not push them out.
    """

    def __init__(self, depth: int = 64):
        self.depth = depth
        self.left: dict[int, object] = {}
        self.right: dict[int, object] = {}

    def _put(self, side: dict, stamp: int, item) -> bool:
        duplicate = stamp in side
        side[stamp] = item
        while len(side) > self.depth:
            side.pop(max(side))
        return duplicate

    def put_left(self, stamp: int, item) -> bool:
        """Store; returns True if this stamp was already there (a duplicate)."""
        return self._put(self.left, stamp, item)

    def put_right(self, stamp: int, item) -> bool:
        return self._put(self.right, stamp, item)

    def pop_pair(self, stamp: int):
        if stamp in self.left and stamp in self.right:
            a, b = self.left.pop(stamp), self.right.pop(stamp)
            for side in (self.left, self.right):  # anything older can never pair now
                for old in [s for s in side if s < stamp]:
                    side.pop(old)
            return a, b
        return None
