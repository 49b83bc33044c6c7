"""The README's code blocks run as written, in order, and say what they print.

Every ```python block runs in one namespace, in the README's order, in a fresh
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
with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as _fh:
    README = _fh.read()
BLOCKS = re.findall(r"^```(\w*)\n(.*?)^```", README, flags=re.S | re.M)


def _blocks(language):
    return [text for lang, text in BLOCKS if lang == language]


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
    exponent = decimal.Decimal(repr(shown)).as_tuple().exponent
    half_unit = 0.5 * 10.0 ** exponent
    return abs(float(value) - shown) <= half_unit * (1 + 1e-9)


def _comment_of(source_line):
    for tok in tokenize.generate_tokens(io.StringIO(source_line).readline):
        if tok.type == tokenize.COMMENT:
            return tok.string.lstrip("#").strip()
    return ""


def _run_python(text, namespace):
    """Run one block statement by statement; check each claimed value. Returns the claims."""
    lines, claims = text.splitlines(), []
    for stmt in ast.parse(text).body:
        code = compile(ast.Module([stmt], type_ignores=[]), "<README>", "exec")
        if not isinstance(stmt, ast.Expr):
            exec(code, namespace)
            continue
        value = eval(compile(ast.Expression(stmt.value), "<README>", "eval"), namespace)
        shown = _claimed(_comment_of(lines[stmt.end_lineno - 1]))
        if shown is not None:
            claims.append(ast.unparse(stmt))
            assert _agrees(value, shown), f"README: {ast.unparse(stmt)} is {value!r}, not {shown!r}"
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


def test_python_blocks_run_in_order_and_print_what_they_say(beside_the_checkout):
    namespace, claims = {"__name__": "__readme__"}, []
    for text in _blocks("python"):
        claims += _run_python(text, namespace)
    # the claims checked: the slice's tf and J, its violation, and the price of completeness
    assert "(res.tf, res.cost)" in claims and "res.max_violation" in claims
    assert "plan.price_of_completeness['time']" in claims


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


def test_bash_blocks_run_as_written(beside_the_checkout):
    ran = []
    for text in _blocks("bash")[1:]:
        for argv in _commands(text):
            if argv[0] == "pontryagin-cov":
                assert main(argv[1:]) == 0, " ".join(argv)
                ran.append(argv[1])
            elif "python" in argv:
                _check_offline(argv)
            else:
                pytest.fail(f"README: a command this test does not know: {' '.join(argv)}")
    assert {"slice", "compare", "derive", "study"} <= set(ran)
    assert (beside_the_checkout / "jumps.png").stat().st_size > 0
    assert (beside_the_checkout / "study-w-small" / "summary.csv").exists()
