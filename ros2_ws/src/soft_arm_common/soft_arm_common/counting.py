"""Publish counters: every node reports how many messages it published per topic when it stops,
so a run can check that the bag holds exactly what was sent."""
from __future__ import annotations

from collections import Counter


class CountingPublisher:
    """A publisher that counts what it sends in `counter[topic]` (the resolved topic name)."""

    def __init__(self, publisher, counter: Counter):
        self._pub, self._counter = publisher, counter
        self.topic = publisher.topic_name

    def publish(self, msg) -> None:
        self._pub.publish(msg)
        self._counter[self.topic] += 1

    def get_subscription_count(self) -> int:
        return self._pub.get_subscription_count()
