"""Small helpers for the text of figures and of the command's lines."""

__all__ = ["plural"]


def plural(n, noun, many=None):
    """``'1 seed'``, ``'2 seeds'``: the count and the noun in its number.

    Parameters
    ----------
    n : int
        The count.
    noun : str
        The singular.
    many : str, optional
        The plural, when it is not ``noun + 's'``.

    Returns
    -------
    str
    """
    return f"{n} {noun if n == 1 else (many or noun + 's')}"
