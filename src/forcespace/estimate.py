"""The expected cost of a study, per stage, from rates measured on this machine.

Measured once and cached (:func:`measure_rates`, a small JSON under the user's
cache folder, keyed by the machine and forcespace's version), for one core:

* ``simulate``: seconds per time step at ``n_ref`` particles (phi = 0.78,
  sigma = 10, over 0.2 strain from a random start) and at ``n_large`` = 2000 (the
  paper's N; 60 steps after a short start), interpolated as a power of N between the
  two (without the large-N rate: ~ N^1.2, the sparse Cholesky of the 3N x 3N
  resistance matrix: DEPENDENCIES.md measures N^1.14 for CHOLMOD, plus linear pair
  terms);
  steps per unit strain come from a :class:`StepModel`, ln n = c . (1, dphi,
  log10 sigma, dphi log10 sigma) with dphi = phi - 0.78, scaled by
  (1e-3/disp_max)^alpha (alpha fitted; about 0.25 with explicit springs, 1 with
  implicit ones):
  by default forcespace's own steady-state counts
  (:func:`measured_step_model`, fitted to ``forcespace/data/steps_per_strain.json``,
  written by ``benchmarks/steps_per_strain.py``), or LF_DEM's
  (:func:`lfdem_step_model`; METHODS.md 10: about 9,000 at (0.76, 1), 33,900 at
  (0.78, 10), 48,000 at (0.78, 100));
  the strain of a point is ``replicas * equilibration_strain + n_snapshots *
  snapshot_strain_interval`` (each replica equilibrates on its own);
* ``tile``: seconds per tiling of an ``n_ref``-particle snapshot, ~ N^1.1;
* ``correlate``: seconds per frame of ``n_v_ref`` = 300 vertices and of ``n_v_large``
  (the paper's physical N_v, about 2900), interpolated as a power of N_v between
  the two (without the large-N_v rate: ~ N_v^2, the pairs within the fixed
  sigma_box window; measured: about N_v^0.75, per-frame overheads dominate);
* ``potential``: seconds per inversion (independent of N);
* ``mc`` and the NVT/NPT parts of ``freeenergy``: seconds per sweep with the
  paper's cut-off (h_CO = 10), timed at ``n_v_ref`` and ``n_v_large`` and
  interpolated likewise (without the large-N_v rate ~ N_v^2; measured: about
  N_v^1.5);
* the ``paper`` free-energy estimator: seconds per total-energy evaluation of a
  uniform configuration of ``energy_eval_n_v`` = 1024 vertices (batched), ~ N_v^2, times
  len(mu_grid) * sum_k n_mc[k] (N_v[k]/energy_eval_n_v)^2.

The physical N_v (set by the pipeline from the tilings) is taken as
:data:`N_V_PER_PARTICLE` N (LF_DEM frames give 1.33-1.48; the paper about 1.5).
Every task is single-threaded, so core-hours are the summed task times; the wall
time on a node of ``cores`` cores is at least the larger of (core-hours / cores)
and the longest chain of tasks of one state point (its slowest replica, then its
tiling, correlation, potential and the slower of Monte Carlo and free energy),
:meth:`CostEstimate.wall_hours`. The reference is LF_DEM's cost for the paper
study's simulations on this machine kind,
about 310 core-hours (:data:`LFDEM_PAPER_CORE_HOURS`).

>>> rates = StageRates(simulate_step_s=2e-3, n_ref=200, tile_frame_s=0.01,
...                    correlate_frame_s=0.01, n_v_ref=300, potential_s=0.1,
...                    mc_sweep_s=2e-3, energy_eval_s=5e-4)
>>> round(lfdem_steps_per_strain(0.78, 10.0, 1e-3))
33900
>>> round(lfdem_step_model().steps_per_strain(0.78, 10.0, 2e-3, 2000))
16950
>>> from forcespace.studies import study_path
>>> from forcespace.study.config import load_study
>>> from forcespace.study.pipeline import REGISTRY
>>> est = estimate_study(load_study(study_path("tiny"), registry=REGISTRY), rates)
>>> [s.stage for s in est.stages][:3]
['simulate', 'summarize', 'tile']
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from forcespace._version import __version__
from forcespace.errors import DataFormatError, ParameterError
from forcespace.params import require_range
from forcespace.progress import ProgressCallback, report

__all__ = [
    "LFDEM_PAPER_CORE_HOURS",
    "LFDEM_STEP_S",
    "MAX_LOAD_CHANGE",
    "N_V_PER_PARTICLE",
    "CachedRates",
    "CostEstimate",
    "References",
    "StageCost",
    "StageRates",
    "StepModel",
    "Timing",
    "cached_rates",
    "estimate_study",
    "factor_kernel",
    "fit_step_model",
    "lfdem_step_model",
    "lfdem_steps_per_strain",
    "load_rates",
    "load_references",
    "machine_load",
    "measure_rates",
    "measure_references",
    "measured_step_model",
    "quiet_rates",
    "rates_from_timings",
    "rates_path",
    "references_path",
    "stale_reason",
    "time_against",
]

LFDEM_PAPER_CORE_HOURS = 310.0
"""LF_DEM's cost for the paper study's simulations on this machine kind [core-hours]."""

N_V_PER_PARTICLE = 1.45
"""Physical vertices per particle (LF_DEM frames: 1.33-1.48, METHODS.md 10)."""

#: The paper's N, at which the simulation step and the vertex stages are also timed.
N_LARGE = 2000

SIMULATE_EXPONENT = 1.2
PAPER_EVAL_N_V = 1024  # size at which the paper estimator's energy evaluation is timed
TILE_EXPONENT = 1.1
PAIR_EXPONENT = 2.0

# ln(steps per strain) = C0 + C1 (phi - 0.78) + C2 log10(sigma), at disp_max = 1e-3 (METHODS.md 10)
_C2 = math.log(48_000 / 33_900)
_C0 = math.log(33_900) - _C2
_C1 = (_C0 - math.log(9_000)) / 0.02


def lfdem_steps_per_strain(phi: float, sigma: float, disp_max: float) -> float:
    """LF_DEM's steps per unit strain at (phi, sigma), scaled by 1e-3/disp_max
    (:func:`lfdem_step_model`)."""
    return lfdem_step_model().steps_per_strain(phi, sigma, disp_max)


@dataclasses.dataclass(frozen=True)
class StepModel:
    """Steps per unit strain: ln n = c . (1, dphi, log10 sigma, dphi log10 sigma).

    dphi = phi - 0.78, for one contact-spring scheme (``springs``).

    At ``disp_max`` = 1e-3, scaled by (1e-3/disp_max)^``disp_exponent`` and by
    (N / ``n_particles``)^``n_exponent``. The step is disp_max over the fastest speed,
    so the exponent is 1 where that speed is physical (implicit springs); with explicit
    springs the speed grows with the step (the stability bound, suspension.step) and
    the measured exponent is about 0.25.
    ``phi_range`` and ``sigma_range`` are the measured span (outside it the model
    extrapolates; :meth:`covers`).
    """

    name: str
    coef: tuple[float, float, float, float]
    n_particles: int
    n_exponent: float = 0.0
    phi_range: tuple[float, float] = (0.0, 1.0)
    sigma_range: tuple[float, float] = (0.0, math.inf)
    jammed: tuple[tuple[float, float], ...] = ()  # (phi, sigma) seen to jam at n_particles
    disp_exponent: float = 1.0
    springs: str = "explicit"
    # (phi, sigma, steps per strain at disp_max 1e-3 and n_particles): points that ran out
    # of time in the measurement, with the count over the second half of their run
    lower_bounds: tuple[tuple[float, float, float], ...] = ()

    def steps_per_strain(
        self, phi: float, sigma: float, disp_max: float, n_particles: int | None = None
    ) -> float:
        """Expected steps per unit strain at (phi, sigma) for ``disp_max`` and N."""
        if sigma <= 0 or disp_max <= 0:
            raise ParameterError(f"sigma={sigma} and disp_max={disp_max} must be positive")
        x = _step_features(phi, sigma)
        n = math.exp(float(np.dot(self.coef, x)))
        for bphi, bsigma, bound in self.lower_bounds:
            if math.isclose(bphi, phi) and math.isclose(bsigma, sigma):
                n = max(n, bound)
        n *= (1e-3 / disp_max) ** self.disp_exponent
        if n_particles is not None:
            n *= (n_particles / self.n_particles) ** self.n_exponent
        return n

    def covers(self, phi: float, sigma: float) -> bool:
        """True if (phi, sigma) lies within the measured span."""
        eps = 1e-9
        return self.phi_range[0] - eps <= phi <= self.phi_range[1] + eps and self.sigma_range[0] * (
            1 - eps
        ) <= sigma <= self.sigma_range[1] * (1 + eps)


def _step_features(phi: float, sigma: float) -> np.ndarray:
    d, ls = phi - 0.78, math.log10(sigma)
    return np.array([1.0, d, ls, d * ls])


def lfdem_step_model() -> StepModel:
    """LF_DEM's counts (METHODS.md 10): 9,000 at (0.76, 1), 33,900 at (0.78, 10), 48,000 at
    (0.78, 100); 33,500 at N = 2000 against 33,900 at N = 500, so no N dependence."""
    return StepModel("LF_DEM's counts", (_C0, _C1, _C2, 0.0), 500, 0.0, (0.76, 0.78), (1.0, 100.0))


def fit_step_model(
    table: dict[str, Any], name: str = "measured", springs: str = "explicit"
) -> StepModel:
    """Fit a :class:`StepModel` to the ``springs`` points of a steps-per-strain table.

    The table is ``benchmarks/steps_per_strain.py``'s (points without ``springs`` are
    explicit). Steady points only. With points at two or more N the N exponent is
    fitted (else 0); at two or more disp_max the disp_max exponent (else 1); the
    interaction term only with at least 5 state points (else 0).
    """
    try:
        mine = [p for p in table["points"] if p.get("springs", "explicit") == springs]
        points = [p for p in mine if p.get("status") == "steady"]
        jammed = tuple(
            dict.fromkeys(
                (float(p["phi"]), float(p["sigma"])) for p in mine if p.get("status") == "jammed"
            )
        )
        slow = [
            p for p in mine if p.get("status") == "out_of_time" and "steps_per_strain_late" in p
        ]
        rows = [
            (float(p["phi"]), float(p["sigma"]), int(p["n_particles"]),
             float(p["disp_max"]), math.log(float(p["steps_per_strain"])))
            for p in points
        ]  # fmt: skip
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFormatError(f"{name}: malformed steps-per-strain table ({exc})") from exc
    if len(rows) < 3:
        raise DataFormatError(
            f"{name}: {len(rows)} steady points with {springs} springs; a step model needs 3"
        )
    sizes = sorted({r[2] for r in rows})
    n_ref = max(sizes, key=lambda n: sum(r[2] == n for r in rows))
    design = np.array(
        [[*_step_features(r[0], r[1]), math.log(r[2] / n_ref), math.log(1e-3 / r[3])]
         for r in rows]
    )  # fmt: skip
    target = np.array([r[4] for r in rows])
    use = [0, 1, 2] + ([3] if len({(r[0], r[1]) for r in rows}) >= 5 else [])
    if len(sizes) > 1:
        use.append(4)
    if len({r[3] for r in rows}) > 1:
        use.append(5)
    else:  # one disp_max: the exponent is taken as 1
        target = target - design[:, 5]
    sol, *_ = np.linalg.lstsq(design[:, use], target, rcond=None)
    full = np.zeros(6)
    full[use] = sol
    if 5 not in use:
        full[5] = 1.0
    bounds = tuple(
        (float(p["phi"]), float(p["sigma"]),
         float(p["steps_per_strain_late"]) * (float(p["disp_max"]) / 1e-3) ** full[5]
         * (n_ref / int(p["n_particles"])) ** full[4])
        for p in slow
    )  # fmt: skip
    phis = [r[0] for r in rows]
    sigmas = [r[1] for r in rows]
    return StepModel(
        name, (float(full[0]), float(full[1]), float(full[2]), float(full[3])), n_ref,
        float(full[4]), (min(phis), max(phis)), (min(sigmas), max(sigmas)), jammed,
        float(full[5]), springs, bounds,
    )  # fmt: skip


def measured_step_model(path: str | Path | None = None, springs: str = "explicit") -> StepModel:
    """forcespace's own steady-state step counts with ``springs`` (the shipped table, or
    ``path``)."""
    if path is None:
        from importlib.resources import files

        text = (files("forcespace") / "data" / "steps_per_strain.json").read_text("utf-8")
        source = "forcespace/data/steps_per_strain.json"
    else:
        from forcespace.io.text import read_text

        text, source = read_text(path, "steps-per-strain table"), str(path)
    try:
        table = json.loads(text)
    except ValueError as exc:
        raise DataFormatError(f"{source}: not JSON ({exc})") from exc
    return fit_step_model(
        table, name=f"forcespace's counts, {springs} springs ({source})", springs=springs
    )


def _power_law(
    small: float,
    n_small: float,
    large: float | None,
    n_large: float,
    n: float,
    exponent: float,
) -> float:
    """A rate measured at ``n_small`` scaled to ``n`` by the power law through the one at
    ``n_large`` where measured, else by ``exponent``."""
    if large is not None and n_large != n_small:
        exponent = math.log(large / small) / math.log(n_large / n_small)
    return small * (n / n_small) ** exponent


@dataclasses.dataclass(frozen=True)
class StageRates:
    """Per-core rates measured on one machine (see the module docstring) [s]."""

    simulate_step_s: float
    n_ref: int
    tile_frame_s: float
    correlate_frame_s: float
    n_v_ref: int
    potential_s: float
    mc_sweep_s: float
    energy_eval_s: float
    energy_eval_n_v: int = 300  # N_v of the uniform configurations behind energy_eval_s
    simulate_step_large_s: float | None = None  # seconds per step at n_large particles
    n_large: int = 2000  # N_LARGE
    # the same at the physical N_v of n_large particles (N_V_PER_PARTICLE n_large)
    correlate_frame_large_s: float | None = None
    mc_sweep_large_s: float | None = None
    n_v_large: int = 2900
    machine: str = ""
    forcespace_version: str = __version__
    measured: str = ""
    # per rate field: its repeats and those of its reference kernel (:class:`Timing`)
    timings: dict[str, Timing] = dataclasses.field(default_factory=dict)
    load_avg: tuple[float, float, float] | None = None  # os.getloadavg() before measuring
    cores: int | None = None  # os.cpu_count() then
    clock: str = ""  # what the timings measure (CLOCK_NAME)

    @property
    def load_per_core(self) -> float | None:
        """The 1-minute load average per core when the rates were measured."""
        if self.load_avg is None or not self.cores:
            return None
        return self.load_avg[0] / self.cores

    def timing_lines(self) -> list[str]:
        """One line per timed rate: median [min-max] of the repeats, and its reference's."""
        out = []
        for name, t in self.timings.items():
            lo, hi = t.spread
            rlo, rhi = t.reference_spread
            out.append(
                f"{name:<24s} {t.median:.3g} s [{lo:.3g}-{hi:.3g}] against {t.kernel} "
                f"{t.reference_median:.3g} s [{rlo:.3g}-{rhi:.3g}]: ratio {t.ratio:.3g} "
                f"({len(t.seconds)} repeats)"
            )
        return out

    def simulate_step(self, n_particles: int) -> float:
        """Seconds per time step at ``n_particles`` (module docstring)."""
        return _power_law(
            self.simulate_step_s, self.n_ref, self.simulate_step_large_s, self.n_large,
            n_particles, SIMULATE_EXPONENT,
        )  # fmt: skip

    def correlate_frame(self, n_v: float) -> float:
        """Seconds per g2 frame of ``n_v`` vertices."""
        return _power_law(
            self.correlate_frame_s, self.n_v_ref, self.correlate_frame_large_s, self.n_v_large,
            n_v, PAIR_EXPONENT,
        )  # fmt: skip

    def mc_sweep(self, n_v: float) -> float:
        """Seconds per Monte Carlo sweep of ``n_v`` vertices."""
        return _power_law(
            self.mc_sweep_s, self.n_v_ref, self.mc_sweep_large_s, self.n_v_large, n_v,
            PAIR_EXPONENT,
        )  # fmt: skip

    def to_json(self) -> str:
        """JSON text of the rates."""
        return json.dumps(dataclasses.asdict(self), indent=1, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, source: str = "rates") -> StageRates:
        """Rates from :meth:`to_json` text; DataFormatError naming ``source`` if malformed."""
        try:
            data = json.loads(text)
            data["timings"] = {k: Timing.from_dict(v) for k, v in data.get("timings", {}).items()}
            if data.get("load_avg") is not None:
                data["load_avg"] = tuple(float(v) for v in data["load_avg"])
            return cls(**data)
        except (ValueError, TypeError, KeyError, AttributeError) as exc:
            raise DataFormatError(f"{source}: malformed rates file ({exc})") from exc


