"""Issue 13's decisive check: at (0.76, 10), with the demo's simulation, tiling and g2
(N = 200, 40 frames; the point of the demo the issue was written on), the pipeline's
inversion with its full default protocol reproduces the data's g2 (chi2 per bin <= 2,
from a chain that converged).

It does not, and this test says so as a strict expected failure: if a change makes it
pass, the run reports XPASS as a failure and docs/theory.md (section 3) must be
revisited. Measured (scripts/inversion_paths.py on the demo's data): the fluid pair
potentials closest to the data reach chi2 ~ 12 per bin; one step further the vertex gas
collapses (E/N_v -> -30 to -100), and only chains in the middle of that collapse pass
through chi2 ~ 1.6, without converging.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from forcespace.io.hdf5 import load_result
from forcespace.studies import study_path
from forcespace.study.config import load_study
from forcespace.study.pipeline import PIPELINE, REGISTRY
from forcespace.study.runner import plan_study, run_study

UP_TO_REFINE = ("simulate", "tile", "correlate", "potential", "refine")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="no converged pair-potential fluid reproduces the tiling g2 (docs/theory.md 3)",
)
def test_demo_point_inversion_reproduces_g2(tmp_path: Path) -> None:
    text = Path(study_path("demo")).read_text()
    grid = re.search(r"\[grid\]\n(.*?)\n\[", text, flags=re.S)
    assert grid is not None
    text = text.replace(grid.group(1), "points = [[0.76, 10]]\n")
    # the inversion's full protocol (RefineParams' defaults), not the demo's cut-down one
    text = re.sub(r"\[refine\]\n.*?\n\[", "[refine]\n\n[", text, count=1, flags=re.S)
    path = tmp_path / "study.toml"
    path.write_text(text)
    study = load_study(path, registry=REGISTRY)
    stages = [s for s in PIPELINE if s.name in UP_TO_REFINE]
    run_study(study, stages, tmp_path, scheduler="serial")
    (task,) = [t for t in plan_study(study, stages, tmp_path) if t.label.startswith("refine[")]
    history = load_result(task.path).history
    assert history is not None and np.all(np.isfinite(history.chi2))
    best = history.best
    assert history.chain_converged[best], "the best potential's chain did not converge"
    assert history.chi2[best] <= 2.0, f"chi2 per bin {history.chi2[best]:.2f} > 2"
