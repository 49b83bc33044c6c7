"""The installed package: its metadata, dependencies and console script.

setup.cfg ignores unknown keys silently; this catches a typo in it.
"""

from importlib import metadata

import pontryagin_cov


def test_metadata_and_entry_point():
    meta = metadata.metadata("pontryagin_cov")
    assert meta["Name"].replace("-", "_") == "pontryagin_cov"
    assert meta["Version"] == pontryagin_cov.__version__
    requires = " ".join(metadata.requires("pontryagin_cov"))
    for dep in ("numpy", "scipy", "sympy", "matplotlib", "shapely", "pytest"):
        assert dep in requires
    scripts = {ep.name: ep.value for ep in metadata.entry_points(group="console_scripts")}
    assert scripts["pontryagin-cov"] == "pontryagin_cov.cli:main"
