"""Fields planned by cells: the report's obstacle-size study and random fields.

``size``: the report's obstacle-size study (its Fig. 17): the 10 x 10 field,
10 equal discs of radius 0.1, 0.2, ..., 2.0 drawn by
``random_obstacles(field, 10, seed, radius=rho)`` (centres uniform in
[1, 9]^2, a disc reaching out of the field redrawn), r = 0.25, w = 0.5,
seeds 0-4. Each field is planned in the default mode (complete; by cells
where a disc walls off a sweep) and in ``mode='report'``; the obstacle-free
plan of the same field is the reference of time and energy. Per field: the
coverage of the free area and of the coverable area, the walled-off pockets,
the dense penetration (field boundary, holes, discs), cells and transfers,
infeasible or failed sweeps, planning time, total time and energy.

``random``: random fields (star-shaped polygons of 5-9 corners, a
polygonal hole in half of them, 2-3 large discs of radius 0.5-1.2 and 2-4
small ones of 0.05-0.2), r = 0.25, planned in the default mode: the dense
check (path in the field, out of every disc and hole), every cell of the
start's region visited, and every infeasible sweep and failed transfer
reported with its message.

Run::

    python benchmarks/bench_cells.py size   [--seeds 5] [--jobs 2]   # -> bench_cells_size.txt/.json, size_study.png
    python benchmarks/bench_cells.py random [--n 50] [--jobs 2]      # -> bench_cells_random.txt
"""

import argparse
import json
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
R = 0.25
RADII = [round(0.1 * k, 1) for k in range(1, 21)]


def _sweeps_penetration(field, obstacles, plan):
    """The dense check of a plan's solved sweeps against the field and its discs (a plan
    by cells carries its own, ``plan.penetration``)."""
    from pontryagin_cov.coverage.metrics import penetration

    worst = {"boundary": 0.0, "holes": 0.0, "discs": 0.0}
    for sl, res in zip(plan.geometry, plan.slices):
        if res.success:
            t = np.linspace(0.0, float(res.tf), 4001)
            xy = sl.frame.to_field(np.asarray(res.sol(t), dtype=float)[:2])
            for key, val in penetration(field, obstacles, xy).items():
                worst[key] = max(worst[key], val)
    return worst


def _plan(field, obstacles, mode):
    import pontryagin_cov as pc

    t0, c0 = time.perf_counter(), time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = pc.plan_coverage(field, R, obstacles, mode=mode)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    m = plan.metrics
    tot = dict(plan.totals())
    for key in ("time", "energy", "cost"):
        tot.setdefault(f"transfer_{key}", 0.0)
    pen = plan.get("penetration")
    if pen is None:  # a plan without cells: its sweeps' dense check here
        pen = _sweeps_penetration(field, obstacles, plan)
    failed_tr = [k for k, tr in (plan.get("transfers") or {}).items() if not tr.success]
    return {
        "mode": mode, "by_cells": plan.get("layout") is not None, "wall": wall,
        "cpu": cpu,
        "coverage": m.coverage_fraction,
        "coverable": m.get("coverable_fraction", m.coverage_fraction),
        "pockets": m.get("pockets", []), "pocket_area": m.get("pocket_area", 0.0),
        "penetration": pen, "cells": len(plan.get("cells") or []),
        "n_cells": len(plan.layout.decomposition.cells) if plan.get("layout") else 0,
        "transfers": len(plan.get("transfers") or {}), "failed_transfers": failed_tr,
        "slices": len(plan.slices), "infeasible": plan.n_infeasible, "failed": plan.n_failed,
        # sweeps and transfers; the turns apart (benchmarks/bench_trajectory.py
        # counts them: a plan by cells joins the sweeps inside a cell by optimal turns)
        **{f"{part}_{key}": float(tot.get(f"{part}_{key}", 0.0))
           for part in ("sweep", "turn", "transfer", "repair") for key in ("time", "energy", "cost")},
        "repair_passes": int(plan.repairs.n_passes) if plan.get("repairs") is not None else 0,
        "repair_message": plan.repairs.message if plan.get("repairs") is not None else "",
        "time": tot["sweep_time"] + tot["transfer_time"] + tot.get("repair_time", 0.0),
        "energy": tot["sweep_energy"] + tot["transfer_energy"] + tot.get("repair_energy", 0.0),
        "cost": tot["sweep_cost"] + tot["transfer_cost"] + tot.get("repair_cost", 0.0),
        "message": plan.message,
        # every cell of the start's region in the order, and swept by a sweep of its own
        "visited_all": (plan.get("layout") is None or sorted(c["cell"] for c in plan.cells) == sorted(
            set(range(len(plan.layout.decomposition.cells))) - set(plan.layout.pocket_cells))),
        "unswept": [(c["cell"], c["area"]) for c in (plan.get("cells") or []) if not c["sweeps"]],
        "remainders": ([res.message for res in plan.slices if not res.success]
                       + [plan.transfers[k].message for k in failed_tr]
                       + [f"repair tour: {note}" for note in
                          (plan.repairs.get("notes") or [] if plan.get("repairs") else [])]),
    }


