"""Where a study's runs go: one `concurrent.futures.Executor` for every back end.

* serial: `SerialExecutor`, each run in this process when it is submitted
  (``workers=1``);
* a local process pool, one worker per core (the default):
  `concurrent.futures.ProcessPoolExecutor` with `init_worker` as its
  initializer;
* a Dask cluster: a ``dask.distributed.Client`` (given, or connected to
  ``scheduler``), through its ``get_executor()``; `init_worker` runs on every
  worker first (``client.run``). Needs the optional extra:
  ``pip install "pontryagin_cov[dask]"``; the package must be installed on
  the workers too.
"""

import concurrent.futures
import os

from .._checks import integer
from ..exceptions import MissingExtra
from .worker import _warm, init_worker

__all__ = ["SerialExecutor", "make_executor", "import_distributed"]

DASK_HINT = ('Dask is an optional extra of pontryagin_cov: pip install "pontryagin_cov[dask]" '
             '(which installs "dask[distributed]")')


class SerialExecutor(concurrent.futures.Executor):
    """An executor that runs each task in this process, at once, when it is submitted."""

    def submit(self, fn, /, *args, **kwargs):
        """Run ``fn(*args, **kwargs)`` now; its future is already done.

        Parameters
        ----------
        fn : callable
        *args, **kwargs
            Its arguments.

        Returns
        -------
        concurrent.futures.Future
        """
        future = concurrent.futures.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            future.set_exception(exc)
        return future


def import_distributed():
    """``dask.distributed``, or an ImportError that names the extra to install."""
    try:
        import distributed
    except ImportError as exc:
        raise MissingExtra(f"{DASK_HINT}; importing it failed: {exc}") from None
    return distributed


def make_executor(workers=None, scheduler=None, client=None):
    """The executor of a study and what it is; the caller shuts it down.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (default: one per core); 1 runs serially in
        this process. Ignored with a Dask client or scheduler.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``) to connect to.
    client : distributed.Client, optional
        A connected Dask client (takes precedence over ``scheduler``).

    Returns
    -------
    executor : concurrent.futures.Executor
    description : str
        ``'serial'``, ``'process pool (N workers)'`` or ``'dask (...)'``.
    slots : int
        How many runs can run at once (the number of workers).
    close : callable
        Shuts the executor down (and closes a client this call opened);
        ``close(cancel=True)`` drops the tasks not yet started.
    """
    if client is not None or scheduler is not None:
        return _dask_executor(scheduler, client)
    n = (os.cpu_count() or 1) if workers is None else integer("workers", workers, low=1,
                                                               high=1024)
    if n == 1:
        _warm()
        return SerialExecutor(), "serial", 1, lambda cancel=False: None
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=n, initializer=init_worker)

    def close(cancel=False):
        if cancel:
            # the running plans would otherwise finish first (seconds each)
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.terminate()
        pool.shutdown(wait=True, cancel_futures=cancel)

    return pool, f"process pool ({n} workers)", n, close


def _dask_executor(scheduler, client):
    distributed = import_distributed()
    owned = client is None
    if owned:
        if not isinstance(scheduler, str) or not scheduler.strip():
            raise ValueError(f"`scheduler` must be an address such as 'tcp://host:8786', got "
                             f"{scheduler!r}.")
        try:
            client = distributed.Client(scheduler, timeout=10)
        except OSError as exc:
            raise ValueError(f"`scheduler` {scheduler!r}: cannot connect ({exc}).") from None
    elif not isinstance(client, distributed.Client):
        raise TypeError(f"`client` must be a dask.distributed.Client, got "
                        f"{type(client).__name__}.")
    client.run(init_worker, signals=False)
    executor = client.get_executor(pure=False)
    info = client.scheduler_info().get("workers", {})
    n = len(info)
    slots = sum(int(w.get("nthreads", 1)) for w in info.values()) or 1

    def close(cancel=False):
        executor.shutdown(wait=not cancel)
        if owned:
            client.close()

    return executor, f"dask ({client.scheduler.address}, {n} workers)", slots, close
