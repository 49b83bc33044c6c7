"""What every figure shares: a pyplot-free figure, full axis values, atomic saving, colours.

matplotlib is imported lazily, inside each function, like every module of
`pontryagin_cov.viz`: importing one imports no matplotlib.
"""

import io
import os

from .._io import atomic_write_bytes

__all__ = ["new_figure", "no_offsets", "save_figure", "save_by_suffix", "FORMATS",
           "MODE_COLOURS"]

#: The file formats of the figures (``--format``, `save_figures`, `plot_study`).
FORMATS = ("png", "pdf", "svg")

#: The colour of each planner mode in the figures that draw both (`plot_study`).
MODE_COLOURS = {"complete": "C0", "report": "C3"}


def new_figure(**kw):
    """A matplotlib `Figure` without pyplot (Agg-safe: no window, no global state).

    Parameters
    ----------
    **kw
        Keyword arguments of `matplotlib.figure.Figure` (``figsize``, ``dpi``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    return Figure(**kw)


def no_offsets(fig):
    """Show every linear axis of ``fig`` in full values, without an offset ("+9.925e1").

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    matplotlib.figure.Figure
        ``fig``.
    """
    from matplotlib.ticker import ScalarFormatter

    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if isinstance(axis.get_major_formatter(), ScalarFormatter):
                axis.get_major_formatter().set_useOffset(False)
    return fig


def save_figure(fig, path, fmt, dpi=150):
    """Render ``fig`` in format ``fmt`` (no axis offsets) and write it to ``path`` atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or path-like
    fmt : str
        A matplotlib output format (``'png'``, ``'pdf'``, ``'svg'``).
    dpi : float
        Resolution of a raster format.

    Returns
    -------
    str
        The path written.
    """
    no_offsets(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return atomic_write_bytes(str(path), buf.getvalue())


def save_by_suffix(fig, path):
    """`save_figure` in the format ``path``'s suffix names (``'png'`` without one).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or path-like

    Returns
    -------
    str
        The path written.
    """
    return save_figure(fig, path, os.path.splitext(str(path))[1].lstrip(".") or "png")
