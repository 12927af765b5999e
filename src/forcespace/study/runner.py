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
its own result, and returns only its key. Results are written only here.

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
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import json
import math
import os
import platform
import shutil
import socket
import threading
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from forcespace.errors import ConvergenceError, DataFormatError, ParameterError, TaskTimeoutError
from forcespace.io.hdf5 import is_complete, load_result, save_result, verify_result
from forcespace.params import Params
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result
from forcespace.study.config import StatePoint, Study
from forcespace.study.keys import content_key, derive_seed, task_key

Scope = Literal["point", "replica", "study"]


@dataclasses.dataclass(frozen=True)
class TaskContext:
    """Everything one task's ``compute`` may use.

    ``upstream`` maps each upstream stage name to its result; for a study-wide
    task consuming a per-point stage it is the tuple of results in grid order.
    ``seed`` is the task's derived seed (use :meth:`rng`), ``key`` its content key.
    ``scratch`` is a folder private to the task (``<root>/scratch/<stage>/<key>``) for
    checkpoints of long computations: it survives a crash, so a resumed task can pick
    up where it stopped, and it is removed once the task's result is saved.
    ``replica`` is this task's replica index in ``[0, n_replicas)`` for a stage of
    scope ``"replica"`` (``None`` otherwise). ``upstream_paths`` maps each upstream
    stage name to the files its results were loaded from (to name them in errors).
    """

    stage: str
    params: Params
    point: StatePoint | None
    upstream: dict[str, Result | tuple[Result, ...]]
    seed: int
    key: str
    progress: ProgressCallback | None = None
    scratch: Path | None = None
    replica: int | None = None
    n_replicas: int = 1
    upstream_paths: dict[str, tuple[Path, ...]] = dataclasses.field(default_factory=dict)

    def rng(self) -> np.random.Generator:
        """A fresh ``numpy.random.Generator`` seeded with :attr:`seed`."""
        return np.random.default_rng(self.seed)


@dataclasses.dataclass(frozen=True)
class Stage:
    """One stage of a pipeline.

    ``name`` is also the ``results/`` subfolder; ``params_key`` the study table
    holding its parameters; ``upstream`` the stages whose results it consumes;
    ``scope`` is ``"point"`` (once per state point), ``"replica"`` (once per replica
    of each state point, :attr:`~forcespace.study.config.Study.replicas`) or
    ``"study"`` (once over the grid). A consumer gets one result from a stage of its
    own or a coarser scope, and the tuple of results of a finer one (replicas in
    order; for a study-wide consumer, points in grid order, each point's replicas
    together); ``compute`` a pure function ``TaskContext -> Result``, importable at
    module level (Dask pickles it by reference). ``version`` enters the task key:
    bump it (e.g. with the result's ``SCHEMA_VERSION``) to invalidate cached results.
    ``check(study)``, if given, runs before any task and raises
    :class:`~forcespace.errors.ParameterError` for a study this stage cannot serve (a
    grid too small for a flow diagram), so it fails at once, not hours later.
    ``params`` is the :class:`~forcespace.params.Params` class of table ``params_key``
    (:func:`study_tables` collects them for :func:`~forcespace.study.config.load_study`);
    ``None`` for a stage that reads a table another stage of the pipeline declares.
    """

    name: str
    params_key: str
    upstream: tuple[str, ...]
    scope: Scope
    compute: Callable[[TaskContext], Result]
    version: int = 1
    check: Callable[[Study], None] | None = None  # raises ParameterError before any task runs
    params: type[Params] | None = None

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name or self.name.startswith("."):
            raise ParameterError(f"stage name {self.name!r} must be a plain folder name")
        if self.scope not in ("point", "replica", "study"):
            raise ParameterError(
                f"stage {self.name}: scope={self.scope!r} must be 'point', 'replica' or 'study'"
            )
        if not callable(self.compute):
            raise ParameterError(f"stage {self.name}: compute must be callable")
        if self.params is not None and not (
            isinstance(self.params, type) and issubclass(self.params, Params)
        ):
            raise ParameterError(f"stage {self.name}: params must be a Params subclass")
        object.__setattr__(self, "upstream", tuple(self.upstream))


