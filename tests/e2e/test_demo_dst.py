"""The demo shows DST in its own simulations, and the README states the grid it timed.

The README's demo paragraph names the grid, the strain per point and the pair of
adjacent stresses where the densest row thickens discontinuously; these tests hold
the shipped study to it, and the slow one reruns that pair (the demo's own seeds)
and checks d ln eta_r/d ln sigma - its error >= 1.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from forcespace.rheology.dst import adjacent_slopes
from forcespace.studies import study_path
from forcespace.study.config import StatePoint, load_study
from forcespace.study.pipeline import PIPELINE, REGISTRY
from forcespace.study.runner import run_study

README = Path(__file__).resolve().parents[2] / "README.md"


def _demo():
    return load_study(study_path("demo"), registry=REGISTRY)


def _demo_paragraph() -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index("Run the demo:")
    return " ".join(text[start : text.index("```bash", start)].split())


def _dst_pair() -> tuple[float, float, float]:
    """(phi, s1, s2) of the README's 'DST ... at phi = F, between sigma/sigma0 = A and B'."""
    m = re.search(
        r"DST[^.]*?at phi = ([0-9.]+),? between sigma/sigma0 = ([0-9.]+) and ([0-9.]+)",
        _demo_paragraph(),
    )
    assert m, (
        "README's demo paragraph names no DST pair (at phi = F, between sigma/sigma0 = A and B)"
    )
    return float(m[1]), float(m[2]), float(m[3])


def test_adjacent_slopes_of_a_power_law_and_their_errors() -> None:
    sigma = np.array([1.0, 2.0, 5.0])
    eta = np.array([[3.0 * s**1.3 for s in sigma], [10.0, np.nan, 40.0]])
    err = 0.05 * eta
    slope, slope_err = adjacent_slopes(sigma, eta, err)
    assert slope[0] == pytest.approx([1.3, 1.3])
    assert slope_err[0] == pytest.approx(math.hypot(0.05, 0.05) / np.log([2.0, 2.5]))
    assert np.isnan(slope[1]).all() and np.isnan(slope_err[1]).all()
    # a falling shear rate sigma/eta is S > 1
    assert (np.diff(sigma / eta[0]) < 0).all() == (slope[0] > 1).all()


def test_readme_states_the_demo_grid_and_run_length() -> None:
    demo = _demo()
    sim = demo.params_for("simulate", demo.grid[0])
    text = _demo_paragraph()
    phis = sorted({p.phi for p in demo.grid})
    sigmas = sorted({p.sigma for p in demo.grid})
    assert f"{sim.n_particles} particles" in text
    assert "phi in {" + ", ".join(f"{p:g}" for p in phis) + "}" in text
    assert "sigma/sigma0 in {" + ", ".join(f"{s:g}" for s in sigmas) + "}" in text
    strain = sim.equilibration_strain + sim.n_snapshots * sim.snapshot_strain_interval
    assert f"{strain:g} strain per point" in text
    assert f"{demo.replicas} replica" in text


def test_the_readme_dst_pair_is_adjacent_in_the_densest_row_with_a_row_below() -> None:
    demo = _demo()
    phi, s1, s2 = _dst_pair()
    phis = sorted({p.phi for p in demo.grid})
    assert phi == phis[-1] and len(phis) >= 2
    row = sorted(p.sigma for p in demo.grid if p.phi == phi)
    assert s1 in row and s2 in row and row.index(s2) == row.index(s1) + 1


@pytest.mark.slow
def test_the_demo_densest_row_thickens_discontinuously(tmp_path: Path) -> None:
    """Both points of the README's pair, as the demo simulates them.

    Measured 2026-12-16 21:40 UTC: 278 core-s, 6 min 29 s wall at a load of 4-5 on 2 cores.
    """
    phi, s1, s2 = _dst_pair()
    demo = dataclasses.replace(_demo(), grid=(StatePoint(phi, s1), StatePoint(phi, s2)))
    stages = [s for s in PIPELINE if s.name in ("simulate", "summarize")]
    outcome = run_study(demo, stages, tmp_path, scheduler="serial")
    sims = {s: outcome.load("summarize", StatePoint(phi, s)) for s in (s1, s2)}
    eta = np.array([[sims[s1].eta_r, sims[s2].eta_r]])
    err = np.array([[sims[s1].eta_r_err, sims[s2].eta_r_err]])
    slope, slope_err = adjacent_slopes([s1, s2], eta, err)
    assert slope[0, 0] - slope_err[0, 0] >= 1.0, (slope, slope_err, eta, err)
