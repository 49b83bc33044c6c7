"""The teaching documents in derivations/: regenerated and compared, their checks run.

Rendering a script executes its cells, and every number it reports goes
through `Document.check`, which asserts it against a closed form: the
regeneration test is also the numerical test of each document.
"""

import importlib.util
import os

import numpy as np
import pytest

from pontryagin_cov import teaching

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
    assert teaching.fmt(2e-16) == "< 1e-12"
    assert teaching.fmt(-0.0708213849, 6) == "-0.0708214"
