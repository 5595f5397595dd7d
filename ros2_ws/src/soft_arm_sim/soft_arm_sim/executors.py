"""Executor choice for the nodes' processes."""
from __future__ import annotations

import os

import rclpy


def make_executor():
    """rclpy's SingleThreadedExecutor by default. SOFT_ARM_EXECUTOR=events selects the experimental
    EventsExecutor, which on this rclpy (7.1.6) did not start the graph and ignored SIGINT."""
    if os.environ.get("SOFT_ARM_EXECUTOR", "single") != "events":
        return rclpy.executors.SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()
