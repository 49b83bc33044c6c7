"""File writing and JSON-safe numbers, shared by the plan, the field and the figures.

Every file the package writes goes through `atomic_write_bytes`: a temporary
file in the same folder, then `os.replace`, so a reader never sees half a file.
"""

import math
import os
import tempfile

import numpy as np

__all__ = ["atomic_write_bytes", "atomic_write_text", "json_number", "jsonable",
           "check_output_folder", "check_output_file", "check_input_file", "StagedFolder"]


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


# ------------------------------------------------------------ paths checked before any work


def _path_text(name, path):
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`{name}` must be a path, got {type(path).__name__} {path!r}.")
    text = os.fspath(path)
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"`{name}` must name a file or folder, got {text!r}.")
    return text


def _writable_folder(name, shown, folder):
    """Refuse `folder` (an existing directory) unless a file can be created in it.

    Permission bits say nothing to root (``/proc`` reads as writable), so the
    check creates and removes an empty temporary folder there.
    """
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".write-check-", dir=folder))
    except OSError as exc:
        raise ValueError(f"`{name}` {shown!r}: cannot write in {folder!r} "
                         f"({exc.strerror or exc}).") from None


def check_output_folder(name, path):
    """Refuse an output folder that is a file, lies under a file or cannot be written.

    Nothing is created: the nearest existing ancestor is checked instead.

    Parameters
    ----------
    name : str
        The option or argument named in the message (e.g. ``'--out'``).
    path : str or path-like

    Returns
    -------
    str
        The path.
    """
    text = _path_text(name, path)
    if os.path.exists(text) and not os.path.isdir(text):
        raise ValueError(f"`{name}` {text!r} is an existing file, not a folder.")
    folder = os.path.abspath(text)
    while not os.path.exists(folder):
        folder = os.path.dirname(folder)
    if not os.path.isdir(folder):
        raise ValueError(f"`{name}` {text!r} lies under {folder!r}, which is a file.")
    _writable_folder(name, text, folder)
    return text


def check_output_file(name, path, suffixes):
    """Refuse an output file that is a folder, has no known suffix, or whose folder is missing
    or not writable.

    Parameters
    ----------
    name : str
        The option or argument named in the message (e.g. ``'--figure'``).
    path : str or path-like
    suffixes : collection of str
        The accepted suffixes, without the dot.

    Returns
    -------
    str
        The path.
    """
    text = _path_text(name, path)
    if os.path.isdir(text):
        raise ValueError(f"`{name}` {text!r} is a folder, not a file.")
    suffix = os.path.splitext(text)[1].lstrip(".").lower()
    if suffix not in suffixes:
        raise ValueError(f"`{name}` {text!r} must end in one of "
                         f"{', '.join('.' + s for s in sorted(suffixes))}.")
    folder = os.path.dirname(os.path.abspath(text))
    if not os.path.isdir(folder):
        what = "is a file" if os.path.exists(folder) else "does not exist"
        raise ValueError(f"`{name}` {text!r}: its folder {folder!r} {what}.")
    _writable_folder(name, text, folder)
    return text


def check_input_file(name, path):
    """Refuse an input file that is missing, a folder, or unreadable.

    Parameters
    ----------
    name : str
        The option or argument named in the message (e.g. ``'--field'``).
    path : str or path-like

    Returns
    -------
    str
        The path.
    """
    text = _path_text(name, path)
    if not os.path.exists(text):
        raise ValueError(f"`{name}` {text!r}: no such file.")
    if os.path.isdir(text):
        raise ValueError(f"`{name}` {text!r} is a folder, not a file.")
    try:
        with open(text, "rb") as fh:
            fh.read(1)
    except OSError as exc:
        raise ValueError(f"`{name}` {text!r} cannot be read ({exc.strerror or exc}).") from None
    return text


class StagedFolder:
    """Files written into a hidden staging folder inside `out`, then moved into `out`.

    Every file lands in ``out/.staging-*/`` first (each written atomically);
    `commit` moves the finished ones into `out` (one `os.replace` each) and
    removes the staging folder, so `out` never holds half a file. The caller
    blocks signals around `commit`.

    Parameters
    ----------
    out : str
        The output folder, created if missing.
    """

    def __init__(self, out):
        os.makedirs(out, exist_ok=True)
        self.out = out
        self.stage = tempfile.mkdtemp(prefix=".staging-", dir=out)

    def path(self, name):
        """The staging path of the file `name`.

        Parameters
        ----------
        name : str
        """
        return os.path.join(self.stage, name)

    def finished(self):
        """The names of the finished files in the staging folder, sorted."""
        return sorted(f for f in os.listdir(self.stage) if not f.startswith("."))

    def commit(self, last=None, remove=()):
        """Move the finished files into `out` (`last` after the others), drop `remove`.

        Parameters
        ----------
        last : str, optional
            The file moved last (the plan's index, ``plan.json``).
        remove : iterable of str
            Earlier files of `out` to delete unless replaced (results of an
            earlier run that this one did not write).

        Returns
        -------
        list of str
            The files moved into `out`.
        """
        names = self.finished()
        for f in set(remove) - set(names):
            target = os.path.join(self.out, f)
            if os.path.isfile(target):
                os.unlink(target)
        order = [f for f in names if f != last] + ([last] if last in names else [])
        for f in order:
            os.replace(os.path.join(self.stage, f), os.path.join(self.out, f))
        self.discard()
        return order

    def discard(self):
        """Remove the staging folder and whatever it still holds."""
        import shutil

        shutil.rmtree(self.stage, ignore_errors=True)
