"""Start-up: the package and the CLI's help load no SymPy and no solver."""

import subprocess
import sys


def _modules_after(code):
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint(' '.join(sys.modules))"],
                         capture_output=True, text=True, check=True, timeout=60)
    return set(out.stdout.split())


def test_import_loads_no_sympy_and_no_scipy():
    loaded = _modules_after("import pontryagin_cov")
    assert "sympy" not in loaded and "scipy" not in loaded


def test_help_loads_no_sympy():
    loaded = _modules_after(
        "import contextlib, io\n"
        "from pontryagin_cov.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        main(['plan', '--help'])\n"
        "    except SystemExit:\n"
        "        pass\n")
    assert "sympy" not in loaded and "matplotlib" not in loaded


def test_public_names_resolve_on_first_use():
    import pontryagin_cov as pc

    for name in pc.__all__:
        assert getattr(pc, name).__name__ == name
    assert set(pc.__all__) <= set(dir(pc))