@dataclasses.dataclass(frozen=True)
class Timing:
    """Repeated timings of one rate and of its reference kernel, back to back in one run.

    ``seconds[k]`` is the rate in repeat k [s per unit], ``reference_s[k]`` the reference
    kernel ``kernel`` timed right before or after it [s]. A uniform slowdown (another
    process on the core, a lower clock) scales both, so their ratio carries over.

    >>> t = Timing("mc_sweeps", (2.0, 4.0, 2.2), (1.0, 2.0, 1.0))
    >>> t.median, t.spread, t.ratio
    (2.2, (2.0, 4.0), 2.0)
    """

    kernel: str
    seconds: tuple[float, ...]
    reference_s: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.seconds or len(self.seconds) != len(self.reference_s):
            raise ParameterError(
                f"timing of {self.kernel}: {len(self.seconds)} rates and "
                f"{len(self.reference_s)} references (need as many, at least one)"
            )
        if min(self.reference_s) <= 0:
            raise ParameterError(f"timing of {self.kernel}: a reference took no time")

    @property
    def median(self) -> float:
        """Median of the repeats [s]."""
        return float(np.median(self.seconds))

    @property
    def spread(self) -> tuple[float, float]:
        """(min, max) of the repeats [s]."""
        return float(min(self.seconds)), float(max(self.seconds))

    @property
    def reference_median(self) -> float:
        """Median of the reference kernel's repeats [s]."""
        return float(np.median(self.reference_s))

    @property
    def reference_spread(self) -> tuple[float, float]:
        """(min, max) of the reference kernel's repeats [s]."""
        return float(min(self.reference_s)), float(max(self.reference_s))

    @property
    def ratio(self) -> float:
        """Median over the repeats of rate / reference (each pair timed back to back)."""
        return float(np.median(np.divide(self.seconds, self.reference_s)))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Timing:
        """From :func:`dataclasses.asdict` (JSON lists become tuples)."""
        return cls(
            str(data["kernel"]),
            tuple(float(v) for v in data["seconds"]),
            tuple(float(v) for v in data["reference_s"]),
        )


