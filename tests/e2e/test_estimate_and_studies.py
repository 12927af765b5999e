"""The shipped studies and the cost estimate (with fixed rates, so it is exact and fast)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from forcespace.cli import main
from forcespace.estimate import (
    LFDEM_PAPER_CORE_HOURS,
    SIMULATE_EXPONENT,
    StageRates,
    estimate_study,
    load_rates,
    lfdem_steps_per_strain,
)
from forcespace.studies import available_studies, study_path
from forcespace.study.config import load_study
from forcespace.study.pipeline import REGISTRY

RATES = StageRates(
    simulate_step_s=2e-3,
    n_ref=200,
    tile_frame_s=0.02,
    correlate_frame_s=0.01,
    n_v_ref=300,
    potential_s=0.1,
    mc_sweep_s=2e-3,
    energy_eval_s=5e-4,
    machine="test",
    measured="never",
)


def _load(name: str):
    return load_study(study_path(name), registry=REGISTRY)


def test_shipped_studies_load_and_the_paper_study_is_the_papers() -> None:
    assert set(available_studies()) >= {"tiny", "demo", "paper"}
    paper = _load("paper")
    assert sorted({p.phi for p in paper.grid}) == [0.76, 0.77, 0.78, 0.79, 0.80]
    assert sorted({p.sigma for p in paper.grid}) == [1, 2, 5, 10, 20, 50, 100]
    sim = paper.params_for("simulate", paper.grid[0])
    assert sim.n_particles == 2000 and sim.n_snapshots == 200
    fe = paper.params_for("freeenergy")
    assert fe.paper_n_v == (128, 256, 512, 768, 1024)
    assert fe.paper_n_mc == (50000, 50000, 50000, 37500, 25000)
    demo = _load("demo")
    assert len(demo.grid) == 9 and demo.params_for("simulate", demo.grid[0]).n_particles <= 300
    with pytest.raises(Exception, match="known studies"):
        study_path("nope")


def test_steps_per_strain_reproduces_the_lfdem_counts() -> None:
    assert lfdem_steps_per_strain(0.76, 1.0, 1e-3) == pytest.approx(9000)
    assert lfdem_steps_per_strain(0.78, 10.0, 1e-3) == pytest.approx(33900)
    assert lfdem_steps_per_strain(0.78, 100.0, 1e-3) == pytest.approx(48000)
    assert lfdem_steps_per_strain(0.78, 10.0, 2e-3) == pytest.approx(33900 / 2)


def test_estimate_scales_with_size_and_strain() -> None:
    paper = _load("paper")
    base = estimate_study(paper, RATES)
    assert {s.stage for s in base.stages} >= {"simulate", "tile", "correlate", "mc", "freeenergy"}
    assert base.total_core_hours == pytest.approx(sum(s.core_hours for s in base.stages))
    # Simulation: 35 points, 21 strain units each, 2000 particles
    expected = (
        sum(
            21.0 * lfdem_steps_per_strain(p.phi, p.sigma, 1e-3) * 2e-3 * 10.0**SIMULATE_EXPONENT
            for p in paper.grid
        )
        / 3600
    )
    assert base.stage("simulate").core_hours == pytest.approx(expected, rel=1e-12)
    doubled = dataclasses.replace(RATES, simulate_step_s=4e-3, mc_sweep_s=4e-3)
    twice = estimate_study(paper, doubled)
    assert twice.stage("simulate").core_hours == pytest.approx(2 * expected)
    assert twice.stage("mc").core_hours == pytest.approx(2 * base.stage("mc").core_hours)
    assert estimate_study(_load("tiny"), RATES).total_core_hours < 0.05 * base.total_core_hours
    lines = base.lines()
    assert lines[-1].startswith("LF_DEM reference") and f"{LFDEM_PAPER_CORE_HOURS:g}" in lines[-1]


def test_estimate_command_with_a_rates_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rates = tmp_path / "rates.json"
    rates.write_text(RATES.to_json(), encoding="utf-8")
    assert load_rates(rates) == RATES
    assert main(["estimate", str(study_path("paper")), "--rates", str(rates)]) == 0
    out = capsys.readouterr().out
    assert "paper: 35 state points" in out and "total" in out and "LF_DEM" in out
    rates.write_text("{not json", encoding="utf-8")
    assert main(["estimate", str(study_path("paper")), "--rates", str(rates)]) == 2
    assert "malformed rates file" in capsys.readouterr().err
    assert math.isfinite(estimate_study(_load("demo"), RATES).total_core_hours)
