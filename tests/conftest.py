"""Shared pytest set-up: a headless matplotlib backend for every test, and the tiny study.

``tiny_root`` is a finished study folder (results/ and report/) made by the CLI
exactly as a user would (``forcespace run`` then ``forcespace report``), run once per
test session and shared by the end-to-end and report tests; tests that damage a study
work on a copy (``study_copy``).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

# Set before any test module imports matplotlib (the plots and the report need no display).
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def tiny_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tiny study with its report."""
    from forcespace.cli import main
    from forcespace.studies import study_path

    root = tmp_path_factory.mktemp("tiny") / "study"
    root.mkdir()
    study = root / "study.toml"
    shutil.copyfile(study_path("tiny"), study)
    args = ["run", str(study), "--root", str(root), "--scheduler", "serial", "--no-progress"]
    args.append("--no-report")  # built below by `forcespace report`, as a user would
    assert main(args) == 0
    assert main(["report", str(root)]) == 0
    return root


@pytest.fixture
def study_copy(tiny_root: Path, tmp_path: Path) -> Path:
    """A copy of the finished tiny study (results and study file, no report)."""
    root = tmp_path / "copy"
    shutil.copytree(tiny_root, root, ignore=shutil.ignore_patterns("report"))
    return root
