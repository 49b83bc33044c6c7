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
    t = np.linspace(0.0, float(res.tf), n)
    y = np.asarray(res.sol(t), dtype=float)
    x = sl.frame.state_to_field(y[:4])
    control = getattr(res.sol, "control", None)
    u_loc = control(t) if control is not None else optimal_control(y, sl.problem.w)
    return t, x, sl.frame.vector_to_field(u_loc)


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

    def to_dict(self, n_samples=101):
        """Inputs, totals and per-slice results as plain JSON-ready data."""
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
                "solve_time": json_number(res.get("solve_time")),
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
            "solve_time": self.solve_time,
            "cumulative": {k: v.tolist() for k, v in m.cumulative.items()},
            "connectors": [c.tolist() for c in self.connectors],
            "turn_totals": self.get("turn_totals"),
            "price_of_completeness": self.get("price_of_completeness"),
            "slices": slices,
        }

    def to_json(self, path, n_samples=101):
        """Write `to_dict` as JSON to `path`, atomically. Returns the path."""
        return atomic_write_text(path, json.dumps(self.to_dict(n_samples), indent=1,
                                                  allow_nan=True))

    def metrics_csv(self, path=None):
        """Per-slice numbers and cumulative curves as CSV text (written atomically to `path`)."""
        cum = self.metrics.cumulative
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(["slice", "status", "tf", "cost", "energy", "path_length", "area",
                     "cum_area", "cum_coverage_fraction", "cum_time", "cum_energy",
                     "cum_cost", "max_violation", "solve_time"])
        for k, res in enumerate(self.slices):
            plen = cum["path_length"][k] - (cum["path_length"][k - 1] if k else 0.0)
            wr.writerow([k, int(res.status), json_number(res.tf), json_number(res.cost), json_number(res.energy),
                         plen, self.metrics.slice_area[k], cum["area"][k],
                         cum["coverage_fraction"][k], cum["time"][k], cum["energy"][k],
                         cum["cost"][k], json_number(res.max_violation),
                         json_number(res.get("solve_time"))])
        text = buf.getvalue()
        if path is not None:
            atomic_write_text(path, text)
        return text

    def plot(self, out_dir, formats=("png",), **kwargs):
        """Write every figure into `out_dir`; returns the written paths (see `plotting.save_figures`)."""
        from ..plotting import save_figures

        return save_figures(self, out_dir, formats=formats, **kwargs)