def study_tables(stages: Sequence[Stage]) -> Mapping[str, type[Params]]:
    """Study table -> parameter class, as the stages declare them (for ``load_study``).

    A table that two stages declare must have one class (the pipeline's
    ``paper_route`` and ``freeenergy`` have two tables of one class, which is fine).

    >>> from forcespace.study.pipeline import PIPELINE
    >>> study_tables(PIPELINE)["tile"].__name__
    'TilingParams'
    """
    tables: dict[str, type[Params]] = {}
    for stage in stages:
        if stage.params is None:
            continue
        known = tables.setdefault(stage.params_key, stage.params)
        if known is not stage.params:
            raise ParameterError(
                f"stage {stage.name}: table [{stage.params_key}] is declared as "
                f"{known.__name__} and as {stage.params.__name__}"
            )
    return MappingProxyType(tables)


@dataclasses.dataclass(frozen=True)
class Task:
    """One planned task: what to compute, where its result goes, what it reads.

    ``upstream`` holds, per upstream stage, ``(name, paths, many)``: the result
    files to load and whether they are passed as a tuple (a consumer of a stage of
    finer scope). ``replica`` is set for a stage of scope ``"replica"``.
    """

    stage: str
    point: StatePoint | None
    key: str
    path: Path
    seed: int
    params: Params
    upstream: tuple[tuple[str, tuple[Path, ...], bool], ...]
    upstream_keys: tuple[str, ...]
    replica: int | None = None
    n_replicas: int = 1

    @property
    def label(self) -> str:
        """``stage``, ``stage[phi.._sigma..]`` or ``stage[phi.._sigma..#r]``, for messages."""
        if self.point is None:
            return self.stage
        if self.replica is None or self.n_replicas == 1:
            return f"{self.stage}[{self.point.label}]"
        return f"{self.stage}[{self.point.label}#{self.replica}]"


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


def result_path(root: str | Path, stage: str, key: str) -> Path:
    """``<root>/results/<stage>/<key>.h5``."""
    return Path(root) / "results" / stage / f"{key}.h5"


def _check_graph(stages: Sequence[Stage]) -> dict[str, Stage]:
    by_name: dict[str, Stage] = {}
    for stage in stages:
        if stage.name in by_name:
            raise ParameterError(f"stage {stage.name!r} is defined twice")
        for up in stage.upstream:
            if up not in by_name:
                raise ParameterError(
                    f"stage {stage.name!r}: upstream {up!r} must be a stage listed before it"
                )
        by_name[stage.name] = stage
    return by_name


_Slot = tuple[StatePoint | None, int | None]  # (point, replica) of one task


def _slots(stage: Stage, study: Study) -> list[_Slot]:
    """The (point, replica) of every task of ``stage``, in plan order."""
    if stage.scope == "study":
        return [(None, None)]
    if stage.scope == "point":
        return [(p, None) for p in study.grid]
    return [(p, r) for p in study.grid for r in range(study.replicas)]


def _upstream_slots(up: Stage, slot: _Slot, study: Study) -> tuple[list[_Slot], bool]:
    """The slots of ``up`` that the task at ``slot`` consumes, and whether as a tuple."""
    point, replica = slot
    if up.scope == "study":
        return [(None, None)], False
    if point is None:  # a study-wide consumer of a finer stage: all of it, as a tuple
        return _slots(up, study), True
    if up.scope == "point":
        return [(point, None)], False
    if replica is not None:  # replica consumer of a replica stage: the same replica
        return [(point, replica)], False
    return [(point, r) for r in range(study.replicas)], True


