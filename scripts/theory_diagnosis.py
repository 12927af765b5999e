"""Diagnose the paper's vertex-gas Monte Carlo on a finished study (METHODS.md 5, 6, 11).

Three questions, answered with numbers at a few (phi, sigma) points of a finished
study (default: the demo's (0.76, 10) and (0.72, 1)), each Monte Carlo run at the
data's N_v and tiling box (``physical_box``, ``data_mu``), NVT:

1. Is the paper's potential (stage 4: V2 + hard core h_HC = 0.02 + Fermi cut-off)
   H-stable?  (a) E/N_v every ``--print-every`` sweeps of chains with jump moves
   (``jump_fraction``), which can collapse the gas if collapse pays; (b) an explicit
   construction: E/M of M vertices on a straight chain of spacing d along the most
   attractive direction theta* of V (the minimum over theta of the ray integral of V
   over 0.05 <= |h| <= 0.5), in open space.
2. The paper's literal protocol: Gaussian vertex step of variance 1e-4 (vertex_step
   = 0.01 per component, no tuning), started (a) from a uniform random gas and (b)
   from the data's own vertices (one tiling frame with N_v equal to the rounded mean,
   the one whose area is closest to the mean area; s = lattice^-1 h mod 1, placed in
   the Monte Carlo box). Per chain: statistical inefficiency tau of the energy and the
   detected equilibration start (both in sweeps), E/N_v at the start and at the end,
   the mean of E/N_v over the second half with its error, the rms vertex displacement
   over the run in units of the spacing rho^-1/2, and the g2 distance to the data
   (``compare_g2``: rms of g_MC - g_data over 0.5 <= |h| <= 10, on the 0.1 bins and
   on 0.5 x 0.5 coarse bins) of the last ``--g2-frames`` saved frames. Reference
   distances: a uniform gas (1 and k frames), the start frame of (b) alone, and k
   data frames (a subset of the target, so a lower bound of the noise floor).
3. The same with the tuned step (target acceptance 0.4) and with tuned step + jump
   moves: what equilibrium gives.

Usage (the commands recorded in docs/theory_measurements.md):

    .venv/bin/python scripts/theory_diagnosis.py                      # all questions
    .venv/bin/python scripts/theory_diagnosis.py --points 0.76,10 --sweeps-literal 1000

The runs are distributed over ``--jobs`` processes; random numbers come from
``--seed`` only, so a rerun prints the same tables.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEFAULT_ROOT = "/tmp/demo1/forcespace-demo"
CHAIN_SPACINGS = (0.01, 0.015, 0.02, 0.03, 0.05, 0.1, 0.2)
CHAIN_SIZES = (2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048)
CLOSE = 0.25  # "close pair" radius for the cluster measure [force units]


# ----------------------------------------------------------------------------- data


@dataclass
class Point:
    label: str
    phi: float
    sigma_xy: float
    pot: object
    corr: object
    series: object
    n_v: int
    sigma: float
    mu: float
    area: float


def load_points(root: str, points: list[tuple[float, float]]) -> list[Point]:
    from forcespace.io.hdf5 import load_result
    from forcespace.montecarlo import box_area
    from forcespace.study.config import load_study
    from forcespace.study.pipeline import PIPELINE, REGISTRY
    from forcespace.study.runner import plan_study
    from forcespace.tiling.series import data_mu, physical_box

    rootp = Path(root)
    study = load_study(rootp / "study.toml", registry=REGISTRY)
    tasks = {t.label: t for t in plan_study(study, PIPELINE, rootp)}
    out = []
    for phi, sig in points:
        label = f"phi{phi:g}_sigma{sig:g}"
        paths = {s: tasks[f"{s}[{label}]"].path for s in ("potential", "correlate", "tile")}
        missing = [str(p) for p in paths.values() if not Path(p).exists()]
        if missing:
            sys.exit(f"theory_diagnosis: missing results for {label}: {missing}")
        pot = load_result(paths["potential"])
        corr = load_result(paths["correlate"])
        series = load_result(paths["tile"])
        n_v, sigma = physical_box(series)
        mu = data_mu(series, 0.0, 1.0)
        out.append(Point(label, phi, sig, pot, corr, series, n_v, sigma, mu, box_area(mu, sigma)))
    return out


def data_start(point: Point, seed: int) -> tuple[np.ndarray, int, float]:
    """Fractional coordinates of one data frame (N_v = point.n_v), its index and area."""
    tilings = list(point.series.tilings)
    mean_area = float(np.mean([t.area for t in tilings]))
    nv = np.array([t.heights.shape[0] for t in tilings])
    exact = np.flatnonzero(nv == point.n_v)
    pool = exact if exact.size else np.arange(len(tilings))
    k = int(pool[np.argmin([abs(tilings[i].area - mean_area) for i in pool])])
    t = tilings[k]
    s = np.linalg.solve(np.asarray(t.lattice, float), np.asarray(t.heights, float).T).T
    s -= np.floor(s)
    rng = np.random.default_rng(seed)
    if len(s) > point.n_v:  # trim
        s = s[np.sort(rng.choice(len(s), point.n_v, replace=False))]
    elif len(s) < point.n_v:  # pad with uniform vertices
        s = np.vstack([s, rng.random((point.n_v - len(s), 2))])
    return s, k, float(t.area)


def energy_in_lattice(h: np.ndarray, lattice: np.ndarray, pot) -> float:
    """U (pairs once, all images) of heights ``h`` in the periodic box ``lattice`` (columns)."""
    from forcespace.montecarlo.cells import build_grid
    from forcespace.montecarlo.energy import grid_sums

    s = np.linalg.solve(lattice, h.T).T
    s -= np.floor(s)
    return float(grid_sums(build_grid(s, lattice, pot.cutoff, 5), pot)[0])


def close_pairs(
    h: np.ndarray, lattice: np.ndarray, radius: float = CLOSE
) -> tuple[float, float, float]:
    """(mean neighbours within ``radius``, m = 2 order |<e^{2 i theta}>|, its angle [deg])."""
    from forcespace.geometry.box import lagrange_gauss_reduce

    red, _ = lagrange_gauss_reduce(np.asarray(lattice, float))
    n = len(h)
    i, j = np.triu_indices(n, 1)
    t = (h[j] - h[i]) @ np.linalg.inv(red).T
    t -= np.rint(t)
    best = np.full(len(i), np.inf)
    best_d = np.zeros((len(i), 2))
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            dd = (t + np.array([a, b])) @ red.T
            r = np.hypot(dd[:, 0], dd[:, 1])
            better = r < best
            best[better], best_d[better] = r[better], dd[better]
    close = best_d[best < radius]
    count = len(close)
    z = np.exp(2j * np.arctan2(close[:, 1], close[:, 0])).sum()
    mean_nb = 2.0 * count / n
    if count == 0:
        return mean_nb, math.nan, math.nan
    z /= count
    return mean_nb, float(abs(z)), float(np.degrees(0.5 * np.angle(z)) % 180.0)


# ------------------------------------------------------------------------ chain


def chain_table(pot) -> tuple[float, float, np.ndarray, np.ndarray, tuple[float, float]]:
    """The open-chain construction of question 1.

    Returns theta* [deg] (minimum over theta of the ray integral of V over 0.05 <= |h|
    <= 0.5), that integral, E/M (len(spacings), len(sizes)) of an open chain of M
    vertices at spacing d along theta*, the infinite-chain E/M = sum_{k >= 1} V(k d e)
    for each spacing, and (d, E/M) of the best infinite chain on a fine grid of d.
    """
    th = np.radians(np.arange(0.0, 180.0, 1.0))
    r = np.linspace(0.05, 0.5, 46)
    dh = np.stack([np.outer(np.cos(th), r), np.outer(np.sin(th), r)], -1)
    ray = pot.evaluate(dh).mean(axis=1) * (r[-1] - r[0])
    k = int(np.argmin(ray))
    e = np.array([math.cos(th[k]), math.sin(th[k])])

    def infinite(d: float) -> float:
        lags = np.arange(1, math.ceil(pot.cutoff / d) + 1)
        return float(np.sum(pot.evaluate(lags[:, None] * d * e)))

    table = np.zeros((len(CHAIN_SPACINGS), len(CHAIN_SIZES)))
    for i, d in enumerate(CHAIN_SPACINGS):
        for j, m in enumerate(CHAIN_SIZES):
            # E = sum_{k=1}^{M-1} (M - k) V(k d e): the pair energy of an open chain
            lags = np.arange(1, m)
            v = pot.evaluate(lags[:, None] * d * e)
            table[i, j] = float(np.sum((m - lags) * v)) / m
    inf = np.array([infinite(d) for d in CHAIN_SPACINGS])
    fine = np.geomspace(0.008, 0.2, 120)
    e_fine = np.array([infinite(d) for d in fine])
    best = int(np.argmin(e_fine))
    return (
        float(np.degrees(th[k])),
        float(ray[k]),
        table,
        inf,
        (float(fine[best]), float(e_fine[best])),
    )


# ------------------------------------------------------------------------ MC runs


@dataclass(frozen=True)
class RunSpec:
    point: int
    protocol: str  # "literal", "tuned", "jump"
    start: str  # "random", "data"


def mc_params(point: Point, protocol: str, args, seed: int):
    from forcespace.montecarlo import MonteCarloParams

    common = dict(
        n_vertices=point.n_v, sigma=point.sigma, mu_init=point.mu, ensemble="nvt",
        record_every=args.record_every, n_saved_frames=args.saved_frames, seed=seed,
    )  # fmt: skip
    if protocol == "literal":  # the paper: variance 1e-4, no tuning
        return MonteCarloParams(
            n_sweeps=args.sweeps_literal, n_tune_sweeps=0, vertex_step=0.01, **common
        )
    tune = args.tune_sweeps
    jump = args.jump_fraction if protocol == "jump" else 0.0
    total = args.sweeps_jump if protocol == "jump" else args.sweeps_tuned
    return MonteCarloParams(
        n_sweeps=total - tune, n_tune_sweeps=tune, vertex_step=0.1,
        target_acceptance=0.4, jump_fraction=jump, **common,
    )  # fmt: skip


_POINTS: list[Point] = []


def _run_one(job: tuple[RunSpec, object, np.ndarray]):
    from forcespace.montecarlo import monte_carlo, tiling_box, total_energy

    spec, params, s0 = job
    point = _POINTS[spec.point]
    t0 = time.time()
    e0 = total_energy(s0, point.mu, point.sigma, point.pot)
    run = monte_carlo(point.pot, params, initial_s=s0)
    # rms displacement, minimum image in the (fixed, NVT) box
    disp = rms_displacement(s0, run.final_s, tiling_box(point.mu, point.sigma))
    return spec, run, e0, disp, time.time() - t0


def run_all(points: list[Point], args) -> dict[RunSpec, tuple]:
    global _POINTS
    _POINTS = points
    jobs = []
    for ip, p in enumerate(points):
        s_data, _, _ = data_start(p, args.seed)
        s_rand = np.random.default_rng(args.seed + 1000 * ip).random((p.n_v, 2))
        for k, protocol in enumerate(("literal", "tuned", "jump")):
            for j, (start, s0) in enumerate((("random", s_rand), ("data", s_data))):
                seed = args.seed + 100 * ip + 10 * k + j
                jobs.append((RunSpec(ip, protocol, start), mc_params(p, protocol, args, seed), s0))
    # largest boxes of neighbours first (cost ~ N_v^2 / A)
    jobs.sort(key=lambda j: -(points[j[0].point].n_v ** 2) / points[j[0].point].area)
    results = {}
    if args.jobs > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            for spec, run, e0, disp, dt in ex.map(_run_one, jobs):
                results[spec] = (run, e0, disp, dt)
    else:
        for job in jobs:
            spec, run, e0, disp, dt = _run_one(job)
            results[spec] = (run, e0, disp, dt)
    return results


# -------------------------------------------------------------------- analysis


def series_stats(energy: np.ndarray, n_v: int, record_every: int) -> dict[str, float]:
    from forcespace.stats import detect_equilibration, statistical_inefficiency

    x = np.asarray(energy, float) / n_v
    g = statistical_inefficiency(x)
    t0, _, _ = detect_equilibration(x)
    half = x[len(x) // 2 :]
    g_half = statistical_inefficiency(half)
    err = math.sqrt(g_half * float(half.var(ddof=1)) / len(half))
    tail = x[-max(1, len(x) // 10) :]
    return {
        "tau": g * record_every,
        "t0": t0 * record_every,
        "n_eff": len(x) / g,
        "mean2": float(half.mean()),
        "err2": err,
        "end": float(tail.mean()),
    }


def g2_distance(corr, frames, rebin: int = 5, r_min: float = 0.5, r_max: float = 10.0):
    """(compare_g2 distance, the same rms on rebin x rebin coarse bins) to the data g2.

    Both g2 are symmetrized in h -> -h; the coarse bins (0.5 x 0.5 for the demo's
    0.1 bins) hold rebin^2 times the pairs, so the counting noise of a few frames of
    a few hundred vertices (about one pair per fine bin and frame) drops by rebin.
    """
    from forcespace.correlation import g2 as stage3
    from forcespace.montecarlo import compare_g2
    from forcespace.montecarlo.compare import _coarse

    pc = stage3.pair_correlation(frames, corr.params, n_threads=1)
    fine = compare_g2(corr, pc, r_min, r_max).distance

    def sym(g):
        g = np.asarray(g, float)
        return _coarse(0.5 * (g + g[::-1, ::-1]), rebin) / rebin**2

    edges = np.asarray(corr.x_edges, float)
    w = (edges[1] - edges[0]) * rebin
    m = (len(edges) - 1) // rebin
    c = edges[0] + w * (np.arange(m) + 0.5)
    r = np.hypot(*np.meshgrid(c, c, indexing="ij"))
    mask = (r >= r_min) & (r <= r_max)
    coarse = float(np.sqrt(np.mean((sym(pc.g2) - sym(corr.g2))[mask] ** 2)))
    return fine, coarse


def _d(x) -> str:
    return f"{x[0]:.3f} / {x[1]:.3f}"


@dataclass
class _Frame:
    heights: np.ndarray
    lattice: np.ndarray


def reference_distances(point: Point, k: int, seed: int) -> str:
    """g2 distances of reference frame sets (same N_v and MC box unless noted).

    A uniform gas (1 frame and k frames), the start frame of chains (b) in the MC
    box (1 frame: a chain that does not move keeps about this value) and k data
    frames in their own lattices (the noise floor of k independent data frames).
    """
    from forcespace.montecarlo import tiling_box

    m = tiling_box(point.mu, point.sigma)
    rng = np.random.default_rng(seed)
    gas = [_Frame(rng.random((point.n_v, 2)) @ m.T, m) for _ in range(k)]
    tilings = list(point.series.tilings)
    idx = np.linspace(0, len(tilings) - 1, k).round().astype(int)
    data = [
        _Frame(np.asarray(tilings[i].heights, float), np.asarray(tilings[i].lattice, float))
        for i in idx
    ]
    s_d, _, _ = data_start(point, seed)
    start = [_Frame(s_d @ m.T, m)]
    d = {
        "gas x1": g2_distance(point.corr, gas[:1]),
        f"gas x{k}": g2_distance(point.corr, gas),
        "start frame x1": g2_distance(point.corr, start),
        f"data frames x{k}": g2_distance(point.corr, data),
    }
    return ", ".join(f"{name} {_d(v)}" for name, v in d.items())


def rms_displacement(s0: np.ndarray, s1: np.ndarray, matrix: np.ndarray) -> float:
    """rms of the minimum-image displacement s0 -> s1 in the box ``matrix`` (columns)."""
    from forcespace.geometry.box import lagrange_gauss_reduce

    red, uni = lagrange_gauss_reduce(np.asarray(matrix, float))
    t = (np.asarray(s1) - np.asarray(s0)) @ np.linalg.inv(uni).T
    t -= np.rint(t)
    best = np.full(len(t), np.inf)
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            dd = (t + np.array([a, b])) @ red.T
            best = np.minimum(best, np.hypot(dd[:, 0], dd[:, 1]))
    return float(np.sqrt(np.mean(best**2)))


def fmt(x: float, p: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "nan"
    return f"{x:.{p}f}"


def print_table(title: str, header: list[str], rows: list[list[str]]) -> None:
    print(f"\n### {title}\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    sys.stdout.flush()


# ------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default=DEFAULT_ROOT, help="finished study directory")
    ap.add_argument("--points", nargs="+", default=["0.76,10", "0.72,1"], help="phi,sigma")
    ap.add_argument("--sweeps-literal", type=int, default=3000, help="sweeps, literal chains")
    ap.add_argument("--sweeps-tuned", type=int, default=1500, help="sweeps (with tuning), tuned")
    ap.add_argument("--sweeps-jump", type=int, default=2000, help="sweeps (with tuning), jump")
    ap.add_argument("--tune-sweeps", type=int, default=200, help="tuning sweeps (tuned, jump)")
    ap.add_argument("--jump-fraction", type=float, default=0.5)
    ap.add_argument("--record-every", type=int, default=10)
    ap.add_argument("--print-every", type=int, default=300)
    ap.add_argument("--saved-frames", type=int, default=20)
    ap.add_argument("--g2-frames", type=int, default=10, help="last saved frames for the g2")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--jobs", type=int, default=2, help="processes for the MC chains")
    ap.add_argument("--only", choices=("chain", "mc", "all"), default="all")
    args = ap.parse_args(argv)
    if args.print_every % args.record_every or args.tune_sweeps % args.record_every:
        ap.error("--print-every and --tune-sweeps must be multiples of --record-every")
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    t_start = time.time()
    pts = [tuple(float(v) for v in s.split(",")) for s in args.points]
    points = load_points(args.root, pts)  # type: ignore[arg-type]
    print(
        f"# theory_diagnosis: root {args.root}, seed {args.seed}, sweeps literal "
        f"{args.sweeps_literal} / tuned {args.sweeps_tuned} / jump {args.sweeps_jump}"
    )
    rows = []
    for p in points:
        rho = p.n_v / p.area
        rows.append([p.label, str(p.n_v), fmt(p.sigma, 2), fmt(p.mu, 4), fmt(p.area, 1),
                     fmt(rho, 3), fmt(rho ** -0.5, 3), fmt(p.pot.cutoff, 2)])  # fmt: skip
    print_table(
        "Points: data N_v, sigma_box, mu (from the mean area), A, rho_v, spacing rho^-1/2, "
        "V cut-off",
        ["point", "N_v", "sigma_box", "mu", "A", "rho_v", "rho^-1/2", "r_c"], rows,
    )  # fmt: skip

    # ---------------- data energies (own lattices) and cluster measure of the data
    data_e = {}
    rows = []
    for p in points:
        import dataclasses

        from forcespace.montecarlo import total_energy

        tilings = list(p.series.tilings)
        smooth = dataclasses.replace(p.pot, hc_amplitude=0.0)  # V without the hard core
        e_full, e_smooth, n_core = [], [], []
        for t in tilings:
            h, lat = np.asarray(t.heights, float), np.asarray(t.lattice, float)
            e_full.append(energy_in_lattice(h, lat, p.pot) / len(h))
            e_smooth.append(energy_in_lattice(h, lat, smooth) / len(h))
            n_core.append(close_pairs(h, lat, p.pot.h_hc)[0] * len(h) / 2)
        s_d, k, a_k = data_start(p, args.seed)
        e_start = total_energy(s_d, p.mu, p.sigma, p.pot) / p.n_v
        t = tilings[k]
        nb, order, ang = close_pairs(np.asarray(t.heights, float), np.asarray(t.lattice, float))
        data_e[p.label] = (float(np.median(e_full)), nb, order, ang)
        se = np.std(e_smooth, ddof=1) / math.sqrt(len(e_smooth))
        rows.append([p.label, str(len(tilings)), fmt(float(np.median(e_full))),
                     f"{np.mean(e_smooth):.3f} +- {se:.3f}", fmt(float(np.mean(n_core)), 1),
                     f"{k} (N_v {t.heights.shape[0]}, A {a_k:.0f})", fmt(e_start),
                     fmt(nb, 2), fmt(order, 2), fmt(ang, 0)])  # fmt: skip
    print_table(
        "Data: E/N_v of the tiling frames in their own lattices (median over frames: the full "
        "V, which is huge or infinite for frames with pairs closer than h_HC; mean +- s.e. of "
        "V without the hard core), pairs with |h| < h_HC per frame, the start frame of chains "
        "(b) and its E/N_v placed in the MC box, close pairs (|h| < 0.25) of that frame",
        ["point", "frames", "median E/N_v (full V)", "E/N_v (V - V_HC)", "pairs < h_HC",
         "start frame", "E/N_v start (MC box)", "neighbours < 0.25", "m=2 order",
         "angle [deg]"], rows,
    )  # fmt: skip

    # ---------------- Q1b: chain construction
    if args.only in ("chain", "all"):
        for p in points:
            theta, ray, table, inf, (d_best, e_best) = chain_table(p.pot)
            rows = [
                [f"{d:g}"] + [fmt(v, 2) for v in table[i]] + [fmt(inf[i], 2)]
                for i, d in enumerate(CHAIN_SPACINGS)
            ]
            rows.append(
                ["min over d"] + [fmt(v, 2) for v in table.min(axis=0)] + [fmt(inf.min(), 2)]
            )
            hc = ", ".join(
                f"{d:g}: {math.expm1((p.pot.h_hc / d) ** 2):.2f}" for d in CHAIN_SPACINGS[:4]
            )
            print_table(
                f"Q1b {p.label}: E/M of an open straight chain of M vertices, spacing d, along "
                f"theta* = {theta:.0f} deg (ray integral of V over 0.05-0.5: {ray:.4f}); "
                f"V_HC(d) alone: {hc}; best infinite chain (column inf) on a fine grid of d "
                f"in [0.008, 0.2]: "
                f"d = {d_best:.4f}, E/M = {e_best:.2f}",
                ["d \\ M"] + [str(m) for m in CHAIN_SIZES] + ["inf"], rows,
            )  # fmt: skip
    if args.only == "chain":
        return 0

    # ---------------- the chains
    t_mc = time.time()
    results = run_all(points, args)
    print(f"\n(Monte Carlo chains: {time.time() - t_mc:.0f} s with {args.jobs} processes)")
    order = [("literal", "random"), ("literal", "data"), ("tuned", "random"), ("tuned", "data"),
             ("jump", "random"), ("jump", "data")]  # fmt: skip
    names = {
        "literal": "literal (step 0.01)",
        "tuned": "tuned step",
        "jump": f"tuned + jump {args.jump_fraction:g}",
    }
    for ip, p in enumerate(points):
        # Q1a trace: E/N_v every print_every sweeps, all six chains
        header = ["sweep"] + [f"{names[a]}, {b}" for a, b in order]
        rows = []
        longest = max(args.sweeps_literal, args.sweeps_tuned, args.sweeps_jump)
        for sweep in range(0, longest + 1, args.print_every):
            row = [str(sweep)]
            for a, b in order:
                run, e0, _, _ = results[RunSpec(ip, a, b)]
                tune = run.params.n_tune_sweeps
                if sweep == 0:
                    row.append(fmt(e0 / p.n_v))
                    continue
                prod = sweep - tune
                hit = np.flatnonzero(run.sweep == prod)
                if hit.size:
                    row.append(fmt(float(run.energy[hit[0]]) / p.n_v))
                else:
                    row.append("(tuning)" if prod <= 0 else "")
            rows.append(row)
        print_table(
            f"Q1a/Q2/Q3 {p.label}: E/N_v along the chains (NVT, N_v {p.n_v}, mu {p.mu:.4f}; "
            f"jump and tuned chains tune the step during the first {args.tune_sweeps} sweeps)",
            header, rows,
        )  # fmt: skip
        refs = reference_distances(p, args.g2_frames, args.seed + 5)
        spacing = (p.n_v / p.area) ** -0.5
        rows = []
        for a, b in order:
            run, e0, disp, dt = results[RunSpec(ip, a, b)]
            st = series_stats(run.energy, p.n_v, args.record_every)
            frames = run.frames()[-args.g2_frames :]
            dist = g2_distance(p.corr, frames)
            last = frames[-1]
            nb, order2, ang = close_pairs(last.heights, last.lattice)
            step = run.vertex_step
            acc = run.vertex_acceptance
            diffuse = spacing**2 / (2.0 * acc * step**2)  # sweeps to diffuse one spacing
            diffuse_s = f"{diffuse:.0f}" if a != "jump" else f"{diffuse:.0f} (+jumps)"
            rows.append([
                f"{names[a]}, {b}", fmt(step, 4), fmt(acc, 3), fmt(st["tau"], 0),
                fmt(st["n_eff"], 1),
                str(int(st["t0"]) + run.params.n_tune_sweeps), fmt(e0 / p.n_v), fmt(st["end"]),
                f"{st['mean2']:.3f} +- {st['err2']:.3f}", fmt(disp / spacing, 2), diffuse_s,
                _d(dist), fmt(nb, 1), fmt(order2, 2), fmt(ang, 0), f"{dt:.0f}",
            ])  # fmt: skip
        print_table(
            f"Q2/Q3 {p.label}: diagnostics per chain (tau, equilibration "
            f"start in sweeps, resolution {args.record_every}; 'mean 2nd half' +- sqrt(g var/n); "
            f"disp = rms displacement start->end / rho^-1/2 = {spacing:.3f}; 'sweeps/spacing' = "
            f"rho^-1 / (2 acc step^2); g2 distance (fine 0.1 / coarse 0.5 bins) of the last "
            f"{args.g2_frames} saved frames, "
            f"references: {refs}; "
            f"data close pairs: {data_e[p.label][1]:.1f} neighbours < {CLOSE}, m=2 order "
            f"{data_e[p.label][2]:.2f})",
            ["chain", "step", "acc", "tau_E", "n_eff", "equil. start", "E/N start", "E/N end",
             "E/N mean 2nd half", "disp", "sweeps/spacing", "g2 dist fine / coarse", "nb<0.25",
             "m=2", "angle", "time [s]"], rows,
        )  # fmt: skip
        rows = []
        for a in ("literal", "tuned", "jump"):
            sa = series_stats(results[RunSpec(ip, a, "random")][0].energy, p.n_v, args.record_every)
            sb = series_stats(results[RunSpec(ip, a, "data")][0].energy, p.n_v, args.record_every)
            diff = sa["mean2"] - sb["mean2"]
            err = math.hypot(sa["err2"], sb["err2"])
            z = diff / err if err > 0 else math.inf
            rows.append([names[a], fmt(sa["mean2"]), fmt(sb["mean2"]), fmt(diff), fmt(z, 1)])
        print_table(
            f"Q2/Q3 {p.label}: do the two starts agree? (E/N_v, mean of the second half)",
            ["protocol", "random start", "data start", "difference", "z"], rows,
        )  # fmt: skip
    print(f"\n(total {time.time() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
