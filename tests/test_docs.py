"""The documentation builds offline: Sphinx renders docs/*.md and an API reference of every
module of blind_cli from its docstrings, and every module imports and appears there."""

from __future__ import annotations

import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import blind_cli

DOCS = Path(__file__).resolve().parents[1] / "docs"

if not os.environ.get("CI"):  # in CI the test extra is installed and the build must run
    pytest.importorskip("sphinx", reason="the API reference needs the test extra (pip install -e '.[test]')")
    pytest.importorskip("myst_parser", reason="the API reference needs the test extra (pip install -e '.[test]')")


def test_docs_and_api_reference_build_offline(tmp_path):
    out, warnings = tmp_path / "html", tmp_path / "warnings.txt"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-b",
            "html",
            "-q",
            "-d",
            str(tmp_path / "doctrees"),
            "-w",
            str(warnings),
            str(DOCS),
            str(out),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert result.returncode == 0, result.stderr
    log = warnings.read_text()
    assert "failed to import" not in log and "Traceback" not in log, log
    assert "Undefined substitution" not in log, log  # a |x| in a docstring is text, not a substitution

    for page in ("index", "design", "internals", "dependencies", "fetch", "experiments", "api"):
        assert (out / f"{page}.html").is_file(), page
    api = (out / "api.html").read_text()
    modules = [blind_cli.__name__] + [m.name for m in pkgutil.walk_packages(blind_cli.__path__, "blind_cli.")]
    missing = [m for m in modules if f'id="module-{m}"' not in api]
    assert not missing, f"not in the API reference: {missing}"
    # docstrings are there, rendered: the BIRL learner's formula and a plugin's Options
    assert "PolicyWalk" in api and "blind_cli.learners.birl.BIRL" in api
    assert "x_a+x_b|" in api and "\\|" not in api
