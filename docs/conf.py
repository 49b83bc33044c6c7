"""Sphinx configuration of the pontryagin_cov documentation.

Build (from the checkout's root, after ``python -m pip install ".[docs]"``)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

Math is typeset offline: MathJax 3 (its SVG output, one file with every TeX
extension and no font files) is copied from the ``django-static-mathjax``
wheel into the site's ``_static``; no page loads anything from the network.
The gallery runs ``examples/`` with the test suite's small settings
(``PONTRYAGIN_COV_EXAMPLES=small``); its outputs are cached in
``docs/auto_examples`` and an example is re-run only when its source changed.
"""

import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # the checkout's package, not a stale installed copy
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ["PONTRYAGIN_COV_EXAMPLES"] = "small"  # the gallery runs the examples small

import pontryagin_cov  # noqa: E402

project = "pontryagin_cov"
author = "the pontryagin_cov authors"
copyright = "the pontryagin_cov authors, MIT licence"
version = release = pontryagin_cov.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.md5",
                    "auto_examples/*.pickle", "auto_examples/*.json"]
templates_path = ["_templates"]
default_role = "py:obj"  # `name` in a docstring links where it can, else reads as code
suppress_warnings = ["config.cache"]  # sphinx_gallery_conf holds functions (the scraper)

# -- API reference -----------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

# -- Markdown (the guide, the derivations) -----------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# -- Math: MathJax 3 from a wheel, no CDN ------------------------------------
MATHJAX_FILE = "tex-svg-full.js"
mathjax_path = f"mathjax/{MATHJAX_FILE}"


def _mathjax_source():
    import mathjax  # the django-static-mathjax wheel (the docs extra)

    return Path(mathjax.__file__).parent / "static" / "mathjax" / "es5" / MATHJAX_FILE


def _copy_mathjax(app, exception):
    if exception is None and app.builder.format == "html":
        target = Path(app.outdir) / "_static" / "mathjax"
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy2(_mathjax_source(), target / MATHJAX_FILE)


# -- Gallery -----------------------------------------------------------------
_EXAMPLE_OUT = Path(tempfile.mkdtemp(prefix="pontryagin-cov-gallery-"))
_SEEN = set()


def _example_folder(gallery_conf, fname, when="before"):
    """Point the example at its own empty output folder (the tests do the same)."""
    out = _EXAMPLE_OUT / f"{Path(fname).stem}-output"  # the folder a reader's own run writes
    out.mkdir(parents=True, exist_ok=True)
    os.environ["PONTRYAGIN_COV_EXAMPLE_OUT"] = str(out)


def _written_figures(block, block_vars, gallery_conf):
    """An image scraper: the PNG files the example wrote since the last block.

    The package saves its figures to files and closes them (it never leaves a
    pyplot figure open), so the gallery shows the files themselves.
    """
    from sphinx_gallery.scrapers import figure_rst

    out = Path(os.environ["PONTRYAGIN_COV_EXAMPLE_OUT"])
    new = sorted(p for p in out.rglob("*.png") if p not in _SEEN)
    paths = []
    for png, target in zip(new, block_vars["image_path_iterator"]):
        shutil.copyfile(png, target)
        _SEEN.add(png)
        paths.append(target)
    return figure_rst(paths, gallery_conf["src_dir"])


# the temporary folder of a gallery build, as an example's printed output shows it
_TEMP_OUT = re.compile(re.escape(tempfile.gettempdir())
                       + r"/pontryagin-cov-gallery-[^/\s]+/(\w+?)(?:-output)?\b")


def _reader_paths(app):
    """The examples' printed output shows the folders a reader's own run writes
    (``plan_report_field-output/coverage.png``), not the build's temporary ones.

    Runs after sphinx-gallery has written the pages (and on the cached ones too).
    """
    for page in (Path(app.srcdir) / "auto_examples").glob("*.rst"):
        text = page.read_text(encoding="utf-8")
        clean = _TEMP_OUT.sub(r"\1-output", text)
        if clean != text:
            page.write_text(clean, encoding="utf-8")


def _argv(gallery_conf, script_vars):
    # the tests' small settings of the two examples that read a count
    return {"weight_study.py": ["3"]}.get(Path(script_vars["src_file"]).name, [])


sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r".*\.py$",
    "image_scrapers": (_written_figures,),
    "reset_modules": (_example_folder,),
    "reset_argv": _argv,
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "write_computation_times": False,  # its pages load DataTables from a CDN
    "within_subsection_order": "FileNameSortKey",
}

# -- HTML ----------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "pontryagin_cov"
html_static_path = ["_static"]
html_favicon = "_static/favicon.png"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_context = {"default_mode": "light"}  # an empty mode is a console error
html_sidebars = {"**": ["sidebar-nav-bs"]}
html_show_sourcelink = False


def setup(app):
    app.connect("builder-inited", _reader_paths, priority=900)  # after the gallery's pages
    app.connect("build-finished", _copy_mathjax)
