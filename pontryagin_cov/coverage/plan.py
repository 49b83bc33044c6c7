"""`CoveragePlan`: the result of `plan_coverage`, and its JSON and CSV views."""

import csv
import io
import json
import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import OptimizeResult

from .._io import atomic_write_text, json_number, jsonable
from ..ocp.numeric import optimal_control

__all__ = ["CoveragePlan"]


def _sample(sl, res, n):
    """Field-frame samples of a solved slice: ``t`` (n,), ``x`` (4, n), ``u`` (2, n)."""
    return _sample_at(sl, res, np.linspace(0.0, float(res.tf), n))


def _pieces(plan):
    """``[(kind, index, duration, evaluate)]`` of a plan in order; ``evaluate(t)`` -> ``(x (4, m), u (2, m))``.

    Any ``kind`` is carried through to `CoveragePlan.trajectory` as it is
    (``'sweep'``, ``'turn'``, ``'connector'`` here; a new kind of piece, such
    as a repair pass or a transfer between cells, enters the same list).
    """
    solved = [(k, sl, res) for k, (sl, res) in enumerate(zip(plan.geometry, plan.slices))
              if res.success]
    turns = {tuple(t["after"]): t for t in plan.turns or []
             if t is not None and t.get("after") is not None}
    out = []
    for n, (k, sl, res) in enumerate(solved):
        # a complete-mode sweep with windows is a chain of segments, and its
        # control may jump at their waypoints: each segment is a piece
        for part in res.get("segments") or [res]:
            out.append(("sweep", k, float(part.tf), _sweep_states(sl, part), _knots(part)))
        if n + 1 == len(solved):
            break
        turn = turns.get(("sweep", k))
        transfer = (plan.transfers or {}).get(k)
        if transfer is not None and transfer.success and solved[n + 1][0] == k + 1:
            for leg in transfer.legs:
                out.append(("transfer", k, float(leg["result"].tf),
                            _leg_states(leg["frame"], leg["result"], plan.w),
                            _knots(leg["result"])))
        elif turn is not None and turn.success and tuple(turn["before"]) == ("sweep",
                                                                              solved[n + 1][0]):
            # a turn round a corner is two legs through a waypoint (`turns._around_corner`)
            for part in turn.get("legs") or [turn]:
                out.append(("turn", k, float(part.tf), _turn_states(part, plan.w),
                            _knots(part)))
        else:
            nxt_sl, nxt = solved[n + 1][1:]
            a = _sweep_states(sl, res)(np.array([float(res.tf)]))[0][:, 0]
            b = _sweep_states(nxt_sl, nxt)(np.array([0.0]))[0][:, 0]
            out.append(("connector", k) + _connector(a, b) + ((),))
    # the repair tour after the last sweep (complete mode): it starts at the
    # last sweep's end state, each segment at the previous one's end state
    repairs = plan.repairs
    for i, seg in enumerate(repairs.segments if repairs is not None else []):
        out.append(("repair", i, float(seg.result.tf), _sweep_states(seg, seg.result),
                    _knots(seg.result)))
    return out


def _knots(res):
    """The junction times inside a solved piece (touch points, ends of boundary arcs),
    where its control's slope may change: between them the control is linear in t."""
    tf = float(res.tf)
    times = {float(t) for a in res.get("arcs") or [] if a.kind != "free"
             for t in (a.t_start, a.t_end)}
    return tuple(sorted(t for t in times if 0.0 < t < tf))


def _sweep_states(sl, res):
    """A sweep's field-frame states and controls at local times ``t``."""
    def evaluate(t):
        _, x, u = _sample_at(sl, res, t)
        return x, u
    return evaluate


