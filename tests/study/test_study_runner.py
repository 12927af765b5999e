"""The runner on a toy stage graph: caching, resumption after SIGKILL, seeds, Dask."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from toy_study_stages import (
    JAMMING_STAGES,
    REPLICA_STAGES,
    TOY_REGISTRY,
    TOY_STAGES,
    Stage,
    ToySample,
    compute_fail,
)

from forcespace.errors import ConvergenceError, ParameterError
from forcespace.io.hdf5 import is_complete, load_result
from forcespace.study.config import StatePoint, study_from_mapping
from forcespace.study.runner import (
    StudyIncomplete,
    plan_study,
    run_study,
    task_failures,
    task_timings,
)

HERE = Path(__file__).parent


def make_study(points=((0.5, 1), (0.5, 10), (0.6, 10)), seed=11, n=8, replicas=None):
    data = {
        "name": "toy",
        "seed": seed,
        "grid": {"points": [list(p) for p in points]},
        "sample": {"n": n},
    }
    if replicas is not None:
        data["grid"]["replicas"] = replicas
    return study_from_mapping(data, registry=TOY_REGISTRY)


def assert_same_results(run_a, run_b) -> None:
    assert [r.key for r in run_a.records] == [r.key for r in run_b.records]
    for ra, rb in zip(run_a.records, run_b.records):
        a, b = load_result(ra.path), load_result(rb.path)
        field = "values" if isinstance(a, ToySample) else "means"
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_serial_run_computes_then_skips(tmp_path) -> None:
    study = make_study()
    calls = []
    run = run_study(
        study,
        TOY_STAGES,
        tmp_path,
        scheduler="serial",
        progress=lambda d, t, i: calls.append((d, t, i)),
    )
    assert len(run.records) == 3 + 3 + 1
    assert len(run.computed) == 7 and not run.skipped
    assert all(is_complete(r.path) for r in run.records)
    assert all(
        r.path == tmp_path.resolve() / "results" / r.stage / f"{r.key}.h5" for r in run.records
    )
    assert calls[-1][:2] == (7, 7)
    assert "sample 3/3 | square 3/3 | summary 1/1" in calls[-1][2]
    assert any("square[phi0.5_sigma1] 0/2 squaring" in c[2] for c in calls)

    # the physics of the toy graph: summary = mean of the squares of each point's sample
    point = study.grid[1]
    sample = run.load("sample", point)
    assert (sample.phi, sample.sigma) == (0.5, 10.0)
    assert sample.values.shape == (8,) and not sample.values.flags.writeable
    summary = run.load("summary")
    expected = [np.mean(run.load("sample", p).values ** 2) for p in study.grid]
    np.testing.assert_allclose(summary.means, expected, rtol=1e-15)
    # provenance written by the runner: stage, params, upstream keys, seed
    square = run.load("square", point)
    assert square.provenance.stage == "square"
    assert square.provenance.upstream == (run.record("sample", point).key,)
    assert summary.provenance.upstream == tuple(run.record("square", p).key for p in study.grid)
    assert '"n":8' in square.provenance.params

    # every computed task's time is a side file, outside the results
    timings = task_timings(tmp_path)
    assert sorted(t["key"] for t in timings) == sorted(r.key for r in run.records)
    assert all(t["wall_s"] >= 0 and t["cpu_s"] >= 0 for t in timings)
    assert {t["point"] for t in timings if t["stage"] == "sample"} == {p.label for p in study.grid}
    assert [t["point"] for t in timings if t["stage"] == "summary"] == [None]

    again = run_study(study, TOY_STAGES, tmp_path)  # default scheduler: nothing to do -> serial
    assert again.scheduler == "serial"
    assert not again.computed and len(again.skipped) == 7
    assert_same_results(run, again)
    assert task_timings(tmp_path) == timings  # skipped tasks keep their first timing


def test_changed_params_recompute_only_downstream(tmp_path) -> None:
    study = make_study()
    run_study(study, TOY_STAGES, tmp_path, scheduler="serial")
    data = {
        "grid": {"points": [[0.5, 1], [0.5, 10], [0.6, 10]]},
        "seed": 11,
        "name": "toy",
        "sample": {"n": 8},
        "summary": {"power": 2.0},
    }
    changed = study_from_mapping(data, registry=TOY_REGISTRY)
    run = run_study(changed, TOY_STAGES, tmp_path, scheduler="serial")
    assert [r.stage for r in run.computed] == ["summary"]


def test_adding_a_point_reseeds_no_other(tmp_path) -> None:
    small = plan_study(make_study(), TOY_STAGES, tmp_path)
    large = plan_study(
        make_study(points=((0.5, 1), (0.7, 3), (0.5, 10), (0.6, 10))), TOY_STAGES, tmp_path
    )
    by_point = {(t.stage, t.point): (t.key, t.seed) for t in large}
    for task in small:
        if task.point is not None:
            assert by_point[(task.stage, task.point)] == (task.key, task.seed)
    seeds = {t.seed for t in small if t.stage == "sample"}
    assert len(seeds) == 3
    other_seed = plan_study(make_study(seed=12), TOY_STAGES, tmp_path)
    assert {t.key for t in other_seed}.isdisjoint({t.key for t in small})


def test_failing_task_raises_and_keeps_finished_results(tmp_path) -> None:
    stages = (*TOY_STAGES[:1], Stage("broken", "sample", ("sample",), "point", compute_fail))
    with pytest.raises(ConvergenceError, match=r"toy failure at phi0\.5_sigma1"):
        run_study(make_study(), stages, tmp_path, scheduler="serial")
    assert len(list((tmp_path / "results" / "sample").glob("*.h5"))) == 3
    assert not (tmp_path / "results" / "broken").exists() or not list(
        (tmp_path / "results" / "broken").glob("*.h5")
    )


@pytest.mark.parametrize("scheduler", ["serial", "local"])
def test_a_failed_point_does_not_stop_the_others(tmp_path, monkeypatch, scheduler) -> None:
    if scheduler == "local":
        pytest.importorskip("distributed")
    study = make_study()  # points (0.5, 1), (0.5, 10), (0.6, 10): two of them "jam"
    with pytest.raises(StudyIncomplete, match=r"2 task\(s\) failed, 3 downstream not run") as info:
        run_study(study, JAMMING_STAGES, tmp_path, scheduler=scheduler, n_workers=2)
    assert sorted(label for label, _ in info.value.failures) == [
        "sample[phi0.5_sigma10]",
        "sample[phi0.6_sigma10]",
    ]
    assert sorted(info.value.blocked) == [
        "square[phi0.5_sigma10]",
        "square[phi0.6_sigma10]",
        "summary",
    ]
    assert "toy jam at phi0.5_sigma10" in str(info.value)
    # the healthy point went all the way; the failures are on record
    assert len(list((tmp_path / "results" / "square").glob("*.h5"))) == 1
    assert sorted(f["label"] for f in task_failures(tmp_path)) == [
        "sample[phi0.5_sigma10]",
        "sample[phi0.6_sigma10]",
    ]
    # fixed, the next run computes only what is missing and clears the record
    monkeypatch.setenv("FORCESPACE_TOY_FIXED", "1")
    again = run_study(study, JAMMING_STAGES, tmp_path, scheduler=scheduler, n_workers=2)
    assert len(again.computed) == 5 and len(again.skipped) == 2
    assert task_failures(tmp_path) == []


def test_fail_fast_raises_the_first_failure(tmp_path) -> None:
    with pytest.raises(ConvergenceError, match=r"toy jam at phi0\.5_sigma10") as info:
        run_study(make_study(), JAMMING_STAGES, tmp_path, scheduler="serial", keep_going=False)
    assert not isinstance(info.value, StudyIncomplete)
    assert not (tmp_path / "results" / "summary").exists()


def test_bad_graphs_are_rejected(tmp_path) -> None:
    study = make_study()
    with pytest.raises(ParameterError, match="upstream 'sample' must be a stage listed before"):
        run_study(study, TOY_STAGES[1:], tmp_path, scheduler="serial")
    with pytest.raises(ParameterError, match="defined twice"):
        plan_study(study, (*TOY_STAGES, TOY_STAGES[0]), tmp_path)
    with pytest.raises(ParameterError, match="scope='grid'"):
        Stage("x", "sample", (), "grid", compute_fail)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="no such stage table"):
        plan_study(study, (Stage("x", "nothere", (), "point", compute_fail),), tmp_path)
    with pytest.raises(ParameterError, match="scheduler=''"):
        run_study(study, TOY_STAGES, tmp_path, scheduler="")


KILLED_RUN = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {here!r})
    from test_study_runner import make_study
    from toy_study_stages import TOY_STAGES
    from forcespace.study.runner import run_study
    run_study(make_study(points={points!r}), TOY_STAGES, {root!r}, scheduler="serial")
    """
)


