"""Helpers of the teaching documents in ``derivations/``.

Three jobs, each small:

* `Document`: collects the Markdown of a derivation (text, equations printed
  by `sympy.latex`, tables, checked numbers, figures). A derivation script
  asks for the active one with `document`; run on its own, the script gets a
  document that prints its checks as it goes. A number is checked against a
  closed form, or against a `Reference` that says what else it is.
* The source report's augmented-state formulation, rebuilt in SymPy so that
  its flaws can be shown rather than asserted: `report_eq5` (its eq. (5): a
  constant multiplier ``lam5`` times indicator-weighted squared violations)
  and `augmented_state` (``x5' =`` the sum of squared violations,
  ``x5(0) = x5(tf) = 0``).
* `conditions_with_constraints` and `format_conditions`: the package's
  necessary conditions with the generic penalty term summed over ``N``
  constraints, in plain text, LaTeX or Markdown (the ``derive`` command).
"""

import math
from typing import NamedTuple

import sympy as sp

from .ocp.conditions import necessary_conditions

__all__ = [
    "Document",
    "Reference",
    "document",
    "Indicator",
    "report_eq5",
    "augmented_state",
    "conditions_with_constraints",
    "format_conditions",
    "penalty_path",
    "transcription",
    "junction_display",
    "fmt",
    "one_minus_w",
    "ONE_MINUS_W",
]


# ----------------------------------------------------------------- display
#: A display symbol for the factor ``1 - w`` (positive for ``0 < w < 1``).
ONE_MINUS_W = sp.Symbol("(1 - w)", positive=True)


def one_minus_w(expr, w=None):
    """``expr`` with every sum proportional to ``1 - w`` written as ``c (1 - w)``.

    SymPy prints ``2 (1 - w)`` as ``2 - 2 w`` and ``-(1 - w)`` as ``w - 1``,
    which hides the sign of the energy weight. Each such sum is replaced by a
    multiple of the display symbol `ONE_MINUS_W`; the result is checked to
    equal ``expr`` once the symbol is replaced by ``1 - w`` again.

    Parameters
    ----------
    expr : Expr, Matrix or Equality
    w : Symbol, optional
        The time weight (default: the package's ``w``).
    """
    w = necessary_conditions().w if w is None else w
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: one_minus_w(e, w))
    if isinstance(expr, sp.Equality):
        return sp.Eq(one_minus_w(expr.lhs, w), one_minus_w(expr.rhs, w), evaluate=False)

    def proportional(e):
        return e.is_Add and e.has(w) and not sp.cancel(e / (1 - w)).has(w)

    out = expr.replace(proportional, lambda e: sp.cancel(e / (1 - w)) * ONE_MINUS_W)
    if sp.simplify(out.subs(ONE_MINUS_W, 1 - w) - expr) != 0:
        raise AssertionError("one_minus_w changed the expression")
    return out


# --------------------------------------------------------------------- numbers
#: Below this magnitude a number in a document is rounding noise (`fmt`).
NOISE = 1e-10
#: Significant digits of a residual above the noise (a discretisation error, say).
RESIDUAL_DIGITS = 2

def fmt(value, digits=10, floor=NOISE):
    """The number ``value`` as text, the same on every machine.

    Parameters
    ----------
    value : float
    digits : int
        Significant digits.
    floor : float
        Magnitudes below it print as ``< floor``: rounding noise, whose digits
        differ from one CPU or BLAS kernel to the next (a residual of 8.7636565e-12
        on one machine was 8.7645446e-12 on another).
    """
    value = float(value)
    if math.isnan(value):
        return "nan"
    if abs(value) < floor:
        return f"< {floor:.0e}"
    return f"{value:.{digits}g}"