@dataclasses.dataclass(frozen=True)
class StageCost:
    """The cost of one stage over the study: its tasks and their summed seconds on one core."""

    stage: str
    tasks: int
    core_seconds: float
    detail: str = ""

    @property
    def core_hours(self) -> float:
        """Summed task time [core-hours]."""
        return self.core_seconds / 3600.0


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


@dataclasses.dataclass(frozen=True)
class CostEstimate:
    """Expected cost of a study per stage, and its total against LF_DEM's reference.

    ``points`` holds every state point's task times (:class:`PointTasks`) and
    ``final_s`` the study-wide tail; ``longest_chain_s`` is the longest chain of tasks
    of one state point (its slowest replica, tiling, correlation, potential, the
    slower of Monte Carlo and free energy) [s]; ``step_model`` names the
    steps-per-strain model used; ``notes`` are warnings (grid points outside the
    measured span, points seen to jam).
    """

    study: str
    stages: tuple[StageCost, ...]
    rates: StageRates
    reference_core_hours: float = LFDEM_PAPER_CORE_HOURS
    longest_chain_s: float = 0.0
    step_model: str = ""
    notes: tuple[str, ...] = ()
    points: tuple[PointTasks, ...] = ()
    final_s: float = 0.0
    # the total from the rates as timed in their run (None: the same as the total, the
    # rates were not normalised), and how the rates were normalised (one line each)
    as_timed_core_hours: float | None = None
    normalization: tuple[str, ...] = ()

    @property
    def total_core_hours(self) -> float:
        """All stages [core-hours]."""
        return sum(s.core_hours for s in self.stages)

    def wall_bound_hours(self, cores: int) -> float:
        """A lower bound of the wall time on ``cores`` cores [h]: the larger of
        core-hours / cores and the longest chain."""
        return max(self.total_core_hours / cores, self.longest_chain_s / 3600.0)

    def wall_hours(self, cores: int) -> float:
        """The wall time on ``cores`` single-threaded workers [h], scheduled as the
        runner does (:func:`scheduled_wall_s`; the lower bound without task times)."""
        if not self.points:
            return self.wall_bound_hours(cores)
        return scheduled_wall_s(self.points, cores, self.final_s) / 3600.0

    def stage(self, name: str) -> StageCost:
        """The cost of stage ``name``."""
        for s in self.stages:
            if s.stage == name:
                return s
        raise ParameterError(f"no stage {name!r} in the estimate")

    def lines(self) -> list[str]:
        """A plain-text table: one line per stage, the total, the comparison."""
        out = [f"{'stage':<11s} {'tasks':>5s} {'core-hours':>11s}  how"]
        for s in self.stages:
            out.append(f"{s.stage:<11s} {s.tasks:>5d} {s.core_hours:>11.3g}  {s.detail}")
        total = self.total_core_hours
        sim = (
            self.stage("simulate").core_hours
            if any(s.stage == "simulate" for s in self.stages)
            else math.nan
        )
        out.append(
            f"{'total':<11s} {'':>5s} {total:>11.3g}  "
            f"(wall {self.wall_hours(64):.3g} h on one 64-core node, longest tasks first; "
            f"{self.wall_hours(2):.3g} h on 2 cores; longest chain of one point "
            f"{self.longest_chain_s / 3600:.3g} h)"
        )
        out.extend(self.normalization)
        if self.as_timed_core_hours is not None:
            load = self.rates.load_per_core
            at = "" if load is None else f" at a 1-min load of {load:.2f} per core"
            out.append(
                f"as timed{at}, before normalising: {self.as_timed_core_hours:.3g} core-hours "
                f"({self.as_timed_core_hours / total:.2f} x the total above)"
            )
        if self.step_model:
            out.append(f"steps per strain: {self.step_model}")
        out.extend(f"note: {n}" for n in self.notes)
        out.append(
            f"LF_DEM reference for the paper study's simulations: "
            f"{self.reference_core_hours:g} core-hours; this study's simulations: {sim:.3g} "
            f"({sim / self.reference_core_hours:.2g} x), all stages: {total:.3g} "
            f"({total / self.reference_core_hours:.2g} x)"
        )
        return out


