"""One BLAS thread in every soft_arm process (each node, the composed container, the in-process
loop), unless $SOFT_ARM_BLAS_THREADS says otherwise.

Why: our matrices are small (the allocation's 2 x 2 systems, the statics' and the EKF's few hundred
square), where a second thread buys nothing, while each of the graph's processes holding a pool of
its own oversubscribes the cores: on this 2-core machine beside a test run, silicone_hanging in
process ran at 1.56x real time with OpenBLAS's default two threads and at 4.46x with one, the same
numbers to the last digit. And OpenBLAS's threaded factorisations round differently from the
single-threaded ones, so a result that depended on the machine's core count (docs/studies.md:
1e-12 relative in the static rows) now does not. Dask's study workers run one thread already.
"""
from __future__ import annotations

import contextlib
import os

ENV = "SOFT_ARM_BLAS_THREADS"


def blas_threads() -> int:
    """The BLAS threads a soft_arm process uses: $SOFT_ARM_BLAS_THREADS, 1 by default."""
    raw = os.environ.get(ENV, "1")
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"{ENV} = {raw!r}: must be an integer >= 1 (the BLAS threads of a soft_arm process)")
    return n


def _limits():
    """threadpoolctl's limits of blas_threads() on every BLAS pool, numpy's and scipy's (both
    loaded first: a limit reaches only the libraries already loaded, and scipy's OpenBLAS, which
    expm and numba's dot use, would otherwise come later with its default pool)."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=blas_threads(), user_api="blas")


def limit_blas_threads() -> None:
    """Limit the process's BLAS pools to blas_threads(), for good."""
    _limits()


@contextlib.contextmanager
def blas_threads_limited():
    """blas_threads() BLAS threads inside the block, the process's own setting after it."""
    with _limits():
        yield
