"""The public face and the house: lazy top-level exports, and an import graph without circles."""

import ast
import os
import subprocess
import sys

import pytest

import pontryagin_cov

PACKAGE = os.path.dirname(os.path.abspath(pontryagin_cov.__file__))


def test_import_does_not_import_sympy():
    code = ("import sys, pontryagin_cov as pc; "
            "assert 'sympy' not in sys.modules, 'sympy imported'; "
            "assert 'scipy' not in sys.modules, 'scipy imported'; "
            "pc.Circle; assert 'sympy' not in sys.modules, 'sympy imported by Circle'")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("name", pontryagin_cov.__all__)
def test_every_exported_name_imports(name):
    namespace = {}
    exec(f"from pontryagin_cov import {name}", namespace)
    assert namespace[name] is getattr(pontryagin_cov, name)
    assert name in dir(pontryagin_cov)


def test_slice_and_coverage_api_at_the_top():
    import pontryagin_cov as pc
    from pontryagin_cov.coverage.field import Field

    for name in ("plan_coverage", "Field", "CoveragePlan", "random_obstacles",
                 "SliceProblem", "solve_indirect", "solve_direct", "solve_slice"):
        assert callable(getattr(pc, name)), name
    assert pc.Field is Field
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        pc.nothing  # noqa: B018


def _module_name(path):
    rel = os.path.relpath(path, os.path.dirname(PACKAGE))[:-3].replace(os.sep, ".")
    return rel[: -len(".__init__")] if rel.endswith(".__init__") else rel


def _modules():
    out = {}
    for folder, _, files in os.walk(PACKAGE):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(folder, f)
                out[_module_name(path)] = path
    return out


def import_graph():
    """Module -> the package modules it imports (anywhere in the file, lazy imports too)."""
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        with open(path, encoding="utf-8") as fh:
            tree = ast.parse(fh.read(), path)
        is_pkg = path.endswith("__init__.py")
        base = name.split(".") if is_pkg else name.split(".")[:-1]
        edges = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parent = base[: len(base) - node.level + 1]
                    mod = ".".join(parent + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                # `from .pkg import sub` imports the submodule pkg.sub
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod
                           for a in node.names]
            else:
                continue
            edges |= {t for t in targets if t in modules and t != name}
        graph[name] = edges
    return graph


def test_the_import_graph_has_no_circle():
    graph = import_graph()
    state = {}
    stack = []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == "open":
                cycle = stack[stack.index(n):] + [n]
                pytest.fail("import circle: " + " -> ".join(cycle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_ocp_never_imports_coverage():
    graph = import_graph()
    assert "pontryagin_cov.ocp.problem" in graph and "pontryagin_cov.coverage.planner" in graph
    for m, edges in graph.items():
        if m.startswith("pontryagin_cov.ocp"):
            bad = sorted(e for e in edges if e.startswith("pontryagin_cov.coverage")
                         or e.startswith("pontryagin_cov.viz") or e == "pontryagin_cov.cli")
            assert not bad, f"{m} imports {bad}"


def test_the_graph_sees_lazy_imports():
    """The checker itself: an import inside a function is an edge too."""
    graph = import_graph()
    assert "pontryagin_cov.viz.plan" in graph["pontryagin_cov.coverage.plan"]


def test_no_function_is_too_long_to_hold_in_ones_head():
    """Orchestrators are split into named stages: at most 80 lines of code per
    function (its docstring not counted)."""
    too_long = []
    for name, path in _modules().items():
        with open(path, encoding="utf-8") as fh:
            tree = ast.parse(fh.read(), path)
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                first = node.body[0]
                has_doc = (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                           and isinstance(first.value.value, str))
                start = first.end_lineno + 1 if has_doc else node.lineno
                if node.end_lineno - start + 1 > 80:
                    too_long.append(f"{name}.{node.name}")
    assert not too_long, too_long


def test_the_library_logs_but_never_prints(capsys):
    """The package's loggers end in a NullHandler: a warning of a module (a cell with no
    sweep line, say) reaches a handler the application installs, and no stderr of its own."""
    import logging

    import pontryagin_cov  # noqa: F401

    root = logging.getLogger("pontryagin_cov")
    assert any(isinstance(h, logging.NullHandler) for h in root.handlers)
    logging.getLogger("pontryagin_cov.coverage.cells").warning("cell 9 holds no sweep line")
    assert capsys.readouterr().err == ""