def _point_params(study: Any, table: str) -> list[Any]:
    return [study.params_for(table, p) for p in study.grid]


def replica_steps(point: Any, p: Any, replicas: int, model: StepModel) -> list[float]:
    """Expected steps of each replica's simulation at ``point`` (simulate parameters ``p``):
    its equilibration plus its share of the snapshots, at the model's steps per strain."""
    from forcespace.study.pipeline import replica_snapshots

    n_step = model.steps_per_strain(point.phi, point.sigma, p.disp_max, p.n_particles)
    return [
        (p.equilibration_strain
         + replica_snapshots(p.n_snapshots, r, replicas) * p.snapshot_strain_interval) * n_step
        for r in range(replicas)
    ]  # fmt: skip


def point_priorities(study: Any, step_model: StepModel | None = None) -> dict[Any, float]:
    """Expected steps of one replica of each state point's simulation, its longest task.

    The runner's priorities (:func:`forcespace.study.runner.run_study`): on a cluster the
    points of the longest chains start first, so the slowest point does not start last.
    """
    sims = _point_params(study, "simulate")
    springs = sims[0].springs if sims else "explicit"
    model = measured_step_model(springs=springs) if step_model is None else step_model
    replicas = int(getattr(study, "replicas", 1))
    return {
        point: max(replica_steps(point, p, replicas, model)) for point, p in zip(study.grid, sims)
    }


def estimate_study(
    study: Any,
    rates: StageRates | None = None,
    step_model: StepModel | None = None,
    references: References | None = None,
    normalize: bool = True,
) -> CostEstimate:
    """Expected core-hours of every stage of ``study`` (a loaded :class:`~forcespace.study.Study`).

    ``rates`` default: :func:`load_rates` (measured on first use, then cached);
    ``step_model`` default: :func:`measured_step_model` for the study's contact springs.
    With ``normalize`` (and rates timed against reference kernels), every rate is
    taken as its same-run ratio to its reference times that reference's quiet time
    (:func:`quiet_rates`; ``references`` default :func:`load_references`): core-hours
    of a quiet machine of the references' kind, whatever the load when timed.
    """
    rates = load_rates() if rates is None else rates
    step_model = (
        measured_step_model(springs=study.params_for("simulate", study.grid[0]).springs)
        if step_model is None
        else step_model
    )
    if not normalize:
        return _estimate(study, rates, step_model)
    references = load_references() if references is None else references
    quiet, lines = quiet_rates(rates, references)
    est = _estimate(study, quiet, step_model)
    if quiet is rates:
        return dataclasses.replace(est, normalization=tuple(lines))
    lines += _lfdem_step_lines(rates, references)
    as_timed = _estimate(study, rates, step_model).total_core_hours
    return dataclasses.replace(est, as_timed_core_hours=as_timed, normalization=tuple(lines))


