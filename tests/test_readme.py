"""The code blocks of the README and of the docs' pages run as written, in order, and say what they print.

The documents: the README, and the pages of the user guide, the learning path
and the benchmarks (``docs/guide/*.md``, ``docs/learn/*.md``,
``docs/benchmarks.md``), where the README's long sections went. In each,
every ```python block runs in one namespace, in the document's order, in a fresh
folder beside the checkout's ``examples/`` (as a user in a checkout runs them).
An expression whose comment starts with a literal (``res.tf, res.cost  # 5.88, 3.44
(...)``) must evaluate to it, to the digits shown. Every ```bash line runs too:
``pontryagin-cov ...`` through the CLI (exit 0); a benchmark or a test run,
which take minutes, is checked for its script and the options it passes. The
first block is the two commands of a fresh machine, which `.ci/run` must run.
"""

import ast
import decimal
import io
import os
import re
import shlex
import tokenize

import pytest

from pontryagin_cov.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCUMENTS = ["README.md"] + sorted(
    os.path.relpath(os.path.join(d, n), ROOT)
    for folder in ("docs/guide", "docs/learn") for d, _, names in os.walk(os.path.join(ROOT, folder))
    for n in names if n.endswith(".md")) + ["docs/benchmarks.md"]


def _blocks(language, document="README.md"):
    with open(os.path.join(ROOT, document), encoding="utf-8") as fh:
        text = fh.read()
    blocks = re.findall(r"^```(\w*)\n(.*?)^```", text, flags=re.S | re.M)
    return [body for lang, body in blocks if lang == language]


def _commands(text):
    """The command lines of a bash block: continuations joined, comments dropped."""
    lines = text.replace("\\\n", " ").splitlines()
    return [shlex.split(line, comments=True) for line in lines if shlex.split(line, comments=True)]


def test_the_readme_starts_with_the_two_commands_and_ci_runs_the_second():
    first = _commands(_blocks("bash")[0])
    assert [" ".join(c) for c in first] == [
        "python -m pip install . && pontryagin-cov plan --out plan-output",
        'python -m pip install .[test] && python -m pytest']
    with open(os.path.join(ROOT, ".ci", "run"), encoding="utf-8") as fh:
        assert fh.read().strip().splitlines()[-1] == 'python -m pip install ".[test]" && python -m pytest'


# ----------------------------------------------------------------- python blocks
def _claimed(comment):
    """The literal a comment starts with (``5.88, 3.44 (the closed form)`` -> (5.88, 3.44)), or None."""
    cuts = [len(comment)] + [m.start() for m in re.finditer(r"\s\(|;|\s[A-Za-z]", comment)]
    for end in sorted(set(cuts), reverse=True):
        try:
            value = ast.literal_eval(comment[:end].strip())
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            continue
        if isinstance(value, (int, float, tuple, list, dict)) and not isinstance(value, bool):
            return value
    return None


def _agrees(value, shown):
    """Whether ``value`` rounds to ``shown`` at the digits ``shown`` has."""
    if isinstance(shown, dict):
        return all(_agrees(value[k], v) for k, v in shown.items())
    if isinstance(shown, (tuple, list)):
        return len(value) == len(shown) and all(map(_agrees, value, shown))
    if isinstance(shown, str):
        return value == shown
    exponent = decimal.Decimal(repr(shown)).as_tuple().exponent
    half_unit = 0.5 * 10.0 ** exponent
    return abs(float(value) - shown) <= half_unit * (1 + 1e-9)


def _comment_of(source_line):
    for tok in tokenize.generate_tokens(io.StringIO(source_line).readline):
        if tok.type == tokenize.COMMENT:
            return tok.string.lstrip("#").strip()
    return ""


def _run_python(text, namespace, document="README.md"):
    """Run one block statement by statement; check each claimed value. Returns the claims."""
    lines, claims = text.splitlines(), []
    for stmt in ast.parse(text).body:
        code = compile(ast.Module([stmt], type_ignores=[]), f"<{document}>", "exec")
        if not isinstance(stmt, ast.Expr):
            exec(code, namespace)
            continue
        value = eval(compile(ast.Expression(stmt.value), f"<{document}>", "eval"), namespace)
        shown = _claimed(_comment_of(lines[stmt.end_lineno - 1]))
        if shown is not None:
            claims.append(ast.unparse(stmt))
            assert _agrees(value, shown), \
                f"{document}: {ast.unparse(stmt)} is {value!r}, not {shown!r}"
    return claims


