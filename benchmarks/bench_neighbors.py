"""Benchmark: the numba cell-list neighbour search against a brute-force NumPy search.

System: N = 2000 bidisperse disks (1325 of radius 1, 675 of radius 1.4, equal area of
each species) at phi = 0.78 in a Lees-Edwards cell of side 103.29 with offset 0.3 L,
r_cut = 1.25 * (2 * 1.4) = 3.5. Positions are uniform random (the search cost depends
on density, not on structure). The numba compile time is excluded (one warm-up call).

Run: python benchmarks/bench_neighbors.py
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from forcespace.geometry.lees_edwards import sheared_box_cell
from forcespace.geometry.neighbors import brute_force_pairs, neighbor_pairs


def _best_of(fn: Callable[[], object], repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    n_small, n_large = 1325, 675
    area = math.pi * (n_small * 1.0**2 + n_large * 1.4**2)
    side = math.sqrt(area / 0.78)
    cell = sheared_box_cell(side, side, 0.3 * side)
    rng = np.random.default_rng(2024)
    x = cell.cartesian(rng.uniform(-0.5, 0.5, size=(n_small + n_large, 2)))
    r_cut = 1.25 * 2 * 1.4

    t0 = time.perf_counter()
    nl = neighbor_pairs(x, cell, r_cut)  # includes numba compile or cache load
    first = time.perf_counter() - t0
    t_fast = _best_of(lambda: neighbor_pairs(x, cell, r_cut), 20)
    t_ref = _best_of(lambda: brute_force_pairs(x, cell, r_cut), 3)
    ref = brute_force_pairs(x, cell, r_cut)
    same = all(np.array_equal(getattr(nl, k), getattr(ref, k)) for k in ("i", "j", "shift"))
    print(
        f"N = {x.shape[0]}, L = {side:.2f}, r_cut = {r_cut:.2f}, pairs = {len(nl)}, "
        f"agree with brute force: {same}"
    )
    print(f"first call (compile or cache load): {first * 1e3:.1f} ms")
    print(f"cell list (numba, best of 20):      {t_fast * 1e3:.2f} ms")
    print(f"brute force O(N^2) NumPy (best of 3): {t_ref * 1e3:.1f} ms")
    print(f"speed-up: {t_ref / t_fast:.1f}x")


if __name__ == "__main__":
    main()
