"""Render the derivation scripts of this folder to Markdown.

Each ``NN_*.py`` here is a script in the percent format (``# %%`` code cells,
``# %% [markdown]`` cells of ``#``-comments), so it runs as a script and opens
as a notebook. `render` executes its cells in order: a Markdown cell is
copied, a code cell runs and writes through
`pontryagin_cov.teaching.document` (equations printed by `sympy.latex` from
the package's SymPy objects, tables, numbers checked against closed forms,
figures). The output is deterministic, so a test can regenerate it and
compare it with the committed ``NN_*.md``.

Usage::

    python derivations/render.py              # write every NN_*.md
    python derivations/render.py --figures    # ... and draw the figures
    python derivations/render.py --check      # exit 1 if a committed .md is stale
"""

import argparse
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:  # run from a checkout without installing
    sys.path.insert(0, ROOT)

from pontryagin_cov import teaching  # noqa: E402

_CELL = re.compile(r"^# %%(?P<rest>.*)$")


def scripts():
    """The derivation scripts, in order: ``NN_*.py`` of this folder."""
    return sorted(f for f in os.listdir(HERE) if re.match(r"^\d\d_.*\.py$", f))


def cells(source):
    """``[(kind, text)]`` of a percent-format script; ``kind`` is 'markdown' or 'code'."""
    out = []
    kind, lines = "code", []
    for line in source.splitlines():
        m = _CELL.match(line)
        if m:
            out.append((kind, "\n".join(lines)))
            kind = "markdown" if "[markdown]" in m.group("rest") else "code"
            lines = []
        else:
            lines.append(line)
    out.append((kind, "\n".join(lines)))
    result = []
    for kind, text in out:
        if kind == "markdown":
            text = "\n".join(re.sub(r"^# ?", "", ln) for ln in text.splitlines())
        if text.strip():
            result.append((kind, text))
    return result


def render(name, figures=False):
    """The Markdown of one script (a file name in this folder)."""
    path = os.path.join(HERE, name)
    with open(path, encoding="utf-8") as fh:
        source = fh.read()
    doc = teaching.Document(figures=figures, root=HERE)
    doc.md(f"<!-- Generated from {name} by render.py: edit the script, not this file. -->")
    namespace = {"__name__": "__derivation__", "__file__": path}
    teaching._push(doc)
    try:
        for kind, text in cells(source):
            if kind == "markdown":
                doc.md(text)
            else:
                exec(compile(text, path, "exec"), namespace)  # noqa: S102
    finally:
        teaching._pop()
    return doc.text


def output_name(name):
    return name[:-3] + ".md"


def necessary_conditions_figure(path, n_constraints=None):
    """Draw the main necessary conditions with matplotlib's mathtext to ``path``.

    The lines are printed by `sympy.latex` from the package's expressions, in
    two groups that are alternative formulations: (A) the penalty
    formulation (Hamiltonian with ``mu P(g)``, control law, costate
    equations, free-time condition) and (B) the exact touch-point conditions
    (``mu = 0``: jump, tangency, sign of ``nu``, continuity of ``H``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import sympy as sp

    from pontryagin_cov import necessary_conditions

    nc = necessary_conditions()
    eqs = teaching.conditions_with_constraints(n_constraints)
    lam_dot = [sp.Symbol(rf"\dot{{\lambda}}_{i + 1}") for i in range(4)]
    j = teaching.junction_display()
    mu = nc.mu
    j_H = teaching.one_minus_w(j["hamiltonian"].subs(mu, 0))
    # Two alternative formulations: the penalty one the solver continues in
    # mu, and the exact touch-point conditions (no penalty term, mu = 0).
    rows = [
        ("A. Penalty formulation", None),
        ("Hamiltonian", eqs["Hamiltonian"]),
        ("optimal control", teaching.one_minus_w(eqs["control law"][0])),
        ("", teaching.one_minus_w(eqs["control law"][1])),
        ("costate equations", sp.Eq(lam_dot[0], eqs["costate equations"].rhs[0])),
        ("", sp.Eq(lam_dot[1], eqs["costate equations"].rhs[1])),
        ("", sp.Eq(lam_dot[2], eqs["costate equations"].rhs[2])),
        ("", sp.Eq(lam_dot[3], eqs["costate equations"].rhs[3])),
        ("free final time", teaching.one_minus_w(eqs["free final time"][0])),
        ("B. Exact junction conditions (mu = 0; otherwise as A)", None),
        ("touch point $t_1$", j["constraint"]),
        ("", sp.Eq(j["costate"].lhs[0], j["costate"].rhs[0])),
        ("", sp.Eq(j["costate"].lhs[1], j["costate"].rhs[1])),
        ("", j["tangency"]),
        ("", j["multiplier_sign"]),
        ("", j_H),
    ]
    fig = plt.figure(figsize=(11, 0.46 * len(rows) + 0.6))
    fig.text(0.01, 1 - 0.25 / (0.46 * len(rows) + 0.6),
             "Necessary conditions of a slice (generated by SymPy)", fontsize=13,
             weight="bold", va="top")
    for k, (label, e) in enumerate(rows):
        y = 1 - (0.75 + 0.46 * k) / (0.46 * len(rows) + 0.6)
        if e is None:  # a heading: which formulation the lines below belong to
            fig.text(0.01, y, label, fontsize=11.5, va="center", style="italic")
            continue
        fig.text(0.03, y, label, fontsize=11, va="center")
        fig.text(0.22, y, "$" + sp.latex(e) + "$", fontsize=12, va="center")
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110, metadata={"Software": None})
    plt.close(fig)
    os.replace(tmp, path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", action="store_true", help="draw the figures too")
    parser.add_argument("--check", action="store_true",
                        help="compare with the committed files instead of writing")
    args = parser.parse_args(argv)
    stale = []
    for name in scripts():
        text = render(name, figures=args.figures)
        out = os.path.join(HERE, output_name(name))
        if args.check:
            old = open(out, encoding="utf-8").read() if os.path.exists(out) else None
            if old != text:
                stale.append(out)
            continue
        with open(out, "w", encoding="utf-8") as fh:
            fh.write(text)
        print(f"wrote {os.path.relpath(out, ROOT)}")
    if args.figures and not args.check:
        fig = os.path.join(ROOT, "docs", "necessary_conditions.png")
        os.makedirs(os.path.dirname(fig), exist_ok=True)
        necessary_conditions_figure(fig)
        print(f"wrote {os.path.relpath(fig, ROOT)}")
    for s in stale:
        print(f"stale: {os.path.relpath(s, ROOT)}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
