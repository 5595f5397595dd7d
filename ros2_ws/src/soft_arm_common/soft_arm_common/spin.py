"""How every node process starts, spins and stops: `run_node` is each executable's main().

rclpy's default signal handling raises KeyboardInterrupt wherever the interpreter happens to be,
for example half-way through writing a bag chunk. Instead, SIGINT and SIGTERM only set a flag;
the spin loop sees it between callbacks and the node shuts down cleanly.
"""
from __future__ import annotations

import os
import signal
import sys
import time

import rclpy
from rclpy.signals import SignalHandlerOptions

from .errors import ParameterError

EXECUTORS = ("events", "single")


def executor_kind(kind: str | None = None) -> str:
    kind = os.environ.get("SOFT_ARM_EXECUTOR", "events") if kind is None else kind
    if kind not in EXECUTORS:
        raise ValueError(f"SOFT_ARM_EXECUTOR = {kind!r}: must be one of {', '.join(EXECUTORS)}")
    return kind


def init(argv) -> None:
    """rclpy's init without its signal handlers, in a process with one BLAS thread (blas.py)."""
    from .blas import limit_blas_threads

    try:
        executor_kind()  # a bad SOFT_ARM_EXECUTOR stops the process before it joins the graph
        limit_blas_threads()
    except ValueError as e:
        raise SystemExit(str(e)) from None
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)


def make_executor(kind: str | None = None, context=None):
    """The executor every node process spins. `kind` defaults to $SOFT_ARM_EXECUTOR, else "events".

    "events": rclpy's EventsExecutor (rclpy.experimental, in Jazzy since rclpy 7.1.4). Its wait
    loop is C++, which roughly halves the CPU each message costs in rclpy: the lockstep graph's
    real-time factor went from 1.2 to 2.0-2.2 on 2 cores (docs/benchmarks.md).
    "single": rclpy's SingleThreadedExecutor, the conservative fallback.
    """
    if executor_kind(kind) == "single":
        return rclpy.executors.SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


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


LET_OUT = 3.0   # [s] at most, in all, for the subscribers' acknowledgements on a stop (the launcher's grace is 5 s)


def let_out(node, timeout: float = LET_OUT) -> bool:
    """Wait until every reliable subscriber has acknowledged what the node's publishers sent, at
    most `timeout` [s] in all; whether all were. DDS acknowledges on its own threads, so the
    executor need not spin. A participant that goes drops what it has not delivered yet: on a
    loaded machine a node that exits right after its last publish lost those messages to a
    recorder that had not yet been scheduled (launch_graph's MISSING, exit 4)."""
    from rclpy.duration import Duration

    end = time.monotonic() + timeout
    acked = True
    for pub in list(node.publishers):
        left = end - time.monotonic()
        acked = left > 0 and pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and acked
    return acked


def run_node(factory, argv=None, refused=(ParameterError,)) -> int:
    """The main() of every soft_arm executable: build the node, spin it until it is done (its
    `done` future, if it has one) or signalled, then stop it cleanly.

    The node may define `on_stopped(executor, why)` (work after spinning, e.g. let the last
    messages out); then every reliable subscriber's acknowledgement of what it sent is waited for
    (let_out), and `close()` (release resources after the executor is down). Exit code: 2 when
    the factory refuses its parameters (exceptions in `refused`, one line on stderr), else the
    node's `exit_code` (0 by default).
    """
    init(argv if argv is not None else sys.argv)
    try:
        node = factory()
    except refused as e:
        print(f"invalid parameters: {e}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = make_executor()
    executor.add_node(node)
    try:
        why = spin_until_stopped(executor, getattr(node, "done", None))
        if hasattr(node, "on_stopped"):
            node.on_stopped(executor, why)
        let_out(node)
    finally:
        executor.shutdown()
        if hasattr(node, "close"):
            node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return getattr(node, "exit_code", 0)


class _AnyDone:
    """Done when any of the futures is (spin_until_stopped's `done`); which: the first that was."""

    def __init__(self, named: dict):
        self.named, self.which = named, None

    def done(self) -> bool:
        for name, fut in self.named.items():
            if fut.done():
                self.which = self.which or name
                return True
        return False


def run_nodes(factories: dict, last: tuple = (), argv=None, refused=(ParameterError,)) -> tuple[int, str | None]:
    """Several nodes in one process on one executor, as a ROS user composes nodes in a container
    (the composed graph, soft_arm_bringup/container.py): what run_node does for one node, in the
    order a graph stops. `factories` {name: factory} are built in order; the run ends when any
    node's `done` future completes, or on SIGINT/SIGTERM; then every node's on_stopped(), those in
    `last` (the recorder, which drains what is still in flight) after the others, the
    acknowledgements (let_out), and close() in the same order. Returns (exit code, the node whose
    `done` ended the run, or None): 2 when a factory refuses its parameters (the others built so
    far are destroyed), else the exit_code of the node that ended the run (0 by default)."""
    init(argv if argv is not None else sys.argv)
    nodes: dict = {}
    try:
        for name, factory in factories.items():
            nodes[name] = factory()
    except refused as e:
        print(f"invalid parameters: {e}", file=sys.stderr)
        for node in nodes.values():
            node.destroy_node()
        rclpy.try_shutdown()
        return 2, None
    executor = make_executor()
    for node in nodes.values():
        executor.add_node(node)
    order = [n for n in nodes if n not in last] + [n for n in nodes if n in last]
    ended = _AnyDone({n: node.done for n, node in nodes.items() if getattr(node, "done", None) is not None})
    try:
        why = spin_until_stopped(executor, ended)
        for name in order:
            if hasattr(nodes[name], "on_stopped"):
                nodes[name].on_stopped(executor, why)
        end = time.monotonic() + LET_OUT
        for name in order:
            let_out(nodes[name], max(end - time.monotonic(), 0.0))
    finally:
        executor.shutdown()
        for name in order:
            if hasattr(nodes[name], "close"):
                nodes[name].close()
        for node in nodes.values():
            node.destroy_node()
        rclpy.try_shutdown()
    return getattr(nodes.get(ended.which), "exit_code", 0), ended.which
