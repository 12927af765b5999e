"""Live timing of every stage on this machine, each rate next to its reference kernel.

:func:`measure_rates` times short representative runs (the rates of
:class:`~forcespace.estimate.rates.StageRates`); :func:`measure_references` times the
reference kernels alone, for their quiet times
(:class:`~forcespace.estimate.references.References`).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import os
import platform
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import forcespace.estimate as _package
from forcespace.errors import ParameterError
from forcespace.estimate.kernels import _MonteCarloReference, _Stepper
from forcespace.estimate.rates import (
    N_LARGE,
    N_V_PER_PARTICLE,
    PAPER_EVAL_N_V,
    StageRates,
    Timing,
)
from forcespace.estimate.references import (
    CLOCK_NAME,
    LFDEM_STEP_S,
    MC_REFERENCE,
    References,
    factor_kernel,
)
from forcespace.paper import SIGMA_BOX
from forcespace.params import require_range
from forcespace.progress import ProgressCallback, report


def time_against(
    rate: Callable[[], float], reference: Callable[[], float], kernel: str, repeats: int = 5
) -> Timing:
    """``repeats`` timings of ``rate`` and of ``reference`` (each returns seconds), back to
    back, in alternating order (so a drift of the load hits both alike)."""
    require_range("repeats", repeats, 1, None)
    seconds, ref = [], []
    for k in range(repeats):
        if k % 2:
            ref.append(reference())
            seconds.append(rate())
        else:
            seconds.append(rate())
            ref.append(reference())
    return Timing(kernel, tuple(seconds), tuple(ref))


def machine_load() -> tuple[tuple[float, float, float], int]:
    """(os.getloadavg(), os.cpu_count()): the load averages over 1, 5, 15 minutes and the
    cores they are shared by."""
    try:
        load = os.getloadavg()
    except OSError:  # pragma: no cover - not available
        load = (math.nan, math.nan, math.nan)
    return (float(load[0]), float(load[1]), float(load[2])), os.cpu_count() or 1


def _per_call(func: Callable[[], Any], units: int = 1) -> Callable[[], float]:
    def timed() -> float:
        start = _package._clock()
        func()
        return (_package._clock() - start) / units

    return timed


def measure_rates(
    progress: ProgressCallback | None = None, n_ref: int = 200, repeats: int = 5
) -> StageRates:
    """Time short representative runs of every stage on this machine (30 s of CPU time).

    Each rate is timed ``repeats`` times, each time next to its reference kernel: the
    simulation step at N against one factorization and solve of its own matrix
    (:func:`factor_kernel`), one after every step (:meth:`_Stepper.timing`), every
    other stage against the fixed Monte Carlo kernel (:data:`MC_REFERENCE`, before or
    after each repeat: :func:`time_against`). The rates are the medians; the
    timings, the load averages and the clock are kept with them.
    """
    from forcespace.potential.invert import PotentialParams, effective_potential

    load_avg, cores = machine_load()
    timings: dict[str, Timing] = {}
    mc_ref = _MonteCarloReference()

    def timed(name: str, rate: Callable[[], float]) -> None:
        timings[name] = time_against(rate, mc_ref, MC_REFERENCE, repeats)

    report(progress, 0, 5, "simulate")
    timings["simulate_step_s"] = _Stepper(n_ref).timing(20, repeats)
    timings["simulate_step_large_s"] = _Stepper(N_LARGE).timing(12, repeats)

    report(progress, 1, 5, "tile")
    _time_tiling(timed, n_ref)

    report(progress, 2, 5, "correlate")
    n_v_ref = 300
    n_v_large = round(N_V_PER_PARTICLE * N_LARGE)  # the paper's physical N_v
    rng = np.random.default_rng(0)
    corr = _time_correlation(timed, n_v_ref, n_v_large, rng)

    report(progress, 3, 5, "potential")
    timed("potential_s", _per_call(lambda: effective_potential(corr, PotentialParams())))

    report(progress, 4, 5, "mc")
    _time_monte_carlo(timed, n_v_ref, n_v_large, rng)
    report(progress, 5, 5, "done")
    return rates_from_timings(
        timings, n_ref=n_ref, n_v_ref=n_v_ref, n_v_large=n_v_large, load_avg=load_avg,
        cores=cores,
    )  # fmt: skip


#: ``timed(name, rate)``: time ``rate`` against the Monte Carlo reference and keep it as
#: the :class:`Timing` of rate field ``name`` (:func:`measure_rates`).
_Timed = Callable[[str, Callable[[], float]], None]


def _time_tiling(timed: _Timed, n_ref: int) -> None:
    """``tile_frame_s``: tilings of snapshots of a sheared, contact-rich configuration
    (0.05 strain from a random start)."""
    from forcespace.suspension.params import SuspensionParams
    from forcespace.suspension.run import simulate
    from forcespace.tiling.build import TilingParams, build_tilings

    sp = SuspensionParams(
        n_particles=n_ref, phi=0.78, sigma=10.0, equilibration_strain=0.05, n_snapshots=2,
        snapshot_strain_interval=0.01, record_interval=10, disp_max=3e-3,
    )  # fmt: skip
    snaps = simulate(sp).snapshots
    build_tilings(snaps[:1], TilingParams())
    timed("tile_frame_s", _per_call(lambda: build_tilings(snaps, TilingParams()), len(snaps)))


def _time_correlation(timed: _Timed, n_v_ref: int, n_v_large: int, rng: np.random.Generator) -> Any:
    """``correlate_frame_s`` and ``correlate_frame_large_s``: g2 of uniform frames of
    ``n_v_ref`` and ``n_v_large`` vertices. Returns the small frames' correlation (the
    potential stage's input)."""
    from forcespace.correlation.g2 import CorrelationParams, pair_correlation
    from forcespace.montecarlo.box import tiling_box

    lattice = tiling_box(0.36, SIGMA_BOX)
    frames = [_Frame(rng.random((n_v_ref, 2)) @ lattice.T, lattice) for _ in range(4)]
    cp = CorrelationParams(n_bootstrap=10)
    corr = pair_correlation(frames[:1], cp)
    timed("correlate_frame_s", _per_call(lambda: pair_correlation(frames, cp), len(frames)))
    big = [_Frame(rng.random((n_v_large, 2)) @ lattice.T, lattice)]
    pair_correlation(big, cp)
    timed("correlate_frame_large_s", _per_call(lambda: pair_correlation(big, cp)))
    return corr


