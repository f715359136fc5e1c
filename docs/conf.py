"""Sphinx configuration of clamber's documentation.

Build (CI runs it with warnings as errors; ``tests/test_docs.py`` does too)::

    sphinx-build -W --keep-going -b html docs docs/_build/html

Pages are Markdown (myst-parser); the API reference is generated from the
NumPy-style docstrings (sphinx.ext.autodoc + sphinx.ext.napoleon).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent

# Import clamber from the checkout even when it is not installed (e.g. a bare CI job).
for path in (ROOT / "core", ROOT / "plugins"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))
# Never pull third-party plugins into the API reference.
os.environ.setdefault("CLAMBER_DISABLE_PLUGIN_AUTOLOAD", "1")

project = "clamber"
author = "the clamber developers"
copyright = "clamber developers, BSD-3-Clause"
try:
    from clamber import __version__ as release
except Exception:  # pragma: no cover - documentation still builds without the package
    release = "0.1.0"
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
]

root_doc = "index"
source_suffix = {".md": "markdown"}

# Only the example plugin's README is a page of this site; its sources, tests and
# build output are not.
EXAMPLE_README = "examples/clamber-example-plugin/README.md"
exclude_patterns = ["_build", "**/.pytest_cache", "**/*.egg-info", "**/__pycache__"]
exclude_patterns += sorted(
    p.relative_to(DOCS).as_posix()
    for p in (DOCS / "examples").rglob("*")
    if p.is_file() and p.relative_to(DOCS).as_posix() != EXAMPLE_README
)

# -- MyST ---------------------------------------------------------------------
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3

# -- autodoc / napoleon -------------------------------------------------------
autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
    "member-order": "bysource",
}
autodoc_typehints = "signature"
autodoc_type_aliases = {"FloatArray": "clamber.model.geometry.FloatArray"}
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_preprocess_types = False

# -- HTML ---------------------------------------------------------------------
html_theme = "alabaster"
html_title = f"clamber {release}"
html_static_path: list[str] = []
