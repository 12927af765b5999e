"""Independent sampling tasks of stage 6, serially or on a pool of processes.

Every task carries its own seed (drawn from ``numpy.random.SeedSequence``), so the
result is the same, bit for bit, whatever the number of workers. Workers are
started with the "spawn" method (safe with numba's threading layers); the task
function must be a module-level function and its arguments picklable.

>>> map_tasks(pow, [(2, 3), (3, 2)], n_workers=1)
[8, 9]
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from forcespace.params import require_range
from forcespace.progress import ProgressCallback, report


def map_tasks(
    fn: Callable[..., Any],
    tasks: Sequence[tuple[Any, ...]],
    n_workers: int = 1,
    progress: ProgressCallback | None = None,
    label: str = "",
) -> list[Any]:
    """[fn(*t) for t in tasks], in order, on ``n_workers`` processes (1: in this process)."""
    require_range("n_workers", n_workers, 1, None)
    total = len(tasks)
    if n_workers == 1 or total <= 1:
        out = []
        for k, t in enumerate(tasks):
            out.append(fn(*t))
            report(progress, k + 1, total, label)
        return out
    results: list[Any] = [None] * total
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(n_workers, total), mp_context=context) as pool:
        futures = {pool.submit(fn, *t): k for k, t in enumerate(tasks)}
        for done, future in enumerate(as_completed(futures), start=1):
            results[futures[future]] = future.result()
            report(progress, done, total, label)
    return results