def _estimate(study: Any, rates: StageRates, model: StepModel) -> CostEstimate:
    grid = study.grid
    n_points = len(grid)
    replicas = int(getattr(study, "replicas", 1))
    sims = _point_params(study, "simulate")
    notes: list[str] = []

    priority: list[float] = []  # point_priorities, from the same steps
    sim_task_s: list[list[float]] = []
    tile_each: list[float] = []
    n_v: list[float] = []
    for point, p in zip(grid, sims):
        per_step = rates.simulate_step(p.n_particles)
        steps = replica_steps(point, p, replicas, model)
        priority.append(max(steps))
        sim_task_s.append([n * per_step for n in steps])
        frame_s = rates.tile_frame_s * (p.n_particles / rates.n_ref) ** TILE_EXPONENT
        tile_each.append(p.n_snapshots * frame_s)
        n_v.append(N_V_PER_PARTICLE * p.n_particles)
        if not model.covers(point.phi, point.sigma):
            notes.append(f"{point.label}: outside the step model's measured span (extrapolated)")
        if (point.phi, point.sigma) in model.jammed:
            notes.append(
                f"{point.label}: shear-jammed in the step measurements (its count is "
                "extrapolated; docs/studies.md, 'Points that shear-jam')"
            )
        if any(
            math.isclose(b[0], point.phi) and math.isclose(b[1], point.sigma)
            for b in model.lower_bounds
        ):
            notes.append(
                f"{point.label}: not steady within the step measurement's time; "
                "its late-run count is used as a lower bound"
            )
    frames = sum(p.n_snapshots for p in sims)
    summarize_s = 0.05
    costs: list[StageCost] = [
        StageCost(
            "simulate",
            n_points * replicas,
            float(sum(map(sum, sim_task_s))),
            f"{sims[0].n_particles} particles, {replicas} replica(s) per point",
        ),
        StageCost("summarize", n_points, summarize_s * n_points, "averages"),
        StageCost("tile", n_points, float(sum(tile_each)), f"{frames} tilings"),
    ]
    corr = [p.n_snapshots * rates.correlate_frame(v) for p, v in zip(sims, n_v)]
    costs.append(
        StageCost("correlate", n_points, sum(corr), f"{frames} frames, N_v ~ {n_v[0]:.0f}")
    )
    costs.append(StageCost("potential", n_points, n_points * rates.potential_s, "inversions"))
    refine_each = np.zeros(n_points)
    if "refine" in study.params:
        rp = study.params_for("refine")
        if rp.n_iterations > 0:
            # each sampled potential: a Monte Carlo run (jump moves cost about a sweep
            # per vertex moved) and the pair counts of its saved frames
            runs = rp.n_iterations + 1
            sweeps = (rp.n_sweeps + rp.n_tune_sweeps) * (1.0 + rp.jump_fraction)
            refine_each = np.array([
                runs * (sweeps * rates.mc_sweep(v) + rp.n_saved_frames * rates.correlate_frame(v))
                for v in n_v
            ])  # fmt: skip
            costs.append(
                StageCost(
                    "refine",
                    n_points,
                    float(refine_each.sum()),
                    f"at most {runs} runs of {rp.n_sweeps + rp.n_tune_sweeps} sweeps",
                )
            )
    mc_each = np.zeros(n_points)
    if "mc" in study.params:
        mc = study.params_for("mc")
        sweeps = mc.n_sweeps + mc.n_tune_sweeps
        mc_each = np.array([sweeps * rates.mc_sweep(v) for v in n_v])
        costs.append(
            StageCost("mc", n_points, float(mc_each.sum()), f"{sweeps} sweeps at physical N_v")
        )
    fe_each = np.zeros(n_points)
    if "freeenergy" in study.params:
        fe = study.params_for("freeenergy")
        sweeps = 0
        if "mechanical" in fe.estimators:
            sweeps += len(fe.mechanical_mu) * (fe.n_sweeps + fe.n_tune_sweeps)
        if "npt" in fe.estimators:
            sweeps += fe.npt_sweeps + fe.n_tune_sweeps
        evals = 0.0
        if "paper" in fe.estimators:
            evals = len(fe.mu_grid) * sum(
                m * (v / rates.energy_eval_n_v) ** PAIR_EXPONENT
                for v, m in zip(fe.paper_n_v, fe.paper_n_mc)
            )
        fe_each = np.array([sweeps * rates.mc_sweep(v) + evals * rates.energy_eval_s
                            for v in n_v])  # fmt: skip
        costs.append(
            StageCost(
                "freeenergy",
                n_points,
                float(fe_each.sum()),
                f"{sweeps} sweeps + {evals:.3g} N_v-weighted evaluations",
            )
        )
    paper_each = np.zeros(n_points)
    if "paper_route" in study.params:
        pr = study.params_for("paper_route")
        evals = len(pr.mu_grid) * sum(
            m * (v / rates.energy_eval_n_v) ** PAIR_EXPONENT
            for v, m in zip(pr.paper_n_v, pr.paper_n_mc)
        )
        paper_each = np.full(n_points, evals * rates.energy_eval_s)
        costs.append(
            StageCost(
                "paper_route",
                n_points,
                float(paper_each.sum()),
                f"{evals:.3g} N_v-weighted evaluations (the paper's estimator)",
            )
        )
    calibrate_s, rheology_s = 1.0, 2.0
    costs.append(StageCost("calibrate", 1, calibrate_s, "reweighting"))
    costs.append(StageCost("rheology", 1, rheology_s, "flow diagram"))
    points = tuple(
        PointTasks(
            priority=priority[k], simulate=tuple(sim_task_s[k]), tile=tile_each[k],
            summarize=summarize_s, correlate=corr[k],
            potential=rates.potential_s + float(refine_each[k]),
            mc=float(mc_each[k]), freeenergy=float(fe_each[k] + paper_each[k]),
        )
        for k, point in enumerate(grid)
    )  # fmt: skip
    final_s = calibrate_s + rheology_s
    return CostEstimate(
        study=study.name, stages=tuple(costs), rates=rates,
        longest_chain_s=max(pt.chain_s for pt in points) + final_s, step_model=model.name,
        notes=tuple(notes), points=points, final_s=final_s,
    )  # fmt: skip