def test_killed_run_resumes_to_identical_results(tmp_path) -> None:
    points = tuple((0.5, float(s)) for s in range(1, 9))
    root = tmp_path / "killed"
    script = KILLED_RUN.format(here=str(HERE), points=points, root=str(root))
    env = {**os.environ, "FORCESPACE_TOY_DELAY": "0.25"}
    proc = subprocess.Popen([sys.executable, "-c", script], env=env)
    square_dir = root / "results" / "square"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if square_dir.is_dir() and len(list(square_dir.glob("*.h5"))) >= 2:
                break
            assert proc.poll() is None, "the slow run ended before it could be killed"
            time.sleep(0.02)
        else:
            pytest.fail("the slow run made no progress in 60 s")
        assert proc.poll() is None
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    finished = len(list(square_dir.glob("*.h5")))
    assert 2 <= finished < len(points)

    resumed = run_study(make_study(points=points), TOY_STAGES, root, scheduler="serial")
    assert len(resumed.skipped) >= len(points) + finished
    assert {r.stage for r in resumed.computed} >= {"square", "summary"}
    fresh = run_study(make_study(points=points), TOY_STAGES, tmp_path / "fresh", scheduler="serial")
    assert len(fresh.computed) == len(fresh.records)
    assert_same_results(resumed, fresh)


