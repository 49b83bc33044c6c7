"""Closed-form unconstrained optimum of a slice, and the solvers' initial guesses.

Without state constraints the slice separates into two axes. For a fixed final
time ``T`` each axis is a minimum-energy double integrator whose optimum is a
cubic position profile with the energy

.. math::

    E(T) = \\frac{12 D^2}{T^3} + \\frac{(v_f - v_0)^2}{T},
    \\qquad D = L - \\frac{(v_0 + v_f) T}{2},

(``L`` the displacement). The cost ``J(T) = w T + (1 - w) E(T)`` is then
minimised over ``T``: ``dJ/dT = 0`` is the quartic

.. math::

    w T^4 - (1 - w)(c T^2 + 2 b T + 3 a) = 0

with ``E(T) = a / T^3 + b / T^2 + c / T`` summed over the axes. Its stationary
point is exactly the free-final-time condition ``H = 0``. For a fixed final
time (``SliceProblem(..., tf=T)``) the cubic at that ``T`` is the extremal
itself: its Hamiltonian is constant, ``H = w + (1 - w) dE/dT = dJ/dT``, zero
only at the optimal ``T``.
"""

import numpy as np

from .numeric import optimal_control

__all__ = ["FreeExtremal", "free_extremal", "free_times", "initial_mesh", "guess_trajectory", "guess_functions"]


