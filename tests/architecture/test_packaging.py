"""The installed package holds every top-level package of the product, so that `alex` and
`python -m services.<name>` work outside the source tree (an installed wheel, the image)."""

from __future__ import annotations

import tomllib
from fnmatch import fnmatch
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NOT_SHIPPED = {"tests", "benchmarks"}  # research and tests run from a checkout


def test_every_top_level_package_is_installed():
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "packages"
    ]["find"]["include"]
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")} - NOT_SHIPPED
    missing = sorted(p for p in packages if not any(fnmatch(p, pat) for pat in patterns))
    assert missing == []