def test_local_dask_cluster_matches_serial(tmp_path) -> None:
    pytest.importorskip("distributed")
    study = make_study()
    serial = run_study(study, TOY_STAGES, tmp_path / "serial", scheduler="serial")
    calls = []
    dask_run = run_study(
        study,
        TOY_STAGES,
        tmp_path / "dask",
        scheduler="local",
        n_workers=2,
        progress=lambda d, t, i: calls.append((d, t)),
    )
    assert dask_run.scheduler == "local"
    assert len(dask_run.computed) == 7
    assert calls[-1] == (7, 7)
    assert_same_results(serial, dask_run)
    # a partial cache: only the summary is left to do, so the default runs it in-process
    dask_run.record("summary").path.unlink()
    rest = run_study(study, TOY_STAGES, tmp_path / "dask")
    assert rest.scheduler == "serial" and [r.stage for r in rest.computed] == ["summary"]


def test_dask_runs_the_highest_priority_point_first(tmp_path) -> None:
    pytest.importorskip("distributed")
    study = make_study()
    low, mid, high = study.grid[1], study.grid[0], study.grid[2]
    run = run_study(
        study, TOY_STAGES, tmp_path, scheduler="local", n_workers=1,
        priority={low: 1.0, mid: 5.0, high: 100.0},
    )  # fmt: skip
    done = {  # when each point's sample result was written (one worker: one at a time)
        r.point: r.path.stat().st_mtime_ns for r in run.records if r.stage == "sample"
    }
    # the first submitted task may start before the rest arrive; after it, priority rules
    assert done[high] < done[low]
    assert done[mid] < done[low]


def test_state_point_label() -> None:
    assert StatePoint(0.78, 10).label == "phi0.78_sigma10"


