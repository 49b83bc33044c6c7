"""BLAS threads: one by default while the package solves.

SLSQP (the direct solver) works on dense matrices of a few hundred rows; on
such small problems a multi-threaded BLAS, as numpy's and scipy's wheels
bring, spends more time synchronising threads than computing (measured: the
obstacle slice 1.02 s with 2 OpenBLAS threads on a loaded 2-core machine,
0.11 s with one; `benchmarks/bench_direct.py`). `threadpoolctl`, a core
dependency, limits the threads of every BLAS loaded at the time of the call,
with no environment variable needed.
"""

import contextlib

__all__ = ["blas_threads"]


@contextlib.contextmanager
def blas_threads(limit=1):
    """Limit BLAS to ``limit`` threads within the block (``None``: leave it alone).

    The limit applies to the BLAS libraries loaded when the block starts, so
    the solvers enter it after importing scipy's optimisers and linear algebra.

    Parameters
    ----------
    limit : int or None
        Maximum number of BLAS threads in the block; None leaves them alone.

    Yields
    ------
    threadpoolctl.threadpool_limits or None
        The active limiter, None when ``limit`` is None.
    """
    if limit is None:
        yield None
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=int(limit), user_api="blas") as ctl:
        yield ctl
