"""`CoveragePlan`: the result of `plan_coverage`, and its JSON and CSV views."""

import csv
import io
import json
import math

import numpy as np
from scipy.optimize import OptimizeResult

from .._io import atomic_write_text, json_number, jsonable
from ..ocp.numeric import optimal_control

__all__ = ["CoveragePlan"]


def _sample(sl, res, n):
    """Field-frame samples of a solved slice: ``t`` (n,), ``x`` (4, n), ``u`` (2, n)."""
    return _sample_at(sl, res, np.linspace(0.0, float(res.tf), n))


def _pieces(plan):
    """``[(kind, index, duration, evaluate)]`` of a plan in order; ``evaluate(t)`` -> ``(x (4, m), u (2, m))``."""
    solved = [(k, sl, res) for k, (sl, res) in enumerate(zip(plan.geometry, plan.slices))
              if res.success]
    turns = plan.get("turns") or []
    out = []
    for n, (k, sl, res) in enumerate(solved):
        # a complete-mode sweep with windows is a chain of segments, and its
        # control may jump at their waypoints: each segment is a piece
        for part in res.get("segments") or [res]:
            out.append(("sweep", k, float(part.tf), _sweep_states(sl, part)))
        if n + 1 == len(solved):
            break
        turn = turns[k] if k < len(turns) and solved[n + 1][0] == k + 1 else None
        if turn is not None and turn.success:
            out.append(("turn", k, float(turn.tf), _turn_states(turn, plan.w)))
        else:
            nxt_sl, nxt = solved[n + 1][1:]
            a = _sweep_states(sl, res)(np.array([float(res.tf)]))[0][:, 0]
            b = _sweep_states(nxt_sl, nxt)(np.array([0.0]))[0][:, 0]
            out.append(("connector", k) + _connector(a, b))
    return out


def _sweep_states(sl, res):
    """A sweep's field-frame states and controls at local times ``t``."""
    def evaluate(t):
        _, x, u = _sample_at(sl, res, t)
        return x, u
    return evaluate


def _turn_states(res, w):
    """A turn's field-frame states and controls (the turn is solved in the field frame)."""
    def evaluate(t):
        y = np.asarray(res.sol(t), dtype=float)
        control = getattr(res.sol, "control", None)
        return y[:4], (control(t) if control is not None else optimal_control(y, w))
    return evaluate