def rates_path() -> Path:
    """``$XDG_CACHE_HOME/forcespace/rates-<version>-<machine>-<solver>.json`` (default
    ``~/.cache``; the solver is the simulator's automatic sparse back-end, so installing
    another one means measuring again)."""
    from forcespace.suspension.resistance import resolve_solver

    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    machine = f"{platform.machine()}-{os.cpu_count()}cpu".replace(" ", "_")
    solver = resolve_solver("auto", 2000)
    return base / "forcespace" / f"rates-{__version__}-{machine}-{solver}.json"


# --- reference kernels and their quiet times -------------------------------------------

_clock: Callable[[], float] = time.process_time
"""The clock of every timing: this process's CPU time, which leaves out the time the
process waits for a core; what load still costs (a busy sibling hyperthread, a shared
cache, a lower clock) the same-run reference kernels take out."""

CLOCK_NAME = "process CPU time"

#: Re-measure cached rates when the 1-minute load per core differs by more than this.
MAX_LOAD_CHANGE = 0.5

#: The Monte Carlo reference kernel: :func:`_reference_sweeps` of this many disks and sweeps.
MC_REFERENCE = "mc_sweeps"
_MC_REFERENCE_N, _MC_REFERENCE_SWEEPS = 300, 10


def factor_kernel(backend: str, n_particles: int) -> str:
    """Name of the simulator's reference kernel: one numeric factorization of the
    resistance matrix of ``n_particles`` (phi 0.78, sigma 10, after 40 steps from a random
    start) with ``backend`` plus one solve of two right-hand sides, as in every step."""
    return f"factor:{backend}:N{n_particles}"


@dataclasses.dataclass(frozen=True)
class References:
    """Quiet times of the reference kernels on one machine kind, and LF_DEM's step there.

    ``kernels[name]`` is the quiet time [s] (the minimum over ``repeats``; ``spread[name]``
    the median and maximum), ``lfdem_step_s[N]`` LF_DEM's seconds per step at N particles
    (METHODS.md 10: one core, OpenBLAS CHOLMOD), ``load_avg`` the load averages and
    ``how`` the circumstances of the measurement (``benchmarks/bench_estimate_load.py
    --write-references``).
    """

    kernels: dict[str, float]
    lfdem_step_s: dict[int, float]
    machine: str = ""
    measured: str = ""
    load_avg: tuple[float, float, float] | None = None
    cores: int | None = None
    clock: str = CLOCK_NAME
    repeats: int = 0
    spread: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    how: str = ""

    def lfdem_ratio(self, backend: str, n_particles: int) -> float | None:
        """LF_DEM's step at ``n_particles`` over the quiet factor kernel (None if unmeasured)."""
        ref = self.kernels.get(factor_kernel(backend, n_particles))
        lf = self.lfdem_step_s.get(n_particles)
        return None if ref is None or lf is None else lf / ref

    def to_json(self) -> str:
        """JSON text."""
        return json.dumps(dataclasses.asdict(self), indent=1, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, source: str = "references") -> References:
        """From :meth:`to_json` text; DataFormatError naming ``source`` if malformed."""
        try:
            data = json.loads(text)
            data["kernels"] = {str(k): float(v) for k, v in data["kernels"].items()}
            data["lfdem_step_s"] = {int(k): float(v) for k, v in data["lfdem_step_s"].items()}
            data["spread"] = {k: tuple(map(float, v)) for k, v in data.get("spread", {}).items()}
            if data.get("load_avg") is not None:
                data["load_avg"] = tuple(float(v) for v in data["load_avg"])
            return cls(**data)
        except (ValueError, TypeError, KeyError, AttributeError) as exc:
            raise DataFormatError(f"{source}: malformed references file ({exc})") from exc


def references_path() -> Path:
    """The package's references (``forcespace/data/estimate_references.json``)."""
    return Path(__file__).parent / "data" / "estimate_references.json"


def load_references(path: str | Path | None = None) -> References | None:
    """The quiet reference times (default :func:`references_path`); None if there are none."""
    path = references_path() if path is None else Path(path)
    if not path.is_file():
        return None
    return References.from_json(path.read_text(encoding="utf-8"), str(path))


def quiet_rates(rates: StageRates, references: References | None) -> tuple[StageRates, list[str]]:
    """Each timed rate as (its same-run ratio to its reference) x (the reference's quiet time).

    rate_quiet = median_k(rate_k / reference_k) * reference_quiet: a slowdown that hits a
    rate and its reference alike (they are timed back to back) cancels. Rates without a
    timing or a quiet reference stay as timed; the lines say what was done. The same
    ``rates`` object comes back when nothing was normalised.
    """
    if not rates.timings:
        return rates, [
            "rates as timed: no same-run reference timings (measured by an older forcespace; "
            "--remeasure)"
        ]
    if references is None:
        return rates, ["rates as timed: no quiet reference times (forcespace/data)"]
    changes: dict[str, float] = {}
    missing = []
    for name, t in rates.timings.items():
        quiet = references.kernels.get(t.kernel)
        if quiet is None:
            missing.append(t.kernel)
        else:
            changes[name] = t.ratio * quiet
    lines = []
    if changes:
        kernels = sorted({rates.timings[n].kernel for n in changes})
        lines.append(
            f"normalised: each rate = its median ratio to a reference kernel timed in the same "
            f"run x that kernel's quiet time ({', '.join(kernels)}; measured {references.measured}"
            f" on {references.machine}, {references.clock})"
        )
    if missing:
        lines.append(
            f"as timed (no quiet time for {', '.join(sorted(set(missing)))}): "
            + ", ".join(n for n, t in rates.timings.items() if t.kernel in missing)
        )
    if not changes:
        return rates, lines
    return dataclasses.replace(rates, **changes), lines


def _lfdem_step_lines(rates: StageRates, references: References | None) -> list[str]:
    """The simulation step against LF_DEM's, from the same-run reference only."""
    t = rates.timings.get("simulate_step_large_s")
    if t is None or references is None:
        return []
    backend = t.kernel.split(":")[1]
    ratio = references.lfdem_ratio(backend, rates.n_large)
    if ratio is None:
        return []
    quiet = references.kernels[t.kernel]
    lfdem_ms = 1e3 * references.lfdem_step_s[rates.n_large]
    return [
        f"step at N = {rates.n_large}: {t.ratio:.3g} x its same-run reference ({t.kernel}, "
        f"{1e3 * t.reference_median:.3g} ms here); LF_DEM's {lfdem_ms:.3g} ms "
        f"step is {ratio:.3g} x that reference on a quiet machine ({1e3 * quiet:.3g} ms): "
        f"forcespace's step is {t.ratio / ratio:.2g} x LF_DEM's"
    ]


