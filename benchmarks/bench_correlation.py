"""Benchmark of stage 3: ordered vertex pairs binned per second.

Workload (the seed's): N_v = 3000 uniform vertices in the tiling box at mu = 0.30,
sigma = 15 (A = 2275), 200 frames, default CorrelationParams (window |h| <= 12,
bins 0.1, radial and lobe histograms too). References measured in the same run on
the same cores: freud's PMFTXY (METHODS.md 7.3 recipe; 2D histogram only), timed
frame by frame interleaved with forcespace's kernel (which also fills the radial and
angular histograms), and the plain NumPy implementation ``count_frame_numpy``.

    python benchmarks/bench_correlation.py [--frames 200] [--n-v 3000] [--ref-frames 10]
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from forcespace.correlation.freud_recipe import compute_pmftxy
from forcespace.correlation.g2 import CorrelationParams, pair_correlation
from forcespace.correlation.histogram import count_frame, count_frame_numpy


class Frame:
    def __init__(self, heights: np.ndarray, lattice: np.ndarray) -> None:
        self.heights, self.lattice = heights, lattice


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--n-v", type=int, default=3000)
    ap.add_argument("--ref-frames", type=int, default=10)
    args = ap.parse_args()
    mu, sigma = 0.30, 15.0
    lattice = np.array([[-sigma, sigma / mu], [-sigma / mu, sigma]])
    rng = np.random.default_rng(0)
    frames = [Frame(rng.random((args.n_v, 2)) @ lattice.T, lattice) for _ in range(args.frames)]
    params = CorrelationParams(n_bootstrap=0)
    pairs = args.n_v * (args.n_v - 1)
    threads = numba.get_num_threads()

    pair_correlation(frames[:1], params)  # compile / load the cache
    t0 = time.perf_counter()
    pair_correlation(frames, params, n_threads=threads)
    ours = time.perf_counter() - t0
    rate = pairs * args.frames / ours
    print(
        f"forcespace: {args.frames} frames of N_v = {args.n_v} in {ours:.2f} s "
        f"({threads} threads): {rate:.3g} ordered pairs/s, {1e3 * ours / args.frames:.1f} ms/frame"
    )

    try:
        import freud
    except ImportError:
        print("freud: not installed, skipped")
    else:
        # interleaved per-frame timings: a fair ratio even while the load fluctuates
        freud.parallel.set_num_threads(threads)
        binning = params.binning()
        pmft = freud.pmft.PMFTXY(params.h_max, params.h_max, binning.nx)
        compute_pmftxy(pmft, frames[0].heights, lattice)
        t_ours = t_freud = 0.0
        for f in frames[: args.ref_frames]:
            t0 = time.perf_counter()
            count_frame(f.heights, lattice, binning, threads)
            t1 = time.perf_counter()
            compute_pmftxy(pmft, f.heights, lattice)
            t2 = time.perf_counter()
            t_ours += t1 - t0
            t_freud += t2 - t1
        t_ours /= args.ref_frames
        t_freud /= args.ref_frames
        print(
            f"freud PMFTXY: {1e3 * t_freud:.1f} ms/frame ({threads} threads): "
            f"{pairs / t_freud:.3g} pairs/s; forcespace kernel on the same frames, interleaved: "
            f"{1e3 * t_ours:.1f} ms/frame, {t_freud / t_ours:.2f}x faster than freud"
        )

    binning = params.binning()
    t0 = time.perf_counter()
    count_frame_numpy(frames[0].heights, lattice, binning)
    t_np = time.perf_counter() - t0
    print(
        f"plain NumPy: {1e3 * t_np:.0f} ms/frame (1 thread): {pairs / t_np:.3g} pairs/s; "
        f"forcespace is {t_np * args.frames / ours:.1f}x faster"
    )


if __name__ == "__main__":
    main()
