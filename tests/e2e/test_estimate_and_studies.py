"""The shipped studies and the cost estimate (with fixed rates, so it is exact and fast)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from forcespace.cli import main
from forcespace.errors import DataFormatError, ParameterError
from forcespace.estimate import (
    LFDEM_PAPER_CORE_HOURS,
    SIMULATE_EXPONENT,
    StageRates,
    estimate_study,
    fit_step_model,
    lfdem_step_model,
    lfdem_steps_per_strain,
    load_rates,
    measured_step_model,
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
    assert len(demo.grid) == 6 and demo.params_for("simulate", demo.grid[0]).n_particles <= 300
    with pytest.raises(Exception, match="known studies"):
        study_path("nope")


def test_steps_per_strain_reproduces_the_lfdem_counts() -> None:
    assert lfdem_steps_per_strain(0.76, 1.0, 1e-3) == pytest.approx(9000)
    assert lfdem_steps_per_strain(0.78, 10.0, 1e-3) == pytest.approx(33900)
    assert lfdem_steps_per_strain(0.78, 100.0, 1e-3) == pytest.approx(48000)
    assert lfdem_steps_per_strain(0.78, 10.0, 2e-3) == pytest.approx(33900 / 2)


def test_estimate_scales_with_size_and_strain() -> None:
    paper = dataclasses.replace(_load("paper"), replicas=1)
    lfdem = lfdem_step_model()
    base = estimate_study(paper, RATES, lfdem)
    assert {s.stage for s in base.stages} >= {"simulate", "tile", "correlate", "mc", "freeenergy"}
    assert base.total_core_hours == pytest.approx(sum(s.core_hours for s in base.stages))
    # Simulation: 31 points, 21 strain units each, 2000 particles
    expected = (
        sum(
            21.0 * lfdem_steps_per_strain(p.phi, p.sigma, 1e-3) * 2e-3 * 10.0**SIMULATE_EXPONENT
            for p in paper.grid
        )
        / 3600
    )
    assert base.stage("simulate").core_hours == pytest.approx(expected, rel=1e-12)
    doubled = dataclasses.replace(RATES, simulate_step_s=4e-3, mc_sweep_s=4e-3)
    twice = estimate_study(paper, doubled, lfdem)
    assert twice.stage("simulate").core_hours == pytest.approx(2 * expected)
    # a step timed at N = 2000 as well replaces the N^1.2 law by the measured power
    timed = dataclasses.replace(RATES, simulate_step_large_s=2e-3 * 10.0**1.1, n_large=2000)
    assert timed.simulate_step(2000) == pytest.approx(2e-3 * 10.0**1.1)
    assert timed.simulate_step(500) == pytest.approx(2e-3 * 2.5**1.1)
    assert estimate_study(paper, timed, lfdem).stage("simulate").core_hours == pytest.approx(
        expected * 10.0 ** (1.1 - SIMULATE_EXPONENT)
    )
    assert twice.stage("mc").core_hours == pytest.approx(2 * base.stage("mc").core_hours)
    assert (
        estimate_study(_load("tiny"), RATES, lfdem).total_core_hours < 0.05 * base.total_core_hours
    )
    lines = base.lines()
    assert lines[-1].startswith("LF_DEM reference") and f"{LFDEM_PAPER_CORE_HOURS:g}" in lines[-1]


def test_estimate_command_with_a_rates_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rates = tmp_path / "rates.json"
    rates.write_text(RATES.to_json(), encoding="utf-8")
    assert load_rates(rates) == RATES
    # RATES carry no same-run reference timings: stale, kept with --reuse (not re-measured)
    args = ["estimate", str(study_path("paper")), "--rates", str(rates), "--reuse"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "paper: 31 state points" in out and "total" in out and "LF_DEM" in out
    assert "used anyway" in out and "rates as timed" in out
    rates.write_text("{not json", encoding="utf-8")
    assert main(args) == 2
    assert "malformed rates file" in capsys.readouterr().err
    assert math.isfinite(estimate_study(_load("demo"), RATES).total_core_hours)


def _table(model, sizes=(500,), phis=(0.76, 0.78, 0.8), sigmas=(1.0, 10.0, 100.0), disp=1e-3):
    points = [
        {"phi": f, "sigma": g, "n_particles": n, "status": "steady", "disp_max": disp,
         "steps_per_strain": model.steps_per_strain(f, g, disp, n)}
        for n in sizes for f in phis for g in sigmas
    ]  # fmt: skip
    points.append({"phi": 0.82, "sigma": 100.0, "n_particles": 500, "status": "jammed"})
    points.append({"phi": 0.8, "sigma": 100.0, "n_particles": 500, "status": "out_of_time",
                   "disp_max": disp, "steps_per_strain_late": 1e9})  # fmt: skip
    return {"points": points}


def test_the_step_model_fit_recovers_a_known_model() -> None:
    from forcespace.estimate import StepModel

    truth = StepModel("truth", (10.0, 40.0, 0.5, 8.0), 500, 0.3)
    fitted = fit_step_model(_table(truth, sizes=(500, 2000), disp=2e-3))
    assert fitted.coef == pytest.approx(truth.coef, rel=1e-9, abs=1e-9)
    assert fitted.n_exponent == pytest.approx(0.3, abs=1e-9)
    assert fitted.covers(0.77, 5.0) and not fitted.covers(0.81, 5.0)
    assert fitted.jammed == ((0.82, 100.0),)
    # a point that ran out of time: its late count bounds the model from below
    assert fitted.steps_per_strain(0.8, 100.0, 2e-3, 500) == pytest.approx(1e9, rel=1e-9)
    assert fitted.steps_per_strain(0.79, 20.0, 1e-3, 1000) == pytest.approx(
        truth.steps_per_strain(0.79, 20.0, 1e-3, 1000), rel=1e-9
    )
    one_size = fit_step_model(_table(truth))
    assert one_size.n_exponent == 0.0 and one_size.disp_exponent == 1.0
    # explicit springs: the step count barely falls with disp_max (exponent fitted)
    pinned = StepModel("pinned", (10.0, 40.0, 0.5, 8.0), 500, 0.0, disp_exponent=0.25)
    table = _table(pinned, disp=1e-3)
    table["points"] += _table(pinned, disp=4e-3)["points"]
    assert fit_step_model(table).disp_exponent == pytest.approx(0.25, abs=1e-9)
    for p in table["points"]:
        p["springs"] = "implicit"
    assert fit_step_model(table, springs="implicit").springs == "implicit"
    with pytest.raises(DataFormatError, match="explicit springs"):
        fit_step_model(table)  # no explicit points left
    with pytest.raises(DataFormatError, match="3"):
        fit_step_model({"points": _table(truth)["points"][:2]})
    with pytest.raises(DataFormatError, match="malformed"):
        fit_step_model({"rows": []})


def test_the_shipped_step_table_is_forcespace_s_own_and_used_by_default() -> None:
    model = measured_step_model()
    assert "forcespace" in model.name and model.n_particles >= 500
    # steady-state counts at disp_max = 1e-3 lie within a factor 3 of LF_DEM's where both exist
    for phi, sigma in ((0.76, 1.0), (0.78, 10.0), (0.78, 100.0)):
        ratio = model.steps_per_strain(phi, sigma, 1e-3) / lfdem_steps_per_strain(phi, sigma, 1e-3)
        assert 1 / 3 < ratio < 3, (phi, sigma, ratio)
    paper = _load("paper")
    assert estimate_study(paper, RATES).step_model == model.name


def test_replicas_cost_their_equilibration_and_shorten_the_longest_chain() -> None:
    lfdem = lfdem_step_model()
    one = estimate_study(dataclasses.replace(_load("paper"), replicas=1), RATES, lfdem)
    four = estimate_study(dataclasses.replace(_load("paper"), replicas=4), RATES, lfdem)
    # 4 x 1.0 equilibration + 200 x 0.1 against 1.0 + 20 strain per point
    ratio = four.stage("simulate").core_hours / one.stage("simulate").core_hours
    assert ratio == pytest.approx(24.0 / 21.0, rel=1e-12)
    assert four.stage("simulate").tasks == 4 * one.stage("simulate").tasks
    # only the simulations of a point's chain shorten: 1.0 + 20 / 4 strain against 21
    for p1, p4 in zip(one.points, four.points, strict=True):
        assert max(p4.simulate) == pytest.approx(max(p1.simulate) * 6.0 / 21.0, rel=1e-9)
        rest1, rest4 = p1.chain_s - max(p1.simulate), p4.chain_s - max(p4.simulate)
        assert rest4 == pytest.approx(rest1, rel=1e-9)
    assert four.longest_chain_s < one.longest_chain_s
    assert four.wall_hours(64) >= four.total_core_hours / 64
    assert one.wall_hours(64) == pytest.approx(one.longest_chain_s / 3600)


def test_scheduled_wall_time_lies_between_its_bounds() -> None:
    est = estimate_study(_load("paper"), RATES, lfdem_step_model())
    # one core runs every task in turn; more cores never beat the bound
    assert est.wall_hours(1) == pytest.approx(est.total_core_hours, rel=1e-9)
    for cores in (2, 8, 64, 4096):
        assert est.wall_hours(cores) >= est.wall_bound_hours(cores) * (1 - 1e-12)
        assert est.wall_hours(cores) <= est.wall_hours(max(1, cores // 2)) * (1 + 1e-12)
    assert est.wall_hours(4096) == pytest.approx(est.longest_chain_s / 3600)


def test_the_longest_chain_first_shortens_the_schedule() -> None:
    from forcespace.estimate import PointTasks, scheduled_wall_s

    def point(priority: float, sim: float) -> PointTasks:
        return PointTasks(priority, (sim,), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    # on 2 cores, a long task left for last finishes at 2 + 10; started first, at 10
    grid_order = [point(0.0, 1.0), point(0.0, 1.0), point(0.0, 1.0), point(0.0, 1.0),
                  point(0.0, 10.0)]  # fmt: skip
    longest_first = [dataclasses.replace(p, priority=p.simulate[0]) for p in grid_order]
    assert scheduled_wall_s(grid_order, cores=2) == pytest.approx(12.0)
    assert scheduled_wall_s(longest_first, cores=2) == pytest.approx(10.0)
    with pytest.raises(ParameterError):
        scheduled_wall_s(grid_order, cores=0)


def test_vertex_rates_follow_the_two_measured_sizes() -> None:
    # without a large-N_v rate: N_v^2 from n_v_ref
    assert RATES.mc_sweep(3000) == pytest.approx(RATES.mc_sweep_s * 100.0)
    timed = dataclasses.replace(
        RATES, n_v_large=3000, mc_sweep_large_s=RATES.mc_sweep_s * 10.0**1.5,
        correlate_frame_large_s=RATES.correlate_frame_s * 10.0**0.75,
    )  # fmt: skip
    assert timed.mc_sweep(3000) == pytest.approx(RATES.mc_sweep_s * 10.0**1.5)
    assert timed.mc_sweep(1000) == pytest.approx(RATES.mc_sweep_s * (1000 / 300) ** 1.5)
    assert timed.correlate_frame(3000) == pytest.approx(RATES.correlate_frame_s * 10.0**0.75)
    paper = _load("paper")
    slow, fast = estimate_study(paper, RATES), estimate_study(paper, timed)
    assert fast.stage("mc").core_hours < slow.stage("mc").core_hours
    assert fast.stage("simulate").core_hours == pytest.approx(slow.stage("simulate").core_hours)


# Points measured to shear-jam or stall in forcespace's model (docs/studies.md, "Points
# that shear-jam"; benchmarks/steps_per_strain.py): no shipped study may hold them.
JAMMED = {(0.80, 100.0), (0.80, 50.0), (0.80, 20.0), (0.79, 100.0)}
# and at N = 500 in the workstation study's own run (its seed; another start flowed)
JAMMED_IN = {"paper": JAMMED, "workstation": JAMMED | {(0.79, 20.0)}}


@pytest.mark.parametrize("name", ["paper", "workstation"])
def test_shipped_studies_calibrate_at_a_grid_point_that_flows(name: str) -> None:
    """issue 17 item 7: the calibration and mu_c points are in the grid, and no point of
    the grid is one measured to jam (a jammed point fails its chain, and the final
    study-wide job of docs/cluster.md would never start)."""
    study = _load(name)
    grid = {(p.phi, p.sigma) for p in study.grid}
    assert not grid & JAMMED_IN[name]
    cal = study.params_for("calibrate")
    rheo = study.params_for("rheology")
    assert (cal.point_phi, cal.point_sigma) in grid or cal.mode == "fixed"
    assert (rheo.mu_c_phi, rheo.mu_c_sigma) in grid
    # the densest point at the grid's largest stress
    top = max(p.sigma for p in study.grid)
    assert rheo.mu_c_sigma == top
    assert rheo.mu_c_phi == max(p.phi for p in study.grid if p.sigma == top)


def test_the_workstation_study_is_the_papers_grid_at_n_500() -> None:
    ws = _load("workstation")
    sim = ws.params_for("simulate", ws.grid[0])
    assert sim.n_particles == 500 and ws.replicas == 1
    rows = {phi: sorted(p.sigma for p in ws.grid if p.phi == phi) for phi in (0.76, 0.77, 0.78)}
    assert all(r == [1, 2, 5, 10, 20, 50, 100] for r in rows.values())
    assert sorted(p.sigma for p in ws.grid if p.phi == 0.79) == [1, 2, 5, 10]
    assert len(ws.grid) == 25