class FreeExtremal:
    """The unconstrained optimal extremal between two states, in closed form.

    Parameters
    ----------
    x0, xf : array_like, shape (4,)
    w : float
    tf : float, optional
        Final time. If omitted, the optimal one (``H = 0``) is used.

    Attributes
    ----------
    tf : float
    cost, energy : float
    c2, c3 : ndarray, shape (2,)
        Cubic coefficients of each axis, ``p(t) = p0 + v0 t + c2 t^2 + c3 t^3``.
    """

    def __init__(self, x0, xf, w, tf=None):
        self.x0 = np.asarray(x0, dtype=float)
        self.xf = np.asarray(xf, dtype=float)
        self.w = float(w)
        L = self.xf[:2] - self.x0[:2]
        v0, vf = self.x0[2:], self.xf[2:]
        a = 12.0 * np.sum(L**2)
        b = -12.0 * np.sum(L * (v0 + vf))
        c = 4.0 * np.sum(v0**2 + v0 * vf + vf**2)
        self._abc = (a, b, c)
        self.tf = self.optimal_time() if tf is None else float(tf)
        T = self.tf
        R = L - v0 * T
        S = vf - v0
        self.c3 = (S * T - 2.0 * R) / T**3
        self.c2 = (3.0 * R - S * T) / T**2
        self.energy = a / T**3 + b / T**2 + c / T
        self.cost = self.w * T + (1.0 - self.w) * self.energy

    def optimal_time(self):
        """The ``T > 0`` minimising ``J(T)``: the best positive root of dJ/dT."""
        a, b, c = self._abc
        w = self.w
        roots = np.roots([w, 0.0, -(1 - w) * c, -2 * (1 - w) * b, -3 * (1 - w) * a])
        T = roots[(np.abs(roots.imag) < 1e-9 * np.abs(roots)) & (roots.real > 0)].real
        if T.size == 0:
            raise ValueError("no positive stationary final time: degenerate end states")
        J = w * T + (1 - w) * (a / T**3 + b / T**2 + c / T)
        T = T[np.argmin(J)]
        # Polish the root by Newton's method on the quartic.
        for _ in range(3):
            f = w * T**4 - (1 - w) * (c * T**2 + 2 * b * T + 3 * a)
            df = 4 * w * T**3 - (1 - w) * (2 * c * T + 2 * b)
            T = T - f / df
        return float(T)

    def __call__(self, t):
        """Stacked state and costate ``y = (x, lam)`` at times ``t``, shape (8, m)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))[None, :]
        p0, v0 = self.x0[:2, None], self.x0[2:, None]
        c2, c3 = self.c2[:, None], self.c3[:, None]
        pos = p0 + v0 * t + c2 * t**2 + c3 * t**3
        vel = v0 + 2 * c2 * t + 3 * c3 * t**2
        u = 2 * c2 + 6 * c3 * t
        lam_v = -2.0 * (1.0 - self.w) * u
        lam_p = 12.0 * (1.0 - self.w) * c3 * np.ones_like(t)
        return np.vstack([pos, vel, lam_p, lam_v])


def free_times(x0, xf, w):
    """The optimal final times of many closed-form free extremals at once.

    `FreeExtremal` solves the quartic ``dJ/dT = 0`` of one pair of states
    (`numpy.roots`, its companion matrix's eigenvalues); a route search that
    ranks hundreds of candidate moves by their free time needs them all,
    and one object per candidate was its cost. Here the companion matrices
    of every pair are stacked and their eigenvalues found in one call, the
    positive real root of least ``J`` kept and polished by the same three
    Newton steps: the same time as ``FreeExtremal(x0, xf, w).tf``.

    Parameters
    ----------
    x0, xf : array_like, shape (4,) or (n, 4)
        Start and end states (broadcast against each other).
    w : float

    Returns
    -------
    ndarray, shape (n,)
        ``nan`` where no positive time is stationary (degenerate end states,
        where `FreeExtremal` raises).

    Examples
    --------
    >>> t = free_times([0.0, 0.0, 1.0, 0.0], [[2.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0]], 0.5)
    >>> bool(abs(t[0] - FreeExtremal([0, 0, 1, 0], [2, 0, 1, 0], 0.5).tf) < 1e-12)
    True
    """
    x0, xf = np.broadcast_arrays(np.atleast_2d(np.asarray(x0, dtype=float)),
                                 np.atleast_2d(np.asarray(xf, dtype=float)))
    w = float(w)
    L = xf[:, :2] - x0[:, :2]
    v0, vf = x0[:, 2:], xf[:, 2:]
    a = 12.0 * np.sum(L**2, axis=1)
    b = -12.0 * np.sum(L * (v0 + vf), axis=1)
    c = 4.0 * np.sum(v0**2 + v0 * vf + vf**2, axis=1)
    k = (1.0 - w) / w
    comp = np.zeros((a.size, 4, 4))
    comp[:, 0, 1:] = np.column_stack([k * c, 2 * k * b, 3 * k * a])
    comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
    roots = np.linalg.eigvals(comp) if a.size else np.zeros((0, 4), dtype=complex)
    T = roots.real
    ok = (np.abs(roots.imag) < 1e-9 * np.abs(roots)) & (T > 0)
    Ts = np.where(ok, T, 1.0)
    J = np.where(ok, w * Ts + (1 - w) * (a[:, None] / Ts**3 + b[:, None] / Ts**2
                                           + c[:, None] / Ts), np.inf)
    T = np.take_along_axis(Ts, np.argmin(J, axis=1)[:, None], axis=1)[:, 0]
    for _ in range(3):  # the same polish as FreeExtremal.optimal_time
        f = w * T**4 - (1 - w) * (c * T**2 + 2 * b * T + 3 * a)
        df = 4 * w * T**3 - (1 - w) * (2 * c * T + 2 * b)
        T = T - f / df
    return np.where(ok.any(axis=1), T, np.nan)


def free_extremal(problem, tf=None):
    """The closed-form unconstrained extremal of ``problem`` (constraints ignored).

    Parameters
    ----------
    problem : SliceProblem
    tf : float, optional
        Final time; default the problem's fixed ``tf`` if it has one, else
        the optimal one (``H = 0``).

    Returns
    -------
    FreeExtremal
    """
    if tf is None:
        tf = problem.tf
    return FreeExtremal(problem.x0, problem.xf, problem.w, tf=tf)


def initial_mesh(problem, guess, n=11):
    """``(tau, y, p)`` for `solve_bvp` from a guess, or from the closed form.

    Parameters
    ----------
    problem : SliceProblem
    guess : object with ``sol(t)`` and ``tf``, or None
        A solution of the slice (validated here); None: the closed form.
    n : int
        Mesh points on ``[0, 1]`` (at least 41 from a guess).
    """
    if guess is None:
        ext = free_extremal(problem)
        tau = np.linspace(0.0, 1.0, n)
        return tau, ext(tau * ext.tf), np.array([ext.tf])
    sol, tf = _solution(guess, TypeError(
        "`guess` must have a callable `sol(t)` and a final time `tf`."))
    tau = np.linspace(0.0, 1.0, max(n, 41))
    y = _samples(sol, tau * tf)
    return tau, y, np.array([tf])


def guess_trajectory(guess):
    """A user's guess as a `Trajectory`-like callable with ``tf`` (validated).

    Parameters
    ----------
    guess : object with ``sol(t)`` and ``tf``
    """
    tau, y, p = initial_mesh(None, guess)  # validates sol and tf
    sol, tf = guess.sol, float(p[0])

    class _Guess:
        def __call__(self, t):
            return np.asarray(sol(np.asarray(t, dtype=float)), dtype=float)

    g = _Guess()
    g.tf = tf
    return g


def guess_functions(problem, guess):
    """``(y_of_t, u_of_t, tf)`` of an initial guess of the direct solver (validated).

    Parameters
    ----------
    problem : SliceProblem
    guess : SliceResult, object with ``sol(t)`` and ``tf``, callable with ``tf``, or None
        None: the closed-form free extremal. The control is ``sol.control(t)``
        when it exists, else the optimal control law of the costates.
    """
    w = problem.w
    if guess is None:
        ext = free_extremal(problem)
        return ext, (lambda t: optimal_control(ext(t), w)), ext.tf
    sol, tf = _solution(guess, ValueError(
        "`guess` must be a SliceResult or an object with a callable `sol(t)` "
        "(or itself callable) returning y with shape (8, m), and a final time `tf`."),
        accept_callable=True)
    _samples(sol, np.linspace(0.0, tf, 11))
    control = getattr(sol, "control", None)
    if callable(control):
        u_of_t = control
    else:
        def u_of_t(t):
            return optimal_control(np.asarray(sol(t), dtype=float), w)
    return sol, u_of_t, tf


def _solution(guess, missing, accept_callable=False):
    """``(sol, tf)`` of a guess, or ``missing`` raised; ``tf`` must be positive and finite."""
    sol = getattr(guess, "sol", None)
    if sol is None and accept_callable and callable(guess):
        sol = guess
    tf = getattr(guess, "tf", None)
    if not callable(sol) or tf is None:
        raise missing
    tf = float(tf)
    if not np.isfinite(tf) or tf <= 0:
        raise ValueError(f"`guess.tf` must be positive and finite, got {tf!r}.")
    return sol, tf


def _samples(sol, t):
    """``sol(t)`` checked: finite, shape (8, len(t))."""
    y = np.asarray(sol(t), dtype=float)
    if y.shape != (8, t.size) or not np.all(np.isfinite(y)):
        raise ValueError("`guess.sol(t)` must return finite values with shape (8, len(t)).")
    return y
