"""Input checks shared by the slice solver, the planner and the CLI.

Every public entry point refuses a bad argument before any solving, with a
`TypeError` (wrong kind: a string where a number is expected, no silent
coercion) or a `ValueError` (wrong value: not finite, out of range, too
large), each naming the argument.

Magnitudes are bounded by `MAX_MAGNITUDE`: the closed-form guesses and the
collocation work in the problem's own units, and coordinates or speeds of
1e308 overflow them (a `LinAlgError` seconds later) instead of being refused.
"""

import math
import numbers

import numpy as np

__all__ = ["MAX_MAGNITUDE", "MAX_SLICES", "MAX_OBSTACLES", "W_MARGIN", "weight", "real", "reals", "integer", "options"]

#: Default most sweeps of one plan (`make_slices`, `plan_coverage`, ``--max-slices``).
MAX_SLICES = 1000
#: Default most obstacles of one plan (``max_obstacles``, ``--max-obstacles``).
MAX_OBSTACLES = 1000

#: Largest absolute coordinate, speed or radius accepted (length and time units).
MAX_MAGNITUDE = 1e6


def real(name, value, *, low=None, high=None, low_open=False, high_open=False):
    """``value`` as a float, refused unless it is a finite real number in range.

    Parameters
    ----------
    name : str
        The argument's name in the messages.
    value : object
        A real number (int, float, NumPy scalar or 0-d array); a string or a
        bool is refused, never converted.
    low, high : float, optional
        Bounds of the accepted interval.
    low_open, high_open : bool
        Whether the bounds themselves are excluded.

    Returns
    -------
    float

    Raises
    ------
    TypeError
        ``value`` is not a real number.
    ValueError
        Not finite, out of ``[low, high]``, or above `MAX_MAGNITUDE` in magnitude.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{name}` must be a real number, got {type(value).__name__} "
                        f"{value!r}.")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the floats
        raise ValueError(f"`{name}` (an integer of {int(value).bit_length()} bits) is beyond "
                         "the range of floats.") from None
    if not math.isfinite(v):
        raise ValueError(f"`{name}` must be finite, got {v!r}.")
    if low is not None and (v < low or (low_open and v == low)):
        raise ValueError(f"`{name}` must be {'>' if low_open else '>='} {low}, got {v!r}.")
    if high is not None and (v > high or (high_open and v == high)):
        raise ValueError(f"`{name}` must be {'<' if high_open else '<='} {high}, got {v!r}.")
    if abs(v) > MAX_MAGNITUDE:
        raise ValueError(f"`{name}` = {v!r} is beyond the supported magnitude {MAX_MAGNITUDE:g}.")
    return v


def _holds_bool(value):
    """Whether a nested list or tuple holds a bool (which numpy would read as a number)."""
    if isinstance(value, (bool, np.bool_)):
        return True
    return isinstance(value, (list, tuple)) and any(_holds_bool(v) for v in value)


def reals(name, value, shape=None, *, limit=MAX_MAGNITUDE):
    """``value`` as a float array, refused unless every entry is a finite real number.

    Parameters
    ----------
    name : str
        The argument's name in the messages.
    value : array_like
        Numbers (nested sequences or an array); strings, bools and other
        objects are refused, never converted.
    shape : tuple, optional
        The required shape; ``-1`` in it matches any length.
    limit : float or None
        Largest accepted ``|entry|`` (default `MAX_MAGNITUDE`).

    Returns
    -------
    ndarray of float
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"`{name}` must be an array of numbers: {exc}") from None
    if arr.dtype.kind not in "iuf" or (arr.dtype == object):
        bad = type(value).__name__ if arr.ndim == 0 else f"entries of kind {arr.dtype}"
        raise TypeError(f"`{name}` must hold real numbers, got {bad}: {value!r:.80}.")
    if _holds_bool(value):  # numpy reads [True, 1] as integers
        raise TypeError(f"`{name}` must hold real numbers, got a bool: {value!r:.80}.")
    arr = arr.astype(float)
    if shape is not None and (arr.ndim != len(shape) or any(
            s not in (-1, a) for s, a in zip(shape, arr.shape))):
        want = "(" + ", ".join("n" if s == -1 else str(s) for s in shape) + ")"
        raise ValueError(f"`{name}` must have shape {want}, got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be finite, got {arr.tolist()!r:.120}.")
    if limit is not None and arr.size and float(np.max(np.abs(arr))) > limit:
        raise ValueError(f"`{name}` has an entry {float(np.max(np.abs(arr))):g} beyond the "
                         f"supported magnitude {limit:g}.")
    return arr


#: Closest the weight ``w`` may come to 0 or 1.
W_MARGIN = 1e-12


def weight(w, name="w"):
    """The time weight ``w`` as a float in ``[W_MARGIN, 1 - W_MARGIN]``.

    Parameters
    ----------
    w : float
        The weight of time in the running cost ``w + (1 - w)|u|^2``.
    name : str
        The argument's name in the messages.

    Returns
    -------
    float
    """
    w = real(name, w)
    if not 0.0 < w < 1.0:
        raise ValueError(
            f"`{name}` must lie in the open interval (0, 1), got {w!r}: at w = 0 "
            "time costs nothing and tf grows without bound; at w = 1 control "
            "is free and the problem has no minimum."
        )
    if min(w, 1.0 - w) < W_MARGIN:
        raise ValueError(
            f"`{name}` = {w!r} lies within {W_MARGIN:g} of {0 if w < 0.5 else 1}: the "
            "closed-form guess overflows (tf grows like w^(-1/4)) or 1 - w loses its "
            "digits; use a weight in [1e-12, 1 - 1e-12].")
    return w


def integer(name, value, low=None, high=None):
    """``value`` as an int, refused unless it is an integer (not a bool) in ``[low, high]``.

    Parameters
    ----------
    name : str
        The argument's name in the messages.
    value : object
        An int or a NumPy integer.
    low, high : int, optional
        Bounds of the accepted range.

    Returns
    -------
    int
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"`{name}` must be an integer, got {type(value).__name__} {value!r}.")
    v = int(value)
    if low is not None and v < low:
        raise ValueError(f"`{name}` must be >= {low}, got {v}.")
    if high is not None and v > high:
        raise ValueError(f"`{name}` must be <= {high}, got {v}.")
    return v


def options(name, value, known):
    """``value`` as a dict of keyword options, refused unless a mapping of known names.

    Parameters
    ----------
    name : str
        The argument's name in the messages.
    value : mapping or None
        The options (None: none).
    known : collection of str
        The accepted keys.

    Returns
    -------
    dict
    """
    if value is None:
        return {}
    if not hasattr(value, "keys") or not hasattr(value, "items"):
        raise TypeError(f"`{name}` must be a dict of keyword options, got "
                        f"{type(value).__name__} {value!r}.")
    unknown = sorted(str(k) for k in value if k not in known)
    if unknown:
        raise ValueError(f"`{name}` has unknown option(s) {unknown}; known: {sorted(known)}.")
    return dict(value)