def _connector(a, b):
    """A straight move at constant speed from position ``a[:2]`` to ``b[:2]``."""
    d = b[:2] - a[:2]
    dist = float(np.hypot(*d))
    speed = max(float(np.hypot(*a[2:])), float(np.hypot(*b[2:])), 1e-9)
    duration = dist / speed if dist > 0 else 0.0
    v = d / duration if duration > 0 else np.zeros(2)

    def evaluate(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pos = a[:2, None] + v[:, None] * t[None, :]
        return np.vstack([pos, np.repeat(v[:, None], t.size, axis=1)]), np.zeros((2, t.size))
    return duration, evaluate


def _sample_at(sl, res, t):
    """Field-frame ``(t, x (4, m), u (2, m))`` of a solved slice at the times ``t``."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    y = np.asarray(res.sol(t), dtype=float)
    x = sl.frame.state_to_field(y[:4])
    control = getattr(res.sol, "control", None)
    u_loc = control(t) if control is not None else optimal_control(y, sl.problem.w)
    return t, x, sl.frame.vector_to_field(u_loc)


#: Entries that are wall times, kept out of the reproducible views (`CoveragePlan.timings`).
_TIMES = ("solve_time", "wall_time")


def _without_times(entries):
    """A dict without its wall-time entries (None stays None)."""
    if entries is None:
        return None
    return {k: v for k, v in entries.items() if k not in _TIMES}


class CoveragePlan(OptimizeResult):
    """A coverage plan (attribute access, like `scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    field : Field
    radius, w, boundary_speed : float
    obstacles : tuple of Circle
    preset : str or None
    method : str
    theta : float
        Sweep-line direction in radians (MSA unless given).
    msa : MSAResult or None
    geometry : list of SweepSlice
        Every sweep, in order.
    slices : list of SliceResult
        The solve result of every sweep, in order; an infeasible sweep has
        ``status = 6`` (`INFEASIBLE`), ``infeasible = True`` and the blocking
        obstacles, and is never dropped.
    connectors : list of ndarray, shape (2, 2)
        The turns, field frame.
    metrics : CoverageMetrics
    n_solved, n_failed, n_infeasible : int
    success : bool
        Every feasible slice solved.
    status : int
        A plan status of `~pontryagin_cov.exceptions.PLAN_MESSAGES` (its own
        table, not a slice's): ``PLAN_SOLVED`` (0), ``PLAN_SLICE_FAILED`` (1),
        ``PLAN_SLICE_INFEASIBLE`` (2: every feasible slice solved).
    message : str
    cross_check : {'warm', 'cold'} or None
        How the slices were cross-checked (`plan_coverage`), None when not;
        each slice's own record is its ``cross_check``.
    cross_check_disagree : list of int
        Slices whose two solutions disagree beyond the cross-check tolerances.
    cross_check_failed : list of int
        Slices where the cross-checking method itself failed (no verdict).
    field_exit : float
        Farthest any solved path leaves the field (a distance, >= 0).
    solve_time : float
        Wall time of the solves (s); ``wall_time`` includes geometry and metrics.
    """

    def paths(self):
        """Field-frame positions (2, m) of every solved slice, None elsewhere."""
        out = []
        for sl, res in zip(self.geometry, self.slices):
            out.append(sl.frame.to_field(res.x[:2]) if res.success else None)
        return out

    def trajectory(self, dt=None, samples=201):
        """The whole plan as one time series: sweeps, turns and connectors in order.

        Parameters
        ----------
        dt : float, optional
            Sample spacing of one uniform time grid over the whole plan. Default:
            ``samples`` points on every piece, its ends included, so that a
            piece boundary appears twice (its left and right limits).
        samples : int
            Points per piece when ``dt`` is None (at least 2).

        Returns
        -------
        OptimizeResult
            ``t`` (m,), ``x``, ``y``, ``vx``, ``vy``, ``ux``, ``uy`` (m,) in the
            field frame; ``kind`` (m,), each sample's piece: ``'sweep'``,
            ``'turn'`` (an optimal turn, `plan_coverage` with
            ``turns='optimal'``) or ``'connector'`` (a straight connector at
            constant speed, which no robot can follow: its velocity jumps at
            both ends); ``index`` (m,), the sweep's index, or for a turn or
            connector the index of the sweep it leaves; ``breaks``, the
            times where one piece ends and the next begins (the waypoints of a
            complete-mode sweep's windows included: its control may jump
            there); ``jumps``, the
            largest state difference ``|x(t+) - x(t-)|`` at each break;
            ``executable``, whether the state is continuous to 1e-9 at every
            break and no piece is a connector. The control may jump at a
            break.
        """
        if dt is not None and not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"`dt` must be a positive number, got {dt!r}.")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
            raise ValueError(f"`samples` must be an integer >= 2, got {samples!r}.")
        pieces = _pieces(self)
        starts = np.concatenate([[0.0], np.cumsum([p[2] for p in pieces])])
        ts, xs, us, kinds, idx = [], [], [], [], []
        for (kind, k, duration, evaluate), t0, t1 in zip(pieces, starts[:-1], starts[1:]):
            if dt is None:
                local = np.linspace(0.0, duration, samples)
            else:
                grid = np.arange(np.ceil(t0 / dt), np.floor(t1 / dt) + 1) * dt
                local = np.clip(grid[(grid >= t0) & ((grid < t1) | (t1 == starts[-1]))] - t0,
                                0.0, duration)
            x, u = evaluate(local)
            ts.append(t0 + local)
            xs.append(x)
            us.append(u)
            kinds += [kind] * local.size
            idx += [k] * local.size
        ends = [p[3](np.array([0.0, p[2]])) for p in pieces]
        jumps = np.array([float(np.max(np.abs(a[0][:, 1] - b[0][:, 0])))
                          for a, b in zip(ends[:-1], ends[1:])])
        x = np.hstack(xs) if xs else np.zeros((4, 0))
        u = np.hstack(us) if us else np.zeros((2, 0))
        return OptimizeResult(
            t=np.concatenate(ts) if ts else np.zeros(0), x=x[0], y=x[1], vx=x[2], vy=x[3],
            ux=u[0], uy=u[1], kind=np.array(kinds), index=np.array(idx, dtype=int),
            breaks=starts[1:-1], jumps=jumps,
            executable=bool(np.all(jumps <= 1e-9) and all(p[0] != "connector" for p in pieces)))

    def to_dict(self, n_samples=101, partial=None):
        """Inputs, totals and per-slice results as plain JSON-ready data.

        The same inputs give the same data, to the byte once written: timings
        are left out (they are in `timings`).

        Parameters
        ----------
        n_samples : int
            Samples of each solved trajectory.
        partial : dict, optional
            Set when the run was cut short (the CLI on an interrupt): what is
            missing, kept as ``"partial"`` (None, i.e. ``null``, in a complete plan).
        """
        m = self.metrics
        slices = []
        for sl, res in zip(self.geometry, self.slices):
            entry = {
                "index": sl.index,
                "status": int(res.status),
                "success": bool(res.success),
                "infeasible": bool(res.get("infeasible", False)),
                "message": res.message,
                "method": res.get("method"),
                "tf": json_number(res.tf),
                "cost": json_number(res.cost),
                "energy": json_number(res.energy),
                "max_violation": json_number(res.max_violation),
                "max_hamiltonian": json_number(res.max_hamiltonian),
                "start": sl.start.tolist(),
                "end": sl.end.tolist(),
                "length": sl.length,
                "obstacles": list(sl.obstacle_ids),
                "blocking": list(sl.blocking),
            }
            if res.get("sol") is not None and np.isfinite(res.tf):
                t, x, u = _sample(sl, res, n_samples)
                entry["trajectory"] = {"t": t.tolist(), "x": x.tolist(), "u": u.tolist()}
            cc = res.get("cross_check")
            if cc is not None:
                entry["cross_check"] = {k: jsonable(v) for k, v in vars(cc).items()}
            slices.append(entry)
        return {
            "inputs": {
                "field": self.field.to_dict(),
                "radius": self.radius,
                "w": self.w,
                "boundary_speed": self.boundary_speed,
                "preset": self.preset,
                "method": self.method,
                "cross_check": self.cross_check,
                "warm_start": self.warm_start,
                "obstacles": [{"x": o.x, "y": o.y, "r": o.r} for o in self.obstacles],
                "theta": self.theta,
                "mode": self.get("mode"),
            },
            "sweep_direction_deg": math.degrees(self.theta),
            "msa_ties_deg": None if self.msa is None else np.degrees(self.msa.ties).tolist(),
            "totals": m.totals(),
            "counts": {"slices": len(self.slices), "solved": self.n_solved,
                       "failed": self.n_failed, "infeasible": self.n_infeasible,
                       "turns": m.n_turns},
            "success": bool(self.success),
            "message": self.message,
            "cross_check_disagree": list(self.cross_check_disagree),
            "cross_check_failed": list(self.get("cross_check_failed", [])),
            "field_exit": self.field_exit,
            "cumulative": {k: v.tolist() for k, v in m.cumulative.items()},
            "connectors": [c.tolist() for c in self.connectors],
            "turn_totals": self.get("turn_totals"),
            "price_of_completeness": _without_times(self.get("price_of_completeness")),
            "partial": partial,
            "slices": slices,
        }

    def to_json(self, path, n_samples=101, partial=None):
        """Write `to_dict` as JSON to `path`, atomically. Returns the path.

        Parameters
        ----------
        path : str or path-like
        n_samples : int
            Samples of each solved trajectory.
        partial : dict, optional
            The mark of a run cut short (see `to_dict`).
        """
        return atomic_write_text(path, json.dumps(self.to_dict(n_samples, partial), indent=1,
                                                  allow_nan=True))

    def timings(self):
        """The wall times of the run (s), which differ from run to run: kept out of
        `to_dict` and `metrics_csv` so that those are reproducible."""
        price = self.get("price_of_completeness") or {}
        return {"solve_time": json_number(self.solve_time),
                "wall_time": json_number(self.get("wall_time")),
                "price_of_completeness": {k: jsonable(v) for k, v in price.items()
                                          if k in _TIMES},
                "slices": [{"index": int(res["index"]),
                            "solve_time": json_number(res.get("solve_time"))}
                           for res in self.slices]}

    def timings_json(self, path):
        """Write `timings` as JSON to `path`, atomically. Returns the path.

        Parameters
        ----------
        path : str or path-like
        """
        return atomic_write_text(path, json.dumps(self.timings(), indent=1))

    def metrics_csv(self, path=None):
        """Per-slice numbers and cumulative curves as CSV text (written atomically to `path`)."""
        cum = self.metrics.cumulative
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(["slice", "status", "tf", "cost", "energy", "path_length", "area",
                     "cum_area", "cum_coverage_fraction", "cum_time", "cum_energy",
                     "cum_cost", "max_violation"])
        for k, res in enumerate(self.slices):
            plen = cum["path_length"][k] - (cum["path_length"][k - 1] if k else 0.0)
            wr.writerow([k, int(res.status), json_number(res.tf), json_number(res.cost), json_number(res.energy),
                         plen, self.metrics.slice_area[k], cum["area"][k],
                         cum["coverage_fraction"][k], cum["time"][k], cum["energy"][k],
                         cum["cost"][k], json_number(res.max_violation)])
        text = buf.getvalue()
        if path is not None:
            atomic_write_text(path, text)
        return text

    def plot(self, out_dir, formats=("png",), **kwargs):
        """Write every figure into `out_dir`; returns the written paths (see `plotting.save_figures`)."""
        from ..plotting import save_figures

        return save_figures(self, out_dir, formats=formats, **kwargs)
