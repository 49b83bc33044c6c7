"""Two runs of ``bench_tail.py --json`` compared case by case.

Run::

    python benchmarks/compare_tail.py BEFORE.json AFTER.json

Prints the cases whose outcome changed, those whose J changed by more than
1e-6 relative (dearer or cheaper), and the total and 98th-percentile times
of both runs.
"""

import json
import sys

import numpy as np


def main(before, after):
    a, b = (json.load(open(f)) for f in (before, after))
    print(f"{len(a)} cases; times: before total {sum(o['time'] for o in a.values()):.1f} s, "
          f"98 % {np.percentile([o['time'] for o in a.values()], 98):.3f} s; after total "
          f"{sum(o['time'] for o in b.values()):.1f} s, "
          f"98 % {np.percentile([o['time'] for o in b.values()], 98):.3f} s")
    dearer = cheaper = 0
    for k in sorted(a, key=int):
        x, y = a[k], b[k]
        if x["kind"] != y["kind"]:
            print(f"  {x['label']}: {x['kind']} ({x['time']:.2f} s) -> {y['kind']} ({y['time']:.2f} s)"
                  + (f", J {y['cost']:.8g}" if y.get("cost") is not None else ""))
        elif x["kind"] == "success" and abs(y["cost"] - x["cost"]) > 1e-6 * abs(x["cost"]):
            dearer += y["cost"] > x["cost"]
            cheaper += y["cost"] < x["cost"]
            print(f"  {x['label']}: J {x['cost']:.8g} -> {y['cost']:.8g} "
                  f"({(y['cost'] - x['cost']) / x['cost']:+.2e})")
    print(f"successes in both with J dearer by more than 1e-6: {dearer}; cheaper: {cheaper}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
