"""Numerical faults stop cleanly (issue 14): shear jams, overlaps, stuck tasks; and the
smaller ones: folded tilings, frame selection by strain, joint sign repair, fit bounds.

The jam detector is tested on synthetic strain histories (its two criteria, and the
recovering stalls and slow steady flows it must let through), then on real runs that
jam: a small dense packing under a high stress ends with ShearJammedError within a
bounded wall time. The runner's per-task time limit is tested on toy stages.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import pytest

from forcespace.errors import (
    ContactOverlapError,
    ConvergenceError,
    ParameterError,
    ShearJammedError,
    TaskTimeoutError,
)
from forcespace.params import Params
from forcespace.progress import report
from forcespace.results import Provenance, Result
from forcespace.study.config import study_from_mapping
from forcespace.study.runner import (
    Stage,
    StudyIncomplete,
    TaskContext,
    TaskDeadline,
    run_study,
    task_failures,
)
from forcespace.suspension.faults import FlowWatch, check_overlap, suggested_kn
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.run import simulate

# --------------------------------------------------------------------------- jam detector


def _feed(watch: FlowWatch, strains, times, step0: int = 0, every: int = 1) -> FlowWatch:
    for k, (g, t) in enumerate(zip(strains, times)):
        watch = watch.update(float(g), float(t), step0 + (k + 1) * every)
    return watch


def test_steady_flow_sets_marks_and_never_jams() -> None:
    t = np.linspace(0.0, 20.0, 20_001)[1:]
    watch = _feed(FlowWatch.start(0.0, 0.0, 0, rate=0.1), 0.1 * t, t)
    assert watch.strain_mark == pytest.approx(2.0, abs=0.011)
    assert watch.rate_ref == pytest.approx(0.1, rel=0.01)


@pytest.mark.parametrize("rate", [1e-6, 1e-3, 1.0])
def test_a_very_viscous_steady_flow_is_not_a_jam(rate: float) -> None:
    """Relative criterion: a constant rate, however small, never trips it."""
    t = np.linspace(0.0, 3.0 / rate, 30_001)[1:]
    _feed(FlowWatch.start(0.0, 0.0, 0, rate=rate), rate * t, t)


@pytest.mark.parametrize("time_scale", [1.0, 1e3])
def test_a_flow_that_stops_jams_whatever_its_time_scale(time_scale: float) -> None:
    """Flow at rate 1 up to strain 0.5, then the strain stops: jammed once the run, at its
    mean rate, would have sheared one strain unit (and the same on a 1000x slower clock)."""
    t1 = np.linspace(0.0, 0.5, 501)[1:]
    t2 = 0.5 + np.linspace(0.0, 2.0, 2001)[1:]
    strain = np.concatenate([t1, np.full(t2.size, 0.5)])
    times = np.concatenate([t1, t2]) * time_scale
    with pytest.raises(ShearJammedError, match=r"shear jammed at strain 0\.5000") as info:
        _feed(FlowWatch.start(0.0, 0.0, 0, rate=1.0 / time_scale), strain, times)
    assert "would have sheared 1" in str(info.value)
    jam_time = float(str(info.value).split("t = ")[1].split(")")[0])
    assert jam_time == pytest.approx(1.5 * time_scale, rel=0.01)  # mark at t = 0.5, +1/rate


def test_a_stall_that_recovers_is_not_a_jam() -> None:
    """Seen at (0.80, 100), N = 40, seed 0: no net strain for about 0.3 expected strain
    units (strain 0.958 -> 0.956 -> 0.958 over t = 6.1 -> 8.2), then flowing again."""
    t1 = np.linspace(0.0, 6.0, 6001)[1:]
    g1 = 0.16 * t1
    t2 = 6.0 + np.linspace(0.0, 2.1, 2101)[1:]
    g2 = g1[-1] - 0.002 * np.sin(np.pi * (t2 - 6.0) / 2.1)
    t3 = t2[-1] + np.linspace(0.0, 2.0, 2001)[1:]
    g3 = g2[-1] + 0.16 * (t3 - t2[-1])
    _feed(
        FlowWatch.start(0.0, 0.0, 0, rate=2.3),
        np.concatenate([g1, g2, g3]),
        np.concatenate([t1, t2, t3]),
    )


def test_backward_drift_jams_by_the_net_strain_window() -> None:
    """The issue's case: the strain falls by about 1.3e-6 per 20,000 steps while the
    simulated time barely moves; the old |change| < 1e-6 test let it run for ever."""
    watch = FlowWatch.start(0.3, 10.0, 100_000, rate=0.0)
    steps = np.arange(1, 45_001)
    strain = 0.3 - 1.3e-6 * steps / 20_000
    times = 10.0 + 1e-9 * steps
    with pytest.raises(
        ShearJammedError, match=r"net strain over the last 20000 steps was -1.3e-06"
    ):
        for s, g, t in zip(steps, strain, times):
            watch = watch.update(float(g), float(t), 100_000 + int(s))


def test_a_single_long_step_is_not_enough() -> None:
    """An implicit-spring step can grow by orders of magnitude as a packing stops: the
    stall must also last ``min_steps`` steps."""
    watch = FlowWatch.start(0.1, 0.1, 100, rate=1.0)
    watch = watch.update(0.1001, 100.0, 101)  # one huge step
    with pytest.raises(ShearJammedError):
        _feed(watch, np.full(300, 0.1001), 100.0 + np.arange(300), step0=101)


#: forcespace's lubrication choices before LF_DEM's became the defaults (docs/lfdem.md)
FORMER_LUBRICATION = {"lubrication_stress": "dipole", "lubrication_distance": "centre"}


def test_simulate_jams_dense_packing_under_high_stress() -> None:
    """N = 40 at phi = 0.82 under sigma = 1000 stops flowing near strain 0.11 (implicit
    springs: the step grows as the packing stops): a ShearJammedError, in seconds."""
    params = SuspensionParams(
        n_particles=40, phi=0.82, sigma=1000.0, disp_max=0.02, equilibration_strain=1.0,
        n_snapshots=1, solver="qdldl", springs="implicit", seed=0,
    )  # fmt: skip
    start = time.monotonic()
    with pytest.raises(ShearJammedError, match=r"shear jammed at strain 0\.1"):
        simulate(params)
    assert time.monotonic() - start < 60.0


@pytest.mark.slow
def test_simulate_jams_with_explicit_springs() -> None:
    """The same packing with LF_DEM's explicit springs: jammed at strain 0.148 after
    about 13,000 steps (30-50 s on a loaded 2-core machine). The detector is what is
    tested, on a trajectory known to jam, so the run keeps forcespace's former
    lubrication choices (with LF_DEM's, the defaults since 2026-12-17, it jams at 0.144)."""
    params = SuspensionParams(
        n_particles=40, phi=0.82, sigma=1000.0, disp_max=0.02, equilibration_strain=1.0,
        n_snapshots=1, solver="qdldl", seed=0, **FORMER_LUBRICATION,
    )  # fmt: skip
    start = time.monotonic()
    with pytest.raises(ShearJammedError, match=r"shear jammed at strain 0\.148"):
        simulate(params)
    assert time.monotonic() - start < 300.0


@pytest.mark.slow
def test_simulate_jams_at_the_issue_point() -> None:
    """(0.80, 100), N = 40, seed 1: flows to strain 0.46, then creeps at about 1e-2 of its
    mean rate; ends with ShearJammedError (about 90,000 steps, a few minutes). With
    forcespace's former lubrication choices, as this trajectory was found: with LF_DEM's
    (the defaults since 2026-12-17) the same start flows through the whole strain."""
    params = SuspensionParams(
        n_particles=40, phi=0.8, sigma=100.0, disp_max=0.02, equilibration_strain=1.0,
        n_snapshots=1, record_interval=20, solver="qdldl", seed=1, **FORMER_LUBRICATION,
    )  # fmt: skip
    with pytest.raises(ShearJammedError, match=r"shear jammed at strain 0\.4"):
        simulate(params)


# --------------------------------------------------------------------------- overlaps


def test_overlap_error_names_kn_and_suggests_a_value() -> None:
    with pytest.raises(ContactOverlapError, match=r"kn=2000 F0/a .* raise kn to about 3.5e\+04"):
        check_overlap(0.52, max_overlap=0.03, kn=2000.0, strain=0.2)
    check_overlap(0.149, max_overlap=0.03, kn=2000.0, strain=0.2)  # below 5 x: no error
    with pytest.raises(ContactOverlapError, match="raise kn or lower disp_max"):
        check_overlap(math.nan, max_overlap=0.03, kn=2000.0, strain=0.2)
    with pytest.raises(ContactOverlapError):  # the threshold is a parameter
        check_overlap(0.1, max_overlap=0.03, kn=2000.0, strain=0.2, factor=3.0)


def test_suggested_kn_scales_with_the_overlap() -> None:
    assert suggested_kn(10_000.0, overlap=1.035, target=0.03) == pytest.approx(345_000, rel=0.02)
    assert suggested_kn(1000.0, overlap=0.06, target=0.03) == 2000.0


@pytest.mark.filterwarnings("ignore:largest overlap")
def test_simulate_with_soft_contacts_stops_with_the_overlap_error() -> None:
    """kn = 0.05 F0/a under sigma = 100: overlaps pass 5 x max_overlap = 0.15 a."""
    params = SuspensionParams(
        n_particles=40, phi=0.8, sigma=100.0, kn=0.05, disp_max=0.02,
        equilibration_strain=0.1, n_snapshots=1, solver="qdldl", seed=3,
    )  # fmt: skip
    with pytest.raises(ContactOverlapError, match=r"kn=0.05 F0/a is far too small; raise kn"):
        simulate(params)
    # the factor is a parameter: with a very loose one the same run only warns
    with pytest.warns(RuntimeWarning, match="increase kn"):
        traj = simulate(params, overlap_error_factor=1e6)
    assert not traj.overlap_ok


# --------------------------------------------------------------------------- task time limit


@dataclasses.dataclass(frozen=True)
class ToyParams(Params):
    phi: float = 0.5
    sigma: float = 1.0


@dataclasses.dataclass(frozen=True)
class ToyValue(Result):
    value: float
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def compute_stuck_at_sigma10(ctx: TaskContext) -> ToyValue:
    """Returns at once, except at sigma = 10, where it reports progress for 30 s."""
    if ctx.point.sigma == 10:
        end = time.monotonic() + 30.0
        k = 0
        while time.monotonic() < end:
            k += 1
            report(ctx.progress, k, 10**9, "stuck")
            time.sleep(0.01)
    return ToyValue(value=ctx.point.phi * ctx.point.sigma)


def compute_after(ctx: TaskContext) -> ToyValue:
    return ToyValue(value=2.0 * ctx.upstream["stuck"].value)


TIMEOUT_STAGES = (
    Stage("stuck", "toy", (), "point", compute_stuck_at_sigma10),
    Stage("after", "toy", ("stuck",), "point", compute_after),
)


def _study():
    data = {
        "name": "timeouts",
        "seed": 3,
        "grid": {"points": [[0.5, 1], [0.5, 10], [0.6, 1]]},
        "toy": {},
    }
    return study_from_mapping(data, registry={"toy": ToyParams})


@pytest.mark.parametrize("scheduler", ["serial", "local"])
def test_a_stuck_task_times_out_and_the_others_go_on(tmp_path: Path, scheduler: str) -> None:
    if scheduler == "local":
        pytest.importorskip("distributed")
    start = time.monotonic()
    with pytest.raises(StudyIncomplete, match=r"1 task\(s\) failed, 1 downstream not run") as info:
        run_study(
            _study(), TIMEOUT_STAGES, tmp_path, scheduler=scheduler, n_workers=2, task_timeout=0.5
        )
    if scheduler == "serial":  # (a local cluster takes 10-30 s to start on a loaded machine)
        assert time.monotonic() - start < 20.0  # the stuck task alone would take 30 s
    ((label, exc),) = info.value.failures
    assert label == "stuck[phi0.5_sigma10]"
    assert isinstance(exc, TaskTimeoutError) and "time limit of 0.5 s" in str(exc)
    assert info.value.blocked == ("after[phi0.5_sigma10]",)
    # the other points are complete; the timed-out one is a recorded failure, not a result
    assert len(list((tmp_path / "results" / "after").glob("*.h5"))) == 2
    assert len(list((tmp_path / "results" / "stuck").glob("*.h5"))) == 2
    (failure,) = task_failures(tmp_path)
    assert failure["error"] == "TaskTimeoutError" and failure["label"] == label


def test_without_a_limit_a_quick_study_is_unchanged(tmp_path: Path) -> None:
    stages = (Stage("stuck", "toy", (), "point", compute_after_nothing),)
    run = run_study(_study(), stages, tmp_path, scheduler="serial", task_timeout=60.0)
    assert len(run.computed) == 3


def compute_after_nothing(ctx: TaskContext) -> ToyValue:
    report(ctx.progress, 1, 1, "done")
    return ToyValue(value=1.0)


@pytest.mark.parametrize("bad", [0, -1.0, math.inf, math.nan, "10", True])
def test_task_timeout_must_be_a_positive_number(tmp_path: Path, bad: object) -> None:
    with pytest.raises(ParameterError, match="task_timeout="):
        run_study(_study(), TIMEOUT_STAGES, tmp_path, scheduler="serial", task_timeout=bad)
    assert not (tmp_path / "results").exists()


def test_deadline_forwards_progress_until_it_passes() -> None:
    seen = []
    deadline = TaskDeadline(lambda d, t, i="": seen.append((d, t, i)), 0.2)
    deadline(1, 3, "a")
    assert seen == [(1, 3, "a")]
    time.sleep(0.25)
    with pytest.raises(TaskTimeoutError, match=r"^over the task time limit of 0.2 s at 2/3 \(b\)"):
        deadline(2, 3, "b")
    assert issubclass(TaskTimeoutError, ConvergenceError)  # a failed task, not a fatal error


def test_cli_run_takes_task_timeout() -> None:
    from forcespace.commands import run as run_command

    parser = argparse.ArgumentParser()
    run_command.add_arguments(parser)
    args = parser.parse_args(["study.toml", "--task-timeout", "3600"])
    assert args.task_timeout == 3600.0
    assert parser.parse_args(["study.toml"]).task_timeout is None


# --------------------------------------------------------------------------- tilings


@pytest.fixture(scope="module")
def start_trajectory(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A random-start run at sigma = 10 with frames at strain 0 and 0.02."""
    params = SuspensionParams(
        n_particles=40, phi=0.76, sigma=10.0, disp_max=0.02, equilibration_strain=0.0,
        n_snapshots=2, snapshot_strain_interval=0.02, record_interval=5, solver="qdldl",
        seed=2,
    )  # fmt: skip
    path = tmp_path_factory.mktemp("traj") / "trajectory.h5"
    simulate(params).save(path)
    return path


def _tile_args(*argv: str) -> argparse.Namespace:
    from forcespace.commands import tile

    parser = argparse.ArgumentParser()
    tile.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_a_strain0_random_start_tiling_is_folded(start_trajectory: Path) -> None:
    from forcespace.suspension.run import Trajectory
    from forcespace.tiling.build import build_tiling

    first = Trajectory.load(start_trajectory).snapshots[0]
    assert first.strain == 0.0
    tiling = build_tiling(first)
    assert tiling.folded
    assert np.linalg.det(tiling.sigma_tilde) < 0 < tiling.area


def test_tile_flags_folded_frames_and_selects_by_strain(
    start_trajectory: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import csv

    from forcespace.commands import tile

    out = tmp_path / "all"
    assert tile.run(_tile_args(str(start_trajectory), "-o", str(out), "--no-progress")) == 0
    line = capsys.readouterr().out
    assert "tiled 2 frames" in line and "folded frame(s) (det sigma~ < 0" in line
    assert "folded frame(s) (det sigma~ < 0, try --strain-min): 0" in line
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert rows[0]["folded"] == "True"
    out2 = tmp_path / "late"
    args = _tile_args(
        str(start_trajectory), "-o", str(out2), "--no-progress", "--strain-min", "0.01"
    )
    assert tile.run(args) == 0
    line = capsys.readouterr().out
    assert "tiled 1 frames" in line and "1 frames below strain 0.01 skipped" in line
    (row,) = list(csv.DictReader((out2 / "summary.csv").open()))
    assert float(row["strain"]) >= 0.01


def test_tile_strain_min_past_every_frame_is_an_error(
    start_trajectory: Path, tmp_path: Path
) -> None:
    from forcespace.commands import tile

    args = _tile_args(str(start_trajectory), "-o", str(tmp_path / "x"), "--strain-min", "5")
    with pytest.raises(ParameterError, match=r"--strain-min=5.0: no frame at or above it"):
        tile.run(args)
    assert not (tmp_path / "x" / "summary.csv").exists()


def test_two_attractive_contacts_on_one_grain_are_flipped_jointly() -> None:
    """Grain 0 touches 1 (along x) and 2 (along y), both contacts attractive but stored
    repulsive: neither single flip cuts the mismatch tenfold, the joint flip removes it."""
    from forcespace.io.lfdem import _repair_signs

    tail, head = np.array([0, 0, 3]), np.array([1, 2, 4])
    fcn = np.array([1.0, 1.0, 0.5])
    nrm = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    mismatch = np.zeros((5, 2))
    for e in (0, 1):  # the drag mismatch of a wrong sign: +2 F n at the tail, -2 F n at the head
        mismatch[tail[e]] += 2 * fcn[e] * nrm[e]
        mismatch[head[e]] -= 2 * fcn[e] * nrm[e]
    sign, n_flip = _repair_signs(tail, head, fcn, nrm, mismatch, np.array([0, 1, 2]))
    assert n_flip == 2 and list(sign) == [-1.0, -1.0, 1.0]
    np.testing.assert_allclose(mismatch, 0.0, atol=1e-12)


def test_tile_lfdem_prints_the_worst_mismatch_left() -> None:
    from sample_paths import LFDEM_INT, LFDEM_PAR

    if not LFDEM_PAR.exists():
        pytest.skip("LF_DEM sample not available")
    from forcespace.io.lfdem import load_lfdem

    run = load_lfdem(LFDEM_PAR, LFDEM_INT)
    worst = max(run.drag_error_max)
    assert math.isfinite(worst)
    from forcespace.commands.tile import _snapshots

    args = _tile_args("--lfdem", str(LFDEM_PAR), str(LFDEM_INT), "-o", "unused")
    snaps, note = _snapshots(args)
    assert len(snaps) == 3 and f"worst drag mismatch left {worst:.3g} rms|d|" in note


# --------------------------------------------------------------------------- clustering fit


def test_a_fit_on_its_bound_is_not_converged() -> None:
    """No peak at all (g2 = 1 with a dip at h = 0): the best C is its bound 0."""
    from forcespace.correlation.clustering import fit_clustering

    edges = np.linspace(0.0, 0.5, 51)
    mid = 0.5 * (edges[1:] + edges[:-1])
    g2 = 1.0 - 0.2 * np.exp(-((mid / 0.05) ** 2))
    fit = fit_clustering(edges, g2, np.full(mid.size, 0.01), 0.5)
    assert not fit.converged
    assert "on its bound: C = " in fit.message


def test_an_interior_fit_still_converges() -> None:
    from forcespace.correlation.clustering import fit_clustering, g2_model_annulus

    edges = np.linspace(0.0, 0.5, 101)
    truth = g2_model_annulus(edges[:-1], edges[1:], 5.17576, 0.438877, 43.8752)
    fit = fit_clustering(edges, truth, np.full(truth.size, 0.05), 0.5)
    assert fit.converged and fit.message == ""
