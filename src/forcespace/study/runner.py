"""Run a study: a graph of (stage, state point) tasks, cached by content key, resumable.

Each task is keyed by :func:`forcespace.study.keys.task_key` (the SHA-256 of the
canonical JSON of its stage, parameters, state point, upstream keys, seed and the
package's major version) and its result lives at
``<root>/results/<stage>/<key>.h5``. A task is *done* when that file exists and
is marked complete (results are written atomically, so a killed run leaves no
file that looks complete): a second run skips it, and a run killed halfway
resumes where it stopped (signac-style; STYLE.md principle 11).

Execution: in-process (``scheduler="serial"``), on a local Dask cluster
(``"local"``: ``LocalCluster(n_workers=cores, threads_per_worker=1)``, the default
when more than one task is to be computed), or on any ``dask.distributed``
scheduler whose address is given (e.g. ``"tcp://10.0.0.1:8786"``, a SLURM
cluster through dask-jobqueue; docs/cluster.md). Each task loads its upstream
results from files (so remote workers need only a shared file system), writes
its own result, and returns only its key. Results are written only there
(:func:`~forcespace.study.tasks.execute_task`).

Per-task seeds derive from the study seed and the state point's content key
(:func:`~forcespace.study.keys.derive_seed`, salted with the stage name), so adding
a point reseeds no other.

Damaged results: at the start of a run every existing result is read whole
(:func:`~forcespace.io.hdf5.verify_result`: its checksums, and the stage its
provenance names). One that fails (a flipped bit, a file of another stage copied
to the key's path) is not done: it is moved aside to ``<key>.h5.damaged``, named
through ``notify`` (the CLI prints it on stderr) and recomputed.

Concurrent runs: a task is computed under a lock of its own,
``<root>/locks/<stage>/<key>.lock`` (``filelock``; an OS lock, released when its
process dies), so two runs into one root (or several ``--point`` jobs) compute each
task once. A run that meets a task being computed by another *waits* for it,
saying through the task's progress line which process holds it, and then takes
its result instead of computing it again. Temporary files left by a killed writer
(``.*.tmp`` under ``results/``, ``failures/``, ``timings/``, ``scratch/``) are
removed by the next run, unless they are newer than that run's start or their
task's lock is held by a live process.

Layout: :mod:`~forcespace.study.plan` (stages, tasks, :func:`plan_study`),
:mod:`~forcespace.study.tasks` (executing one task, its lock, deadline and side files),
:mod:`~forcespace.study.executors` (in this process or on Dask) and this module, the
one loop over an executor that keeps the books of failures and progress. The public
names of the first two are importable from here as well.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

from forcespace.errors import ConvergenceError, DataFormatError, ParameterError
from forcespace.io.hdf5 import is_complete, load_result
from forcespace.progress import ProgressCallback
from forcespace.study.config import StatePoint, Study
from forcespace.study.executors import Executor, Tally, open_executor
from forcespace.study.plan import (
    Scope,
    Stage,
    Task,
    TaskContext,
    plan_study,
    result_path,
    study_tables,
)
from forcespace.study.tasks import (
    TaskDeadline,
    execute_task,
    failure_path,
    lock_path,
    move_damaged_results,
    remove_stale_temporaries,
    require_timeout,
    scratch_path,
    task_failures,
    task_lock,
    task_timings,
    timing_path,
    write_failure,
)

__all__ = [
    "FATAL_ERRORS",
    "Scope",
    "Stage",
    "StudyIncomplete",
    "StudyRun",
    "Task",
    "TaskContext",
    "TaskDeadline",
    "TaskRecord",
    "execute_task",
    "failure_path",
    "lock_path",
    "plan_study",
    "remove_stale_temporaries",
    "require_timeout",
    "result_path",
    "run_study",
    "scratch_path",
    "study_tables",
    "task_failures",
    "task_lock",
    "task_timings",
    "timing_path",
]

#: Errors that stop a run at once even with ``keep_going``: a damaged or malformed
#: input (an upstream result file) or an impossible setting is the study's problem,
#: not one task's, and the rest would meet it too.
FATAL_ERRORS: tuple[type[Exception], ...] = (DataFormatError, ParameterError)


class StudyIncomplete(ConvergenceError):
    """Some tasks failed; every task that did not need them ran and was saved.

    ``failures`` holds (task label, exception) of each failed task, ``blocked`` the
    labels of the tasks not run because an upstream task failed. The failures are
    also written to ``<root>/failures/<stage>/<key>.json`` (removed when the task
    later succeeds), which ``forcespace run STUDY --status`` lists.
    """

    def __init__(
        self, failures: Sequence[tuple[str, BaseException]], blocked: Sequence[str]
    ) -> None:
        self.failures = tuple(failures)
        self.blocked = tuple(blocked)
        shown = "; ".join(f"{label}: {exc}" for label, exc in self.failures[:3])
        more = f" (and {len(self.failures) - 3} more)" if len(self.failures) > 3 else ""
        super().__init__(
            f"{len(self.failures)} task(s) failed, {len(self.blocked)} downstream not run, "
            f"every other result saved: {shown}{more}"
        )


@dataclasses.dataclass(frozen=True)
class TaskRecord:
    """What happened to one task: ``status`` is ``"computed"`` or ``"skipped"``."""

    stage: str
    point: StatePoint | None
    key: str
    path: Path
    status: Literal["computed", "skipped"]
    replica: int | None = None


@dataclasses.dataclass(frozen=True)
class StudyRun:
    """The outcome of :func:`run_study`: one record per task, in plan order.

    ``damaged`` holds (path, reason) of each result found damaged and recomputed.
    """

    study: str
    root: Path
    scheduler: str
    records: tuple[TaskRecord, ...]
    damaged: tuple[tuple[Path, str], ...] = ()

    @property
    def computed(self) -> tuple[TaskRecord, ...]:
        """Tasks computed by this run."""
        return tuple(r for r in self.records if r.status == "computed")

    @property
    def skipped(self) -> tuple[TaskRecord, ...]:
        """Tasks whose complete result already existed."""
        return tuple(r for r in self.records if r.status == "skipped")

    def record(
        self, stage: str, point: StatePoint | None = None, replica: int | None = None
    ) -> TaskRecord:
        """The record of ``stage`` at ``point`` (``None`` for a study-wide stage).

        For a stage of scope ``"replica"``: replica ``replica`` (default: the first).
        """
        for rec in self.records:
            if rec.stage == stage and rec.point == point:
                if replica is None or rec.replica == replica:
                    return rec
        where = "" if point is None else f" at {point.label}"
        where += "" if replica is None else f" replica {replica}"
        raise ParameterError(f"no task {stage}{where} in study {self.study!r}")

    def load(self, stage: str, point: StatePoint | None = None, replica: int | None = None) -> Any:
        """Load the result of ``stage`` at ``point`` (and ``replica``) from its file."""
        return load_result(self.record(stage, point, replica).path)


def run_study(
    study: Study,
    stages: Sequence[Stage],
    root: str | Path,
    *,
    scheduler: str | None = None,
    progress: ProgressCallback | None = None,
    n_workers: int | None = None,
    point_index: int | None = None,
    priority: Mapping[StatePoint, float] | None = None,
    keep_going: bool = True,
    notify: Callable[[str], None] | None = None,
    task_timeout: float | None = None,
) -> StudyRun:
    """Run every task of ``study`` whose complete result is not yet under ``root``.

    ``scheduler``: ``"serial"`` (in this process), ``"local"`` (a local Dask
    cluster of ``n_workers`` single-threaded worker processes, default: the
    usable cores) or the address of a running ``dask.distributed`` scheduler;
    ``None`` picks ``"serial"`` for at most one task to compute and ``"local"``
    otherwise. ``progress(done, total, info)`` reports tasks done over all stages
    and points (``info`` gives the per-stage counts and the latest progress line of
    a running task, forwarded from Dask workers as throttled events). ``point_index``
    restricts the run to the per-point tasks of ``study.grid[point_index]`` (one
    array job per state point on a cluster; the study-wide stages then run in a
    final plain run). ``priority`` (Dask schedulers): every task of a state point
    gets its point's number (default 0; study-wide tasks 0), and among the tasks
    ready to run the highest goes first, so the points with the longest chains
    can start first (the pipeline's :func:`forcespace.estimate.point_priorities`).
    A failed task (e.g. a simulation that shear-jams) does not stop the others:
    with ``keep_going`` every task that does not need it still runs (except after
    :data:`FATAL_ERRORS`: a damaged input or an impossible setting), and
    :class:`StudyIncomplete` is raised at the end, naming the failures; without it
    the first failure is raised at once and the rest cancelled. ``task_timeout``
    [s]: each task's time limit (:class:`TaskDeadline`; ``None``: none), so that one
    stuck point cannot hold a worker for ever; a task past it fails like any other
    (:class:`~forcespace.errors.TaskTimeoutError`). Results already
    written stay valid for the next run, which retries what failed. ``notify(line)``
    receives one line per damaged result found, which is recomputed (module
    docstring); they are also in :attr:`StudyRun.damaged`.
    """
    started = time.time()
    require_timeout(task_timeout)
    tasks = _select_tasks(study, stages, root, point_index)
    remove_stale_temporaries(root, started)
    damaged = move_damaged_results(tasks)
    for _, reason in damaged:
        if notify is not None:
            notify(f"{reason}; recomputing it")
    done = {t.key for t in tasks if is_complete(t.path)}
    pending = [t for t in tasks if t.key not in done]
    _require_upstream(pending, tasks)
    if scheduler is None:
        scheduler = "serial" if len(pending) <= 1 else "local"
    if not isinstance(scheduler, str) or not scheduler:
        raise ParameterError(f"scheduler={scheduler!r} must be 'serial', 'local' or an address")
    tally = Tally(tasks, progress)
    for task in tasks:
        if task.key in done:
            tally.finish(task)
    errors: dict[str, BaseException] = {}  # key -> what the task raised
    if pending:
        # priorities rank the ready tasks of a Dask scheduler; in this process the
        # tasks run in plan order
        weights = {} if scheduler == "serial" else (priority or {})
        with open_executor(scheduler, tally, n_workers, len(pending)) as executor:
            errors = _run_tasks(pending, stages, executor, tally, weights, keep_going, task_timeout)
    _raise_failures(pending, errors)
    return StudyRun(
        study=study.name,
        root=Path(root).resolve(),
        scheduler=scheduler,
        records=_records(tasks, done),
        damaged=tuple(damaged),
    )


def _select_tasks(
    study: Study, stages: Sequence[Stage], root: str | Path, point_index: int | None
) -> tuple[Task, ...]:
    """The planned tasks, after each stage's ``check``; of one point with ``point_index``."""
    tasks = plan_study(study, stages, root)
    for stage in stages:
        if stage.check is not None:
            stage.check(study)
    if point_index is None:
        return tasks
    if isinstance(point_index, bool) or not isinstance(point_index, int):
        raise ParameterError(f"point_index must be an integer, got {point_index!r}")
    if not 0 <= point_index < len(study.grid):
        raise ParameterError(f"point_index={point_index} must lie in [0, {len(study.grid) - 1}]")
    return tuple(t for t in tasks if t.point == study.grid[point_index])


def _require_upstream(pending: Sequence[Task], tasks: Sequence[Task]) -> None:
    """Raise ParameterError if a pending task reads a result neither there nor planned."""
    planned = {t.key for t in tasks}
    for task in pending:
        for _, paths, _ in task.upstream:
            for path in paths:
                if path.stem not in planned and not is_complete(path):
                    raise ParameterError(
                        f"{task.label} needs {path.parent.name} results that this run does "
                        "not compute; run the whole study first"
                    )


def _records(tasks: Sequence[Task], done: set[str]) -> tuple[TaskRecord, ...]:
    """One record per task, in plan order: skipped if its key was ``done`` at the start."""
    return tuple(
        TaskRecord(
            stage=t.stage,
            point=t.point,
            key=t.key,
            path=t.path,
            status="skipped" if t.key in done else "computed",
            replica=t.replica,
        )
        for t in tasks
    )


def _run_tasks(
    pending: Sequence[Task],
    stages: Sequence[Stage],
    executor: Executor,
    tally: Tally,
    weights: Mapping[StatePoint, float],
    keep_going: bool,
    task_timeout: float | None,
) -> dict[str, BaseException]:
    """Run the pending tasks on ``executor``; return key -> error of each that failed.

    Tasks are submitted stage by stage (dependency order), each stage's highest
    ``weights`` first (study-wide tasks: 0), so tasks that start as they arrive
    start in priority order too; upstream jobs are their dependencies. A finished
    task counts in ``tally``; a failed one, with ``keep_going`` and unless it is in
    :data:`FATAL_ERRORS`, is recorded and its cause written at once (``--status``
    shows it while the rest runs), else it is raised and the rest cancelled. A task
    whose upstream failed fails with it and is recorded too, its cause not written
    (:func:`_raise_failures` tells them apart).
    """
    by_name = {s.name: s for s in stages}
    rank = {name: k for k, name in enumerate(by_name)}

    def weight(task: Task) -> float:
        return float(weights.get(task.point, 0.0))  # study-wide tasks (point None): 0

    jobs: dict[str, Any] = {}  # task key -> its job
    owner: dict[str, Task] = {}  # job key -> its task
    for task in sorted(pending, key=lambda t: (rank[t.stage], -weight(t))):
        deps = [jobs[k] for k in task.upstream_keys if k in jobs]
        call = functools.partial(
            execute_task, task, by_name[task.stage].compute, timeout_s=task_timeout
        )
        job = executor.submit(
            call, *deps, key=f"{task.stage}-{task.key}", label=task.label, priority=weight(task)
        )
        jobs[task.key] = job
        owner[job.key] = task
    errors: dict[str, BaseException] = {}
    try:
        for job in executor.as_completed(list(jobs.values())):
            task = owner[job.key]
            if job.status != "error" or not keep_going or isinstance(job.exception(), FATAL_ERRORS):
                job.result()  # re-raises the task's exception here
                tally.finish(task)
            else:
                errors[task.key] = job.exception()
                if not any(k in errors for k in task.upstream_keys):
                    write_failure(task, errors[task.key])
    except BaseException:
        executor.cancel(list(jobs.values()))
        raise
    return errors


def _raise_failures(pending: Sequence[Task], errors: Mapping[str, BaseException]) -> None:
    """Raise :class:`StudyIncomplete` if a task failed, naming those blocked by it.

    A blocked task (its upstream failed) has no failure file: an executor may
    report it before its cause, so one written for it is removed.
    """
    failures: list[tuple[str, BaseException]] = []
    blocked: list[str] = []
    for task in pending:
        if task.key not in errors:
            continue
        if any(k in errors for k in task.upstream_keys):  # not run, or failed with its cause
            failure_path(task).unlink(missing_ok=True)
            blocked.append(task.label)
        else:
            failures.append((task.label, errors[task.key]))
    if failures:
        raise StudyIncomplete(failures, blocked)
