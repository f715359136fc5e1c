"""The documentation site builds with warnings as errors (what CI runs).

Equivalent to ``sphinx-build -W --keep-going -b html docs docs/_build/html``,
into a temporary directory so that a test run leaves the checkout untouched.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def test_docs_build_without_warnings(tmp_path: Path) -> None:
    out = tmp_path / "html"
    env = {**os.environ, "CLAMBER_DISABLE_PLUGIN_AUTOLOAD": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         "-d", str(tmp_path / "doctrees"), str(DOCS), str(out)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, f"sphinx-build failed:\n{proc.stdout}\n{proc.stderr}"
    for page in ("index", "getting_started", "interfaces", "formats", "tutorial_plugin", "api/index"):
        assert (out / f"{page}.html").is_file(), page
    for page in sorted((DOCS / "plugins").glob("*.md")):  # the glob toctree picks up every plugin page
        assert (out / "plugins" / f"{page.stem}.html").is_file(), page.name
    assert (out / "examples" / "clamber-example-plugin" / "README.html").is_file()
    assert not (out / "examples" / "clamber-example-plugin" / "src").exists()
