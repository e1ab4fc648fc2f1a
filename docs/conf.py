"""Sphinx configuration of the activetouch API reference (``make docs``)."""

import os
import sys

sys.path.insert(0, os.path.abspath(".."))

project = "activetouch"
author = "activetouch developers"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# the docs' pages that are not part of the site (figures' own notes, data descriptions)
exclude_patterns = ["figures/**", "rig-example.json"]

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False

# Every explicit reference into the package must resolve (a broken one fails the build with
# -W); type names in numpydoc fields and third-party classes are not checked.
nitpicky = True
nitpick_ignore_regex = [(r"py:.*", r"(?!activetouch\.).*")]

myst_heading_anchors = 3
suppress_warnings = ["myst.xref_missing"]

html_theme = "alabaster"
html_title = "activetouch"
# "more than one target found" for a bare word in a numpydoc type ("shape (pins, 2)") is
# ambiguity, not a broken reference
suppress_warnings += ["ref.python"]


def _canonical(target: str) -> list[str]:
    """``activetouch.estimators.HistogramFilter`` -> where it may be defined, if re-exported."""
    import importlib
    import pkgutil

    parts = target.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            package = obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for name in parts[i:]:
                obj = getattr(obj, name)
        except AttributeError:
            return []
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if module is not None and qualname is not None:
            return [f"{module}.{qualname}"] if f"{module}.{qualname}" != target else []
        # a constant has no __module__: try the package's submodules that hold it
        subs = pkgutil.iter_modules(getattr(package, "__path__", []), package.__name__ + ".")
        return [
            f"{m.name}.{parts[i]}"
            for m in subs
            if getattr(importlib.import_module(m.name), parts[i], None) is obj
        ]
    return []


def _resolve_reexports(app, env, node, contnode):
    """Resolve references to a subpackage's re-exported names (its ``__all__``)."""
    target = node.get("reftarget", "")
    if node.get("refdomain") != "py" or not target.startswith("activetouch."):
        return None
    domain = env.get_domain("py")
    for canonical in _canonical(target):
        found = domain.resolve_xref(
            env, node["refdoc"], app.builder, node["reftype"], canonical, node, contnode
        )
        if found is not None:
            return found
    return None


def setup(app):
    app.connect("missing-reference", _resolve_reexports)