def _size_case(args):
    import pontryagin_cov as pc

    rho, seed = args
    field = pc.Field.rectangle(10, 10)
    obstacles = pc.random_obstacles(field, 10, seed=seed, radius=rho)
    return {"rho": rho, "seed": seed, "complete": _plan(field, obstacles, "complete"),
            "report": _plan(field, obstacles, "report")}


def size_study(seeds, jobs, radii=RADII, tag=""):
    import pontryagin_cov as pc

    free = _plan(pc.Field.rectangle(10, 10), (), "complete")
    # seed-major: a run cut short has every radius for its first seeds
    cases = [(rho, s) for s in range(seeds) for rho in radii]
    rows = []
    with ProcessPoolExecutor(jobs) as ex, \
            open(os.path.join(HERE, f"bench_cells_size{tag}.jsonl"), "w") as log:
        for row in ex.map(_size_case, cases):  # each logged as it lands
            rows.append(row)
            log.write(json.dumps(row, default=float) + "\n")
            log.flush()
    out = {"free": free, "rows": rows}
    with open(os.path.join(HERE, f"bench_cells_size{tag}.json"), "w") as fh:
        json.dump(out, fh, indent=1, default=float)
    command = f"$ python benchmarks/bench_cells.py size --seeds {seeds} --jobs {jobs}"
    if list(radii) != RADII:
        command += " --radii " + " ".join(f"{rho:g}" for rho in radii)
    size_report(out, command, tag)


def size_report(out, command, tag=""):
    """The size study's table (bench_cells_size.txt) and figure (size_study.png)."""
    free, rows = out["free"], out["rows"]
    radii = sorted({row["rho"] for row in rows})
    lines = [f"obstacle-free plan: time {free['time']:.6f}, energy {free['energy']:.6f}, "
             f"planning {free['wall']:.2f} s", "",
             f"{'rho':>4} {'seed':>4} | {'cells':>5} {'cover':>7} {'coverbl':>7} {'pockets':>7} "
             f"{'pen':>8} {'inf':>3} {'fail':>4} {'pass':>4} {'rep t':>7} {'time':>8} "
             f"{'energy':>8} {'cpu s':>6} | "
             f"{'report':>7} {'inf':>3} {'time':>8} {'energy':>8} {'cpu s':>6}"]
    for row in sorted(rows, key=lambda q: (q["rho"], q["seed"])):
        c, r = row["complete"], row["report"]
        pen = max(c["penetration"].values())
        lines.append(
            f"{row['rho']:4.1f} {row['seed']:4d} | {c['n_cells']:5d} {c['coverage']:7.4f} "
            f"{c['coverable']:7.4f} {c['pocket_area']:7.4f} {pen:8.1e} {c['infeasible']:3d} "
            f"{c['failed'] + len(c['failed_transfers']):4d} {c.get('repair_passes', 0):4d} "
            f"{c.get('repair_time', 0.0):7.3f} {c['time']:8.3f} {c['energy']:8.3f} "
            f"{_cpu(c):6.1f} | {r['coverage']:7.4f} {r['infeasible']:3d} {r['time']:8.3f} "
            f"{r['energy']:8.3f} {_cpu(r):6.1f}")
    lines += ["", "time, energy: sweeps, transfers between cells and the repair tour ('pass': its "
              "passes, 'rep t': its time); the turns apart (the optimal turns, inside the cells "
              "too, are not counted here: bench_trajectory.py counts them); 'cpu s': the "
              "plan's CPU time in its worker (the machine is shared: wall time is not comparable)",
              "",
              "per radius over the seeds: least coverable fraction (default mode), least "
              "coverage (report), worst penetration; time, energy, planning time of the default "
              "mode over the report's and over the obstacle-free plan (means)"]
    for rho in radii:
        sel = [row for row in rows if row["rho"] == rho]
        c = [row["complete"] for row in sel]
        r = [row["report"] for row in sel]
        lines.append(
            f"{rho:4.1f}: coverable >= {min(x['coverable'] for x in c):.4f} "
            f"(by cells {sum(x['by_cells'] for x in c)}/{len(c)}), report >= "
            f"{min(x['coverage'] for x in r):.4f}, pen {max(max(x['penetration'].values()) for x in c):.1e}; "
            f"time x{np.mean([a['time'] / b['time'] for a, b in zip(c, r)]):.3f} report, "
            f"x{np.mean([a['time'] for a in c]) / free['time']:.3f} free; energy "
            f"x{np.mean([a['energy'] / b['energy'] for a, b in zip(c, r)]):.3f} report, "
            f"x{np.mean([a['energy'] for a in c]) / free['energy']:.3f} free; planning "
            f"x{np.mean([_cpu(a) / _cpu(b) for a, b in zip(c, r)]):.2f} report")
    text = "\n".join(lines) + "\n"
    with open(os.path.join(HERE, f"bench_cells_size{tag}.txt"), "w") as fh:
        fh.write(command + "\n\n" + text)
    print(text)
    size_figure(out, os.path.join(HERE, f"size_study{tag}.png"))


