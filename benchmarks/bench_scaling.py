"""Benchmark of stage 1's scaling: ms per step and s per strain at N = 500 ... 4000, fitted.

    python benchmarks/bench_scaling.py [--sizes 500 1000 2000 4000] [--phi 0.76] [--sigma 10]
        [--warmup-strain 0.15] [--steps 240] [--repeats 4] [--seed 1] [--solver auto]

One state point (default phi = 0.76, sigma = 10 sigma0; every other parameter is the
simulator's default: springs, integrator, disp_max, skin, back-end), one core (BLAS and
numba threads set to 1 here), process CPU time (the estimate's clock). For each N:

1. **warm-up**: a random start (``--seed``) is sheared for ``--warmup-strain`` (default
   0.15, untimed except for its total), which forms the contact network: at N = 500 the
   contact number Z = 2 (contacts)/N grows from 0 to about 1.3 by strain 0.15 and 1.5 by
   0.2, peaks near 2.1 at strain 0.3-0.5 and settles near 1.8 by strain 1 (measured for
   this script). A steady start (strain ~1, ~15,000 steps) would cost ~25 CPU minutes at
   N = 4000 alone, and 0.2 strain made the default run 12 minutes at load 5, so the
   state is a sheared, contact-rich transient; Z at its end and over the timed run is
   printed;
2. **timed run**: ``--repeats`` x (``--steps`` / ``--repeats``) steps, each step followed
   by one call of the estimate's own reference kernel at that N
   (``forcespace.estimate._Stepper.reference``: one numeric factorization of the
   resistance matrix of a phi = 0.78, sigma = 10 run 40 steps after a random start, plus
   one solve of two right-hand sides; :func:`forcespace.estimate.factor_kernel`), timed
   back to back so that a burst of load hits both. Per repeat: the median step and the
   median kernel; printed: the median over repeats with the min-max spread, and the mean
   step over all timed steps (with Verlet-list rebuilds, each a new symbolic analysis);
3. **steps per strain**: the timed steps over the strain they covered (the adaptive
   Euler step dt = disp_max / v_max, or the spring bound); seconds per strain = median
   ms per step x steps per strain (the "with rebuilds" column uses the mean step).
4. **load meter**: the estimate's kernel at N = 500, whose quiet time is in the
   references, timed 3 times after each repeat at every N; "load x" is its median over
   that quiet time, and the "/ load x" fits divide each N's figure by its own load x,
   so a load that changes during the run (it does: the N = 4000 part runs minutes after
   the N = 500 one) does not tilt the exponent. (A 500-particle factorization feels a
   shared cache less than a 4000-particle one: the correction is first-order.)

Then a least-squares fit of log y = log A + b log N for ms/step, s/strain, the kernel
and steps/strain, with the standard error of b (from the residuals; none with two
sizes), beside LF_DEM's two measured steps (``forcespace.estimate.LFDEM_STEP_S``:
6.5 ms at N = 500, 45.7 ms at N = 2000, one core of this machine kind, OpenBLAS CHOLMOD)
and their exponent log(45.7/6.5)/log 4. The ratio forcespace / LF_DEM at those N is
taken as the estimate takes it (issue 16, item 2), so that it holds under load:
(step / kernel, same run) / (LF_DEM's step / the kernel's quiet time,
``forcespace/data/estimate_references.json``). The load averages are printed before
and after each N.

The steps per strain are those of the transient after ``--warmup-strain``: below the
steady state (12,700 at (0.76, 10), N = 500, explicit springs:
forcespace/data/steps_per_strain.json) and growing with N (v_max is an extreme over N
particles); so the s/strain exponent carries that growth at equal strain history.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import dataclasses
import datetime as dt
import math
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import forcespace.estimate as est
from forcespace.estimate import (
    LFDEM_STEP_S,
    Timing,
    factor_kernel,
    lfdem_steps_per_strain,
    load_references,
    machine_load,
)
from forcespace.suspension.initial import random_configuration
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.resistance import resolve_solver
from forcespace.suspension.state import Model
from forcespace.suspension.step import simulator


@dataclasses.dataclass(frozen=True)
class PowerLaw:
    """y = prefactor N^exponent, fitted by least squares in log-log.

    ``stderr`` is the standard error of the exponent from the residuals (nan with two
    points, which the line passes through exactly).

    >>> fit = fit_power_law([500, 2000], [6.5, 45.7])
    >>> round(fit.exponent, 3), math.isnan(fit.stderr)
    (1.407, True)
    """

    exponent: float
    stderr: float
    prefactor: float
    points: int


def fit_power_law(n: Sequence[float], y: Sequence[float]) -> PowerLaw:
    """Fit log y = log A + b log n (ordinary least squares); the exponent's standard error
    is sqrt(s^2 / S_xx), s^2 = (residual sum of squares) / (points - 2)."""
    x, v = np.log(np.asarray(n, dtype=float)), np.log(np.asarray(y, dtype=float))
    if x.shape != v.shape or x.size < 2 or np.ptp(x) == 0:
        raise ValueError(f"a power law needs two or more distinct sizes, got {list(n)}")
    b, a = np.polyfit(x, v, 1)
    resid = v - (a + b * x)
    sxx = float(np.sum((x - x.mean()) ** 2))
    se = math.sqrt(float(resid @ resid) / (x.size - 2) / sxx) if x.size > 2 else math.nan
    return PowerLaw(float(b), se, float(math.exp(a)), int(x.size))


def contact_number(state) -> float:
    """Z = 2 (pairs in contact) / N."""
    return 2.0 * float(np.count_nonzero(state.contact_state)) / state.radii.shape[0]


@dataclasses.dataclass(frozen=True)
class SizeResult:
    n: int
    backend: str
    springs: str
    pairs: int
    z_warm: float  # Z at the end of the warm-up
    z_timed: float  # mean Z over the timed run
    warmup_steps: int
    warmup_strain: float
    warmup_cpu_s: float
    warmup_wall_s: float
    timing: Timing  # per-repeat median step and median kernel [s]
    mean_step_s: float  # over every timed step, rebuilds included
    rebuilds: int  # Verlet-list rebuilds in the timed run
    steps_per_strain: float  # timed steps / strain covered
    late_steps_per_strain: float  # the same over the last quarter of the warm-up
    load_before: tuple[float, float, float]
    load_after: tuple[float, float, float]
    meter_s: tuple[float, ...] = ()  # the load meter's kernel after each repeat [s]

    @property
    def s_per_strain(self) -> float:
        return self.timing.median * self.steps_per_strain

    @property
    def s_per_strain_rebuilds(self) -> float:
        return self.mean_step_s * self.steps_per_strain

    def slowdown(self, quiet_s: float | None) -> float | None:
        """The load meter's median over its quiet time (None without either)."""
        if quiet_s is None or not self.meter_s:
            return None
        return float(np.median(self.meter_s)) / quiet_s


