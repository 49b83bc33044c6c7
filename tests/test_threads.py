"""BLAS threads: right with no environment variable and no extra installed."""

import json
import os
import subprocess
import sys

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                    "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")

PROBE = r"""
import json
import threadpoolctl
from pontryagin_cov import Circle, SliceProblem
from pontryagin_cov._threads import _register_casadi_blas
from pontryagin_cov.ocp import direct, nlp

def blas():
    return sorted(i["num_threads"] for i in threadpoolctl.threadpool_info()
                  if i["user_api"] == "blas")

seen = {"slsqp": [], "ipopt": []}

def spy(name, real):
    def spied(*args, **kwargs):
        seen[name].append(blas())
        return real(*args, **kwargs)
    return spied

nlp.minimize = spy("slsqp", nlp.minimize)
nlp._SOLVERS["ipopt"] = spy("ipopt", nlp._SOLVERS["ipopt"])
p = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], 0.5, corridor=(0.125, 0.625),
                 obstacles=[Circle(5, 0.30, 0.15)])
import scipy.optimize  # load every BLAS the solve uses before measuring
ipopt = nlp.resolve_nlp("auto") == "auto"  # loads CasADi's IPOPT and its BLAS, if installed
_register_casadi_blas()  # so that threadpool_info sees CasADi's BLAS before the solve too
before = blas()
res = direct.solve_direct(p, n_nodes=60)
print(json.dumps({"before": before, "during": seen, "after": blas(), "ipopt": ipopt,
                  "success": bool(res.success), "cost": res.cost}))
"""



def test_direct_solver_is_single_threaded_in_a_fresh_interpreter():
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, check=True, timeout=120)
    probe = json.loads(out.stdout.strip().splitlines()[-1])
    assert probe["success"] and abs(probe["cost"] - 3.44362847) < 1e-7
    during = probe["during"]
    assert during["slsqp"], "SLSQP was never called"
    # with CasADi installed (the test extra), the segment NLP goes to IPOPT
    assert bool(during["ipopt"]) == probe["ipopt"]
    for threads in during["slsqp"] + during["ipopt"]:
        assert threads and threads == [1] * len(threads)
    # the limit is lifted afterwards: the process keeps its own setting
    assert probe["after"] == probe["before"]
    if (os.cpu_count() or 1) > 1:
        assert max(probe["before"]) > 1, "the probe saw no multi-threaded BLAS to limit"
