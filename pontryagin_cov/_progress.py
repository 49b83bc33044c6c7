"""Progress of a long computation, reported to a callback that the caller installs.

The library never prints: a stage that can take more than about a second
calls `stage` as it starts and as it advances, and whoever wants to show it
(the CLI's progress line) installs a callback with `reporting`. Without one
`stage` does nothing. The callback lives in a context variable, as the solve's
time budget does (`pontryagin_cov.ocp.budget`), so no signature between the
caller and the stage has to carry it, and a thread sees only its own.
"""

import contextlib
import contextvars
import functools

__all__ = ["reporting", "nested", "stage", "installs"]

_CALLBACK = contextvars.ContextVar("pontryagin_cov_progress", default=None)


@contextlib.contextmanager
def reporting(callback):
    """Within this block, `stage` calls ``callback(name, done, total)``; None: nothing.

    Parameters
    ----------
    callback : callable or None
        ``callback(name, done, total)``: ``name`` the stage (str), ``done``
        the items finished so far (0 as it starts), ``total`` the number of
        items, or None where the stage has no count.
    """
    token = _CALLBACK.set(callback)
    try:
        yield
    finally:
        _CALLBACK.reset(token)


@contextlib.contextmanager
def nested(prefix):
    """Within this block, every stage name is reported as ``'{prefix}: {name}'``
    (a computation inside another: the report-mode plan of the price of completeness).

    Parameters
    ----------
    prefix : str
    """
    outer = _CALLBACK.get()
    if outer is None:
        yield
        return

    def inner(name, done, total):
        outer(f"{prefix}: {name}", done, total)

    with reporting(inner):
        yield


def stage(name, done=0, total=None):
    """Report that stage ``name`` has ``done`` of ``total`` items finished (see `reporting`).

    Parameters
    ----------
    name : str
    done : int
    total : int or None
    """
    callback = _CALLBACK.get()
    if callback is not None:
        callback(name, done, total)


def installs(function):
    """`function` with its keyword ``on_stage`` installed as the progress callback
    (`reporting`) while it runs; ``on_stage=None`` keeps the callback already
    installed (a plan inside a plan reports to the outer caller).

    Parameters
    ----------
    function : callable
        A function with a keyword argument ``on_stage`` (callable or None).

    Returns
    -------
    callable
    """
    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        on_stage = kwargs.get("on_stage")
        if on_stage is None:
            return function(*args, **kwargs)
        if not callable(on_stage):
            raise TypeError(f"`on_stage` must be callable or None, got "
                            f"{type(on_stage).__name__}.")
        with reporting(on_stage):
            return function(*args, **kwargs)
    return wrapper