# -------------------------------------------------------------------- document
class Reference(NamedTuple):
    """A value `Document.check` compares with that is not a closed form, and what it is.

    Parameters
    ----------
    value : float
        The value.
    kind : str
        What it is, as the checked line names it: ``'expected value'`` (an
        asymptotic or heuristic one), ``"solve_bvp's value"``, ... (a plain
        number is a ``'closed form'``: an exact value).
    """

    value: float
    kind: str


class Document:
    """The Markdown of one derivation, built cell by cell.

    Parameters
    ----------
    figures : bool
        Draw the figures (`figure` calls its ``draw`` function); otherwise
        only the image link is written.
    root : str or path, optional
        Directory the figure paths are relative to (the ``derivations/``
        folder).
    echo : bool
        Print each check as it is made (a script run on its own).
    """

    def __init__(self, figures=False, root=None, echo=False):
        self.figures = bool(figures)
        self.root = root
        self.echo = bool(echo)
        self.parts = []
        self.checks = []

    @property
    def text(self):
        """The Markdown so far, ending in one newline."""
        return "\n\n".join(p.strip("\n") for p in self.parts if p.strip()) + "\n"

    def md(self, text):
        """A Markdown paragraph (or several)."""
        self.parts.append(str(text))

    def eq(self, *exprs):
        """Display equations, one ``$$ ... $$`` block each, printed by `sympy.latex`."""
        for e in exprs:
            for item in e if isinstance(e, (list, tuple)) else [e]:
                self.parts.append("$$" + sp.latex(item) + "$$")

    def eq_named(self, name, expr):
        """``$$name = latex(expr)$$``: for a matrix, which `sympy.Eq` cannot hold."""
        self.parts.append("$$" + name + " = " + sp.latex(expr) + "$$")

    def table(self, header, rows):
        """A Markdown table; cells are written as given (format numbers with `fmt`)."""
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
        self.parts.append("\n".join(lines))

    def check(self, name, value, expected, *, rtol=0.0, atol=0.0, digits=8):
        """Assert ``|value - expected| <= atol + rtol |expected|`` and record it.

        The line written shows the computed value and the value it is checked
        against, both to ``digits`` significant digits; a residual (``expected``
        0) shows as ``< 1e-10`` (or ``< tolerance``, if smaller) when it is
        rounding noise, and to `RESIDUAL_DIGITS` digits above it, so that the
        document is the same on every CPU. The line names what ``expected``
        is: a closed form (an exact value) when it is a number, else the
        ``kind`` of its `Reference` (such as an expected value: an asymptotic
        or heuristic one).
        """
        kind = expected.kind if isinstance(expected, Reference) else "closed form"
        if isinstance(expected, Reference):
            expected = expected.value
        value, expected = float(value), float(expected)
        err = abs(value - expected)
        ok = err <= atol + rtol * abs(expected)
        self.checks.append((name, value, expected, ok))
        if self.echo:
            print(f"{'ok  ' if ok else 'FAIL'} {name}: {value!r} (expected {expected!r})")
        if not ok:
            raise AssertionError(
                f"{name}: {value!r} differs from the {kind} {expected!r} by {err:.3g} "
                f"(atol {atol:g}, rtol {rtol:g})")
        tolerance = atol + rtol * abs(expected)
        if expected == 0:  # a residual: its size, not its noise digits
            shown, computed = "0", fmt(value, RESIDUAL_DIGITS, floor=min(NOISE, tolerance) or NOISE)
        else:
            shown, computed = fmt(expected, digits), fmt(value, digits)
        self.parts.append(f"- {name}: {computed} ({kind} {shown}, tolerance {tolerance:.0e})")

    def figure(self, path, draw, caption):
        """An image link; ``draw(full_path)`` writes the figure when ``figures`` is on."""
        if self.figures:
            import os

            full = os.path.join(self.root, path) if self.root else path
            os.makedirs(os.path.dirname(full) or ".", exist_ok=True)
            draw(full)
        self.parts.append(f"![{caption}]({path})")


_ACTIVE = []


