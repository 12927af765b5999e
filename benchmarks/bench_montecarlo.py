"""Benchmark of stages 4-5: pair-potential evaluations/s and MC sweeps/s at N_v = 3000.

Reference, measured in the same run: a plain NumPy implementation of the same
bilinear table lookup (vectorised over pairs), and a plain NumPy Metropolis vertex
move (energy of the moved vertex against all N - 1 others through minimum images
in the reduced box). The 10^4-sweep time is extrapolated from a few sweeps.

Run: ``python benchmarks/bench_montecarlo.py``
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

from forcespace.geometry.box import lagrange_gauss_reduce
from forcespace.montecarlo import MonteCarloParams, box_area, monte_carlo, tiling_box
from forcespace.potential import PotentialParams, effective_potential
from forcespace.potential.table import evaluate_many

N_V, MU = 3000, 0.3572


def data_like_potential():
    """A potential with the seed's structure: 4-fold lobes, hard core, Fermi cut-off."""
    edges = np.linspace(-12.0, 12.0, 241)
    c = 0.5 * (edges[1:] + edges[:-1])
    hx, hy = np.meshgrid(c, c, indexing="ij")
    r, th = np.hypot(hx, hy), np.arctan2(hy, hx)
    g2 = (1 + 2 * np.exp(-r)) * (1 + 0.3 * np.exp(-r / 3) * np.sin(2 * th))
    pc = SimpleNamespace(x_edges=edges, y_edges=edges, g2=g2, counts=np.full(g2.shape, 10**4))
    return effective_potential(pc, PotentialParams())


def numpy_energy(dh, args):
    """The kernel of forcespace.potential.table in plain NumPy."""
    x0, y0, ix_, iy_, table, rc2, hc2, amp, _ = args
    r2 = np.einsum("ij,ij->i", dh, dh)
    inside = r2 < rc2
    d = dh[inside]
    fx, fy = (d[:, 0] - x0) * ix_, (d[:, 1] - y0) * iy_
    i, j = fx.astype(np.int64), fy.astype(np.int64)
    u, v = fx - i, fy - j
    t = (1 - v) * (table[i, j] + u * (table[i + 1, j] - table[i, j])) + v * (
        table[i, j + 1] + u * (table[i + 1, j + 1] - table[i, j + 1])
    )
    out = np.zeros(len(dh))
    with np.errstate(divide="ignore"):
        out[inside] = t + amp * np.expm1(hc2 / r2[inside])
    return out


def best_rate(func, n, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - t0)
    return n / best


def numpy_sweep_rate(potential, s, n_moves, rng):
    """Metropolis vertex moves in plain NumPy: moves per second."""
    m = tiling_box(MU)
    red, _ = lagrange_gauss_reduce(m)
    inv = np.linalg.inv(red)
    h = s @ m.T
    args = potential.kernel_args()

    def energy(i, hi):
        dt = (h - hi) @ inv.T
        dt -= np.rint(dt)
        dh = dt @ red.T
        e = numpy_energy(dh, args)
        e[i] = 0.0
        return e.sum()  # nearest image only (enough for timing: r_c < half the box here)

    t0 = time.perf_counter()
    for _ in range(n_moves):
        i = rng.integers(len(h))
        new = h[i] + 0.1 * rng.standard_normal(2)
        if rng.random() < np.exp(-(energy(i, new) - energy(i, h[i]))):
            h[i] = new
    return n_moves / (time.perf_counter() - t0)


def main() -> None:
    rng = np.random.default_rng(0)
    potential = data_like_potential()
    args = potential.kernel_args()
    rc = potential.cutoff
    r = rc * np.sqrt(rng.random(2_000_000))
    th = rng.uniform(0, 2 * np.pi, r.size)
    dh = np.column_stack([r * np.cos(th), r * np.sin(th)])
    evaluate_many(dh[:10], args)
    numba_rate = best_rate(lambda: evaluate_many(dh, args), len(dh))
    numpy_rate = best_rate(lambda: numpy_energy(dh, args), len(dh))
    print(f"pair evaluations/s (within r_c = {rc:.2f}): numba {numba_rate:.3g}, "
          f"numpy {numpy_rate:.3g}, ratio {numba_rate / numpy_rate:.1f}")  # fmt: skip

    area = box_area(MU)
    pairs_per_move = 2 * (N_V - 1) * np.pi * rc**2 / area
    params = MonteCarloParams(n_vertices=N_V, mu_init=MU, n_sweeps=2, n_tune_sweeps=0,
                              record_every=10, vertex_step=0.3, box_move_every=1,
                              cells_per_cutoff=5)  # fmt: skip
    monte_carlo(potential, params.replace(n_vertices=50))  # compile
    n_sweeps = 10
    t0, c0 = time.perf_counter(), time.process_time()
    run = monte_carlo(potential, params.replace(n_sweeps=n_sweeps, box_move_every=10))
    per_sweep = (time.perf_counter() - t0) / n_sweeps
    cpu_per_sweep = (time.process_time() - c0) / n_sweeps
    t0 = time.perf_counter()
    monte_carlo(potential, params.replace(n_sweeps=n_sweeps, box_move_every=1))
    per_sweep_box = (time.perf_counter() - t0) / n_sweeps
    np_moves = numpy_sweep_rate(potential, rng.random((N_V, 2)), 200, rng)
    sweep_rate = 1.0 / per_sweep
    numpy_sweeps = np_moves / N_V
    print(f"N_v = {N_V}, mu = {MU}: {sweep_rate:.3g} sweeps/s (box move every 10 sweeps; "
          f"{1 / per_sweep_box:.3g} with one every sweep), numpy {numpy_sweeps:.3g} sweeps/s, "
          f"ratio {sweep_rate / numpy_sweeps:.0f}")  # fmt: skip
    in_range = pairs_per_move * N_V * sweep_rate
    print(f"  in-range pair evaluations in sweeps: {in_range:.3g}/s ({pairs_per_move:.0f} per "
          f"move); vertex acceptance {run.vertex_acceptance:.2f}")  # fmt: skip
    print(f"  extrapolated 10^4-sweep NPT run: {1e4 * per_sweep / 60:.1f} min wall, "
          f"{1e4 * cpu_per_sweep / 60:.1f} min CPU (target < 30 min; shared machine)")  # fmt: skip


if __name__ == "__main__":
    main()
