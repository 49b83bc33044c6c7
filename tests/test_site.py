"""The documentation site builds with no warning, links only to itself, and renders in a browser.

The site is built once per session, with ``sphinx-build -W --keep-going``,
from a copy of ``docs/`` (autosummary and sphinx-gallery write into their
source folder; the checkout stays as it was). The gallery comes from its
cached outputs in ``docs/auto_examples`` (an example runs again only if its
source changed, and `test_the_gallery_cache_is_fresh` says so first).

The browser test opens four pages in headless Chromium (Debian's ``chromium``
and ``chromedriver``, driven by Selenium) served from 127.0.0.1, checks the
console, the images and the math, and saves a screenshot of each into
``$PONTRYAGIN_COV_SITE_OUT/_screenshots`` (a temporary folder by default).
Without Chromium it skips, except under CI (``CI=true``), whose ``.ci/run``
installs it.
"""

import functools
import hashlib
import html.parser
import http.server
import importlib
import inspect
import os
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

for _module in ("sphinx", "myst_parser", "numpydoc", "sphinx_gallery", "pydata_sphinx_theme",
                "mathjax"):
    pytest.importorskip(_module, reason='the docs extra: pip install ".[docs]"')

import pontryagin_cov  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
LINKED = ("pontryagin_cov", "examples", "derivations", "benchmarks", "CHANGELOG.md")
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The built site's folder (``PONTRYAGIN_COV_SITE_OUT``, or a temporary one)."""
    src = tmp_path_factory.mktemp("checkout")
    shutil.copytree(ROOT / "docs", src / "docs",
                    ignore=shutil.ignore_patterns("_build", "generated", "__pycache__"))
    for name in LINKED:
        os.symlink(ROOT / name, src / name)
    out = Path(os.environ.get("PONTRYAGIN_COV_SITE_OUT") or tmp_path_factory.mktemp("site"))
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                          str(src / "docs"), str(out)], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stderr.strip() == "", run.stderr
    return out


def test_the_gallery_cache_is_fresh():
    """Each example's cached gallery output was made from its current source."""
    cache = ROOT / "docs" / "auto_examples"
    for example in sorted((ROOT / "examples").glob("*.py")):
        digest = hashlib.md5(example.read_bytes()).hexdigest()
        stored = cache / f"{example.name}.md5"
        assert stored.exists() and stored.read_text().strip() == digest, (
            f"docs/auto_examples is stale for {example.name}: rebuild the site "
            "(python -m sphinx -W --keep-going -b html docs docs/_build/html) and commit "
            "docs/auto_examples")


# ------------------------------------------------------------------- the API reference
def _public_names():
    """Every public name: ``pontryagin_cov.__all__``, the subpackages' and modules'
    ``__all__``, and the figure functions of ``viz`` (which has no ``__all__``)."""
    names = {f"pontryagin_cov.{n}" for n in pontryagin_cov.__all__}
    for module in ("ocp", "coverage", "studies", "exceptions", "teaching",
                   "teaching_bryson_denham", "cli"):
        mod = importlib.import_module(f"pontryagin_cov.{module}")
        names |= {f"pontryagin_cov.{module}.{n}" for n in mod.__all__
                  if n not in pontryagin_cov.__all__}
    for module in ("slice", "plan", "modes", "study", "animation"):
        mod = importlib.import_module(f"pontryagin_cov.viz.{module}")
        names |= {f"{mod.__name__}.{n}" for n, f in vars(mod).items()
                  if inspect.isfunction(f) and f.__module__ == mod.__name__
                  and not n.startswith("_") and n != "animation_suffix"}
    return sorted(names)


def test_every_public_name_has_its_api_page(site):
    pages = {p.stem for p in (site / "api" / "generated").glob("*.html")}
    missing = [n for n in _public_names() if n not in pages]
    assert missing == []
    assert len(pages) == len(_public_names())  # and nothing else


def test_every_api_page_is_grouped_on_the_reference_page(site):
    index = (site / "api" / "index.html").read_text(encoding="utf-8")
    for group in ("One slice", "A coverage plan", "Parameter studies", "Figures"):
        assert f">{group}<" in index
    for name in _public_names():
        assert f'href="generated/{name}.html' in index, name


# ---------------------------------------------------------------- links, offline
class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.ids = [], set()

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.add(attrs["id"])
        for key in ("href", "src"):
            if attrs.get(key):
                self.links.append((tag, key, attrs[key]))


@functools.lru_cache(maxsize=None)
def _parsed(path):
    parser = _Links()
    parser.feed(Path(path).read_text(encoding="utf-8"))
    return parser