def document():
    """The document a renderer is building, or a new echoing one for a script run."""
    return _ACTIVE[-1] if _ACTIVE else Document(echo=True)


def _push(doc):
    _ACTIVE.append(doc)


def _pop():
    _ACTIVE.pop()


# -------------------------------------------------------- the report's eq. (5)
class Indicator(sp.Function):
    """The indicator ``1(z)``: 1 for ``z > 0``, 0 otherwise (the report's eq. (5)).

    Its derivative is a Dirac delta: zero wherever it exists.

    Parameters
    ----------
    z : Expr
    """

    @classmethod
    def eval(cls, z):
        if z.is_extended_negative or z.is_zero:
            return sp.S.Zero
        if z.is_extended_positive:
            return sp.S.One
        return None

    def fdiff(self, argindex=1):
        return sp.DiracDelta(self.args[0])

    def _latex(self, printer):
        return r"\mathbb{1}\left(" + printer._print(self.args[0]) + r"\right)"

    def _sympystr(self, printer):
        return f"1({printer._print(self.args[0])})"


def report_eq5(x_field=10, y_field=10):
    """The Hamiltonian of the report's eq. (5), with its errors corrected.

    The multiplier ``lam5`` multiplies the sum of the squared violations of
    the field bounds and of one circular obstacle (centre ``(x0, y0)``,
    radius ``r_o``), each switched on by an indicator of its violation. The
    obstacle's indicator has the argument ``r_o^2 - ((x1 - x0)^2 + (x2 - y0)^2)``
    (the report drops the inner parentheses), and its squared violation sits
    inside the ``lam5`` bracket (the report closes the bracket before the
    indicator).

    Parameters
    ----------
    x_field, y_field : float
        Extent of the field ``[0, x_field] x [0, y_field]`` in the bound terms.

    Returns
    -------
    dict
        ``H`` (Expr), ``violations`` (list of Expr: the squared violations,
        each times its indicator), ``lam5``, ``obstacle`` (``(x0, y0, r_o)``
        symbols), ``x``, ``lam``, ``u``, ``w``.
    """
    nc = necessary_conditions()
    x1, x2 = nc.x[:2]
    lam5 = sp.Symbol("lambda5", real=True)
    xo, yo = sp.symbols("x_o y_o", real=True)
    ro = sp.Symbol("r_o", positive=True)
    d2 = (x1 - xo) ** 2 + (x2 - yo) ** 2
    X, Y = sp.Integer(x_field), sp.Integer(y_field)
    violations = [
        x1**2 * Indicator(-x1),
        (X - x1) ** 2 * Indicator(x1 - X),
        x2**2 * Indicator(-x2),
        (Y - x2) ** 2 * Indicator(x2 - Y),
        (d2 - ro**2) ** 2 * Indicator(ro**2 - d2),
    ]
    lam = sp.Matrix(nc.lam)
    H = nc.running_cost + (lam.T * nc.dynamics)[0] + lam5 * sp.Add(*violations)
    return {"H": H, "violations": violations, "lam5": lam5, "obstacle": (xo, yo, ro),
            "x": nc.x, "lam": nc.lam, "u": nc.u, "w": nc.w}


def augmented_state(eq5=None):
    """The augmented state of the report's formulation.

    ``x5' = sum of the squared violations``, ``x5(0) = 0``, ``x5(tf) = 0``:
    since ``x5' >= 0``, the end conditions force every violation to vanish.
    ``lam5`` is then the costate of ``x5``: ``lam5' = -dH/dx5 = 0``.

    Parameters
    ----------
    eq5 : dict, optional
        A `report_eq5` result (default: built here).

    Returns
    -------
    dict
        ``x5`` (Symbol), ``rate`` (Eq ``x5' = ...``), ``boundary`` (list of
        Eq), ``costate`` (Eq ``lam5' = -dH/dx5``).
    """
    eq5 = report_eq5() if eq5 is None else eq5
    x5 = sp.Symbol("x5", real=True)
    tf = necessary_conditions().tf
    rate = sp.Add(*eq5["violations"])
    x5_of = sp.Function("x5")
    return {
        "x5": x5,
        "rate": sp.Eq(sp.Symbol(r"\dot{x}_5"), rate),
        "boundary": [sp.Eq(x5_of(0), 0), sp.Eq(x5_of(tf), 0)],
        "costate": sp.Eq(sp.Symbol(r"\dot{\lambda}_5"), -eq5["H"].diff(x5)),
    }