def measure(
    n: int, phi: float, sigma: float, warmup_strain: float, steps: int, repeats: int, seed: int,
    solver: str, meter=None,
) -> SizeResult:  # fmt: skip
    """Warm up, then time ``steps`` steps in ``repeats`` blocks (the module docstring);
    ``meter`` (an ``estimate._Stepper``) times its kernel 3 times after each block."""
    load_before = machine_load()[0]
    clock = getattr(est, "_clock", time.process_time)  # the estimate's clock (CPU time)
    p = SuspensionParams(n_particles=n, phi=phi, sigma=sigma, solver=solver)
    model = Model.from_params(p)
    backend = resolve_solver(p.solver, n)
    x, radii, side = random_configuration(n, phi, np.random.default_rng(seed))
    sim = simulator(model, backend, p.integrator)
    state = sim.init(x, radii, (side, side))
    wall0, cpu0, k = time.perf_counter(), clock(), 0
    marks = []  # (step, strain) through the last quarter of the warm-up
    while state.strain < warmup_strain:
        state = sim.step(state, sim.evaluate(state))
        k += 1
        if state.strain >= 0.75 * warmup_strain:
            marks.append((k, state.strain))
    warm_cpu, warm_wall = clock() - cpu0, time.perf_counter() - wall0
    late = (
        (marks[-1][0] - marks[0][0]) / (marks[-1][1] - marks[0][1])
        if len(marks) > 1 and marks[-1][1] > marks[0][1]
        else math.nan
    )
    z_warm = contact_number(state)
    kernel = est._Stepper(n, backend)  # the estimate's reference kernel at this N
    kernel.reference(1)  # its symbolic analysis, outside the timing
    per = max(1, steps // repeats)
    s0, rebuilds, all_steps, z_sum = state.strain, 0, [], 0.0
    med_step, med_ref, meter_s = [], [], []
    for _ in range(repeats):
        times, refs = [], []
        for _ in range(per):
            pairs = state.pair_i
            t0 = clock()
            state = sim.step(state, sim.evaluate(state))
            times.append(clock() - t0)
            refs.append(kernel.reference(1))
            rebuilds += state.pair_i is not pairs
            z_sum += contact_number(state)
        all_steps += times
        med_step.append(float(np.median(times)))
        med_ref.append(float(np.median(refs)))
        if meter is not None:
            meter_s.append(meter.reference(3))
    return SizeResult(
        n=n, backend=backend, springs=p.springs, pairs=int(state.pair_i.shape[0]),
        z_warm=z_warm, z_timed=z_sum / len(all_steps), warmup_steps=k,
        warmup_strain=float(s0), warmup_cpu_s=warm_cpu, warmup_wall_s=warm_wall,
        timing=Timing(factor_kernel(backend, n), tuple(med_step), tuple(med_ref)),
        mean_step_s=float(np.mean(all_steps)), rebuilds=int(rebuilds),
        steps_per_strain=len(all_steps) / (state.strain - s0), late_steps_per_strain=late,
        load_before=load_before, load_after=machine_load()[0], meter_s=tuple(meter_s),
    )  # fmt: skip


def _commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True,
            cwd=Path(__file__).resolve().parents[1],
        )  # fmt: skip
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "src"],
            capture_output=True, text=True, check=True, cwd=Path(__file__).resolve().parents[1],
        ).stdout.strip()  # fmt: skip
        return out.stdout.strip() + (" (src/ modified)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


#: The load meter: the estimate's kernel at this N, timed after every repeat at every N.
METER_N = 500


def _ms(seconds: float | None) -> str:
    return "?" if seconds is None else f"{1e3 * seconds:.2f}"


def _x(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def _fit_line(name: str, sizes: list[int], values: list[float]) -> str:
    if len(sizes) < 2:
        return f"  {name}: one size, no fit"
    f = fit_power_law(sizes, values)
    se = "" if math.isnan(f.stderr) else f" +- {f.stderr:.2f}"
    return f"  {name:<24s} ~ N^{f.exponent:.2f}{se}  ({f.points} sizes)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 1000, 2000, 4000])
    ap.add_argument("--phi", type=float, default=0.76)
    ap.add_argument("--sigma", type=float, default=10.0)
    ap.add_argument("--warmup-strain", type=float, default=0.15)
    ap.add_argument("--steps", type=int, default=240, help="timed steps per N (all repeats)")
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--solver", default="auto")
    args = ap.parse_args()
    start = time.perf_counter()
    load, cores = machine_load()
    p0 = SuspensionParams(phi=args.phi, sigma=args.sigma, solver=args.solver)
    print(
        f"bench_scaling {dt.datetime.now(dt.UTC).isoformat(timespec='seconds')}, commit "
        f"{_commit()}, load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {cores} cores"
    )
    print(
        f"phi={args.phi} sigma={args.sigma}: springs {p0.springs}, {p0.integrator}, "
        f"disp_max {p0.disp_max}, k_n {p0.resolved_kn():g}; warm-up {args.warmup_strain} "
        f"strain from a random start (seed {args.seed}), then {args.steps} timed steps in "
        f"{args.repeats} repeats, each step followed by the estimate's kernel; process CPU time"
    )
    refs = load_references()
    meter = est._Stepper(METER_N, resolve_solver(args.solver, METER_N))  # compiles numba too
    meter_quiet = None if refs is None else refs.kernels.get(meter.kernel)
    print(
        f"load meter: {meter.kernel} (quiet {_ms(meter_quiet)} ms), 3 calls after each "
        "repeat at every N; 'load x' = its median / its quiet time"
    )
    results = []
    head = (
        f"{'N':>5s} {'pairs':>6s} {'Z warm/timed':>12s} {'ms/step [min-max]':>21s} "
        f"{'mean (rebuilds)':>15s} {'kernel ms':>9s} {'step/kernel':>11s} "
        f"{'steps/strain':>12s} {'s/strain':>8s} {'w/ rebuilds':>11s} {'load x':>6s} "
        f"{'load 1-min':>11s}"
    )
    print(head)
    for n in args.sizes:
        r = measure(
            n, args.phi, args.sigma, args.warmup_strain, args.steps, args.repeats, args.seed,
            args.solver, meter,
        )  # fmt: skip
        results.append(r)
        t = r.timing
        lo, hi = t.spread
        print(
            f"{n:5d} {r.pairs:6d} {r.z_warm:5.2f}/{r.z_timed:<6.2f} "
            f"{1e3 * t.median:7.2f} [{1e3 * lo:5.2f}-{1e3 * hi:5.2f}] "
            f"{1e3 * r.mean_step_s:9.2f} ({r.rebuilds}) {1e3 * t.reference_median:9.2f} "
            f"{t.ratio:11.2f} {r.steps_per_strain:12.0f} {r.s_per_strain:8.0f} "
            f"{r.s_per_strain_rebuilds:11.0f} {_x(r.slowdown(meter_quiet)):>6s} "
            f"{r.load_before[0]:5.2f}->{r.load_after[0]:<5.2f}",
            flush=True,
        )
    print("warm-up (strain from a random start: steps, steps/strain over its last quarter, "
          "CPU and wall time):")  # fmt: skip
    for r in results:
        print(
            f"  N={r.n}: {r.warmup_strain:.3f} strain in {r.warmup_steps} steps, "
            f"{r.late_steps_per_strain:.0f} steps/strain late, {r.warmup_cpu_s:.0f} s CPU "
            f"({1e3 * r.warmup_cpu_s / r.warmup_steps:.1f} ms/step), {r.warmup_wall_s:.0f} s wall"
        )
    sizes = [r.n for r in results]
    print("fitted exponents (least squares in log-log, +- standard error of the exponent):")
    print(_fit_line("ms/step (median)", sizes, [r.timing.median for r in results]))
    print(_fit_line("s/strain", sizes, [r.s_per_strain for r in results]))
    print(_fit_line("s/strain with rebuilds", sizes, [r.s_per_strain_rebuilds for r in results]))
    print(_fit_line("steps/strain", sizes, [r.steps_per_strain for r in results]))
    print(_fit_line("kernel (factor + solve)", sizes,
                    [r.timing.reference_median for r in results]))  # fmt: skip
    slow = [r.slowdown(meter_quiet) for r in results]
    if all(v is not None for v in slow):
        print(_fit_line("ms/step / load x", sizes,
                        [r.timing.median / v for r, v in zip(results, slow)]))  # fmt: skip
        print(_fit_line("s/strain / load x", sizes,
                        [r.s_per_strain / v for r, v in zip(results, slow)]))  # fmt: skip
    lf_n = sorted(LFDEM_STEP_S)
    lf = fit_power_law(lf_n, [LFDEM_STEP_S[n] for n in lf_n])
    lf_pts = ", ".join(f"N = {n}: {1e3 * LFDEM_STEP_S[n]:.1f} ms" for n in lf_n)
    print(
        f"  {'LF_DEM ms/step':<24s} ~ N^{lf.exponent:.2f}  ({lf_pts}; "
        f"log({1e3 * LFDEM_STEP_S[lf_n[-1]]:.1f}/{1e3 * LFDEM_STEP_S[lf_n[0]]:.1f})/"
        f"log({lf_n[-1] // lf_n[0]}); one core, OpenBLAS CHOLMOD)"
    )
    lf_steps = lfdem_steps_per_strain(args.phi, args.sigma, p0.disp_max)
    print(
        f"against LF_DEM (step / kernel in this run) / (LF_DEM's step / the kernel's quiet time"
        f"{'' if refs is None else ', measured ' + refs.measured}); LF_DEM's steps/strain "
        f"at this point {lf_steps:.0f} (its step model):"
    )
    for r in results:
        if r.n not in LFDEM_STEP_S:
            continue
        lf_ms = 1e3 * LFDEM_STEP_S[r.n]
        as_timed = f"as timed {1e3 * r.timing.median / lf_ms:.2f}"
        ratio = None if refs is None else refs.lfdem_ratio(r.backend, r.n)
        if ratio is None:
            print(f"  N={r.n}: no quiet time of {r.timing.kernel}; ms/step {as_timed} x LF_DEM's")
            continue
        step = r.timing.ratio / ratio
        quiet_ms = r.timing.ratio * 1e3 * refs.kernels[r.timing.kernel]
        per_strain = step * r.steps_per_strain / lf_steps
        print(
            f"  N={r.n}: step = {r.timing.ratio:.2f} x kernel here, LF_DEM's {lf_ms:.1f} ms = "
            f"{ratio:.2f} x its quiet {1e3 * refs.kernels[r.timing.kernel]:.2f} ms -> "
            f"forcespace/LF_DEM = {step:.2f} per step ({quiet_ms:.1f} ms at the quiet kernel; "
            f"{as_timed}); per strain {per_strain:.2f} (our transient steps/strain "
            f"{r.steps_per_strain:.0f} vs LF_DEM's {lf_steps:.0f})"
        )
    load, _ = machine_load()
    print(
        f"done in {time.perf_counter() - start:.0f} s wall; load {load[0]:.2f} {load[1]:.2f} "
        f"{load[2]:.2f} on {cores} cores"
    )


if __name__ == "__main__":
    main()
