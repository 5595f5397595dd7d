"""Publish counters: every node reports how many messages it published per topic when it stops,
so a run can check that the bag holds exactly what was sent."""
from __future__ import annotations

from collections import Counter


class CountingPublisher:
    """A publisher that counts what it sends in `counter[topic]` (the resolved topic name), and
    tells the node's heartbeat (heartbeat.py) what it sent last."""

    def __init__(self, publisher, counter: Counter, heartbeat=None):
        self._pub, self._counter = publisher, counter
        self._beat = heartbeat if heartbeat is not None and heartbeat.enabled else None
        self.topic = publisher.topic_name

    def publish(self, msg) -> None:
        self._pub.publish(msg)
        self._counter[self.topic] += 1
        if self._beat is not None:
            self._beat.published(self.topic, msg, self._counter[self.topic])

    def get_subscription_count(self) -> int:
        return self._pub.get_subscription_count()