def test_scheduler_address_runs_and_propagates_failures(tmp_path) -> None:
    distributed = pytest.importorskip("distributed")
    study = make_study()
    serial = run_study(study, TOY_STAGES, tmp_path / "serial", scheduler="serial")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        remote = run_study(
            study, TOY_STAGES, tmp_path / "remote", scheduler=cluster.scheduler_address
        )
        assert remote.scheduler == cluster.scheduler_address
        assert_same_results(serial, remote)
        broken = (*TOY_STAGES[:1], Stage("broken", "sample", ("sample",), "point", compute_fail))
        with pytest.raises(ConvergenceError, match="toy failure"):
            run_study(study, broken, tmp_path / "remote", scheduler=cluster.scheduler_address)
    assert not list((tmp_path / "remote" / "results").glob("broken/*.h5"))


def test_one_replica_keeps_the_per_point_keys(tmp_path) -> None:
    per_point = plan_study(make_study(), TOY_STAGES, tmp_path)
    one = plan_study(make_study(replicas=1), REPLICA_STAGES, tmp_path)
    keys = [(t.key, t.seed) for t in per_point if t.stage == "sample"]
    assert [(t.key, t.seed) for t in one if t.stage == "sample"] == keys
    assert next(t.label for t in one if t.stage == "sample") == "sample[phi0.5_sigma1]"


def test_replicas_run_apart_and_are_pooled_in_order(tmp_path) -> None:
    study = make_study(replicas=3)
    run = run_study(study, REPLICA_STAGES, tmp_path, scheduler="serial")
    samples = [r for r in run.records if r.stage == "sample"]
    assert len(samples) == 9 and len(run.records) == 9 + 3 + 1 + 1
    assert [r.replica for r in samples] == [0, 1, 2] * 3
    tasks = plan_study(study, REPLICA_STAGES, tmp_path)
    assert tasks[1].label == "sample[phi0.5_sigma1#1]"
    assert len({t.seed for t in tasks if t.stage == "sample"}) == 9  # independent draws
    point = study.grid[1]
    replica_values = [run.load("sample", point, r).values for r in range(3)]
    assert not np.array_equal(replica_values[0], replica_values[1])
    np.testing.assert_array_equal(run.load("pool", point).values, np.concatenate(replica_values))
    every = run.load("every").means  # points in grid order, each point's replicas together
    expected = [np.mean(run.load("sample", p, r).values) for p in study.grid for r in range(3)]
    np.testing.assert_allclose(every, expected, rtol=1e-15)
    assert run.load("sample", point).values.tobytes() == replica_values[0].tobytes()
    with pytest.raises(ParameterError, match="replica 3"):
        run.record("sample", point, 3)
    # more replicas: new keys, nothing reused by mistake
    more = plan_study(make_study(replicas=4), REPLICA_STAGES, tmp_path)
    assert not {t.key for t in more} & {r.key for r in run.records}
    again = run_study(study, REPLICA_STAGES, tmp_path)
    assert not again.computed


def test_replicas_on_a_local_dask_cluster_match_serial(tmp_path) -> None:
    pytest.importorskip("distributed")
    study = make_study(replicas=2)
    serial = run_study(study, REPLICA_STAGES, tmp_path / "serial", scheduler="serial")
    dask_run = run_study(study, REPLICA_STAGES, tmp_path / "dask", scheduler="local", n_workers=2)
    assert_same_results(serial, dask_run)


@pytest.mark.parametrize("value", [0, -1, 1.5, True, "2"])
def test_bad_replica_counts_are_refused(value) -> None:
    with pytest.raises(ParameterError, match=r"grid\.replicas"):
        make_study(replicas=value)


def test_dask_workers_forward_each_task_s_own_progress(tmp_path, monkeypatch) -> None:
    pytest.importorskip("distributed")
    monkeypatch.setenv("FORCESPACE_TOY_DELAY", "1.0")  # the task outlives its first event
    lines: list[str] = []
    run_study(
        make_study(), TOY_STAGES, tmp_path, scheduler="local", n_workers=2,
        progress=lambda d, t, info: lines.append(info),
    )  # fmt: skip
    inner = [line for line in lines if "square[" in line]
    assert any("0/2 squaring" in line for line in inner), lines
    assert lines[-1] == "sample 3/3 | square 3/3 | summary 1/1"  # nothing left running
