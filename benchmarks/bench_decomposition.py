"""Geometry of cellular coverage: free space, cells, order, directions, coverable area.

The report's obstacle-size study (10 x 10 field, 10 equal discs with centres
uniform in [1, 9]^2, r = 0.25) over five seeds and the radii 0.1 ... 2.0:
blocking discs, cells (plain and merged below one swath), the cell order
(exact up to 12 cells, else the heuristic; ``unr``: cells not connected to
the start's), the cells whose own MSA direction beats the global one, and the
coverable fraction with the walled-off pockets, the robot starting in the
largest free region; with the time of each stage. No slice is solved.

Run::

    python benchmarks/bench_decomposition.py [--seeds 5]
"""

import argparse
import time

import numpy as np

from pontryagin_cov.coverage.cell_order import order_cells
from pontryagin_cov.coverage.decomposition import (
    cell_direction, coverable_area, decompose, free_space)

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
R = 0.25


def run(rho, seed):
    discs = [(x, y, rho) for x, y in np.random.default_rng(seed).uniform(1, 9, (10, 2))]
    t = [time.perf_counter()]
    fs = free_space(SQUARE, discs=discs, radius=R)
    t.append(time.perf_counter())
    dec = decompose(fs)
    t.append(time.perf_counter())
    merged = decompose(fs, min_height=2 * R)
    t.append(time.perf_counter())
    cov = coverable_area(fs, R, None)  # the robot starts in the largest region
    t.append(time.perf_counter())
    start = cov.region.representative_point()
    order = order_cells(merged, start=(start.x, start.y))
    t.append(time.perf_counter())
    n_msa = sum(cell_direction(c, R, 0.0).source == "msa" for c in merged.cells)
    t.append(time.perf_counter())
    return dict(blocking=len(fs.blocking), cells=len(dec.cells), thin=int((dec.heights < 2 * R).sum()),
                merged=len(merged.cells), thin_merged=int((merged.heights < 2 * R).sum()),
                method=order.method, cost=order.cost, unreachable=len(order.unreachable), msa=n_msa,
                coverable=cov.fraction,
                pockets=len(cov.pockets), pocket_area=cov.pocket_area, times=np.diff(t))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    print(f"{'rho':>4} {'seed':>4} {'block':>5} {'cells':>5} {'<2r':>4} {'merged':>6} {'<2r':>4} "
          f"{'order':>9} {'cost':>7} {'unr':>3} {'msa':>3} {'coverable':>9} {'pockets':>7} {'area':>7}   "
          "time: free/cells/merged/coverable/order/dirs (ms)")
    for rho in (0.1, 0.25, 0.5, 1.0, 1.5, 2.0):
        for seed in range(args.seeds):
            res = run(rho, seed)
            ms = "/".join(f"{1e3 * x:.0f}" for x in res["times"])
            print(f"{rho:4.2f} {seed:4d} {res['blocking']:5d} {res['cells']:5d} {res['thin']:4d} "
                  f"{res['merged']:6d} {res['thin_merged']:4d} {res['method']:>9} {res['cost']:7.2f} "
                  f"{res['unreachable']:3d} {res['msa']:3d} {res['coverable']:9.4f} {res['pockets']:7d} "
                  f"{res['pocket_area']:7.3f}   {ms}")


if __name__ == "__main__":
    main()
