"""The stages x state points view of a study: which tasks are done, as a text table.

Read from the result files alone (:func:`~forcespace.io.hdf5.is_complete`), so it
shows the state of a study that another process or a cluster is running:

    >>> from forcespace.study.config import StatePoint
    >>> from forcespace.study.runner import Task
    >>> def task(stage, point, replica=None):
    ...     return Task(stage, point, stage, None, 0, None, (), (), replica, 2)
    >>> a, b = StatePoint(0.78, 10), StatePoint(0.8, 10)
    >>> tasks = [task("simulate", a, 0), task("simulate", a, 1), task("simulate", b, 0),
    ...          task("simulate", b, 1), task("tile", a), task("tile", b), task("rheology", None)]
    >>> done = {id(t) for t in tasks[:3] + tasks[4:5]}
    >>> print("\\n".join(status_table(tasks, lambda t: id(t) in done)))
    state point       simulate  tile
    phi0.78_sigma10   done      done
    phi0.8_sigma10    1/2       todo
    study-wide: rheology todo
    4 of 7 tasks done
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from forcespace.study.runner import Task

__all__ = ["stage_totals", "status_table", "timing_lines"]


def stage_totals(
    timings: Sequence[dict], keys: set[str] | None = None
) -> dict[str, tuple[int, float, float]]:
    """Stage -> (tasks, wall seconds, CPU seconds) summed over the runner's timing records.

    ``keys`` restricts the sums to these tasks (the study's current plan).

    >>> stage_totals([{"stage": "tile", "key": "a", "wall_s": 2.0, "cpu_s": 1.5},
    ...               {"stage": "tile", "key": "b", "wall_s": 3.0}], keys={"a", "b"})
    {'tile': (2, 5.0, 1.5)}
    """
    totals: dict[str, tuple[int, float, float]] = {}
    for t in timings:
        if keys is not None and t.get("key") not in keys:
            continue
        n, wall, cpu = totals.get(str(t.get("stage")), (0, 0.0, 0.0))
        totals[str(t.get("stage"))] = (
            n + 1, wall + float(t.get("wall_s", 0.0)), cpu + float(t.get("cpu_s", 0.0))
        )  # fmt: skip
    return totals


def timing_lines(timings: Sequence[dict], keys: set[str] | None = None) -> list[str]:
    """Recorded task time per stage (the runner's ``timings/`` side files), one line.

    ``keys`` restricts the sum to these tasks (the study's current plan).

    >>> print(timing_lines([{"stage": "simulate", "key": "a", "wall_s": 5400.0},
    ...                     {"stage": "simulate", "key": "b", "wall_s": 1800.0},
    ...                     {"stage": "tile", "key": "c", "wall_s": 12.0}])[0])
    task time: simulate 2 h (2 tasks), tile 12 s (1 task); total 2 core-hours
    """
    per_stage = stage_totals(timings, keys)
    if not per_stage:
        return []

    def span(seconds: float) -> str:
        if seconds >= 3600:
            return f"{seconds / 3600:.3g} h"
        if seconds >= 60:
            return f"{seconds / 60:.3g} min"
        return f"{seconds:.3g} s"

    parts = [
        f"{stage} {span(wall)} ({n} task{'s' if n > 1 else ''})"
        for stage, (n, wall, _) in per_stage.items()
    ]
    total = sum(wall for _, wall, _ in per_stage.values()) / 3600
    return [f"task time: {', '.join(parts)}; total {total:.3g} core-hours"]


def status_table(tasks: Sequence[Task], is_done: Callable[[Task], bool]) -> list[str]:
    """Lines of the table: one row per state point, one column per per-point stage.

    A cell is ``done``, ``todo`` or ``k/R`` (k of the point's R replicas done); the
    study-wide stages follow on one line, then the count of tasks done.
    """
    stages: list[str] = []
    points: list = []
    cells: dict[tuple[str, object], list[int]] = {}
    wide: list[str] = []
    n_done = 0
    for task in tasks:
        done = bool(is_done(task))
        n_done += done
        if task.point is None:
            wide.append(f"{task.stage} {'done' if done else 'todo'}")
            continue
        if task.stage not in stages:
            stages.append(task.stage)
        if task.point not in points:
            points.append(task.point)
        cell = cells.setdefault((task.stage, task.point), [0, 0])
        cell[0] += done
        cell[1] += 1
    width = max([len("state point"), *(len(p.label) for p in points)]) + 3
    lines = []
    if points:
        cols = [max(len(s), 4) + 2 for s in stages]
        lines.append(
            (
                "state point".ljust(width) + "".join(s.ljust(c) for s, c in zip(stages, cols))
            ).rstrip()
        )
        for point in points:
            row = point.label.ljust(width)
            for stage, c in zip(stages, cols):
                k, n = cells.get((stage, point), (0, 0))
                text = "-" if n == 0 else "done" if k == n else "todo" if k == 0 else f"{k}/{n}"
                row += text.ljust(c)
            lines.append(row.rstrip())
    if wide:
        lines.append("study-wide: " + ", ".join(wide))
    lines.append(f"{n_done} of {len(tasks)} tasks done")
    return lines