def test_the_claim_reader_takes_literals_only():
    assert _claimed("5.88029828, 3.44362847 (the closed form to 1e-8)") == (5.88029828, 3.44362847)
    assert _claimed("0.0 on a dense grid") == 0.0
    assert _claimed("{'complete': 236.87428, 'ratio': 1.006636}") == {"complete": 236.87428,
                                                                      "ratio": 1.006636}
    assert _claimed("time, energy, cost with the turns") is None
    assert _claimed("free arc, touch point of 'obstacle 0'") is None
    assert _agrees(3.443628474, 3.44362847) and not _agrees(3.4436286, 3.44362847)
    assert _agrees({"a": 1.0049, "b": 2}, {"a": 1.005}) and not _agrees(0.051, 0.0)


@pytest.fixture
def beside_the_checkout(tmp_path, monkeypatch):
    """A fresh folder holding a link to the checkout's examples/, as the cwd."""
    os.symlink(os.path.join(ROOT, "examples"), tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    return tmp_path


# claims each document must make (a block that lost one is caught)
CLAIMS = {
    "README.md": {"(res.tf, res.cost)", "res.max_violation",
                  "(plan.metrics.coverage_fraction, plan.totals()['time'])"},
    "docs/guide/one_slice.md": {"(res.tf, res.cost)", "res.max_violation"},
    "docs/guide/complete_coverage.md": {"plan.price_of_completeness['time']"},
    "docs/guide/moving_discs.md": {"plan.moving_clearance['clearance']",
                                   "(plan.metrics.coverage_fraction, plan.totals()['time'])"},
    "docs/learn/1_free_slice.md": {"(res.tf, res.cost)"},
    "docs/learn/2_costate_jump.md": {"touch.multiplier"},
    "docs/learn/4_boundary_arc.md": {"res.cost"},
    "docs/learn/5_direct_costates.md": {"d.lam_nodes[:, 0]", "ind.lam[:, 0]",
                                        "[round(costate_error(d), 3) for d in one]"},
    "docs/learn/6_moving_disc.md": {"(res.tf, res.cost)", "(touch.t_start, touch.multiplier)",
                                    "(round(jump, 7), round(-touch.multiplier * g_t, 7))"},
}


def test_the_documents_are_found():
    assert {"docs/guide/one_slice.md", "docs/learn/1_free_slice.md"} <= set(DOCUMENTS)
    assert set(CLAIMS) <= set(DOCUMENTS)


@pytest.mark.parametrize("document", [d for d in DOCUMENTS if _blocks("python", d)])
def test_python_blocks_run_in_order_and_print_what_they_say(document, beside_the_checkout):
    namespace, claims = {"__name__": "__readme__"}, []
    for text in _blocks("python", document):
        claims += _run_python(text, namespace, document)
    assert CLAIMS.get(document, set()) <= set(claims)


# ------------------------------------------------------------------- bash blocks
def _check_offline(argv):
    """A command that takes minutes: its script exists and knows what it is given."""
    script = next(a for a in argv if a.endswith(".py"))
    with open(os.path.join(ROOT, script), encoding="utf-8") as fh:
        source = fh.read()
    for arg in argv[:argv.index("python")]:  # VAR=value before the command
        assert arg.split("=", 1)[1] in source, f"{script} does not read {arg}"
    for opt in (a for a in argv if a.startswith("--") and a not in PYTEST_OPTIONS):
        assert opt in source, f"{script} takes no {opt}"


PYTEST_OPTIONS = {"--hypothesis-show-statistics"}


# commands each document must run, and a file each must leave
RUNS = {
    "README.md": ({"slice", "compare", "derive"}, "jumps.png"),
    "docs/guide/one_slice.md": ({"slice", "compare", "derive"}, "jumps.png"),
    "docs/guide/studies.md": ({"study"}, "study-w-small/summary.csv"),
    "docs/guide/moving_discs.md": ({"study"}, "study-speed-small/summary.csv"),
}


@pytest.mark.parametrize("document", [d for d in DOCUMENTS if _blocks("bash", d)])
def test_bash_blocks_run_as_written(document, beside_the_checkout):
    ran = []
    blocks = _blocks("bash", document)
    for text in blocks[1:] if document == "README.md" else blocks:
        for argv in _commands(text):
            if argv[0] == "pontryagin-cov":
                assert main(argv[1:]) == 0, " ".join(argv)
                ran.append(argv[1])
            elif "sphinx" in argv:  # the docs' build: tests/test_site.py runs it
                assert argv[:4] == ["python", "-m", "pip", "install"] and ".[docs]" in argv
                assert {"-W", "--keep-going", "docs"} <= set(argv)
            elif "python" in argv:
                _check_offline(argv)
            else:
                pytest.fail(f"{document}: a command this test does not know: {' '.join(argv)}")
    commands, leaves = RUNS.get(document, (set(), None))
    assert commands <= set(ran)
    if leaves:
        assert (beside_the_checkout / leaves).stat().st_size > 0