# ------------------------------------------------ conditions with N constraints
def conditions_with_constraints(n=None, fixed_tf=False):
    """The package's necessary conditions, the penalty term summed over ``n`` constraints.

    With ``n=None`` the generic single term ``mu P(g(x1, x2))`` of
    `~pontryagin_cov.ocp.conditions.NecessaryConditions` is kept. Otherwise the
    term becomes ``mu sum_i P(g_i(x1, x2))`` and the Hamiltonian, costate
    equations and free-time condition are derived again from it (the same
    lines as the package: ``lam' = -dH/dx`` at ``u = u*``).

    Parameters
    ----------
    n : int, optional
        Number of constraints.
    fixed_tf : bool
        A fixed final time: ``'fixed final time'`` (H constant, no condition
        on its value) instead of ``'free final time'`` (``H(tf) = 0``), each
        the equation and its reason.

    Returns
    -------
    dict
        Name -> SymPy object or list of them, in the order of
        `NecessaryConditions.equations`.
    """
    nc = necessary_conditions()
    eqs = nc.equations(fixed_tf)
    if n is None:
        return eqs
    n = int(n)
    if n < 0:
        raise ValueError(f"`n` must be a non-negative number of constraints, got {n!r}.")
    x1, x2 = nc.x[:2]
    generic = nc.P(nc.g(x1, x2))
    terms = sp.Add(*[nc.P(sp.Function(f"g_{i + 1}")(x1, x2)) for i in range(n)])
    H = nc.hamiltonian.subs(generic, terms)
    costate = sp.Matrix([-H.diff(xi) for xi in nc.x]).subs(nc.control_law)
    H_star = nc.optimal_hamiltonian.subs(generic, terms)
    eqs = dict(eqs)
    eqs["Hamiltonian"] = sp.Eq(sp.Symbol("H"), H)
    eqs["costate equations"] = sp.Eq(eqs["costate equations"].lhs, costate)
    if not fixed_tf:
        eqs["free final time"] = [sp.Eq(H_star, 0), eqs["free final time"][1]]
    return eqs


