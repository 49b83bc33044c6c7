"""BLAS threads: one by default while the package solves.

SLSQP (the direct solver) works on dense matrices of a few hundred rows; on
such small problems a multi-threaded BLAS, as numpy's and scipy's wheels
bring, spends more time synchronising threads than computing (measured: the
obstacle slice 1.02 s with 2 OpenBLAS threads on a loaded 2-core machine,
0.11 s with one; `benchmarks/bench_direct.py`). `threadpoolctl`, a core
dependency, limits the threads of every BLAS loaded at the time of the call,
with no environment variable needed.

CasADi's IPOPT (the sparse NLP solver of the direct method) factorises with
MUMPS on CasADi's own OpenBLAS, ``libcasadi-tp-openblas``, whose name
threadpoolctl does not know: `blas_threads` registers a controller for it
(measured: 67 IPOPT iterations on a 233-unknown slice NLP, 1.5 s with its 2
threads on the loaded 2-core machine, 0.56 s with one).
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

    _register_casadi_blas()
    with threadpool_limits(limits=int(limit), user_api="blas") as ctl:
        yield ctl


_REGISTERED = []


def _register_casadi_blas():
    """Make threadpoolctl control CasADi's bundled OpenBLAS (once per process)."""
    if _REGISTERED:
        return
    import threadpoolctl

    class CasadiOpenBLAS(threadpoolctl.LibController):
        """CasADi's OpenBLAS: the OpenBLAS thread calls under CasADi's file name."""

        user_api = "blas"
        internal_api = "openblas"
        filename_prefixes = ("libcasadi-tp-openblas",)

        def get_num_threads(self):
            return self.dynlib.openblas_get_num_threads()

        def set_num_threads(self, num_threads):
            self.dynlib.openblas_set_num_threads(num_threads)

        def get_version(self):
            return None

    threadpoolctl.register(CasadiOpenBLAS)
    _REGISTERED.append(CasadiOpenBLAS)