def test_internal_links_resolve_and_nothing_loads_from_the_network(site):
    broken, remote = [], []
    for page in sorted(site.rglob("*.html")):
        if page.relative_to(site).parts[0] in ("_static", "_sources"):
            continue  # the theme's templates, the sources
        for tag, key, url in _parsed(page).links:
            parts = urlsplit(url)
            if parts.scheme in ("http", "https") or url.startswith("//"):
                if tag != "a":  # a script, a style sheet, an image: must be local
                    remote.append(f"{page.relative_to(site)}: {url}")
                continue
            if parts.scheme or url.startswith("#") and not parts.fragment:
                continue  # mailto:, javascript:, data:
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if target.is_dir():
                target = target / "index.html"
            if not target.exists():
                broken.append(f"{page.relative_to(site)}: {url}")
            elif parts.fragment and target.suffix == ".html" and \
                    unquote(parts.fragment) not in _parsed(target).ids:
                broken.append(f"{page.relative_to(site)}: {url} (no such anchor)")
    assert remote == []
    assert broken == []


def test_math_is_bundled_not_fetched(site):
    assert (site / "_static" / "mathjax" / "tex-svg-full.js").stat().st_size > 1e6
    page = (site / "theory" / "01_unconstrained_slice.html").read_text(encoding="utf-8")
    assert "_static/mathjax/tex-svg-full.js" in page


def test_the_gallery_pages_have_figures_and_downloads(site):
    page = (site / "auto_examples" / "obstacle_slice.html").read_text(encoding="utf-8")
    assert re.search(r'<img src="../_images/sphx_glr_obstacle_slice_001\.png"', page)
    assert "obstacle_slice.py" in page and "obstacle_slice.ipynb" in page
    assert "jump nu: indirect" in page  # the example's printed output


def test_the_gallery_shows_the_folders_a_reader_writes(site):
    """An example's printed paths are those of a reader's own run
    (``plan_report_field-output/...``), not the build's temporary folder."""
    pages = sorted((site / "auto_examples").glob("*.html"))
    assert len(pages) >= 7
    for page in pages:
        assert "pontryagin-cov-gallery-" not in page.read_text(encoding="utf-8"), page.name
    plan = (site / "auto_examples" / "plan_report_field.html").read_text(encoding="utf-8")
    assert "plan_report_field-output/coverage.png" in plan


# ------------------------------------------------------------------- the browser
PAGES = {
    "index": "index.html",
    "api": "api/generated/pontryagin_cov.solve_indirect.html",
    "gallery": "auto_examples/obstacle_slice.html",
    "derivation": "theory/02_constrained_slice.html",
}


@pytest.fixture(scope="module")
def browser():
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.path.exists(p)]
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        missing.append("selenium")
    if missing:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI must have {missing}: .ci/run installs chromium and chromium-driver")
        pytest.skip(f"no {', '.join(missing)}: apt-get install chromium chromium-driver")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1280,1600"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def served(site):
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


# MathJax loads deferred: on a loaded machine the page's load event came before its
# script had run, so a page that loads it waits for its startup; a page without
# math loads no MathJax and answers -1 at once.
MATH_DONE = """
const done = arguments[arguments.length - 1];
if (!document.querySelector('script[src*="mathjax/"]')) { done(-1); return; }
const started = Date.now();
(function wait() {
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
    MathJax.startup.promise.then(() => done(document.querySelectorAll('mjx-container').length),
                                 () => done(-2));
  } else if (Date.now() - started > 50000) {
    done(-1);
  } else {
    setTimeout(wait, 50);
  }
})();
"""


@pytest.mark.parametrize("name", list(PAGES))
def test_the_page_renders_in_chromium(name, browser, served, site):
    browser.get_log("browser")  # drop what an earlier page left
    browser.get(served + PAGES[name])
    browser.set_script_timeout(60)
    typeset = browser.execute_async_script(MATH_DONE)
    images = browser.execute_script(
        "return Array.from(document.images).map(i => [i.currentSrc, i.complete, i.naturalWidth]);")
    text = browser.execute_script("return document.body.innerText;")
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    if name == "gallery":  # the screenshot shows the example's figure
        browser.execute_script("document.querySelector('img.sphx-glr-single-img').scrollIntoView();")
    shots = site / "_screenshots"
    shots.mkdir(exist_ok=True)
    browser.save_screenshot(str(shots / f"{name}.png"))

    assert errors == []
    assert all(complete and width > 0 for _, complete, width in images), images
    if name != "api":
        assert images, "the page shows no image"
    assert "$$" not in text and "\\frac" not in text and "\\left" not in text
    if name == "derivation":
        assert typeset > 50, "the derivation's math was not typeset by MathJax"