def format_conditions(fmt_="pretty", n=None, fixed_tf=False, moving=False):
    """The necessary conditions as text.

    Parameters
    ----------
    fmt_ : {'pretty', 'latex', 'markdown'}
        Output format (the CLI's ``--format``).
    n : int, optional
        Number of constraints the penalty term is summed over (default: one
        generic ``g``).
    fixed_tf : bool
        The conditions of a fixed final time (the CLI's ``--fixed-tf``): which
        condition on H holds, and why, is printed either way.
    moving : bool
        The conditions of a time-dependent constraint ``g(x1, x2, t)``, a
        moving disc (the CLI's ``--moving``;
        `~pontryagin_cov.ocp.moving.MovingConditions`): ``H`` depends on
        ``t``, ``dH/dt`` is its explicit part, ``H`` jumps at a touch point.
        Not with ``n``.
    """
    if fmt_ not in ("pretty", "latex", "markdown"):
        raise ValueError(f"`format` must be 'pretty', 'latex' or 'markdown', got {fmt_!r}.")
    if moving and n is not None:
        raise ValueError("`moving` prints one generic constraint g(x1, x2, t): `n` must be None.")
    if moving:
        from .ocp.moving import moving_conditions

        eqs = moving_conditions().equations(fixed_tf)
    else:
        eqs = dict(conditions_with_constraints(n, fixed_tf))
        eqs["touch-point junction"] = list(junction_display().values())
    lines = []
    if fmt_ == "markdown":
        what = ("a moving constraint g(x1, x2, t)" if moving else "a generic constraint g"
                if n is None else f"{n} constraint{'s' if n != 1 else ''} g_i")
        when = "fixed" if fixed_tf else "free"
        lines.append(f"# Necessary conditions of a slice ({what}, {when} final time)")
    for name, eq in eqs.items():
        items = eq if isinstance(eq, list) else [eq]
        reasons = [e for e in items if isinstance(e, str)]
        items = [e for e in items if not isinstance(e, str)]
        if fmt_ == "pretty":
            lines.append(f"{name}:")
            lines += ["  " + sp.pretty(e, use_unicode=False).replace("\n", "\n  ") for e in items]
        elif fmt_ == "latex":
            lines += [f"{name}: $${sp.latex(e)}$$" for e in items]
        else:
            title = name[0].upper() + name[1:] if name[:2].isalpha() else name
            lines.append(f"\n## {title}\n")
            lines += [f"$${sp.latex(e)}$$" for e in items]
        lines += [("  because: " if fmt_ == "pretty" else f"{name}: because " if fmt_ == "latex"
                   else "Because ") + r for r in reasons]
    return "\n".join(lines)


# ------------------------------------------------------------ transcription
def transcription():
    """The LGL transcription of a slice, in SymPy, from the package's cost and dynamics.

    Nodes ``tau_k``, ``k = 0..N``, on ``[-1, 1]`` with ``t = t_f (tau + 1) / 2``;
    quadrature weights ``omega_k`` (``w_k`` in `pontryagin_cov.ocp.direct`, renamed
    here so as not to clash with the cost weight ``w``); differentiation matrix
    ``D``; nodal states ``X_{s,k}`` and controls ``U_{i,k}``.

    Returns
    -------
    dict
        ``cost`` (Eq ``J^N = t_f/2 sum_k omega_k L(U_k)``), ``defects`` (list of
        Eq, one per state, at node ``k``), ``lagrangian_node`` (the terms of the
        NLP Lagrangian that hold ``U_k``), ``stationarity`` (list of Eq
        ``dLagr/dU_{i,k} = 0``), ``nu_solution`` (dict), ``covector`` (list of
        Eq ``lambda_s(tau_k) = eta_{s,k} / omega_k``), and the symbols (the
        defect multipliers ``eta_{s,k}`` under the key ``nu``).
    """
    nc = necessary_conditions()
    k, j, N = sp.symbols("k j N", integer=True, nonnegative=True)
    omega = sp.IndexedBase("omega")
    D = sp.IndexedBase("D")
    X = [sp.IndexedBase(f"X_{s + 1}") for s in range(4)]
    U = [sp.IndexedBase(f"U_{i + 1}") for i in range(2)]
    # eta_{s,k}: the defect multipliers (named apart from the jump multiplier nu)
    nu = [sp.IndexedBase(f"eta_{s + 1}") for s in range(4)]
    tf = nc.tf
    at_node = {**{xs: X[s][k] for s, xs in enumerate(nc.x)},
               **{ui: U[i][k] for i, ui in enumerate(nc.u)}}
    L_k = nc.running_cost.subs(at_node)
    cost = sp.Eq(sp.Symbol("J^N"), tf / 2 * sp.Sum(omega[k] * L_k, (k, 0, N)))
    f_k = nc.dynamics.subs(at_node)
    c_k = [sp.Sum(D[k, j] * X[s][j], (j, 0, N)) - tf / 2 * f_k[s] for s in range(4)]
    defects = [sp.Eq(c, 0) for c in c_k]
    # The terms of L = J^N - sum_k nu_k . c_k that depend on U_k (node k alone).
    lagr = tf / 2 * omega[k] * L_k - sum(nu[s][k] * c_k[s] for s in range(4))
    stationarity = [sp.Eq(lagr.diff(U[i][k]).doit(), 0) for i in range(2)]
    nu_solution = sp.solve([e.lhs for e in stationarity], [nu[2][k], nu[3][k]], dict=True)[0]
    lam_at = [sp.Function(f"lambda_{s + 1}")(sp.Symbol("tau_k")) for s in range(4)]
    covector = [sp.Eq(lam_at[s], nu[s][k] / omega[k]) for s in range(4)]
    return {"cost": cost, "defects": defects, "lagrangian_node": lagr,
            "stationarity": stationarity, "nu_solution": nu_solution, "covector": covector,
            "k": k, "j": j, "N": N, "omega": omega, "D": D, "X": X, "U": U, "nu": nu,
            "lam_at": lam_at}


