"""Benchmark of stage 2: milliseconds per force tiling at N = 2000 (lubrication range).

The network: bidisperse disks at phi = 0.78 relaxed to no overlap, every pair with
reduced gap xi < 0.5, random forces (forcespace.tiling.synthetic). The reference,
measured in the same run: one sparse graph-Laplacian solve of the same size (the
physical floor of the balance projection). Target: under 50 ms per frame.

    python benchmarks/bench_tiling.py [N] [repeats]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from forcespace.tiling.build import TilingParams, build_tiling
from forcespace.tiling.network import (
    giant_component,
    laplacian,
    network_from_snapshot,
    solve_laplacian,
)
from forcespace.tiling.synthetic import random_snapshot


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(n: int = 2000, repeats: int = 10) -> None:
    snap = random_snapshot(n, np.random.default_rng(0), le_fraction=0.3)
    params = TilingParams(scale="fixed")
    tiling = build_tiling(snap, params)  # compile / warm up
    net = giant_component(network_from_snapshot(snap))[0]
    lap = laplacian(net.tail, net.head, net.n_nodes)
    labels = np.zeros(net.n_nodes, dtype=np.int64)
    body = -net.net_force()
    t_tile = _best(lambda: build_tiling(snap, params), repeats)
    t_solve = _best(lambda: solve_laplacian(lap, body, labels), repeats)
    print(
        f"N = {n}, edges = {net.n_edges}, crossings = {tiling.n_crossings}, "
        f"N_v = {tiling.n_v}, N_v/N = {tiling.n_v / n:.3f}"
    )
    print(f"tiling: {1e3 * t_tile:.2f} ms per frame (target < 50 ms)")
    print(f"one sparse Laplacian solve (same size): {1e3 * t_solve:.2f} ms")
    print(f"ratio tiling / solve: {t_tile / t_solve:.1f}")


if __name__ == "__main__":
    args = [int(a) for a in sys.argv[1:3]]
    main(*args)