@njit(cache=True)
def _reference_sweeps(x0, moves, width):  # pragma: no cover - compiled
    """The fixed Monte Carlo reference kernel: Metropolis moves of N soft disks.

    u(r) = exp(-r^2 / width^2) at kT = 1 in a unit periodic square, every pair per move
    (N^2 pair terms per sweep); ``moves`` (M, 3) holds each move's particle fraction,
    displacement and acceptance draws. Fixed code, so that it times the machine and
    not forcespace's Monte Carlo (which may get faster). Returns the accepted moves.
    """
    x = x0.copy()
    n = x.shape[0]
    w2 = width * width
    accepted = 0
    for m in range(moves.shape[0]):
        i = min(int(moves[m, 0] * n), n - 1)
        nx = (x[i, 0] + 0.1 * (moves[m, 1] - 0.5)) % 1.0
        ny = (x[i, 1] + 0.1 * (moves[m, 2] - 0.5)) % 1.0
        du = 0.0
        for j in range(n):
            if j == i:
                continue
            dx, dy = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
            dx -= round(dx)
            dy -= round(dy)
            ex, ey = x[j, 0] - nx, x[j, 1] - ny
            ex -= round(ex)
            ey -= round(ey)
            du += math.exp(-(ex * ex + ey * ey) / w2) - math.exp(-(dx * dx + dy * dy) / w2)
        if du <= 0.0 or moves[m, 2] < math.exp(-du):
            x[i, 0], x[i, 1] = nx, ny
            accepted += 1
    return accepted


class _MonteCarloReference:
    """:data:`MC_REFERENCE`: :func:`_reference_sweeps`, 300 disks, 10 sweeps, fixed seed."""

    def __init__(self) -> None:
        rng = np.random.default_rng(0)
        self.x0 = rng.random((_MC_REFERENCE_N, 2))
        self.moves = rng.random((_MC_REFERENCE_N * _MC_REFERENCE_SWEEPS, 3))
        _reference_sweeps(self.x0, self.moves[:10], 0.05)  # compile

    def __call__(self) -> float:
        start = _clock()
        _reference_sweeps(self.x0, self.moves, 0.05)
        return _clock() - start


class _Stepper:
    """A simulation at N particles (phi 0.78, sigma 10), 40 steps from a random start, with
    its reference kernel (:func:`factor_kernel`) on the matrix of its last step.

    The step's cost is the factorization of the Verlet-list pattern, which is already
    dense at a random start, so a short run gives the steady-state cost. Per-step times
    are medians: a Verlet-list rebuild (a new symbolic analysis, about a second at
    N = 2000) comes every few hundred to thousands of steps in steady state but every
    few dozen right after a random start, and would double a short run's mean.
    """

    def __init__(self, n: int, backend: str = "auto", warmup: int = 40) -> None:
        from forcespace.suspension.initial import random_configuration
        from forcespace.suspension.params import SuspensionParams
        from forcespace.suspension.resistance import resolve_solver
        from forcespace.suspension.step import Engine, Model, advance, initial_state

        self._advance = advance
        self.model = Model.from_params(SuspensionParams(n_particles=n, phi=0.78, sigma=10.0))
        x, radii, side = random_configuration(n, 0.78, np.random.default_rng(0))
        self.state = initial_state(x, radii, (side, side), self.model)
        self.backend = resolve_solver(backend, n)
        self.engine = Engine(self.model, self.backend)
        self.kernel = factor_kernel(self.backend, n)
        self._solver: Any = None
        self._pattern: Any = None
        self.steps(warmup)

    def steps(self, count: int) -> float:
        """Median seconds of ``count`` steps."""
        times = []
        for _ in range(count):
            start = _clock()
            self.state = self._advance(self.state, self.engine.evaluate(self.state), self.model)
            times.append(_clock() - start)
        return float(np.median(times))

    def timing(self, count: int, repeats: int) -> Timing:
        """``repeats`` x (``count`` steps, each followed by its reference kernel): each
        repeat's median step and median reference, timed within milliseconds of each
        other (a burst of load lasts longer than a step, so it hits both)."""
        seconds, ref = [], []
        for _ in range(repeats):
            steps, refs = [], []
            for _ in range(count):
                steps.append(self.steps(1))
                refs.append(self.reference(1))
            seconds.append(float(np.median(steps)))
            ref.append(float(np.median(refs)))
        return Timing(self.kernel, tuple(seconds), tuple(ref))

    def reference(self, calls: int = 3, backend: str | None = None) -> float:
        """Median seconds of one factorization + one solve of the last step's matrix."""
        from forcespace.suspension.resistance import CholeskySolver

        backend = self.backend if backend is None else backend
        pattern, data = self.engine.pattern, self.engine.last_data
        rhs = np.ones((3 * pattern.n, 2))
        if pattern is not self._pattern or self._solver.backend != backend:
            self._solver = CholeskySolver(pattern, backend)
            self._solver.factor(data)  # the symbolic analysis, outside the timing
            self._pattern = pattern
        times = []
        for _ in range(calls):
            start = _clock()
            self._solver.factor(data)
            self._solver.solve(rhs)
            times.append(_clock() - start)
        return float(np.median(times))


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
        start = _clock()
        func()
        return (_clock() - start) / units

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
    from forcespace.correlation.g2 import CorrelationParams, pair_correlation
    from forcespace.montecarlo.box import tiling_box
    from forcespace.montecarlo.energy import total_energies
    from forcespace.montecarlo.sample import MonteCarloParams, monte_carlo
    from forcespace.potential.analytic import hard_core_potential
    from forcespace.potential.invert import PotentialParams, effective_potential
    from forcespace.suspension.params import SuspensionParams
    from forcespace.suspension.run import simulate
    from forcespace.tiling.build import TilingParams, build_tilings

    load_avg, cores = machine_load()
    timings: dict[str, Timing] = {}
    mc_ref = _MonteCarloReference()

    def timed(name: str, rate: Callable[[], float], reference: Callable[[], float], kernel: str):
        timings[name] = time_against(rate, reference, kernel, repeats)

    report(progress, 0, 5, "simulate")
    timings["simulate_step_s"] = _Stepper(n_ref).timing(20, repeats)
    timings["simulate_step_large_s"] = _Stepper(N_LARGE).timing(12, repeats)

    report(progress, 1, 5, "tile")
    # snapshots of a sheared, contact-rich configuration (0.05 strain from a random start)
    sp = SuspensionParams(
        n_particles=n_ref, phi=0.78, sigma=10.0, equilibration_strain=0.05, n_snapshots=2,
        snapshot_strain_interval=0.01, record_interval=10, disp_max=3e-3,
    )  # fmt: skip
    snaps = simulate(sp).snapshots
    build_tilings(snaps[:1], TilingParams())
    tile = _per_call(lambda: build_tilings(snaps, TilingParams()), len(snaps))
    timed("tile_frame_s", tile, mc_ref, MC_REFERENCE)

    report(progress, 2, 5, "correlate")
    n_v_ref = 300
    rng = np.random.default_rng(0)
    lattice = tiling_box(0.36, 15.0)
    frames = [_Frame(rng.random((n_v_ref, 2)) @ lattice.T, lattice) for _ in range(4)]
    cp = CorrelationParams(n_bootstrap=10)
    corr = pair_correlation(frames[:1], cp)
    timed(
        "correlate_frame_s", _per_call(lambda: pair_correlation(frames, cp), len(frames)),
        mc_ref, MC_REFERENCE,
    )  # fmt: skip
    n_v_large = round(N_V_PER_PARTICLE * N_LARGE)  # the paper's physical N_v
    big = [_Frame(rng.random((n_v_large, 2)) @ lattice.T, lattice)]
    pair_correlation(big, cp)
    timed(
        "correlate_frame_large_s", _per_call(lambda: pair_correlation(big, cp)), mc_ref,
        MC_REFERENCE,
    )  # fmt: skip

    report(progress, 3, 5, "potential")
    timed(
        "potential_s", _per_call(lambda: effective_potential(corr, PotentialParams())), mc_ref,
        MC_REFERENCE,
    )  # fmt: skip

    report(progress, 4, 5, "mc")
    potential = hard_core_potential()
    mp = MonteCarloParams(
        n_vertices=n_v_ref, n_sweeps=10, n_tune_sweeps=0, record_every=5, n_saved_frames=1
    )
    monte_carlo(potential, mp.replace(n_sweeps=2))
    timed(
        "mc_sweep_s", _per_call(lambda: monte_carlo(potential, mp), mp.n_sweeps), mc_ref,
        MC_REFERENCE,
    )  # fmt: skip
    mp_large = mp.replace(n_vertices=n_v_large, n_sweeps=2, record_every=2)
    timed(
        "mc_sweep_large_s",
        _per_call(lambda: monte_carlo(potential, mp_large), mp_large.n_sweeps),
        mc_ref, MC_REFERENCE,
    )  # fmt: skip
    # the seed's estimator evaluates batches of uniform configurations (total_energies);
    # timed at its largest size, where the pair sums dominate the per-batch overhead
    batch = rng.random((10, PAPER_EVAL_N_V, 2))
    total_energies(batch[:2], 0.36, 15.0, potential)
    timed(
        "energy_eval_s",
        _per_call(lambda: total_energies(batch, 0.36, 15.0, potential), len(batch)),
        mc_ref, MC_REFERENCE,
    )  # fmt: skip
    report(progress, 5, 5, "done")
    return rates_from_timings(
        timings, n_ref=n_ref, n_v_ref=n_v_ref, n_v_large=n_v_large, load_avg=load_avg,
        cores=cores,
    )  # fmt: skip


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