def junction_display():
    """The package's touch-point conditions with ``lambda(t_1^-)``, ``lambda(t_1^+)`` names.

    The package names the one-sided costates ``lambda1^-`` (formerly
    ``lambda1__minus``) etc.; for print they are renamed, and the sign condition is kept unevaluated (the
    package's ``nu`` is a positive symbol, so ``nu >= 0`` evaluates to True).
    """
    nc = necessary_conditions()
    jc = nc.junction_conditions
    rename = {sp.Symbol("x(t_1^+)"): sp.Function("x")(sp.Symbol("t_1^+")),
              sp.Symbol("x(t_1^-)"): sp.Function("x")(sp.Symbol("t_1^-"))}
    for side, mark in (("minus", "-"), ("plus", "+")):
        for i in range(4):
            one_sided = sp.Function(f"lambda_{i + 1}")(sp.Symbol(f"t_1^{mark}"))
            # both spellings of the package's one-sided costates
            rename[sp.Symbol(f"lambda{i + 1}__{side}", real=True)] = one_sided
            rename[sp.Symbol(f"lambda{i + 1}^{mark}", real=True)] = one_sided
    out = {name: (e.xreplace(rename) if isinstance(e, sp.Basic) else e)
           for name, e in jc.items()}
    out["multiplier_sign"] = sp.GreaterThan(sp.Symbol("nu"), 0, evaluate=False)
    return out


# -------------------------------------------------------------- penalty path
def penalty_path(problem, mus, *, tol=1e-6, max_nodes=20000):
    """The penalty solution at each weight ``mu`` in ``mus`` (increasing), warm-started.

    Parameters
    ----------
    problem : SliceProblem
    mus : sequence of float
    tol, max_nodes : float, int
        `solve_bvp` tolerance and mesh limit of each step.

    Returns
    -------
    list of dict
        ``mu``, ``violation`` (a distance), ``tf``, ``cost`` (the running cost
        ``J`` without the penalty term) and ``trajectory`` of each step.
    """
    from .ocp.guess import initial_mesh
    from .ocp.penalty import MuSchedule, penalty_continuation
    from .ocp.results import Trajectory
    from .ocp.verify import measure

    start = initial_mesh(problem, None, n=41)
    rows = []
    for mu in mus:
        out = penalty_continuation(problem, start, target=0.0,
                                   schedule=MuSchedule(mu0=float(mu), mu_max=float(mu)),
                                   tol=tol, max_nodes=max_nodes)
        if out["res"] is None:
            raise RuntimeError(f"penalty solve failed at mu = {mu:g}")
        res = out["res"]
        traj = Trajectory([res.sol], [float(res.p[0])], knots=[res.x])
        m = measure(problem, traj, H_of_y=out["num"].H)
        rows.append({"mu": float(out["mu"]), "violation": float(out["violation"]),
                     "tf": float(res.p[0]), "cost": float(m["cost"]), "trajectory": traj})
        start = (res.x, res.y, res.p)
    return rows
