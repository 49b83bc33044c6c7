"""Every public function and class documents every one of its arguments, numpydoc-style.

The docstring's ``Parameters`` section is parsed (numpydoc layout: a
``name : type`` line per entry, ``a, b : type`` for several, description
lines indented below it), and each argument of the signature must be one of
its entries, by name: a name that merely appears somewhere in the text does
not count. Sections must be known numpydoc sections with their underline.
"""

import importlib
import inspect
import re

import pytest

import pontryagin_cov

def _all_modules():
    """Every module of the package with an ``__all__`` (found, not listed: a new module is
    checked from the start), as dotted names below ``pontryagin_cov``."""
    import pkgutil

    import pontryagin_cov

    out = []
    for info in pkgutil.walk_packages(pontryagin_cov.__path__, "pontryagin_cov."):
        if info.ispkg or info.name.endswith("__main__"):
            continue
        if hasattr(importlib.import_module(info.name), "__all__"):
            out.append(info.name[len("pontryagin_cov."):])
    return sorted(out)


MODULES = _all_modules()

SECTIONS = {"Parameters", "Returns", "Yields", "Raises", "Warns", "Warnings", "See Also",
            "Notes", "References", "Examples", "Attributes", "Methods", "Other Parameters"}


def sections(doc):
    """``{title: [lines]}`` of a numpydoc docstring (the summary is ``''``)."""
    lines = doc.splitlines()
    out, title = {"": []}, ""
    i = 0
    while i < len(lines):
        line = lines[i]
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if line.strip() and nxt.strip() and set(nxt.strip()) == {"-"} and \
                len(nxt.strip()) == len(line.strip()):
            title = line.strip()
            out[title] = []
            i += 2
            continue
        out[title].append(line)
        i += 1
    return out


def documented_parameters(doc, section="Parameters"):
    """Names of the entries of a section (``*args``/``**kw`` without stars)."""
    names = []
    for line in sections(doc).get(section, []):
        if not line.strip() or line.startswith((" ", "\t")):
            continue  # a description line
        head = line.split(" : ")[0].strip()
        names += [n.strip().lstrip("*") for n in head.split(",")]
    return names


def public_callables():
    for m in MODULES:
        mod = importlib.import_module(f"pontryagin_cov.{m}")
        for name in mod.__all__:
            obj = getattr(mod, name)
            if not callable(obj) or getattr(obj, "__module__", None) != mod.__name__:
                continue  # constants, and names defined elsewhere (tested there)
            try:
                inspect.signature(obj)
            except (TypeError, ValueError):
                continue
            yield f"{m}.{name}", obj


def _arguments(obj):
    sig = inspect.signature(obj)
    return [p.name for p in sig.parameters.values()
            if p.name not in ("self", "cls") and not p.name.startswith("_")]


@pytest.mark.parametrize("name, obj", list(public_callables()))
def test_every_argument_is_documented(name, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{name} has no docstring"
    args = _arguments(obj)
    if isinstance(obj, type) and not args:
        return  # a class without arguments (a result type, a warning)
    if not args:
        return
    # A dataclass (or a NamedTuple) documents its fields, which are its arguments, as
    # Attributes.
    is_dataclass = isinstance(obj, type) and (hasattr(obj, "__dataclass_fields__")
                                              or hasattr(obj, "_fields"))
    documented = documented_parameters(doc)
    if is_dataclass:
        documented += documented_parameters(doc, "Attributes")
    missing = [a for a in args if a not in documented]
    assert not missing, f"{name} does not document {missing} in its Parameters section"
    if is_dataclass:
        return
    unknown = [d for d in documented if d not in args]
    assert not unknown, f"{name} documents {unknown}, which it does not take"


@pytest.mark.parametrize("name, obj", list(public_callables()))
def test_sections_are_numpydoc_sections(name, obj):
    titles = set(sections(inspect.getdoc(obj) or "")) - {""}
    assert titles <= SECTIONS, f"{name}: unknown sections {sorted(titles - SECTIONS)}"


def test_the_parser_reads_entries_not_words():
    doc = """Summary mentioning n and w.

    Parameters
    ----------
    a, b : float
        The ends; the word n appears here.
    **extra
        More.

    Returns
    -------
    float
    """
    assert documented_parameters(inspect.cleandoc(doc)) == ["a", "b", "extra"]


def test_top_level_names_are_documented():
    for name in pontryagin_cov.__all__:
        obj = getattr(pontryagin_cov, name)
        if callable(obj):
            assert inspect.getdoc(obj), name
    assert re.search(r"lazy|first use", pontryagin_cov.__doc__)
