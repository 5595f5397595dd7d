"""The one seam to the distributed engine: Dask distributed. A LocalCluster of worker processes
(one thread each: a case is CPU-bound Python and numba) by default, or the scheduler of a cluster
that is already running (`--scheduler tcp://host:port`). Workers are long-lived, so each compiles
the kernels once (run_case.py warms them up before its first case).

    engine = DaskEngine(scheduler=None, workers=2)
    for result in engine.map(fn, items, *args):   # as they complete
        ...
    engine.close()
"""
from __future__ import annotations

import logging
import os
from collections.abc import Iterable, Iterator
from typing import Protocol


class Engine(Protocol):
    def map(self, fn, items: Iterable, *args) -> Iterator: ...

    def close(self) -> None: ...


def _die_with_parent() -> None:
    """In a LocalCluster worker: exit when the runner that started it is gone, even after a
    SIGKILL, so that a killed study leaves no worker behind. A thread watches the parent process
    (PR_SET_PDEATHSIG is no help here: it follows the thread that started the worker)."""
    import threading
    import time

    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="soft_arm_watch_runner", daemon=True).start()


try:
    from distributed import WorkerPlugin
except ImportError:  # pragma: no cover (distributed is pinned in requirements)
    WorkerPlugin = object


class ClosedAtHeartbeat(logging.Filter):
    """Drops a LocalCluster worker's "Failed to communicate with scheduler during heartbeat" when
    the scheduler closed the stream (CommClosedError): at a study's end the scheduler can close
    while a loaded worker still beats, and Dask printed a 30-line traceback after a study that had
    ended well. Every other record passes, a heartbeat that times out or is refused too."""

    def filter(self, record: logging.LogRecord) -> bool:
        from distributed.comm.core import CommClosedError

        exc = record.exc_info[1] if record.exc_info else None
        return not (record.getMessage().startswith("Failed to communicate with scheduler during heartbeat")
                    and isinstance(exc, CommClosedError))


class DieWithRunner(WorkerPlugin):
    """A worker plugin (it also runs in workers that a nanny restarts): _die_with_parent, and the
    worker's log without the heartbeat that finds the scheduler closed (ClosedAtHeartbeat)."""

    name = "soft_arm_die_with_runner"

    def setup(self, worker) -> None:
        _die_with_parent()
        logging.getLogger("distributed.worker").addFilter(ClosedAtHeartbeat())


class DaskEngine:
    def __init__(self, scheduler: str | None = None, workers: int | None = None):
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout="20s")
            except OSError as e:
                from .study_file import StudyError
                raise StudyError(f"--scheduler {scheduler}: no Dask scheduler answers there ({e})") from None
        else:
            # Dask's default queuing (worker-saturation 1.1): a worker gets its next case when it
            # is nearly free, so cases run in the study's order and a study stopped half-way
            # leaves whole arms. Sending every case at the start (worker-saturation inf) cut the
            # overhead to 2.4 ms a task but let work stealing run them out of order (bench, docs).
            # No dashboard; the scheduler's HTTP server (health routes) on a free port, so that two
            # studies side by side do not both ask for 8787 (Dask then warns and takes another)
            self.cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                        processes=True, dashboard_address=None, silence_logs=40,
                                        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
            self.client = Client(self.cluster)
            self.client.register_plugin(DieWithRunner())

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info()["workers"])

    def map(self, fn, items: Iterable, *args) -> Iterator:
        """fn(*args, item) for every item on the cluster; results as they complete. A task whose
        worker died gives fn's error convention: (item, exception). The tasks go to the scheduler
        in one message and the results come back in batches (client.map; as_completed with its
        results), not one submit and one fetch a task."""
        from functools import partial

        from distributed import as_completed

        items = list(items)
        futures = self.client.map(partial(fn, *args), items, pure=False)
        item_of = {f.key: item for f, item in zip(futures, items, strict=True)}
        for fut, result in as_completed(futures, with_results=True, raise_errors=False):
            if fut.status == "error":   # (type, exception, traceback): a worker lost mid-case, its row says so
                yield item_of[fut.key], result[1]
            else:
                yield item_of[fut.key], result

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