def plan_study(study: Study, stages: Sequence[Stage], root: str | Path) -> tuple[Task, ...]:
    """All tasks of ``study`` in dependency order (stages in order, points in grid order).

    With one replica a replica-scope task has the same key and seed as a per-point
    one; with several, the replica index enters both.
    """
    by_name = _check_graph(stages)
    root = Path(root).resolve()
    grid_key = content_key([p.to_dict() for p in study.grid])
    keys: dict[tuple[str, StatePoint | None, int | None], str] = {}
    tasks: list[Task] = []
    for stage in stages:
        for point, replica in _slots(stage, study):
            upstream_keys: dict[str, str | tuple[str, ...]] = {}
            upstream_files: list[tuple[str, tuple[Path, ...], bool]] = []
            for up in stage.upstream:
                slots, many = _upstream_slots(by_name[up], (point, replica), study)
                ks = tuple(keys[(up, p, r)] for p, r in slots)
                upstream_keys[up] = ks if many else ks[0]
                upstream_files.append((up, tuple(result_path(root, up, k) for k in ks), many))
            params = study.params_for(stage.params_key, point)
            point_key = grid_key if point is None else content_key(point.to_dict())
            split = replica is not None and study.replicas > 1
            salt = f"{stage.name}#{replica}" if split else stage.name
            seed = derive_seed(study.seed, point_key, salt=salt)
            where: Any = point
            if split and point is not None:
                where = {**point.to_dict(), "replica": replica, "replicas": study.replicas}
            key = task_key(
                stage.name, params, where, upstream_keys, seed=seed, version=stage.version
            )
            keys[(stage.name, point, replica)] = key
            flat = tuple(k for _, paths, _ in upstream_files for k in (p.stem for p in paths))
            tasks.append(
                Task(
                    stage=stage.name,
                    point=point,
                    key=key,
                    path=result_path(root, stage.name, key),
                    seed=seed,
                    params=params,
                    upstream=tuple(upstream_files),
                    upstream_keys=flat,
                    replica=replica,
                    n_replicas=study.replicas,
                )
            )
    return tuple(tasks)


class TaskDeadline:
    """A task's progress callback that ends the task once its time limit has passed.

    Every long stage reports progress through its callback (steps, frames, sweeps),
    so the check costs one clock read per report: once ``limit_s`` seconds of wall
    time have passed since the deadline was made, the next report raises
    :class:`~forcespace.errors.TaskTimeoutError` (a failed task: the runner records
    it and the other tasks go on; a simulation's checkpoint stays in its scratch
    folder, so a rerun with a longer limit resumes it). Reports go on to ``inner``
    (``None``: nowhere). A computation that reports nothing is not bounded.
    """

    def __init__(self, inner: ProgressCallback | None, limit_s: float) -> None:
        self.inner = inner
        self.limit_s = float(limit_s)
        self.deadline = time.monotonic() + self.limit_s

    def __call__(self, done: int, total: int, info: str = "") -> None:
        if time.monotonic() > self.deadline:
            at = f" at {done}/{total}" + (f" ({info})" if info else "")
            raise TaskTimeoutError(
                f"over the task time limit of {self.limit_s:g} s{at}; "
                "raise --task-timeout, or check the point (a stuck or jammed run?)"
            )
        if self.inner is not None:
            self.inner(done, total, info)


def require_timeout(task_timeout: float | None) -> None:
    """Raise ParameterError unless ``task_timeout`` is None or a positive finite number."""
    if task_timeout is None:
        return
    if (
        isinstance(task_timeout, bool)
        or not isinstance(task_timeout, (int, float))
        or not (math.isfinite(task_timeout) and task_timeout > 0)
    ):
        raise ParameterError(
            f"task_timeout={task_timeout!r} must be a positive number of seconds (or None)"
        )


def execute_task(
    task: Task,
    compute: Callable[[TaskContext], Result],
    *_dependencies: Any,
    progress: ProgressCallback | None = None,
    timeout_s: float | None = None,
) -> str:
    """Compute and save the task under its lock (:func:`task_lock`); return the key.

    If another run into the same root holds the lock, wait for it; a result it
    completed meanwhile is taken as it is, not computed again. ``timeout_s``: the
    task's time limit, counted from the start of its computation (:class:`TaskDeadline`).
    """
    with task_lock(task, progress):
        if is_complete(task.path):  # computed by another run while this one waited
            return task.key
        if timeout_s is not None:
            progress = TaskDeadline(progress, timeout_s)
        return _compute_task(task, compute, progress=progress)


def lock_path(task: Task) -> Path:
    """The task's lock file, ``<root>/locks/<stage>/<key>.lock``."""
    return task.path.parents[2] / "locks" / task.stage / f"{task.key}.lock"


