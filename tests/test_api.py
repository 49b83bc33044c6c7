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


#: Most lines of code of one function (its docstring not counted), and most parameters of a
#: function that is not the package's public API (``self`` not counted).
MAX_LINES, MAX_PARAMETERS = 60, 6


def _functions():
    """``(qualified name, node, public)`` of every function of the package; public: a name
    `pontryagin_cov.__all__` exports, or a public method (or ``__init__``) of one."""
    api = set(pontryagin_cov.__all__)
    out = []

    def visit(node, module, owner):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                visit(child, module, child.name if owner is None else f"{owner}.{child.name}")
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if owner is None:
                    public = child.name in api
                else:
                    public = owner in api and (not child.name.startswith("_")
                                               or child.name == "__init__")
                name = child.name if owner is None else f"{owner}.{child.name}"
                out.append((f"{module}.{name}", child, public))
                visit(child, module, f"{name}.<locals>")

    for module, path in _modules().items():
        with open(path, encoding="utf-8") as fh:
            visit(ast.parse(fh.read(), path), module, None)
    return out


def _code_lines(node):
    first = node.body[0]
    has_doc = (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
               and isinstance(first.value.value, str))
    start = first.end_lineno + 1 if has_doc else node.lineno
    return node.end_lineno - start + 1


def _parameters(node):
    a = node.args
    names = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
    return len(names) - (1 if names[:1] in (["self"], ["cls"]) else 0)


def test_no_function_is_too_long_to_hold_in_ones_head():
    """Orchestrators are split into named stages: at most `MAX_LINES` lines of code per
    function (its docstring not counted)."""
    too_long = [f"{name} ({_code_lines(node)} lines)" for name, node, _ in _functions()
                if _code_lines(node) > MAX_LINES]
    assert not too_long, too_long


def test_no_internal_function_takes_a_long_list_of_arguments():
    """Arguments that travel together travel as one object (the plan's `CoverageProblem`,
    a stage's product, a `SliceSolver`): at most `MAX_PARAMETERS` parameters for every
    function but the public API's, whose keywords are its documented options."""
    long_lists = [f"{name} ({_parameters(node)} parameters)" for name, node, public
                  in _functions() if not public and _parameters(node) > MAX_PARAMETERS]
    assert not long_lists, long_lists


def test_the_rules_checker_sees_what_it_checks():
    """The checker itself: methods and nested functions are seen, public ones known."""
    found = {name: public for name, _, public in _functions()}
    assert found["pontryagin_cov.coverage.planner.plan_coverage"] is True
    assert found["pontryagin_cov.ocp.solvers.SliceSolver.__call__"] is False
    assert found["pontryagin_cov.ocp.solvers.SliceSolver.exact"] is True
    assert "pontryagin_cov.coverage.cell_repair.repair_by_cells.<locals>.residue_of" in found


def test_the_library_logs_but_never_prints(capsys):
    """The package's loggers end in a NullHandler: a warning of a module (a cell with no
    sweep line, say) reaches a handler the application installs, and no stderr of its own."""
    import logging

    import pontryagin_cov  # noqa: F401

    root = logging.getLogger("pontryagin_cov")
    assert any(isinstance(h, logging.NullHandler) for h in root.handlers)
    logging.getLogger("pontryagin_cov.coverage.cells").warning("cell 9 holds no sweep line")
    assert capsys.readouterr().err == ""
