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

__all__ = ["status_table"]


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