@contextlib.contextmanager
def task_lock(task: Task, progress: ProgressCallback | None = None) -> Any:
    """Hold the task's lock; if another process holds it, say which and wait for it."""
    from filelock import FileLock, Timeout

    path = lock_path(task)
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = FileLock(str(path))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        holder = _lock_holder(path)
        report(progress, 0, 1, f"waiting for {holder}, which computes it")
        lock.acquire()
    try:
        try:
            path.write_text(f"pid {os.getpid()} on {socket.gethostname()}\n", encoding="utf-8")
        except OSError:  # who holds it is a courtesy for the waiters
            pass
        yield
    finally:
        lock.release()


def _lock_holder(path: Path) -> str:
    """Who holds a task lock, as its holder wrote it (``pid P on HOST``)."""
    try:
        return path.read_text(encoding="utf-8").strip() or "another process"
    except OSError:
        return "another process"


def _compute_task(
    task: Task,
    compute: Callable[[TaskContext], Result],
    *_dependencies: Any,
    progress: ProgressCallback | None = None,
) -> str:
    """Load the task's upstream results from files, compute, save atomically; return the key.

    Extra positional arguments (the keys of upstream Dask futures) only order the
    execution and are ignored. The result's provenance is set here (stage,
    canonical parameters, upstream keys, seed).
    """
    upstream: dict[str, Result | tuple[Result, ...]] = {}
    for name, paths, many in task.upstream:
        loaded = tuple(load_result(p) for p in paths)
        upstream[name] = loaded if many else loaded[0]
    context = TaskContext(
        stage=task.stage,
        params=task.params,
        point=task.point,
        upstream=upstream,
        seed=task.seed,
        key=task.key,
        progress=progress,
        scratch=scratch_path(task),
        replica=task.replica,
        n_replicas=task.n_replicas,
        upstream_paths={name: paths for name, paths, _ in task.upstream},
    )
    start = time.time()
    cpu = time.process_time()
    result = compute(context)
    if not dataclasses.is_dataclass(result) or isinstance(result, type):
        raise TypeError(f"{task.label}: compute returned {type(result).__name__}, not a Result")
    if any(f.name == "provenance" for f in dataclasses.fields(result)):
        provenance = Provenance.make(task.stage, task.params, task.upstream_keys, task.seed)
        result = dataclasses.replace(result, provenance=provenance)
    save_result(result, task.path)
    shutil.rmtree(context.scratch, ignore_errors=True)
    _write_timing(task, start, time.time() - start, time.process_time() - cpu)
    failure_path(task).unlink(missing_ok=True)
    return task.key


def scratch_path(task: Task) -> Path:
    """The task's private scratch folder, ``<root>/scratch/<stage>/<key>`` (not created)."""
    root = task.path.parents[2]
    return root / "scratch" / task.stage / task.key


#: Errors that stop a run at once even with ``keep_going``: a damaged or malformed
#: input (an upstream result file) or an impossible setting is the study's problem,
#: not one task's, and the rest would meet it too.
FATAL_ERRORS: tuple[type[Exception], ...] = (DataFormatError, ParameterError)


#: Stands for "not run: an upstream task failed" in the serial runner's error record.
_UPSTREAM_FAILED = ConvergenceError("an upstream task failed")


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


def _side_path(task: Task, folder: str) -> Path:
    """``<root>/<folder>/<stage>/<key>.json``: a side file of the task, never a result."""
    return task.path.parents[2] / folder / task.stage / f"{task.key}.json"


def failure_path(task: Task) -> Path:
    """Where a failed task's cause goes: ``<root>/failures/<stage>/<key>.json``."""
    return _side_path(task, "failures")


def timing_path(task: Task) -> Path:
    """Where a finished task's timing goes: ``<root>/timings/<stage>/<key>.json``."""
    return _side_path(task, "timings")


