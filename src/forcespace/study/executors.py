"""Where a study's tasks run: in this process, or on a ``dask.distributed`` cluster.

An executor takes jobs, ``submit(fn, *deps, key=, label=, priority=)``, each a call
that starts once its dependencies (jobs submitted before it) have finished and
fails, without running, with their error if one of them failed; ``as_completed``
yields them as they finish, and each job answers ``status`` (``"finished"`` or
``"error"``), ``exception()`` and ``result()`` (which re-raises the job's error), as
a Dask future does. The runner's one loop over them
(:func:`forcespace.study.runner.run_study`) does the bookkeeping of failures,
timings and progress for both executors:

* :class:`SerialExecutor`: one job at a time, in this process, in submission order;
* :class:`DaskExecutor`: a local cluster of single-threaded worker processes
  (``"local"``) or a running scheduler at an address, whose ready jobs go highest
  ``priority`` first.

Each job gets its progress callback from the executor (``fn(*deps,
progress=...)``): in this process the overall view's own (:class:`Tally`), on a
Dask worker one that sends throttled events back to it (:class:`_WorkerProgress`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import os
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

from forcespace.errors import ParameterError
from forcespace.progress import ProgressCallback, report
from forcespace.study.plan import Task


class Job(Protocol):
    """A submitted job, as the runner's loop reads it (a Dask future is one)."""

    key: str
    status: str

    def result(self) -> Any: ...

    def exception(self) -> BaseException | None: ...


class Executor(Protocol):
    """Runs jobs after their dependencies; see the module docstring."""

    def submit(
        self, fn: Callable[..., Any], *deps: Job, key: str, label: str, priority: float
    ) -> Job: ...

    def as_completed(self, jobs: Sequence[Job]) -> Iterator[Job]: ...

    def cancel(self, jobs: Sequence[Job]) -> None: ...

    def close(self) -> None: ...


class Tally:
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

    def inner(self, label: str) -> ProgressCallback | None:
        """The progress callback of the task ``label`` run in this process."""
        if self.progress is None:
            return None
        return lambda done, total, info="": self.update(label, done, total, info)


@dataclasses.dataclass
class _SerialJob:
    """A job of :class:`SerialExecutor`: run when collected, after its dependencies."""

    key: str
    call: Callable[[], Any]
    deps: tuple[_SerialJob, ...]
    status: str = "pending"
    value: Any = None
    error: BaseException | None = None

    def run(self) -> None:
        failed = [dep for dep in self.deps if dep.status == "error"]
        if failed:  # not run: it fails with its dependency's error, as under Dask
            self.status, self.error = "error", failed[0].error
            return
        try:
            self.value = self.call()
        except Exception as exc:
            self.status, self.error = "error", exc
        else:
            self.status = "finished"

    def exception(self) -> BaseException | None:
        return self.error

    def result(self) -> Any:
        if self.error is not None:
            raise self.error
        return self.value


class SerialExecutor:
    """Runs each job in this process, one at a time, in submission order.

    A job runs when :meth:`as_completed` reaches it, so a loop that stops collecting
    (a failure raised at once) runs no further job. ``priority`` is ignored: submit
    the jobs in the order they are to run.
    """

    def __init__(self, tally: Tally) -> None:
        self.tally = tally

    def submit(
        self, fn: Callable[..., Any], *deps: _SerialJob, key: str, label: str, priority: float
    ) -> _SerialJob:
        return _SerialJob(key, functools.partial(fn, progress=self.tally.inner(label)), deps)

    def as_completed(self, jobs: Sequence[_SerialJob]) -> Iterator[_SerialJob]:
        for job in jobs:
            job.run()
            yield job

    def cancel(self, jobs: Sequence[_SerialJob]) -> None:
        """Nothing to cancel: a job not yet collected never runs."""

    def close(self) -> None:
        """Nothing to release."""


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


class DaskExecutor:
    """Runs jobs on a ``dask.distributed`` cluster, dependencies as future arguments.

    ``scheduler="local"`` starts ``LocalCluster`` with ``n_workers`` single-threaded
    worker processes (default: the usable cores; at most ``n_jobs``); any other value
    is the address of a running scheduler (e.g. ``"tcp://10.0.0.1:8786"``, a SLURM
    cluster through dask-jobqueue). A failed job fails its dependents with the same
    error. The jobs' progress lines reach ``tally`` as events on a topic of this run.
    """

    def __init__(self, scheduler: str, tally: Tally, n_workers: int | None, n_jobs: int) -> None:
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler == "local":
            workers = n_workers if n_workers is not None else _default_workers()
            if workers < 1:
                raise ParameterError(f"n_workers={workers} must lie in [1, inf)")
            self.cluster = LocalCluster(
                n_workers=min(workers, n_jobs),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(scheduler, timeout=30)
            except (OSError, ValueError, TimeoutError) as exc:
                raise ParameterError(
                    f"scheduler={scheduler!r}: cannot connect to a Dask scheduler ({exc})"
                ) from exc
        self.tally = tally
        self.topic = f"forcespace-progress-{uuid.uuid4().hex}"
        try:
            if tally.progress is not None:
                self.client.subscribe_topic(self.topic, lambda event: tally.update(*event[1]))
        except BaseException:
            self.close()
            raise

    def submit(
        self, fn: Callable[..., Any], *deps: Any, key: str, label: str, priority: float
    ) -> Any:
        inner = None if self.tally.progress is None else _WorkerProgress(self.topic, label)
        return self.client.submit(fn, *deps, progress=inner, key=key, pure=False, priority=priority)

    def as_completed(self, jobs: Sequence[Any]) -> Iterator[Any]:
        from distributed import as_completed

        return iter(as_completed(list(jobs)))

    def cancel(self, jobs: Sequence[Any]) -> None:
        self.client.cancel(list(jobs))

    def close(self) -> None:
        if self.tally.progress is not None:
            self.client.unsubscribe_topic(self.topic)
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


@contextlib.contextmanager
def open_executor(
    scheduler: str, tally: Tally, n_workers: int | None, n_jobs: int
) -> Iterator[Executor]:
    """The executor for ``scheduler`` (``"serial"``, ``"local"`` or an address), closed after."""
    executor: Executor
    if scheduler == "serial":
        executor = SerialExecutor(tally)
    else:
        executor = DaskExecutor(scheduler, tally, n_workers, n_jobs)
    try:
        yield executor
    finally:
        executor.close()
