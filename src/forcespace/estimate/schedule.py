"""The wall time of a study on a number of cores: the runner's scheduling, simulated.

Each state point's tasks (:class:`PointTasks`) in the pipeline's dependency order,
list-scheduled greedily by priority as Dask does (:func:`scheduled_wall_s`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from forcespace.params import require_range


@dataclasses.dataclass(frozen=True)
class PointTasks:
    """Expected seconds of one state point's tasks, in the pipeline's dependency order.

    ``simulate`` holds one entry per replica; tile and summarize follow all of them,
    then correlate, potential (with refine), then mc and freeenergy side by side.
    ``priority`` is the runner's (:func:`point_priorities`).
    """

    priority: float
    simulate: tuple[float, ...]
    tile: float
    summarize: float
    correlate: float
    potential: float
    mc: float
    freeenergy: float

    @property
    def chain_s(self) -> float:
        """The longest chain of these tasks [s]."""
        return (
            max(self.simulate) + max(self.tile + self.correlate + self.potential
                                     + max(self.mc, self.freeenergy), self.summarize)
        )  # fmt: skip


def scheduled_wall_s(points: Sequence[PointTasks], cores: int, final_s: float = 0.0) -> float:
    """Wall time of the study on ``cores`` single-threaded workers [s].

    Greedy list scheduling, as Dask does with the runner's priorities: whenever a
    worker is free it takes the ready task of highest priority (ties: grid order,
    then pipeline order); ``final_s`` is the study-wide tail (calibrate, rheology),
    run after every point's free energy.

    >>> a = PointTasks(2.0, (10.0, 10.0), 1.0, 0.0, 1.0, 0.0, 3.0, 5.0)
    >>> b = PointTasks(1.0, (4.0,), 1.0, 0.0, 1.0, 0.0, 1.0, 1.0)
    >>> scheduled_wall_s([a, b], cores=2), scheduled_wall_s([a, b], cores=64)
    (19.0, 17.0)
    """
    import heapq

    require_range("cores", cores, 1, None)
    duration: list[float] = []
    rank: list[tuple[float, int]] = []
    dependents: list[list[int]] = []
    waiting: list[int] = []

    def add(seconds: float, prio: float, deps: Sequence[int]) -> int:
        tid = len(duration)
        duration.append(seconds)
        rank.append((-prio, tid))
        dependents.append([])
        waiting.append(len(deps))
        for d in deps:
            dependents[d].append(tid)
        return tid

    last = []
    for pt in points:
        sims = [add(s, pt.priority, ()) for s in pt.simulate]
        summary = add(pt.summarize, pt.priority, sims)
        tile = add(pt.tile, pt.priority, sims)
        corr = add(pt.correlate, pt.priority, (tile,))
        pot = add(pt.potential, pt.priority, (corr,))
        add(pt.mc, pt.priority, (pot,))
        last += [summary, add(pt.freeenergy, pt.priority, (pot,))]
    add(final_s, 0.0, last)
    ready = [rank[t] for t in range(len(duration)) if waiting[t] == 0]
    heapq.heapify(ready)
    running: list[tuple[float, int]] = []
    now = 0.0
    while ready or running:
        while ready and len(running) < cores:
            _, tid = heapq.heappop(ready)
            heapq.heappush(running, (now + duration[tid], tid))
        now, tid = heapq.heappop(running)
        for dep in dependents[tid]:
            waiting[dep] -= 1
            if waiting[dep] == 0:
                heapq.heappush(ready, rank[dep])
    return now
