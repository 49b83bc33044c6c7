"""The teaching documents in derivations/: regenerated and compared, their checks run.

Rendering a script executes its cells, and every number it reports goes
through `Document.check`, which asserts it against a closed form or an expected value: the
regeneration test is also the numerical test of each document.
"""

import importlib.util
import os

import numpy as np
import pytest
import sympy as sp

from pontryagin_cov import teaching
from pontryagin_cov.cli import main as cli_main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DERIVATIONS = os.path.join(ROOT, "derivations")


def _load_render():
    spec = importlib.util.spec_from_file_location("render", os.path.join(DERIVATIONS, "render.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


render = _load_render()
SCRIPTS = render.scripts()


def test_every_script_has_a_committed_document():
    assert SCRIPTS[0] == "01_unconstrained_slice.py"
    for name in SCRIPTS:
        assert os.path.exists(os.path.join(DERIVATIONS, render.output_name(name))), name


@pytest.mark.parametrize("name", SCRIPTS)
def test_document_is_up_to_date(name):
    text = render.render(name)
    with open(os.path.join(DERIVATIONS, render.output_name(name)), encoding="utf-8") as fh:
        committed = fh.read()
    assert text == committed, (
        f"{render.output_name(name)} is stale: run `python derivations/render.py`")


def test_cells_of_the_percent_format():
    src = "import x\n# %% [markdown]\n# # Title\n#\n# text\n\n# %%\ny = 1\n"
    assert render.cells(src) == [("code", "import x"), ("markdown", "# Title\n\ntext"),
                                 ("code", "y = 1")]


def test_document_check_asserts_and_records():
    doc = teaching.Document()
    doc.check("sqrt 60", np.sqrt(60.0), 7.745966692414834, rtol=1e-12)
    assert doc.checks == [("sqrt 60", np.sqrt(60.0), 7.745966692414834, True)]
    with pytest.raises(AssertionError, match="differs from the closed form"):
        doc.check("wrong", 1.0, 2.0, atol=0.5)


def test_fmt_is_deterministic_for_rounding_noise():
    assert teaching.fmt(3.4436284742) == "3.443628474"
    assert teaching.fmt(2e-16) == "< 1e-10"
    assert teaching.fmt(8.7636565e-12) == teaching.fmt(8.7645446e-12) == "< 1e-10"
    assert teaching.fmt(-0.0708213849, 6) == "-0.0708214"


def test_a_residual_prints_its_size_not_its_noise_digits():
    """Two kernels' residuals of one check (8.7636565e-12 and 8.7645446e-12 were
    measured on two CPUs) give one line; a residual above the noise keeps two digits;
    a tolerance below the noise floor is the bound shown."""
    lines = []
    for value, tol in [(8.7636565e-12, 1e-8), (8.7645446e-12, 1e-8), (3.2164e-5, 1e-2),
                       (3e-13, 1e-12)]:
        doc = teaching.Document()
        doc.check("r", value, 0.0, atol=tol)
        lines.append(doc.text)
    assert lines[0] == lines[1] == "- r: < 1e-10 (closed form 0, tolerance 1e-08)\n"
    assert lines[2] == "- r: 3.2e-05 (closed form 0, tolerance 1e-02)\n"
    assert lines[3] == "- r: < 1e-12 (closed form 0, tolerance 1e-12)\n"


def test_report_eq5_indicator_terms_vanish_when_feasible():
    eq5 = teaching.report_eq5()
    x1, x2 = eq5["x"][:2]
    xo, yo, ro = eq5["obstacle"]
    H = eq5["H"]
    # Outside the disc and inside the field every violation term is zero:
    # H_5 is the free Hamiltonian and its x-gradient has no constraint part.
    point = {x1: 5, x2: 5, xo: 2, yo: 2, ro: 1}
    free_H = H.subs(eq5["lam5"], 0)
    assert sp.simplify((H - free_H).subs(point)) == 0
    for xi in (x1, x2):
        d = H.diff(xi).subs(point)
        assert sp.simplify(d - free_H.diff(xi).subs(point)) == 0
    # Inside the disc the squared violation (d^2 - r^2)^2 is switched on.
    inside = {x1: 2, x2: 2.5, xo: 2, yo: 2, ro: 1, eq5["lam5"]: 1}
    assert float((H - free_H).subs(inside).subs(eq5["lam5"], 1)) == pytest.approx(0.75**2)


def test_augmented_state_costate_is_constant():
    aug = teaching.augmented_state()
    assert aug["costate"].rhs == 0
    assert [b.rhs for b in aug["boundary"]] == [0, 0]
    assert teaching.Indicator(sp.Integer(-3)) == 0 and teaching.Indicator(sp.Integer(2)) == 1


def test_conditions_summed_over_constraints():
    nc = teaching.necessary_conditions()
    eqs = teaching.conditions_with_constraints(3)
    x1, x2 = nc.x[:2]
    gs = [sp.Function(f"g_{i}")(x1, x2) for i in (1, 2, 3)]
    lam1_dot = eqs["costate equations"].rhs[0]
    expected = -nc.mu * sum(nc.P(g).diff(x1) for g in gs)
    assert sp.simplify(lam1_dot - expected) == 0
    assert eqs["costate equations"].rhs[2] == -nc.lam[0]
    assert teaching.conditions_with_constraints(None)["Hamiltonian"].rhs == nc.hamiltonian


def test_transcription_covector_mapping_is_the_control_law():
    tr = teaching.transcription()
    nc = teaching.necessary_conditions()
    k = tr["k"]
    nu3 = tr["nu_solution"][tr["nu"][2][k]]
    assert sp.simplify(nu3 / tr["omega"][k] + 2 * (1 - nc.w) * tr["U"][0][k]) == 0


@pytest.mark.parametrize("argv, needle", [
    (["derive"], "nu >= 0"),
    (["derive", "--latex"], r"\nu \geq 0"),
    (["derive", "--format", "latex"], r"\nu \geq 0"),
    (["derive", "--format", "markdown", "--obstacles", "2"], "P\\left(g_{2}"),
])
def test_cli_derive_formats(capsys, argv, needle):
    assert cli_main(argv) == 0
    out = capsys.readouterr().out
    assert needle in out
    assert "True" not in out


def test_cli_derive_rejects_negative_obstacles(capsys):
    assert cli_main(["derive", "--obstacles", "-1"]) == 2
