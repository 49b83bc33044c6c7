"""File writing and JSON-safe numbers, shared by the plan, the field and the figures.

Every file the package writes goes through `atomic_write_bytes`: a temporary
file in the same folder, then `os.replace`, so a reader never sees half a file.
"""

import math
import os
import tempfile

import numpy as np

__all__ = ["atomic_write_bytes", "atomic_write_text", "json_number", "jsonable"]


def atomic_write_bytes(path, data):
    """Write `data` to `path` atomically: a temporary file in the same folder, then `os.replace`.

    Parameters
    ----------
    path : str or path-like
    data : bytes

    Returns
    -------
    str
        The path written.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.basename(path), dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        # mkstemp creates the file 0600; give it the usual umask-based mode.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path, text):
    """Write `text` (UTF-8) to `path` atomically (see `atomic_write_bytes`).

    Parameters
    ----------
    path : str or path-like
    text : str

    Returns
    -------
    str
        The path written.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_number(v):
    """``v`` as a finite float, or None (JSON has no NaN or infinity).

    Parameters
    ----------
    v : object
        A number, or anything else (which gives None).
    """
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def jsonable(v):
    """``v`` with NumPy scalars, arrays and tuples turned into plain JSON data.

    Parameters
    ----------
    v : object
        A number, bool, sequence, array or dict (nested); other values pass through.
    """
    if isinstance(v, (np.floating, float)):
        return json_number(v)
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (tuple, list, np.ndarray)):
        return [jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: jsonable(x) for k, x in v.items()}
    return v
