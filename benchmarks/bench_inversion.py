"""Benchmark of the g2 inversion (METHODS.md 11): inverse Monte Carlo to convergence.

    python benchmarks/bench_inversion.py [--quick] [--n-v 3000] [--iterations 8]

System: a vertex density like the paper's, sigma = 15, mu = 0.40, A = 1181,
N_v = 3000 (rho_v = 2.54 per force scale^2), and the planted potential (``--potential``)

* ``gaussian`` (default): an anisotropic Gaussian core with its long axis at 30 deg,
  V_true = 2 exp(-(u/1.0)^2 - (v/0.6)^2), (u, v) = h rotated by -30 deg. Bounded with a
  positive Fourier transform, it stays a fluid at any density (g2 from 0.5 to 1.1
  here); the orientation is testable (transposed: 60 deg, mirrored: -30 deg);
* ``test``: the potential of tests/montecarlo/test_inversion.py,
  1.5 exp(-(r/0.8)^2) + 0.6 exp(-(r - 1.5)^2/0.5) cos(2 (theta - 30 deg)). At this
  density (5 vertices within its core) its attractive lobes make the gas cluster:
  g2(0) ~ 2, periodic peaks; the Monte Carlo of its PMF condenses (g2 up to 18) and the
  inversion does not converge (measured with --quick: chi2/dof ~ 4600 after 3 updates).

The "data" are an NVT chain of V_true (``--data-sweeps`` + 100 sweeps) and the stage-3
g2 of ``--data-frames`` of its frames (bins 0.1 on |h_x|, |h_y| <= 6). The inversion
starts from the data's last configuration and the potential of mean force of that g2,
cut off by F_c (h_CO = 5), and runs ``method="imc"`` until chi2/dof <= 1.5
(RefineParams' default target) or ``--iterations`` updates, each an NVT run of
``--sweeps`` production sweeps plus ``--tune`` tuning sweeps, ``--frames`` frames
counted for <T>, Cov(T) and the g2 chi2 (no jump moves: at this density Gaussian moves
decorrelate the fluid).

Reference, measured in the same run: one plain ``monte_carlo`` run of the same length
(the same params, the start potential, the same initial configuration), repeated
``--repeats`` times (mean and spread). The ratio iteration / reference is the
inversion's overhead on its own sampling: the stage-3 count of every frame on the g2
bins, the covariance and the Newton solve, the new potential's table. One core
(numba threads set to 1 here); numba compilation is excluded by a small warm-up.
Printed: per iteration chi2/dof (transposed, mirrored), the largest step, the wall
time, and the potential's error against V_true where the data have > 50 pairs a bin,
0.6 < r < 4; and the floor of the chi2: a run of V_true itself, of one iteration's
length, judged against the data the same way (what an exact inversion would score).
Target: the whole script in under 10 minutes; ``--quick`` (N_v = 400 at the same
density, short chains) is a smoke test of under a minute.

Measured (2-core machine, load ~4, defaults): chi2/dof 6.08 -> 2.63 -> 1.77 -> 1.64 ->
1.47, converged after 4 updates in 148 s; 29.6 +- 1.5 s an iteration against 15.8 +- 0.6 s
for the plain run (ratio 1.87, of which the frame count is 9.3 s); the floor 1.45, so
the default chi2 target 1.5 is only just above what V_true itself scores; rms
|V - V_true| 0.147 (PMF) -> 0.080; the whole script 282 s.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import time

import numpy as np

from forcespace.correlation.g2 import CorrelationParams
from forcespace.montecarlo import MonteCarloParams, box_area, monte_carlo, mu_of_area
from forcespace.montecarlo.compare import (
    comparison_bins,
    sampled_g2_chi2,
    sampled_pair_correlation,
)
from forcespace.montecarlo.inversion import RefineParams, invert_potential, pmf_start
from forcespace.potential import PotentialParams, effective_potential
from forcespace.potential.invert import potential_from_v2
from forcespace.potential.model import tabulate

# the textbook IMC (full Newton steps from the PMF, as measured when this benchmark was
# written), not the refine stage's cautious defaults for tiling data (docs/theory.md 3.1)
TEXTBOOK = dict(start="pmf", backtrack=False, max_step=1.0, basis_dr=0.5)
SIGMA, MU = 15.0, 0.40  # A = 1181
DENSITY = 3000 / box_area(MU, SIGMA)  # 2.54 vertices per force scale^2
CORR = CorrelationParams(h_max=6.0, bin_width=0.1, radial_max=6.0, lobe_r_max=5.0, n_bootstrap=0)
POT = PotentialParams(h_co=5.0)


def v_test(hx: np.ndarray, hy: np.ndarray) -> np.ndarray:
    """The planted potential of tests/montecarlo/test_inversion.py."""
    r, th = np.hypot(hx, hy), np.arctan2(hy, hx)
    return 1.5 * np.exp(-((r / 0.8) ** 2)) + 0.6 * np.exp(-((r - 1.5) ** 2) / 0.5) * np.cos(
        2 * (th - np.pi / 6)
    )


def v_gaussian(hx: np.ndarray, hy: np.ndarray) -> np.ndarray:
    """An anisotropic Gaussian core, long axis (width 1.0) at 30 deg, short axis 0.6."""
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    u, v = c * hx + s * hy, -s * hx + c * hy
    return 2.0 * np.exp(-((u / 1.0) ** 2) - (v / 0.6) ** 2)


PLANTED = {"gaussian": (v_gaussian, 4.0), "test": (v_test, 6.0)}  # (V, its table's range)


def timed(fn, *args, **kwargs):  # type: ignore[no-untyped-def]
    """(result, wall seconds, process CPU seconds) of one call."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0, time.process_time() - c0


