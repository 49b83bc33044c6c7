"""Fingerprints of seven recorded plans: to compare two versions of the package.

Run from the repository root (or with ``PYTHONPATH`` naming another checkout)::

    python benchmarks/plan_fingerprints.py

Prints, for each plan, the first 16 hex digits of the SHA-256 of its
``CoveragePlan.to_dict()`` as sorted JSON, and the JSON's length. The plan
holds no timing, so two versions that plan alike print the same lines; a
change that should keep every plan (a refactoring, a new solver stage that
these plans never reach) is checked by running this on both.
"""

import hashlib
import json
import warnings

import pontryagin_cov as pc
from pontryagin_cov import Circle


def plans():
    """The plans: the report's Case 2 in three modes and with the comparison, an
    L-shaped field, a disc that blocks its corridors, a field with a hole."""
    square = pc.Field.rectangle(10, 10)
    discs = pc.random_obstacles(square, 10, seed=0)
    ell = pc.Field([[0, 0], [8, 0], [8, 3], [3, 3], [3, 8], [0, 8]])
    holed = pc.Field([[0, 0], [8, 0], [8, 6], [0, 6]], holes=[[[3, 2], [5, 2], [5, 4], [3, 4]]])
    return {
        "case 2, default": lambda: pc.plan_coverage(square, 0.125, discs),
        "case 2, report mode": lambda: pc.plan_coverage(square, 0.125, discs, mode="report"),
        "case 2, straight turns": lambda: pc.plan_coverage(square, 0.125, discs, turns="straight"),
        "case 2, compare": lambda: pc.plan_coverage(square, 0.125, discs, compare=True),
        "L field": lambda: pc.plan_coverage(ell, 0.25, [Circle(1.5, 5.0, 0.3)]),
        "blocking disc": lambda: pc.plan_coverage(pc.Field.rectangle(6, 4), 0.25,
                                                  [Circle(3, 2, 0.4)]),
        "holed field": lambda: pc.plan_coverage(holed, 0.25, []),
    }


def main():
    warnings.simplefilter("ignore")
    for name, make in plans().items():
        text = json.dumps(make().to_dict(), sort_keys=True, default=str)
        print(f"{name:24s} {hashlib.sha256(text.encode()).hexdigest()[:16]}  {len(text)} characters")


if __name__ == "__main__":
    main()
