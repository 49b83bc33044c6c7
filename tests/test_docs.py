"""Every public function and class documents every one of its arguments."""

import importlib
import inspect

import pytest

MODULES = ["ocp.problem", "ocp.conditions", "ocp.guess", "ocp.contacts", "ocp.indirect",
           "ocp.boundary", "ocp.lgl", "ocp.direct", "ocp.verify", "ocp.crosscheck",
           "coverage.field", "coverage.planner", "coverage.metrics", "plotting", "ocp.results",
           "teaching"]


def public_callables():
    for m in MODULES:
        mod = importlib.import_module(f"pontryagin_cov.{m}")
        for name in mod.__all__:
            obj = getattr(mod, name)
            try:
                inspect.signature(obj)
            except (TypeError, ValueError):
                continue  # not callable, or a result type (an OptimizeResult dict)
            yield f"{m}.{name}", obj


@pytest.mark.parametrize("name, obj", list(public_callables()))
def test_every_argument_is_documented(name, obj):
    sig = inspect.signature(obj)
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{name} has no docstring"
    missing = [p for p in sig.parameters
               if p not in ("self", "args", "kwargs") and not p.startswith("_") and p not in doc]
    assert not missing, f"{name} does not document {missing}"
