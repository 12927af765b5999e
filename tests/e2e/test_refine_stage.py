"""The inversion stage of the pipeline: off in tiny (the bare V2), wired into mc and freeenergy."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from forcespace.cli import main
from forcespace.io.hdf5 import load_result
from forcespace.studies import study_path
from forcespace.study.config import load_study
from forcespace.study.pipeline import PIPELINE, REGISTRY
from forcespace.study.runner import plan_study


def _tasks(root: Path) -> dict[str, object]:
    study = load_study(root / "study.toml", registry=REGISTRY)
    return {t.label: t for t in plan_study(study, PIPELINE, root)}


def test_bare_potential_passes_through_by_default(tiny_root: Path) -> None:
    tasks = _tasks(tiny_root)
    for label, task in tasks.items():
        if not label.startswith("refine["):
            continue
        refined = load_result(task.path)
        bare = load_result(tasks[label.replace("refine[", "potential[")].path)
        assert refined.refined is False and refined.history is None
        assert np.array_equal(refined.potential.v2, bare.v2)
        mc = load_result(tasks[label.replace("refine[", "mc[")].path)
        assert task.key in mc.provenance.upstream  # the Monte Carlo read this potential


def test_refinement_runs_and_feeds_the_monte_carlo(tmp_path: Path) -> None:
    root = tmp_path / "study"
    root.mkdir()
    study = root / "study.toml"
    text = Path(study_path("tiny")).read_text()
    text = text.replace(
        "n_iterations = 0  # the paper's bare potential (the inversion has its own tests)",
        "n_iterations = 1\nn_sweeps = 20\nn_tune_sweeps = 5\nn_saved_frames = 8\n"
        "n_blocks = 2\nmin_counts = 0",
    )
    study.write_text(text)
    args = ["run", str(study), "--root", str(root), "--scheduler", "serial", "--no-progress"]
    assert main([*args, "--no-report"]) == 0
    tasks = _tasks(root)
    refined = load_result(tasks["refine[phi0.8_sigma100]"].path)
    assert refined.refined is True
    history = refined.history
    assert 1 <= history.chi2.shape[0] <= 2  # the start and at most one update
    assert np.all(np.isfinite(history.chi2)) and history.n_bins > 0
    assert 0 <= history.best < history.chi2.shape[0]
    assert np.all(np.isfinite(load_result(tasks["mc[phi0.8_sigma100]"].path).mu))