def _leg_states(frame, res, w):
    """A transfer leg's field-frame states and controls (the leg is solved in its own frame)."""
    def evaluate(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = np.asarray(res.sol(t), dtype=float)
        control = getattr(res.sol, "control", None)
        u = control(t) if control is not None else optimal_control(y, w)
        return frame.state_to_field(y[:4]), frame.vector_to_field(u)
    return evaluate


def _turn_states(res, w):
    """A turn's field-frame states and controls (the turn is solved in its own frame)."""
    frame = res.get("frame")

    def evaluate(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = np.asarray(res.sol(t), dtype=float)
        control = getattr(res.sol, "control", None)
        u = control(t) if control is not None else optimal_control(y, w)
        if frame is None:
            return y[:4], u
        return frame.state_to_field(y[:4]), frame.vector_to_field(u)
    return evaluate


def _connector(a, b):
    """A straight move at constant speed from position ``a[:2]`` to ``b[:2]``: the larger
    end speed, or 1 between two ends at rest (it is not executable either way)."""
    d = b[:2] - a[:2]
    dist = float(np.hypot(*d))
    speed = max(float(np.hypot(*a[2:])), float(np.hypot(*b[2:])))
    speed = speed if speed > 1e-6 else 1.0   # ends at rest (to rounding)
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


def _turn_entry(res):
    """One turn's record in `CoveragePlan.to_dict`."""
    return {"after": list(res.get("after") or ()), "before": list(res.get("before") or ()),
            "status": int(res.status), "success": bool(res.success), "message": res.message,
            "attempts": _attempts(res), "method": res.get("method"), "tf": json_number(res.tf),
            "cost": json_number(res.cost), "energy": json_number(res.energy),
            "max_violation": json_number(res.max_violation),
            "headland_excess": json_number(res.get("headland_excess")),
            "arcs": [{"kind": a.kind, "t_start": a.t_start, "t_end": a.t_end,
                      "constraint": a.constraint, "multiplier": json_number(a.multiplier)}
                     for a in res.get("arcs") or []]}


def _attempts(res):
    """A result's log of stages, ``[[stage, outcome], ...]`` (`SliceResult` ``attempts``)."""
    return [[str(stage), str(outcome)] for stage, outcome in res.get("attempts") or ()]


def _repair_summary(repairs, n_samples):
    """The repair tour as plain data (None without one)."""
    if repairs is None:
        return None
    segments = []
    for seg in repairs.segments:
        t = np.linspace(0.0, float(seg.result.tf), n_samples)
        _, x, u = _sample_at(seg, seg.result, t)
        segments.append({"kind": seg.kind, "piece": int(seg.piece), "round": int(seg.round),
                         "method": seg.result.get("method"), "tf": float(seg.result.tf),
                         "energy": float(seg.result.energy), "cost": float(seg.result.cost),
                         "trajectory": {"t": t.tolist(), "x": x.tolist(), "u": u.tolist()}})
    return {k: jsonable(repairs[k]) for k in ("time", "energy", "cost", "path_length",
                                               "n_passes", "n_rounds", "failed",
                                               "over_budget", "blocked", "success",
                                               "message", "floor", "budget",
                                               "coverage")} | {
        "segments": segments}


def _slice_entry(sl, res, n_samples):
    """One sweep of `CoveragePlan.to_dict`: its result, its geometry and, when solved, its
    trajectory at ``n_samples`` points."""
    entry = {
        "index": sl.index,
        "status": int(res.status),
        "success": bool(res.success),
        "infeasible": bool(res.get("infeasible", False)),
        "message": res.message,
        "attempts": _attempts(res),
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
    return entry


class CoveragePlan(OptimizeResult):
    """A coverage plan (attribute access, like `scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    field : Field
    radius, w, boundary_speed : float
    obstacles : tuple of Circle
        The discs at rest.
    moving_obstacles : tuple of Circle
        The moving discs (empty: none).
    timeline : Timeline or None
        With moving discs: each solved sweep's, turn's and transfer's absolute
        start and end times (`~pontryagin_cov.coverage.timeline.Timeline`).
    moving_clearance : dict or None
        With moving discs: the least clearance of `trajectory` sampled every
        0.01 s from the moving discs, each where it is at the sample's time
        (``clearance``, ``t``, ``disc``); a negative one fails the plan.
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
    connectors : list of ndarray, shape (2, m)
        The path from each sweep to the next, field frame: a turn, a transfer
        between cells, or a straight connector.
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
        Wall time of the solves (s): the sweeps, the transfers between cells
        and the repair tour (the turns' is ``turn_totals['solve_time']``).
    wall_time : float
        Wall time of the whole `plan_coverage` call (s): geometry, solves,
        turns, metrics, repair tour and, with ``compare``, the report-mode
        plan (`timings`; the CLI prints it as its planning time).
    warm_start : str or None
        The plan's ``warm_start``.
    alternate : bool
        Back and forth.
    mode : {'complete', 'report'}
    turn_mode : {'optimal', 'straight'}
        The plan's ``turns``.
    headland : float or None
        The headland width (None: a plan by cells with straight turns).
    turns : list of SliceResult
        The optimal turns (empty with straight turns).
    turn_totals : dict or None
        Their time, energy, cost and counts (`~pontryagin_cov.coverage.joins.Joins`).
    transfers : dict
        A plan by cells: the last sweep of a cell -> its `TransferResult` (else empty).
    repairs : OptimizeResult or None
        The complete mode's repair tour (`~pontryagin_cov.coverage.repair.plan_repairs`).
    layout : CellLayout or None
        A plan by cells: its cells and their sweeps (None: one cell).
    cells : list of dict or None
        A plan by cells: per-cell numbers (`~pontryagin_cov.coverage.cells.cell_report`).
    penetration : dict or None
        A plan by cells: the dense check's worst ``boundary``, ``holes`` and ``discs``.
    blocking : tuple of int
        The discs the corridor could not absorb (a plan by cells).
    report_plan : CoveragePlan or None
        With ``compare``: the same problem in the report's mode.
    price_of_completeness : dict or None
        With ``compare``: `~pontryagin_cov.coverage.complete.price_of_completeness`.

    Every attribute is set when the plan is built (`assemble_plan`), None where it
    does not apply, and never changed after (but for a plan among moving discs,
    whose ``moving_clearance``, and status where its trajectory enters a disc,
    `assemble_plan` sets from its own trajectory right after).
    """

    def __repr__(self):
        # A short, always-printable form (OptimizeResult's repr would dump every
        # slice and fails on an empty dict).
        metrics = self.get("metrics")
        coverage = getattr(metrics, "coverage_fraction", None)
        parts = [f"status={self.get('status')!r}", f"mode={self.get('mode')!r}",
                 f"slices={len(self.get('slices') or ())}",
                 f"n_solved={self.get('n_solved')!r}", f"n_failed={self.get('n_failed')!r}"]
        if coverage is not None:
            parts.append(f"coverage_fraction={float(coverage):.6g}")
        return "CoveragePlan(" + ", ".join(parts) + ")"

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
            Sample spacing of one uniform time grid over the whole plan, to
            which the breaks (twice each: their left and right limits) and
            the junctions inside the pieces (touch points, ends of boundary
            arcs) are added, so that the control of an exact extremal is
            linear between consecutive samples on its free arcs (cubics); on a
            curved boundary arc (a path riding on a disc) it is smooth. Default: ``samples`` points on
            every piece, its ends and junctions included.
        samples : int
            Points per piece when ``dt`` is None (at least 2).

        Returns
        -------
        OptimizeResult
            ``t`` (m,), ``x``, ``y``, ``vx``, ``vy``, ``ux``, ``uy`` (m,) in the
            field frame; ``kind`` (m,), each sample's piece: ``'sweep'``,
            ``'turn'`` (an optimal turn, `plan_coverage` with
            ``turns='optimal'``), ``'transfer'`` (a leg of a transfer between
            two cells of a field planned by cells), ``'connector'`` (a straight connector at
            constant speed, which no robot can follow: its velocity jumps at
            both ends) or ``'repair'`` (a transfer or pass of the complete
            mode's repair tour, after the last sweep); ``index`` (m,), the
            sweep's index, for a turn or connector the index of the sweep it
            leaves, for a repair the segment's index in
            ``plan.repairs.segments``; ``pieces``, a list of
            ``(kind, index, t_start, t_end)``; ``breaks``, the times where one
            piece ends and the next begins (the waypoints of a complete-mode
            sweep's windows included), the only places where the control may
            jump; ``jumps``, the largest state difference ``|x(t+) - x(t-)|``
            at each break; ``control_jumps``, ``|u(t+) - u(t-)|`` there;
            ``executable``, whether the state is continuous to 1e-9 at every
            break and no piece is a connector; ``time``, ``energy``
            (``int |u|^2 dt``) and ``cost`` of the executable pieces (sweeps
            and turns). A plan with moving discs adds ``clearance``: the
            least distance of a sample from a moving disc's edge, each disc
            where it is at the sample's time ``t`` (the plan starts at
            ``t = 0``), with when and which disc
            (`~pontryagin_cov.coverage.clock.clearance`; negative: inside it).
        """
        if dt is not None and not (isinstance(dt, (int, float)) and not isinstance(dt, bool)
                                   and math.isfinite(dt) and dt > 0):
            raise ValueError(f"`dt` must be a positive number, got {dt!r}.")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
            raise ValueError(f"`samples` must be an integer >= 2, got {samples!r}.")
        pieces = _pieces(self)
        starts = np.concatenate([[0.0], np.cumsum([p[2] for p in pieces])])
        ts, xs, us, kinds, idx = [], [], [], [], []
        for (kind, k, duration, evaluate, knots), t0, t1 in zip(pieces, starts[:-1],
                                                                 starts[1:]):
            if dt is None:
                local = np.linspace(0.0, duration, samples)
            else:
                grid = np.arange(np.ceil(t0 / dt), np.floor(t1 / dt) + 1) * dt - t0
                local = grid[(grid > 0.0) & (grid < duration)]
            local = np.unique(np.concatenate([[0.0, duration], local, knots]))
            x, u = evaluate(local)
            ts.append(t0 + local)
            xs.append(x)
            us.append(u)
            kinds += [kind] * local.size
            idx += [k] * local.size
        ends = [p[3](np.array([0.0, p[2]])) for p in pieces]
        jumps = np.array([float(np.max(np.abs(a[0][:, 1] - b[0][:, 0])))
                          for a, b in zip(ends[:-1], ends[1:])])
        control_jumps = np.array([float(np.hypot(*(a[1][:, 1] - b[1][:, 0])))
                                  for a, b in zip(ends[:-1], ends[1:])])
        x = np.hstack(xs) if xs else np.zeros((4, 0))
        u = np.hstack(us) if us else np.zeros((2, 0))
        totals = self.totals()
        return OptimizeResult(
            t=np.concatenate(ts) if ts else np.zeros(0), x=x[0], y=x[1], vx=x[2], vy=x[3],
            ux=u[0], uy=u[1], kind=np.array(kinds), index=np.array(idx, dtype=int),
            pieces=[(p[0], int(p[1]), float(a), float(b))
                    for p, a, b in zip(pieces, starts[:-1], starts[1:])],
            breaks=starts[1:-1], jumps=jumps, control_jumps=control_jumps,
            executable=bool(np.all(jumps <= 1e-9) and all(p[0] != "connector" for p in pieces)),
            time=totals["time"], energy=totals["energy"], cost=totals["cost"],
            **self._clearance(np.concatenate(ts) if ts else np.zeros(0), x))

    def _clearance(self, t, x):
        """``{'clearance': ...}`` of a trajectory among moving discs (`trajectory`), else {}."""
        moving = self.get("moving_obstacles") or ()
        if not moving:
            return {}
        from .clock import clearance

        return {"clearance": clearance(t, x[0], x[1], moving)}

    def totals(self):
        """The metrics' totals with the turns included: ``time``, ``energy`` and
        ``cost`` of the sweeps and the optimal turns together, the sweep-only
        figures beside them (``sweep_time``, ``sweep_energy``, ``sweep_cost``,
        the report's), the turns' (``turn_time``, ...; 0 with straight
        connectors, which are not solved and count nothing) and the complete
        mode's repair tour's (``repair_time``, ...), all three in the total."""
        out = dict(self.metrics.totals())
        tt = self.turn_totals or {}
        for key in ("time", "energy", "cost"):
            out[f"sweep_{key}"] = out[key] - out.get(f"repair_{key}", 0.0)
            out[f"turn_{key}"] = float(tt.get(key, 0.0))
            # a plan by cells adds its transfers between cells (`metrics.transfer_time`, ...)
            out[key] = out[key] + out[f"turn_{key}"] + out.get(f"transfer_{key}", 0.0)
        return out

    def trajectory_csv(self, path=None, dt=0.05):
        """`trajectory` sampled at ``dt`` as CSV text (written atomically to `path`):
        columns ``t, x, y, vx, vy, ux, uy, kind, index``, one row per sample (a
        break appears twice, its left and right limits)."""
        tr = self.trajectory(dt=dt)
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(["t", "x", "y", "vx", "vy", "ux", "uy", "kind", "index"])
        cols = [tr.t, tr.x, tr.y, tr.vx, tr.vy, tr.ux, tr.uy]
        for i in range(tr.t.size):
            wr.writerow([repr(float(c[i])) for c in cols] + [tr.kind[i], int(tr.index[i])])
        text = buf.getvalue()
        if path is not None:
            atomic_write_text(path, text)
        return text

    def _trajectory_dict(self, dt):
        """The trajectory as plain data for `to_dict`."""
        tr = self.trajectory(dt=dt)
        return {"dt": dt, "executable": tr.executable,
                "pieces": [list(p) for p in tr.pieces], "breaks": tr.breaks.tolist(),
                "jumps": tr.jumps.tolist(), "control_jumps": tr.control_jumps.tolist(),
                **{k: tr[k].tolist() for k in ("t", "x", "y", "vx", "vy", "ux", "uy",
                                               "kind", "index")}}

    def to_dict(self, n_samples=101, partial=None, dt=None):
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
        dt : float, optional
            Sample spacing of the whole trajectory (`trajectory`), kept as
            ``"trajectory"``; None: not included.
        """
        m = self.metrics
        slices = [_slice_entry(sl, res, n_samples) for sl, res in zip(self.geometry, self.slices)]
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
                "mode": self.mode,
                **self._moving_dict(),
            },
            "sweep_direction_deg": math.degrees(self.theta),
            "msa_ties_deg": None if self.msa is None else np.degrees(self.msa.ties).tolist(),
            "totals": self.totals(),
            "counts": {"slices": len(self.slices), "solved": self.n_solved,
                       "failed": self.n_failed, "infeasible": self.n_infeasible,
                       "turns": m.n_turns},
            "success": bool(self.success),
            "message": self.message,
            "cross_check_disagree": list(self.cross_check_disagree),
            "cross_check_failed": list(self.cross_check_failed),
            "field_exit": self.field_exit,
            "cumulative": {k: v.tolist() for k, v in m.cumulative.items()},
            "connectors": [c.tolist() for c in self.connectors],
            "turns": self.turn_mode,
            "headland": json_number(self.headland),
            "turn_totals": _without_times(self.turn_totals),
            "turn_results": [_turn_entry(t) for t in self.turns or []],
            "trajectory": None if dt is None else self._trajectory_dict(dt),
            "repairs": _repair_summary(self.repairs, n_samples),
            "price_of_completeness": _without_times(self.price_of_completeness),
            "partial": partial,
            "slices": slices,
            **self._cells_dict(),
        }

    def _moving_dict(self):
        """The moving discs, the pieces' times and the dense clearance ({} without them)."""
        moving = self.get("moving_obstacles") or ()
        if not moving:
            return {}
        return {"moving_obstacles": [{"x": o.x, "y": o.y, "r": o.r,
                                      "velocity": list(o.velocity)} for o in moving],
                "timeline": [list(p) for p in self.timeline.pieces],
                "moving_clearance": self.moving_clearance}

    def _cells_dict(self):
        """The cells, transfers, pockets and dense checks of a plan by cells ({} otherwise)."""
        layout = self.layout
        if layout is None:
            return {}
        m = self.metrics
        transfers = []
        for k, tr in sorted(self.transfers.items()):
            transfers.append({
                "from_sweep": int(k), "to_sweep": int(tr.to_sweep), "walk": tr.walk,
                "success": bool(tr.success), "message": tr.message, "route": tr.route,
                "waypoints": tr.waypoints.tolist(), "tf": json_number(tr.tf),
                "energy": json_number(tr.energy), "cost": json_number(tr.cost),
                "legs": [{"status": int(leg["result"].status),
                          "method": leg["result"].get("method"),
                          "obstacles": list(leg["obstacle_ids"]),
                          "max_violation": json_number(leg["result"].max_violation)}
                         for leg in tr.legs],
                "penetration": tr.penetration})
        cells = [{**{k: jsonable(v) for k, v in c.items()},
                  "polygon": np.asarray(layout.decomposition.cells[c["cell"]].exterior.coords)
                  .round(12).tolist()} for c in self.cells]
        return {"cells": {
            "n_cells": len(layout.decomposition.cells), "order": list(layout.order.order),
            "order_method": layout.order.method, "order_cost": json_number(layout.order.cost),
            "blocking_discs": list(layout.free.blocking), "small_discs": list(layout.free.small),
            "pocket_cells": list(layout.pocket_cells), "cells": cells,
            "coverable_area": m.coverable_area, "coverable_fraction": m.coverable_fraction,
            "free_area": m.free_area, "coverage_fraction": m.coverage_fraction,
            "pockets": m.pockets, "pocket_area": m.pocket_area,
            "transfer_time": m.transfer_time, "transfer_energy": m.transfer_energy,
            "transfer_cost": m.transfer_cost},
            "transfers": transfers, "penetration": self.penetration}

    def to_json(self, path, n_samples=101, partial=None, dt=None):
        """Write `to_dict` as JSON to `path`, atomically. Returns the path.

        Parameters
        ----------
        path : str or path-like
        n_samples : int
            Samples of each solved trajectory.
        partial : dict, optional
            The mark of a run cut short (see `to_dict`).
        dt : float, optional
            Sample spacing of the trajectory kept in the file (see `to_dict`).
        """
        return atomic_write_text(path, json.dumps(self.to_dict(n_samples, partial, dt),
                                                  indent=1, allow_nan=True))

    def timings(self):
        """The wall times of the run (s), which differ from run to run: kept out of
        `to_dict` and `metrics_csv` so that those are reproducible."""
        price = self.price_of_completeness or {}
        turns = self.turn_totals or {}
        return {"solve_time": json_number(self.solve_time),
                "turns_solve_time": json_number(turns.get("solve_time")),
                "wall_time": json_number(self.wall_time),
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
        """Write every figure into `out_dir`; returns the written paths (`viz.plan.save_figures`)."""
        from ..viz.plan import save_figures

        return save_figures(self, out_dir, formats=formats, **kwargs)


class Products(NamedTuple):
    """The products of a plan's stages, in order (`~pontryagin_cov.coverage.planner`):
    `Layout`, `Sweeps`, `Joins`, `CoverageMetrics`, the repair tour (None: none),
    with ``compare`` the report-mode plan (None: none) and, with moving discs, the
    `~pontryagin_cov.coverage.timeline.Timeline` of the sweeps and joins (None: none)."""

    layout: object
    sweeps: object
    joins: object
    metrics: object
    repairs: object
    report: object
    timeline: object = None


def assemble_plan(problem, products, wall_time):
    """The `CoveragePlan` of ``problem`` from its stages' ``products``, built once: its
    counts, status and message (`plan_status`), the cross-check's summary, the plan's
    exit from the field and its timings."""
    from .plan_status import cross_check_summary, field_exit, plan_status

    layout, sweeps, joins = products.layout, products.sweeps, products.joins
    metrics, repairs, report = products.metrics, products.repairs, products.report
    counts, status, message = plan_status(problem, products)
    by_cells = layout.by_cells
    solve_time = sweeps.solve_time + joins.solve_time
    solve_time += repairs.solve_time if repairs is not None else 0.0
    price = None
    if report is not None:
        from .complete import price_of_completeness

        from types import SimpleNamespace

        price = price_of_completeness(SimpleNamespace(metrics=metrics, solve_time=solve_time),
                                      report)
    exit_, pen = field_exit(problem, products)
    plan = CoveragePlan(
        field=problem.field, radius=problem.radius, w=problem.w, obstacles=problem.obstacles,
        boundary_speed=problem.boundary_speed, preset=problem.preset, method=problem.method,
        theta=float(layout.theta), msa=layout.msa, geometry=layout.geometry,
        slices=sweeps.results, connectors=joins.connectors, metrics=metrics, **counts,
        status=status, message=message, cross_check=problem.solver.cross_check,
        warm_start=problem.warm_start, alternate=problem.alternate or by_cells,
        solve_time=solve_time, field_exit=exit_, **cross_check_summary(sweeps.results),
        turns=joins.turns, turn_totals=joins.turn_totals, wall_time=wall_time,
        mode=problem.mode, turn_mode=problem.turns,
        headland=None if by_cells and problem.turns != "optimal" else problem.headland,
        repairs=repairs, transfers=joins.transfers, layout=layout.cells,
        cells=_cell_rows(layout, metrics), penetration=pen, blocking=layout.blocking,
        report_plan=report, price_of_completeness=price,
        moving_obstacles=problem.moving_obstacles, timeline=products.timeline,
        moving_clearance=None,
    )
    if problem.moving:
        _check_clearance(plan)
    return plan


def _check_clearance(plan):
    """A plan among moving discs checked densely (`trajectory` at
    `~pontryagin_cov.coverage.clock.CHECK_DT`): its ``moving_clearance``; a sample
    inside a disc fails the plan, saying so."""
    import warnings

    from ..exceptions import PLAN_SLICE_FAILED, PlanWarning
    from .clock import CHECK_DT, CLEARANCE_TOL

    got = plan.trajectory(dt=CHECK_DT).clearance
    plan["moving_clearance"] = got
    if got is not None and got["clearance"] < -CLEARANCE_TOL:
        plan["message"] += (f"; the trajectory enters moving disc {got['disc']} by "
                            f"{-got['clearance']:.3g} at t = {got['t']:.6g}")
        plan["status"], plan["success"] = PLAN_SLICE_FAILED, False
        warnings.warn(plan.message, PlanWarning, stacklevel=5)


def _cell_rows(layout, metrics):
    """Per-cell numbers of a plan by cells (`~pontryagin_cov.coverage.cells.cell_report`)."""
    if not layout.by_cells:
        return None
    from .cells import cell_report

    return cell_report(layout.cells, metrics.covered_region)
