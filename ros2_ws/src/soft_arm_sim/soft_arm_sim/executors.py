"""How every node process spins and stops.

rclpy's default signal handling raises KeyboardInterrupt wherever the interpreter happens to be,
for example half-way through writing a bag chunk. Instead, SIGINT and SIGTERM only set a flag;
the spin loop sees it between callbacks and the node shuts down cleanly.
"""
from __future__ import annotations

import os
import signal

import rclpy
from rclpy.signals import SignalHandlerOptions


def init(argv) -> None:
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)


def make_executor():
    """rclpy's SingleThreadedExecutor by default. SOFT_ARM_EXECUTOR=events selects the experimental
    EventsExecutor, which on this rclpy (7.1.6) did not start the graph and ignored SIGINT."""
    if os.environ.get("SOFT_ARM_EXECUTOR", "single") != "events":
        return rclpy.executors.SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def spin_until_stopped(executor, done=None, period: float = 0.05) -> str:
    """Spin until SIGINT/SIGTERM or until the future `done` completes. Returns why it stopped."""
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while stop["signal"] is None and not (done is not None and done.done()) and rclpy.ok():
            executor.spin_once(timeout_sec=period)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return f"signal {stop['signal']}" if stop["signal"] is not None else "done"
