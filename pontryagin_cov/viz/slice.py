"""Figures of one slice: indirect against direct, and the costate jumps of a constrained extremal.

* `plot_comparison`: the indirect solution (lines) against the direct one
  (markers at its LGL nodes): states, controls, costates and ``H(t)``
  (``pontryagin-cov compare --figure``);
* `plot_costate_jumps`: the path of an exact constrained extremal and its
  costates, which jump at each touch point, against a penalty solution's
  (``pontryagin-cov slice --figure``).

matplotlib is imported lazily (no pyplot, so Agg-safe).
"""

import numpy as np

from .common import new_figure, save_by_suffix

__all__ = ["plot_comparison", "plot_costate_jumps"]


def plot_comparison(indirect, direct, path=None):
    """Indirect (lines) against direct (markers at the LGL nodes) for one slice.

    ``indirect`` and ``direct`` are the two `SliceResult` of the same slice;
    ``path`` is an optional output file (its suffix picks the format).

    Four panels: states, controls, costates, and H(t) of both. Returns the
    figure; saves it atomically to ``path`` when given.

    Parameters
    ----------
    indirect, direct : SliceResult
        The two solutions of one slice.
    path : str, optional
        Output file; its suffix picks the format.
    """
    fig = new_figure(figsize=(11, 7))
    (ax_x, ax_u), (ax_l, ax_h) = fig.subplots(2, 2)
    t_d = getattr(direct, "t_nodes", direct.t)
    x_d = getattr(direct, "x_nodes", direct.x)
    u_d = getattr(direct, "u_nodes", direct.u)
    lam_d = getattr(direct, "lam_nodes", direct.lam)
    for i in range(4):
        line, = ax_x.plot(indirect.t, indirect.x[i], label=f"x{i + 1}")
        ax_x.plot(t_d, x_d[i], "o", ms=3, color=line.get_color())
        line, = ax_l.plot(indirect.t, indirect.lam[i], label=f"lam{i + 1}")
        ax_l.plot(t_d, lam_d[i], "o", ms=3, color=line.get_color())
    for i in range(2):
        line, = ax_u.plot(indirect.t, indirect.u[i], label=f"u{i + 1}")
        ax_u.plot(t_d, u_d[i], "o", ms=3, color=line.get_color())
    ax_h.plot(indirect.t, indirect.hamiltonian, label="indirect")
    ax_h.plot(direct.t, direct.hamiltonian, ".", ms=3, label="direct")
    for ax, title in ((ax_x, "states"), (ax_u, "controls"), (ax_l, "costates"),
                      (ax_h, "Hamiltonian H(t)")):
        ax.set_title(title)
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7)
    fig.suptitle("indirect (lines) vs direct LGL (markers at the nodes)")
    fig.tight_layout()
    if path is not None:
        save_by_suffix(fig, path)
    return fig


def plot_costate_jumps(exact, penalty=None, problem=None, path=None):
    """The costates of an exact constrained extremal, with their jumps.

    Above: the path ``x2(x1)`` on equal axes (a disc is round), with the
    constraints of ``problem`` and the touch points. Below: ``lam1`` and
    ``lam2``, which are constant on each arc and jump by ``nu * dg/dx`` at a
    touch point (marked, with ``nu``). With a
    ``penalty`` solution of the same slice, its costates are drawn dashed: the
    exterior penalty smooths each jump into a steep ramp.

    Parameters
    ----------
    exact : SliceResult
        The exact constrained extremal (with ``arcs``).
    penalty : SliceResult, optional
        A penalty solution of the same slice.
    problem : SliceProblem, optional
        The slice, for its constraints.
    path : str, optional
        Output file; its suffix picks the format.
    """
    fig = new_figure(figsize=(11, 5.8))
    ax_p, ax_l = fig.subplots(2, 1, gridspec_kw={"height_ratios": (1, 2.4)})
    ax_p.plot(exact.x[0], exact.x[1], label="exact")
    if penalty is not None:
        ax_p.plot(penalty.x[0], penalty.x[1], "--", label="penalty")
    if problem is not None:
        from matplotlib.patches import Circle as CirclePatch

        for ob in problem.obstacles:
            ax_p.add_patch(CirclePatch((ob.x, ob.y), ob.r, color="k", alpha=0.8))
        for c in problem.constraints:
            if c.kind == "halfplane" and c.params[0] == 0.0:
                ax_p.axhline(c.params[2] / c.params[1], color="0.5", lw=0.8, ls=":")
    touches = [a for a in exact.get("arcs", []) if a.kind == "touch"]
    for a in touches:
        y = exact.sol(np.array([a.t_start]))[:, 0]
        ax_p.plot(y[0], y[1], "o", color="C3")
    ax_p.set_xlabel("x1")
    ax_p.set_ylabel("x2")
    ax_p.set_title("path (equal axes)")
    ax_p.set_aspect("equal", adjustable="datalim")  # a disc is drawn round
    ax_p.legend(fontsize=8, loc="upper right")
    for i, color in ((0, "C0"), (1, "C1")):
        ax_l.plot(exact.t, exact.lam[i], color=color, label=f"lam{i + 1} exact")
        if penalty is not None:
            ax_l.plot(penalty.t, penalty.lam[i], "--", color=color, label=f"lam{i + 1} penalty")
    for a in touches:
        ax_l.axvline(a.t_start, color="C3", lw=0.8, ls=":")
        ax_l.annotate(f"nu = {a.multiplier:.4g}\n{a.constraint}", (a.t_start, 0.0),
                      textcoords="offset points", xytext=(4, 10), fontsize=8, color="C3")
    if touches and penalty is not None:
        # Zoom on the first jump: the penalty's ramp against the exact step.
        t1 = touches[0].t_start
        inset = ax_l.inset_axes([0.55, 0.3, 0.4, 0.35])
        tz = np.linspace(t1 - 0.15, t1 + 0.15, 601)
        inset.plot(tz, exact.sol(tz)[5], color="C1")
        inset.plot(tz, penalty.sol(tz)[5], "--", color="C1")
        inset.set_title("lam2 near t1", fontsize=7)
        inset.tick_params(labelsize=6)
    ax_l.set_xlabel("t [s]")
    ax_l.set_title("costates: jump lam(t1+) - lam(t1-) = nu grad g")
    ax_l.legend(fontsize=8)
    fig.tight_layout()
    if path is not None:
        save_by_suffix(fig, path)
    return fig