def _cpu(row):
    """A plan's CPU seconds (its wall time in rows logged before they were recorded)."""
    return row.get("cpu", row["wall"])


def size_figure(out, path=os.path.join(HERE, "size_study.png")):
    from matplotlib.figure import Figure

    rows = out["rows"]
    radii = sorted({row["rho"] for row in rows})
    fig = Figure(figsize=(8, 4.2))
    ax = fig.add_subplot(111)
    for mode, key, label, color in (("complete", "coverable", "default mode: coverable area", "tab:blue"),
                                    ("complete", "coverage", "default mode: free area", "tab:cyan"),
                                    ("report", "coverage", "mode='report': free area", "tab:red")):
        mean = [np.mean([row[mode][key] for row in rows if row["rho"] == rho]) for rho in radii]
        low = [np.min([row[mode][key] for row in rows if row["rho"] == rho]) for rho in radii]
        ax.plot(radii, mean, marker="o", ms=3, color=color, label=f"{label} (mean)")
        ax.plot(radii, low, ls=":", color=color, lw=1, label="least over the seeds")
    ax.axhline(0.99, color="k", lw=0.6, ls="--")
    ax.set_xlabel("disc radius (10 discs, r = 0.25)")
    ax.set_ylabel("covered fraction")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=130)


def _star_field(rng):
    n = int(rng.integers(5, 10))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    rad = rng.uniform(3.0, 5.0, n)
    return np.c_[5 + rad * np.cos(ang), 5 + rad * np.sin(ang)]


def _random_case(seed):
    field, discs = random_field(seed)
    out = {"seed": seed, "n_vertices": len(field.vertices), "holes": len(field.holes),
           "discs": len(discs), "convex": field.convex}
    try:
        out.update(_plan(field, discs, "complete"))
    except Exception as exc:  # noqa: BLE001 - recorded, the benchmark goes on
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out


def random_field(seed):
    """Random field ``seed`` of the benchmark: ``(Field, discs)``."""
    import pontryagin_cov as pc
    from shapely.geometry import Point, Polygon
    from pontryagin_cov.ocp.problem import Circle

    rng = np.random.default_rng(1000 + seed)
    for _ in range(100):
        try:
            ext = _star_field(rng)
            poly = Polygon(ext)
            holes = []
            inner = poly.buffer(-1.2)
            for _ in range(50 if seed % 2 and not inner.is_empty else 0):
                c = rng.uniform(inner.bounds[:2], inner.bounds[2:])
                s, a0 = rng.uniform(0.4, 0.9), rng.uniform(0, np.pi)
                hole = [c + s * np.array([np.cos(a0 + a), np.sin(a0 + a)])
                        for a in (0, 2.0, np.pi, np.pi + 2.0)]
                if inner.contains(Polygon(hole)):
                    holes = [hole]
                    break
            field = pc.Field(ext, holes=holes)
            break
        except ValueError:
            continue
    space = field.polygon()
    discs = []
    for rho_lo, rho_hi, k in ((0.5, 1.2, int(rng.integers(2, 4))), (0.05, 0.2, int(rng.integers(2, 5)))):
        for _ in range(k):
            for _ in range(200):
                x, y = rng.uniform(space.bounds[:2], space.bounds[2:])
                rho = rng.uniform(rho_lo, rho_hi)
                if space.buffer(-rho).contains(Point(x, y)) and field.signed_distance(x, y) >= rho:
                    discs.append(Circle(float(x), float(y), float(rho)))
                    break
    return field, discs