def _time_monte_carlo(
    timed: _Timed, n_v_ref: int, n_v_large: int, rng: np.random.Generator
) -> None:
    """``mc_sweep_s``, ``mc_sweep_large_s`` (sweeps of the hard-core potential at
    ``n_v_ref`` and ``n_v_large`` vertices) and ``energy_eval_s``."""
    from forcespace.montecarlo.energy import total_energies
    from forcespace.montecarlo.sample import MonteCarloParams, monte_carlo
    from forcespace.potential.analytic import hard_core_potential

    potential = hard_core_potential()
    mp = MonteCarloParams(
        n_vertices=n_v_ref, n_sweeps=10, n_tune_sweeps=0, record_every=5, n_saved_frames=1
    )
    monte_carlo(potential, mp.replace(n_sweeps=2))
    timed("mc_sweep_s", _per_call(lambda: monte_carlo(potential, mp), mp.n_sweeps))
    mp_large = mp.replace(n_vertices=n_v_large, n_sweeps=2, record_every=2)
    timed(
        "mc_sweep_large_s",
        _per_call(lambda: monte_carlo(potential, mp_large), mp_large.n_sweeps),
    )
    # the seed's estimator evaluates batches of uniform configurations (total_energies);
    # timed at its largest size, where the pair sums dominate the per-batch overhead
    batch = rng.random((10, PAPER_EVAL_N_V, 2))
    total_energies(batch[:2], 0.36, SIGMA_BOX, potential)
    timed(
        "energy_eval_s",
        _per_call(lambda: total_energies(batch, 0.36, SIGMA_BOX, potential), len(batch)),
    )


def rates_from_timings(
    timings: dict[str, Timing],
    *,
    n_ref: int,
    n_v_ref: int,
    n_v_large: int,
    load_avg: tuple[float, float, float] | None = None,
    cores: int | None = None,
) -> StageRates:
    """:class:`StageRates` whose every rate is the median of its :class:`Timing`.

    ``timings`` must hold every rate field of :func:`measure_rates` (the step, tile,
    correlate, potential, Monte Carlo and energy-evaluation rates).
    """
    med = {name: t.median for name, t in timings.items()}
    try:
        return StageRates(
            **med, n_ref=n_ref, n_large=N_LARGE, n_v_ref=n_v_ref, n_v_large=n_v_large,
            energy_eval_n_v=PAPER_EVAL_N_V, timings=dict(timings), load_avg=load_avg,
            cores=cores, clock=CLOCK_NAME,
            machine=f"{platform.node()} {platform.machine()} {os.cpu_count()} cpu",
            measured=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        )  # fmt: skip
    except TypeError as exc:
        raise ParameterError(f"timings do not name the rates of measure_rates ({exc})") from exc


def measure_references(
    repeats: int = 15,
    sizes: Sequence[int] = (200, 500, 2000),
    progress: ProgressCallback | None = None,
) -> References:
    """Time every reference kernel ``repeats`` times (each installed sparse back-end at
    each N of ``sizes``; :data:`MC_REFERENCE` as often per N, interleaved with them); the
    quiet time of each is the minimum.

    Run on a quiet machine (``benchmarks/bench_estimate_load.py --write-references``).
    """
    from forcespace.suspension.resistance import resolve_solver

    load_avg, cores = machine_load()
    times: dict[str, list[float]] = {}
    mc_ref = _MonteCarloReference()
    backends = []
    for backend in ("pardiso", "cholmod", "qdldl"):
        try:
            backends.append(resolve_solver(backend, 2000))
        except ParameterError:  # not installed here
            continue
    for k, n in enumerate(sizes):
        report(progress, k, len(sizes), f"factor N = {n}")
        stepper = _Stepper(n)
        for _ in range(repeats):  # interleaved, so that each kernel's minimum is its quietest
            for backend in backends:
                kernel = factor_kernel(backend, n)
                times.setdefault(kernel, []).append(stepper.reference(backend=backend))
            times.setdefault(MC_REFERENCE, []).append(mc_ref())
    report(progress, len(sizes), len(sizes), "done")
    return References(
        kernels={k: float(min(v)) for k, v in times.items()},
        lfdem_step_s=dict(LFDEM_STEP_S),
        machine=f"{platform.machine()} {cores} cpu {_cpu_model()}".strip(),
        measured=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        load_avg=load_avg, cores=cores, repeats=repeats,
        spread={k: (float(np.median(v)), float(max(v))) for k, v in times.items()},
    )  # fmt: skip


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


@dataclasses.dataclass(frozen=True)
class _Frame:
    """A height frame (heights (N_v, 2), lattice (2, 2) columns = periods)."""

    heights: np.ndarray
    lattice: np.ndarray