def _write_side(path: Path, record: dict[str, Any]) -> None:
    """Write a side file atomically; side files are a convenience, so a read-only
    folder must not fail the task."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(record, indent=1), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        pass


def _read_side(root: str | Path, folder: str) -> list[tuple[Path, dict[str, Any]]]:
    """Every side file under ``<root>/<folder>/`` with its record (damaged ones skipped)."""
    out = []
    for path in sorted((Path(root) / folder).glob("*/*.json")):
        try:
            out.append((path, json.loads(path.read_text(encoding="utf-8"))))
        except (OSError, ValueError):  # a file being replaced, or damaged: skip it
            continue
    return out


def _write_failure(task: Task, exc: BaseException) -> None:
    _write_side(failure_path(task), {
        "stage": task.stage,
        "label": task.label,
        "key": task.key,
        "error": type(exc).__name__,
        "message": str(exc),
        "when": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    })  # fmt: skip


def task_failures(root: str | Path) -> list[dict[str, Any]]:
    """The recorded failures of tasks under ``root`` that have not succeeded since."""
    return [
        record
        for path, record in _read_side(root, "failures")
        if not is_complete(Path(root) / "results" / path.parent.name / f"{path.stem}.h5")
    ]


def _write_timing(task: Task, start: float, wall_s: float, cpu_s: float) -> None:
    """Record how long the task took, and where."""
    _write_side(timing_path(task), {
        "stage": task.stage,
        "point": task.point.label if task.point is not None else None,
        "replica": task.replica,
        "key": task.key,
        "started": _dt.datetime.fromtimestamp(start, _dt.UTC).isoformat(timespec="seconds"),
        "wall_s": round(wall_s, 3),
        "cpu_s": round(cpu_s, 3),
        "host": platform.node(),
    })  # fmt: skip


def task_timings(root: str | Path) -> list[dict[str, Any]]:
    """Every recorded task timing under ``root`` (the runner's side files), unordered."""
    return [record for _, record in _read_side(root, "timings")]


class _Tally:
    """Overall progress: tasks done per stage, plus the running tasks' own progress.

    One callback stream: ``info`` holds the per-stage counts and the latest progress
    line of a running task (with how many others run beside it). Thread-safe: under
    Dask the tasks' lines arrive on the client's event-loop thread.
    """

    def __init__(self, tasks: Sequence[Task], progress: ProgressCallback | None) -> None:
        self.progress = progress
        self.total = len(tasks)
        self.per_stage: dict[str, list[int]] = {}
        for task in tasks:
            self.per_stage.setdefault(task.stage, [0, 0])[1] += 1
        self.done = 0
        self.running: dict[str, str] = {}  # label -> its latest progress line
        self.finished: set[str] = set()  # a late event of a finished task is dropped
        self.lock = threading.Lock()

    def info(self, latest: str = "") -> str:
        text = " | ".join(f"{s} {d}/{t}" for s, (d, t) in self.per_stage.items())
        if latest:
            others = len(self.running) - 1
            text += f" | {self.running[latest]}" + (f" (+{others} running)" if others > 0 else "")
        return text

    def finish(self, task: Task) -> None:
        with self.lock:
            self.done += 1
            self.per_stage[task.stage][0] += 1
            self.running.pop(task.label, None)
            self.finished.add(task.label)
            report(self.progress, self.done, self.total, self.info())

    def update(self, label: str, done: int, total: int, info: str = "") -> None:
        """A running task's own progress (``done`` of ``total`` of its units)."""
        with self.lock:
            if label in self.finished:
                return
            self.running[label] = f"{label} {done}/{total}" + (f" {info}" if info else "")
            report(self.progress, self.done, self.total, self.info(label))

    def inner(self, task: Task) -> ProgressCallback | None:
        if self.progress is None:
            return None
        return lambda done, total, info="": self.update(task.label, done, total, info)


class _WorkerProgress:
    """A task's progress callback on a Dask worker: throttled events on a topic.

    Picklable (it travels with the task); each call at least ``interval`` seconds
    after the last one, and the last of the task's units, is sent with
    ``distributed``'s ``log_event``; the client forwards them to the overall view.
    """

    def __init__(self, topic: str, label: str, interval: float = 1.0) -> None:
        self.topic = topic
        self.label = label
        self.interval = interval
        self.last = -math.inf

    def __call__(self, done: int, total: int, info: str = "") -> None:
        now = time.monotonic()
        if now - self.last < self.interval and done < total:
            return
        self.last = now
        try:
            from distributed import get_worker

            get_worker().log_event(self.topic, (self.label, int(done), int(total), str(info)))
        except (ImportError, ValueError):  # not on a worker (e.g. a test calling directly)
            pass


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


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
    by_name = {s.name: s for s in stages}
    tasks = plan_study(study, stages, root)
    for stage in stages:
        if stage.check is not None:
            stage.check(study)
    if point_index is not None:
        if isinstance(point_index, bool) or not isinstance(point_index, int):
            raise ParameterError(f"point_index must be an integer, got {point_index!r}")
        if not 0 <= point_index < len(study.grid):
            raise ParameterError(
                f"point_index={point_index} must lie in [0, {len(study.grid) - 1}]"
            )
        tasks = tuple(t for t in tasks if t.point == study.grid[point_index])
    remove_stale_temporaries(root, started)
    damaged = _damaged_results(tasks)
    for _, reason in damaged:
        if notify is not None:
            notify(f"{reason}; recomputing it")
    done = {t.key for t in tasks if is_complete(t.path)}
    pending = [t for t in tasks if t.key not in done]
    planned = {t.key for t in tasks}
    for task in pending:
        for _, paths, _ in task.upstream:
            for path in paths:
                if path.stem not in planned and not is_complete(path):
                    raise ParameterError(
                        f"{task.label} needs {path.parent.name} results that this run does "
                        "not compute; run the whole study first"
                    )
    if scheduler is None:
        scheduler = "serial" if len(pending) <= 1 else "local"
    if not isinstance(scheduler, str) or not scheduler:
        raise ParameterError(f"scheduler={scheduler!r} must be 'serial', 'local' or an address")
    tally = _Tally(tasks, progress)
    for task in tasks:
        if task.key in done:
            tally.finish(task)
    errors: dict[str, BaseException] = {}  # key -> what the task raised
    if pending and scheduler == "serial":
        for task in pending:
            if any(k in errors for k in task.upstream_keys):
                errors[task.key] = _UPSTREAM_FAILED  # not run
                continue
            try:
                execute_task(
                    task,
                    by_name[task.stage].compute,
                    progress=tally.inner(task),
                    timeout_s=task_timeout,
                )
            except Exception as exc:
                if not keep_going or isinstance(exc, FATAL_ERRORS):
                    raise
                errors[task.key] = exc
                _write_failure(task, exc)  # at once: --status shows it while the rest runs
                continue
            tally.finish(task)
    elif pending:
        _run_dask(
            pending, by_name, scheduler, tally, n_workers, priority or {},
            errors if keep_going else None, task_timeout,
        )  # fmt: skip
    failures: list[tuple[str, BaseException]] = []
    blocked: list[str] = []
    for task in pending:
        if task.key not in errors:
            continue
        if any(k in errors for k in task.upstream_keys):  # not run, or failed with its cause
            failure_path(task).unlink(missing_ok=True)  # Dask may report it before its cause
            blocked.append(task.label)
        else:
            failures.append((task.label, errors[task.key]))
    if failures:
        raise StudyIncomplete(failures, blocked)
    records = tuple(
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
    root = Path(root).resolve()
    return StudyRun(
        study=study.name, root=root, scheduler=scheduler, records=records, damaged=tuple(damaged)
    )


def _damaged_results(tasks: Sequence[Task]) -> list[tuple[Path, str]]:
    """Existing results that fail :func:`verify_result` or hold another stage's result.

    Each is moved aside to ``<key>.h5.damaged`` (kept for inspection, no longer
    counted as done); returns (path, reason naming the file) for each.
    """
    out = []
    for task in tasks:
        if not task.path.is_file():
            continue
        try:
            stage = verify_result(task.path)
        except DataFormatError as exc:
            if not is_complete(task.path):
                continue  # never completed: simply not done (and overwritten when it is)
            reason = str(exc)
        else:
            if not stage or stage == task.stage:
                continue
            reason = f"{task.path}: holds a result of stage {stage!r}, not {task.stage!r}"
        aside = task.path.with_name(task.path.name + ".damaged")
        try:
            os.replace(task.path, aside)
        except OSError:  # e.g. a read-only folder: the recomputed result replaces it
            pass
        else:
            reason += f" (moved to {aside.name})"
        out.append((task.path, reason))
    return out


def _temporaries(root: Path) -> list[tuple[Path, str, str]]:
    """(path, stage, key) of every temporary file a writer of ``root`` may leave."""
    found = []
    for path in root.glob("results/*/.*.tmp"):  # .<key>.h5.<random>.tmp (save_result)
        found.append((path, path.parent.name, path.name[1:].partition(".")[0]))
    for folder in ("failures", "timings"):  # <key>.<pid>.tmp (_write_side)
        for path in root.glob(f"{folder}/*/*.tmp"):
            found.append((path, path.parent.name, path.name.partition(".")[0]))
    for path in root.glob("scratch/*/*/.*.tmp"):  # a checkpoint being written
        found.append((path, path.parent.parent.name, path.parent.name))
    return found


def remove_stale_temporaries(root: str | Path, before: float) -> list[Path]:
    """Remove the temporary files of killed writers under ``root``; return them.

    A file is stale if it was last modified before ``before`` (a timestamp: the
    current run's start) and the lock of its task is free (its writer is dead);
    a file of a live writer in another run is left alone.
    """
    from filelock import FileLock, Timeout

    removed = []
    root = Path(root)
    for path, stage, key in _temporaries(root):
        try:
            if path.stat().st_mtime >= before:
                continue
        except OSError:
            continue
        lock_file = root / "locks" / stage / f"{key}.lock"
        lock = FileLock(str(lock_file))
        try:
            lock_file.parent.mkdir(parents=True, exist_ok=True)
            lock.acquire(timeout=0)
        except (Timeout, OSError):  # a live writer holds it, or a folder we cannot write
            continue
        try:
            path.unlink(missing_ok=True)
            removed.append(path)
        except OSError:
            pass
        finally:
            lock.release()
    return removed


def _run_dask(
    pending: Sequence[Task],
    by_name: dict[str, Stage],
    scheduler: str,
    tally: _Tally,
    n_workers: int | None,
    priority: Mapping[StatePoint, float],
    errors: dict[str, BaseException] | None = None,
    task_timeout: float | None = None,
) -> None:
    """Submit the pending tasks to a Dask cluster, upstream futures as dependencies.

    With ``errors`` (a dict to fill, key -> exception) a failed task is recorded there
    instead of raising at once; Dask fails its dependents with the same error, and
    they are recorded too (:func:`run_study` tells them apart).
    """
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler == "local":
        workers = n_workers if n_workers is not None else _default_workers()
        if workers < 1:
            raise ParameterError(f"n_workers={workers} must lie in [1, inf)")
        cluster = LocalCluster(
            n_workers=min(workers, len(pending)),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, ValueError, TimeoutError) as exc:
            raise ParameterError(
                f"scheduler={scheduler!r}: cannot connect to a Dask scheduler ({exc})"
            ) from exc
    topic = f"forcespace-progress-{uuid.uuid4().hex}"
    try:
        if tally.progress is not None:
            client.subscribe_topic(topic, lambda event: tally.update(*event[1]))
        futures: dict[str, Any] = {}
        owner: dict[str, Task] = {}
        rank = {name: k for k, name in enumerate(by_name)}

        def weight(task: Task) -> float:
            return float(priority.get(task.point, 0.0))  # study-wide tasks (point None): 0

        # stage by stage (dependency order), each stage's highest priorities first: tasks
        # that start as they arrive start in priority order too
        for task in sorted(pending, key=lambda t: (rank[t.stage], -weight(t))):
            deps = [futures[k] for k in task.upstream_keys if k in futures]
            inner = None if tally.progress is None else _WorkerProgress(topic, task.label)
            future = client.submit(
                execute_task,
                task,
                by_name[task.stage].compute,
                *deps,
                progress=inner,
                timeout_s=task_timeout,
                key=f"{task.stage}-{task.key}",
                pure=False,
                priority=weight(task),
            )
            futures[task.key] = future
            owner[future.key] = task
        try:
            for future in as_completed(list(futures.values())):
                task = owner[future.key]
                if (
                    errors is None
                    or future.status != "error"
                    or isinstance(future.exception(), FATAL_ERRORS)
                ):
                    future.result()  # re-raises the task's exception here
                    tally.finish(task)
                else:
                    errors[task.key] = future.exception()
                    if not any(k in errors for k in task.upstream_keys):
                        _write_failure(task, errors[task.key])
        except BaseException:
            client.cancel(list(futures.values()))
            raise
    finally:
        if tally.progress is not None:
            client.unsubscribe_topic(topic)
        client.close()
        if cluster is not None:
            cluster.close()