#: LF_DEM's seconds per step (METHODS.md 10: one core of this project's machine kind,
#: OpenBLAS CHOLMOD).
LFDEM_STEP_S = {500: 6.5e-3, 2000: 45.7e-3}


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


# --- the cache ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class CachedRates:
    """Rates with how they were obtained: ``status`` is one line for the user (cached or
    measured now, and why), ``measured_now`` whether they were timed in this call."""

    rates: StageRates
    path: Path
    status: str
    measured_now: bool


def stale_reason(
    rates: StageRates,
    load_avg: tuple[float, float, float],
    cores: int,
    max_load_change: float = MAX_LOAD_CHANGE,
) -> str:
    """Why cached ``rates`` do not describe this machine now ('' if they do): no same-run
    reference timings or no recorded load, or a 1-min load per core that differs from the
    recorded one by more than ``max_load_change``."""
    if not rates.timings:
        return "they carry no same-run reference timings (an older forcespace measured them)"
    then = rates.load_per_core
    if then is None:
        return "they record no machine load"
    now = load_avg[0] / cores
    if not abs(now - then) <= max_load_change:
        return (
            f"they were measured at a 1-min load of {then:.2f} per core and it is {now:.2f} "
            f"now (more than {max_load_change:g} apart)"
        )
    return ""


def cached_rates(
    path: str | Path | None = None,
    *,
    remeasure: bool = False,
    max_load_change: float | None = MAX_LOAD_CHANGE,
    progress: ProgressCallback | None = None,
) -> CachedRates:
    """Rates from the cache ``path`` (default :func:`rates_path`), measured and cached if
    absent, if ``remeasure``, or if stale (:func:`stale_reason`; ``max_load_change`` None:
    never stale, the status still says so)."""
    path = rates_path() if path is None else Path(path)
    load_avg, cores = machine_load()
    now = f"{load_avg[0] / cores:.2f}"
    if path.is_file() and not remeasure:
        from forcespace.io.text import read_text

        rates = StageRates.from_json(read_text(path, "rates file"), str(path))
        limit = MAX_LOAD_CHANGE if max_load_change is None else max_load_change
        why = stale_reason(rates, load_avg, cores, limit)
        if not why or max_load_change is None:
            then = "unknown" if rates.load_per_core is None else f"{rates.load_per_core:.2f}"
            used = f"; stale ({why}), used anyway" if why else ""
            status = (
                f"cached rates ({path}), measured {rates.measured} at a 1-min load of {then} "
                f"per core, {now} now{used}"
            )
            return CachedRates(rates, path, status, False)
        status = (
            f"rates measured again (1-min load {now} per core): the cached ones are stale ({why})"
        )
    elif remeasure:
        status = f"rates measured now (1-min load {now} per core), as asked"
    else:
        status = f"rates measured now (1-min load {now} per core): none cached at {path}"
    rates = measure_rates(progress)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(rates.to_json(), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:  # a read-only cache only costs a re-measurement next time
        pass
    return CachedRates(rates, path, status, True)


def load_rates(
    path: str | Path | None = None,
    *,
    remeasure: bool = False,
    progress: ProgressCallback | None = None,
    max_load_change: float | None = None,
) -> StageRates:
    """Cached rates from ``path`` (default :func:`rates_path`), measured and cached if absent
    (and, with ``max_load_change``, if stale: :func:`cached_rates`)."""
    return cached_rates(
        path, remeasure=remeasure, max_load_change=max_load_change, progress=progress
    ).rates
