"""Executing one task, and the files it leaves under the study's root.

:func:`execute_task` computes a planned :class:`~forcespace.study.plan.Task` under
its lock (``<root>/locks/<stage>/<key>.lock``, :func:`task_lock`), within its time
limit (:class:`TaskDeadline`), and saves its result atomically; it is what every
executor runs, in this process or on a Dask worker. Beside the results it keeps
side files, which are never results: the cause of a failed task
(``failures/<stage>/<key>.json``, :func:`task_failures`), the timing of a finished
one (``timings/<stage>/<key>.json``, :func:`task_timings`) and a private scratch
folder for checkpoints (``scratch/<stage>/<key>``). A run starts by moving damaged
results aside (:func:`move_damaged_results`) and removing the temporaries of killed
writers (:func:`remove_stale_temporaries`).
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
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from forcespace.errors import DataFormatError, ParameterError, TaskTimeoutError
from forcespace.io.hdf5 import is_complete, load_result, save_result, verify_result
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result
from forcespace.study.plan import Task, TaskContext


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


def write_failure(task: Task, exc: BaseException) -> None:
    """Record why the task failed, at :func:`failure_path` (removed once it succeeds)."""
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


def move_damaged_results(tasks: Sequence[Task]) -> list[tuple[Path, str]]:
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
