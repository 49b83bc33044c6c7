"""The 50 random fields of ``bench_cells.py random`` planned with ``headland=0``: does
the whole trajectory (sweeps, turns, transfers, repair tour) stay inside the field?

    python benchmarks/bench_headland0.py [--n 50]     # writes bench_headland0.txt

For each field: whether it went by cells, the coverable fraction, how far the sampled
trajectory (dt = 0.01) leaves the field and enters a disc, the turns and the failed
ones (a failed turn is a straight connector, named in the plan's message).
"""
import argparse
import os
import sys
import time
import warnings

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def one(seed):
    import pontryagin_cov as pc
    from bench_cells import R, random_field

    field, discs = random_field(seed)
    t0 = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = pc.plan_coverage(field, R, discs, headland=0.0, cross_check=None)
    tr = plan.trajectory(dt=0.01)
    out = -float(np.min(field.signed_distance(tr.x, tr.y)))
    into = max([float(np.max(o.r - np.hypot(tr.x - o.x, tr.y - o.y))) for o in discs],
               default=-np.inf)
    turns = plan.get("turns") or []
    return dict(seed=seed, cells=plan.get("layout") is not None,
                coverable=plan.metrics.get("coverable_fraction", plan.metrics.coverage_fraction),
                out=out, into=into, turns=len(turns),
                failed=sum(not t.success for t in turns), cpu=time.process_time() - t0,
                message=plan.message)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50)
    args = ap.parse_args()
    rows = [one(s) for s in range(args.n)]
    lines = [f"$ python benchmarks/bench_headland0.py --n {args.n}", "",
             "seed cells coverbl  field out   disc in turns fail  cpu s"]
    for r in rows:
        lines.append(f"{r['seed']:4d} {str(r['cells']):>5} {r['coverable']:7.4f} {r['out']:10.1e} "
                     f"{r['into']:9.1e} {r['turns']:5d} {r['failed']:4d} {r['cpu']:6.1f}")
    bad = [r for r in rows if r["failed"]]
    inside = [r for r in rows if not r["failed"]]
    lines += ["", f"{len(rows)} fields, {sum(r['cells'] for r in rows)} by cells; coverable "
              f"fraction min {min(r['coverable'] for r in rows):.4f}, median "
              f"{np.median([r['coverable'] for r in rows]):.4f}; turns {sum(r['turns'] for r in rows)}, "
              f"failed {sum(r['failed'] for r in rows)} (fields {[r['seed'] for r in bad]}); "
              f"farthest outside the field: {max(r['out'] for r in inside):.1e} on the fields "
              f"with every turn solved, {max(r['out'] for r in rows):.1e} overall; deepest in a "
              f"disc {max(r['into'] for r in rows):.1e}", ""]
    lines += [f"  seed {r['seed']}: {r['message']}" for r in bad]
    text = "\n".join(lines) + "\n"
    with open(os.path.join(HERE, "bench_headland0.txt"), "w") as fh:
        fh.write(text)
    print(text)


if __name__ == "__main__":
    main()