def spread(x: np.ndarray) -> str:
    """The sample standard deviation, where there are two values or more."""
    return f"{x.std(ddof=1):.1f}" if x.size > 1 else "n/a"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N_v = 400, short chains (smoke test)")
    ap.add_argument("--potential", choices=sorted(PLANTED), default="gaussian")
    ap.add_argument("--n-v", type=int, default=3000)
    ap.add_argument("--data-sweeps", type=int, default=900)
    ap.add_argument("--data-frames", type=int, default=150)
    ap.add_argument("--sweeps", type=int, default=100)
    ap.add_argument("--tune", type=int, default=20)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    t_script = time.perf_counter()
    if args.quick:
        args.n_v, args.data_sweeps, args.data_frames = 400, 300, 150
        args.sweeps, args.tune, args.frames = 100, 20, 100
        args.iterations, args.repeats = min(args.iterations, 3), 2
    n_v = args.n_v
    mu = MU if n_v == 3000 else mu_of_area(n_v / DENSITY, SIGMA)
    area = box_area(mu, SIGMA)
    v_true, reach = PLANTED[args.potential]
    true = tabulate(v_true, reach, 0.05, kind="custom")
    data_mc = MonteCarloParams(
        n_vertices=n_v, sigma=SIGMA, ensemble="nvt", mu_init=mu, n_sweeps=args.data_sweeps,
        n_tune_sweeps=100, record_every=10, n_saved_frames=args.data_frames, seed=args.seed,
    )  # fmt: skip
    print(f"N_v = {n_v}, sigma = {SIGMA}, mu = {mu:.4f}, A = {area:.0f}, "
          f"rho_v = {n_v / area:.2f}; planted potential {args.potential!r}; one core")  # fmt: skip

    # compile everything on a small system first (excluded from the timings)
    small = data_mc.replace(n_vertices=60, mu_init=0.6, n_sweeps=20, n_tune_sweeps=5,
                            n_saved_frames=10)  # fmt: skip
    warm_target = sampled_pair_correlation(monte_carlo(true, small), CORR)
    invert_potential(
        effective_potential(warm_target, POT), warm_target, small,
        RefineParams(n_iterations=1, r_min=0.0, r_max=5.0, core="paper", n_sweeps=10,
                     n_tune_sweeps=5, n_saved_frames=10, jump_fraction=0.0, min_counts=1,
                     **TEXTBOOK),
    )  # fmt: skip

    data, t_data, _ = timed(monte_carlo, true, data_mc)
    target, t_g2, _ = timed(sampled_pair_correlation, data, CORR)
    print(f"data: {args.data_sweeps} + 100 sweeps of V_true in {t_data:.1f} s "
          f"({1e3 * t_data / (args.data_sweeps + 100):.0f} ms/sweep, vertex acceptance "
          f"{data.vertex_acceptance:.2f}), stage-3 g2 of {args.data_frames} frames in "
          f"{t_g2:.1f} s")  # fmt: skip

    bare = effective_potential(target, POT)
    params = RefineParams(
        method="imc", n_iterations=args.iterations, r_min=0.0, r_max=5.0, core="paper",
        n_sweeps=args.sweeps, n_tune_sweeps=args.tune, n_saved_frames=args.frames,
        jump_fraction=0.0, **TEXTBOOK,
    )  # fmt: skip
    mc = data_mc.replace(seed=args.seed + 1)
    stamps: list[float] = []
    t0 = time.perf_counter()
    (best, history), t_inv, c_inv = timed(
        invert_potential, bare, target, mc, params, initial_s=data.final_s,
        progress=lambda *_: stamps.append(time.perf_counter()),
    )  # fmt: skip
    per_iter = np.diff([t0, *stamps])

    c = 0.5 * (target.x_edges[1:] + target.x_edges[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    r = np.hypot(hx, hy)
    nodes = np.stack([hx, hy], axis=-1)
    mask = (r > 0.6) & (r < 4.0) & (target.counts > 50)
    v_ref = true.evaluate(nodes)

    def error(potential) -> str:  # type: ignore[no-untyped-def]
        d = (potential.evaluate(nodes) - v_ref)[mask]
        return f"rms {np.sqrt(np.mean(d**2)):.3f}, max {np.abs(d).max():.3f}"

    start = potential_from_v2(target.x_edges, target.y_edges, pmf_start(bare, target, 0.0), POT)
    print(f"inversion (imc, {history.n_basis} basis functions, {history.n_bins} comparison "
          f"bins; per iteration {args.sweeps} + {args.tune} sweeps, "
          f"{args.frames} frames):")  # fmt: skip
    for k in range(history.chi2.size):
        print(f"  iteration {k}: chi2/dof {history.chi2[k]:.3f} (transposed "
              f"{history.transposed_chi2[k]:.2f}, mirrored {history.mirrored_chi2[k]:.2f}), "
              f"step {history.step[k]:.3f}, {per_iter[k]:.1f} s")  # fmt: skip
    state = "converged" if history.converged else "NOT converged"
    print(f"  {state} (chi2/dof <= {history.chi2_target}) after {history.chi2.size - 1} "
          f"updates, best = iteration {history.best}; {t_inv:.1f} s in all "
          f"({c_inv:.1f} s CPU)")  # fmt: skip
    print(f"  |V - V_true| where the data have > 50 pairs a bin, 0.6 < r < 4: start (PMF) "
          f"{error(start)}; best {error(best)}")  # fmt: skip

    # the reference: plain runs of one iteration's length, same potential and start
    ref_mc = mc.replace(
        n_sweeps=args.sweeps, n_tune_sweeps=args.tune, n_saved_frames=args.frames,
        record_every=params.record_every, jump_fraction=0.0,
    )  # fmt: skip
    start_nvt = potential_from_v2(
        target.x_edges, target.y_edges, pmf_start(bare, target, 0.0), POT, kind="imc"
    )
    ref_times, ref_cpu = [], []
    for i in range(args.repeats):
        ref_run, t_ref, c_ref = timed(
            monte_carlo, start_nvt, ref_mc.replace(seed=args.seed + 10 + i),
            initial_s=data.final_s,
        )  # fmt: skip
        ref_times.append(t_ref)
        ref_cpu.append(c_ref)
    bins = comparison_bins(target, params.rebin, params.r_min, params.r_max, params.min_counts)
    _, t_count, _ = timed(sampled_g2_chi2, ref_run, target, bins, params.n_blocks)
    # the floor: a run of V_true itself, as long as an iteration, judged like one
    floor_run, t_floor, _ = timed(
        monte_carlo, true, ref_mc.replace(seed=args.seed + 20), initial_s=data.final_s
    )
    floor, _ = sampled_g2_chi2(floor_run, target, bins, params.n_blocks, seed=args.seed)
    print(f"the floor: V_true's own run of one iteration's length scores chi2/dof "
          f"{floor.chi2_per_dof:.3f} (transposed {floor.transposed:.2f}, mirrored "
          f"{floor.mirrored:.2f}) against the data")  # fmt: skip
    ref = np.array(ref_times)
    it = per_iter
    cpu_ratio = (c_inv / it.size) / np.mean(ref_cpu)
    print(f"one iteration: {it.mean():.1f} +- {spread(it)} s (mean +- sd over {it.size}); "
          f"plain monte_carlo of the same length: {ref.mean():.1f} +- {spread(ref)} s "
          f"(over {ref.size}); ratio {it.mean() / ref.mean():.2f} (CPU time: "
          f"{cpu_ratio:.2f})")  # fmt: skip
    print(f"  of which counting {args.frames} frames on the g2 bins + chi2: {t_count:.1f} s "
          f"({1e3 * t_count / args.frames:.0f} ms a frame); iteration - reference - counting "
          f"= {it.mean() - ref.mean() - t_count:.1f} s")  # fmt: skip
    total = t_data + t_g2 + t_inv + ref.sum() + t_count + t_floor
    print(f"wall time: {total:.0f} s after compilation, "
          f"{time.perf_counter() - t_script:.0f} s for the whole script "
          f"(target < 600 s)")  # fmt: skip


if __name__ == "__main__":
    main()