def random_fields(n, jobs, rows=None, command=None):
    if rows is None:
        rows = []
        with ProcessPoolExecutor(jobs) as ex, \
                open(os.path.join(HERE, "bench_cells_random.jsonl"), "w") as log:
            for row in ex.map(_random_case, range(n)):  # each logged as it lands
                rows.append(row)
                log.write(json.dumps(row, default=float) + "\n")
                log.flush()
    lines = [f"{'seed':>4} {'verts':>5} {'holes':>5} {'discs':>5} | {'cells':>5} {'trans':>5} "
             f"{'coverbl':>7} {'pockets':>7} {'boundary':>8} {'holes':>8} {'discs':>8} "
             f"{'visited':>7} {'unswept':>7} {'inf':>3} {'fail':>4} {'pass':>4} {'cpu s':>6}"]
    remainders = []
    for row in rows:
        if "error" in row:
            lines.append(f"{row['seed']:4d} ERROR {row['error']}")
            continue
        p = row["penetration"]
        lines.append(
            f"{row['seed']:4d} {row['n_vertices']:5d} {row['holes']:5d} {row['discs']:5d} | "
            f"{row['n_cells']:5d} {row['transfers']:5d} {row['coverable']:7.4f} "
            f"{row['pocket_area']:7.4f} {p['boundary']:8.1e} {p['holes']:8.1e} {p['discs']:8.1e} "
            f"{str(row['visited_all']):>7} "
            f"{sum(a for _, a in row.get('unswept', [])):7.1e} {row['infeasible']:3d} "
            f"{row['failed'] + len(row['failed_transfers']):4d} {row.get('repair_passes', 0):4d} "
            f"{_cpu(row):6.1f}")
        remainders += [f"  seed {row['seed']}: {msg}" for msg in row["remainders"]]
    ok = [r for r in rows if "error" not in r]
    pen = [max(r["penetration"].values()) for r in ok]
    unswept = [r for r in ok if r.get("unswept")]
    lines += ["", f"{len(ok)} of {len(rows)} fields planned; every cell of the start's region in "
              f"the order in {sum(r['visited_all'] for r in ok)}; cells with no sweep line of "
              f"their own (slivers, 'unswept' = their area): {sum(len(r['unswept']) for r in unswept)} "
              f"in {len(unswept)} fields, largest {max([a for r in unswept for _, a in r['unswept']], default=0):.2e}; worst penetration {max(pen):.2e} "
              f"(boundary {max(r['penetration']['boundary'] for r in ok):.2e}, holes "
              f"{max(r['penetration']['holes'] for r in ok):.2e}, discs "
              f"{max(r['penetration']['discs'] for r in ok):.2e}); fields with penetration > 1e-6: "
              f"{[r['seed'] for r, q in zip(ok, pen) if q > 1e-6]}; coverable fraction: min "
              f"{min(r['coverable'] for r in ok):.4f}, median {np.median([r['coverable'] for r in ok]):.4f}; "
              f">= 0.99 in {sum(r['coverable'] >= 0.99 for r in ok)}",
              "", "infeasible sweeps and failed transfers, as reported:"] + (remainders or ["  none"])
    text = "\n".join(lines) + "\n"
    with open(os.path.join(HERE, "bench_cells_random.txt"), "w") as fh:
        fh.write((command or f"$ python benchmarks/bench_cells.py random --n {n} --jobs {jobs}")
                 + "\n\n" + text)
    print(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=("size", "random", "figure", "random-table"))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--radii", type=float, nargs="+", default=None,
                    help="size study: these radii only (written to bench_cells_size_part.*)")
    args = ap.parse_args()
    if args.study == "size":
        if args.radii:
            size_study(args.seeds, args.jobs, [round(x, 1) for x in args.radii], "_part")
        else:
            size_study(args.seeds, args.jobs)
    elif args.study == "random":
        random_fields(args.n, args.jobs)
    elif args.study == "random-table":  # the table again, from the rows logged so far
        with open(os.path.join(HERE, "bench_cells_random.jsonl")) as fh:
            rows = [json.loads(line) for line in fh if line.strip()]
        random_fields(len(rows), None, rows, f"$ python benchmarks/bench_cells.py random-table   "
                      f"# {len(rows)} rows of bench_cells_random.jsonl")
    else:  # the table and figure again, from the rows logged so far
        import pontryagin_cov as pc

        with open(os.path.join(HERE, "bench_cells_size.jsonl")) as fh:
            rows = [json.loads(line) for line in fh if line.strip()]
        out = {"free": _plan(pc.Field.rectangle(10, 10), (), "complete"), "rows": rows}
        size_report(out, f"$ python benchmarks/bench_cells.py figure   # {len(rows)} rows of "
                         "bench_cells_size.jsonl")


if __name__ == "__main__":
    sys.exit(main())
