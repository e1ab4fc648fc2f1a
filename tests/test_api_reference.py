"""The API reference builds with no warnings and documents every public name."""

import importlib
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")
pytest.importorskip("gymnasium")

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SUBPACKAGES = [
    "beliefs",
    "estimators",
    "policies",
    "tasks",
    "datasets",
    "envs",
    "search",
    "experiments",
    "hardware",
    "hardware.sim",
    "testing",
]


@pytest.fixture(scope="module")
def anchors(tmp_path_factory):
    """Build the reference once (warnings are errors); the ids of its documented objects."""
    out = tmp_path_factory.mktemp("docs")
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-q",
            "-b",
            "html",
            "-d",
            str(out / "doctrees"),
            str(DOCS),
            str(out / "html"),
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    assert "WARNING" not in build.stderr, build.stderr
    pages = (p.read_text() for p in (out / "html").rglob("*.html"))
    return {a for page in pages for a in re.findall(r'id="(activetouch\.[\w.]+)"', page)}


def test_every_module_has_a_page():
    pages = "\n".join(p.read_text() for p in (DOCS / "api").glob("*.rst"))
    documented = set(re.findall(r"^\.\. automodule:: (\S+)", pages, re.M))
    package = importlib.import_module("activetouch")
    modules = {
        m.name
        for m in pkgutil.walk_packages(package.__path__, "activetouch.")
        if not m.name.rsplit(".", 1)[-1].startswith("_")
    }
    assert modules - documented == set()


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_every_name_in_all_is_documented(name, anchors):
    package = importlib.import_module(f"activetouch.{name}")
    missing = []
    for public in package.__all__:
        obj = getattr(package, public)
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if module and qualname and module.startswith("activetouch."):
            found = f"{module}.{qualname}" in anchors
        else:  # a constant: documented in the module that defines it
            found = any(
                a.startswith(package.__name__) and a.endswith(f".{public}") for a in anchors
            )
        if not found:
            missing.append(public)
    assert missing == [], f"activetouch.{name}.__all__ names without a reference entry"
