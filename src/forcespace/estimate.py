"""The expected cost of a study, per stage, from rates measured on this machine.

Measured once and cached (:func:`measure_rates`, a small JSON under the user's
cache folder, keyed by the machine and forcespace's version), for one core:

* ``simulate``: seconds per time step at ``n_ref`` particles (phi = 0.78,
  sigma = 10, over 0.2 strain from a random start); a step costs ~ N^1.2
  (sparse Cholesky of the 3N x 3N resistance matrix: DEPENDENCIES.md measures
  N^1.14 for CHOLMOD, plus linear pair terms);
  steps per unit strain are LF_DEM's measured counts at disp_max = 1e-3
  (METHODS.md 10: about 9,000 at (0.76, 1), 33,900 at (0.78, 10), 48,000 at
  (0.78, 100)), interpolated as ln n = c0 + c1 (phi - 0.78) + c2 log10 sigma
  (which extrapolates to about 1.3e5 at (0.80, 100)) and scaled by 1e-3/disp_max;
  the strain is ``equilibration_strain + n_snapshots * snapshot_strain_interval``;
* ``tile``: seconds per tiling of an ``n_ref``-particle snapshot, ~ N^1.1;
* ``correlate``: seconds per frame of ``n_v_ref`` vertices, ~ N_v^2 (the tiling box
  is fixed by sigma_box, so the pairs within the window grow as N_v^2);
* ``potential``: seconds per inversion (independent of N);
* ``mc`` and the NVT/NPT parts of ``freeenergy``: seconds per sweep of ``n_v_ref``
  vertices with the paper's cut-off (h_CO = 10), ~ N_v^2;
* the ``paper`` free-energy estimator: seconds per total-energy evaluation of a
  uniform configuration of ``energy_eval_n_v`` = 1024 vertices (batched), ~ N_v^2, times
  len(mu_grid) * sum_k n_mc[k] (N_v[k]/energy_eval_n_v)^2.

The physical N_v (set by the pipeline from the tilings) is taken as
:data:`N_V_PER_PARTICLE` N (LF_DEM frames give 1.33-1.48; the paper about 1.5).
Every task is single-threaded, so core-hours are the summed task times. The
reference is LF_DEM's cost for the paper study's simulations on this machine kind,
about 310 core-hours (:data:`LFDEM_PAPER_CORE_HOURS`).

>>> rates = StageRates(simulate_step_s=2e-3, n_ref=200, tile_frame_s=0.01,
...                    correlate_frame_s=0.01, n_v_ref=300, potential_s=0.1,
...                    mc_sweep_s=2e-3, energy_eval_s=5e-4)
>>> round(lfdem_steps_per_strain(0.78, 10.0, 1e-3))
33900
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
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from forcespace._version import __version__
from forcespace.errors import DataFormatError, ParameterError
from forcespace.progress import ProgressCallback, report

__all__ = [
    "LFDEM_PAPER_CORE_HOURS",
    "N_V_PER_PARTICLE",
    "CostEstimate",
    "StageCost",
    "StageRates",
    "estimate_study",
    "load_rates",
    "measure_rates",
    "rates_path",
    "lfdem_steps_per_strain",
]

LFDEM_PAPER_CORE_HOURS = 310.0
"""LF_DEM's cost for the paper study's simulations on this machine kind [core-hours]."""

N_V_PER_PARTICLE = 1.45
"""Physical vertices per particle (LF_DEM frames: 1.33-1.48, METHODS.md 10)."""

SIMULATE_EXPONENT = 1.2
PAPER_EVAL_N_V = 1024  # size at which the paper estimator's energy evaluation is timed
TILE_EXPONENT = 1.1
PAIR_EXPONENT = 2.0

# ln(steps per strain) = C0 + C1 (phi - 0.78) + C2 log10(sigma), at disp_max = 1e-3 (METHODS.md 10)
_C2 = math.log(48_000 / 33_900)
_C0 = math.log(33_900) - _C2
_C1 = (_C0 - math.log(9_000)) / 0.02


def lfdem_steps_per_strain(phi: float, sigma: float, disp_max: float) -> float:
    """LF_DEM's steps per unit strain at (phi, sigma), scaled by 1e-3/disp_max."""
    if sigma <= 0 or disp_max <= 0:
        raise ParameterError(f"sigma={sigma} and disp_max={disp_max} must be positive")
    return math.exp(_C0 + _C1 * (phi - 0.78) + _C2 * math.log10(sigma)) * (1e-3 / disp_max)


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
    machine: str = ""
    forcespace_version: str = __version__
    measured: str = ""

    def to_json(self) -> str:
        """JSON text of the rates."""
        return json.dumps(dataclasses.asdict(self), indent=1, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, source: str = "rates") -> StageRates:
        """Rates from :meth:`to_json` text; DataFormatError naming ``source`` if malformed."""
        try:
            data = json.loads(text)
            return cls(**data)
        except (ValueError, TypeError) as exc:
            raise DataFormatError(f"{source}: malformed rates file ({exc})") from exc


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
class CostEstimate:
    """Expected cost of a study per stage, and its total against LF_DEM's reference."""

    study: str
    stages: tuple[StageCost, ...]
    rates: StageRates
    reference_core_hours: float = LFDEM_PAPER_CORE_HOURS

    @property
    def total_core_hours(self) -> float:
        """All stages [core-hours]."""
        return sum(s.core_hours for s in self.stages)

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
            f"(= {total / 64:.3g} h on one 64-core node, {total / 2:.3g} h on 2 cores)"
        )
        out.append(
            f"LF_DEM reference for the paper study's simulations: "
            f"{self.reference_core_hours:g} core-hours; this study's simulations: {sim:.3g} "
            f"({sim / self.reference_core_hours:.2g} x), all stages: {total:.3g} "
            f"({total / self.reference_core_hours:.2g} x)"
        )
        return out


def _point_params(study: Any, table: str) -> list[Any]:
    return [study.params_for(table, p) for p in study.grid]


def estimate_study(study: Any, rates: StageRates | None = None) -> CostEstimate:
    """Expected core-hours of every stage of ``study`` (a loaded :class:`~forcespace.study.Study`).

    ``rates`` default: :func:`load_rates` (measured on first use, then cached).
    """
    rates = load_rates() if rates is None else rates
    grid = study.grid
    n_points = len(grid)
    sims = _point_params(study, "simulate")
    costs: list[StageCost] = []

    sim_s = 0.0
    tile_s = 0.0
    n_v: list[float] = []
    for point, p in zip(grid, sims):
        strain = p.equilibration_strain + p.n_snapshots * p.snapshot_strain_interval
        steps = strain * lfdem_steps_per_strain(point.phi, point.sigma, p.disp_max)
        sim_s += steps * rates.simulate_step_s * (p.n_particles / rates.n_ref) ** SIMULATE_EXPONENT
        tile_s += (
            p.n_snapshots * rates.tile_frame_s * (p.n_particles / rates.n_ref) ** TILE_EXPONENT
        )
        n_v.append(N_V_PER_PARTICLE * p.n_particles)
    frames = sum(p.n_snapshots for p in sims)
    costs.append(
        StageCost(
            "simulate",
            n_points,
            sim_s,
            f"{sims[0].n_particles} particles, steps/strain from LF_DEM's counts",
        )
    )
    costs.append(StageCost("summarize", n_points, 0.05 * n_points, "averages"))
    costs.append(StageCost("tile", n_points, tile_s, f"{frames} tilings"))
    pair = [(v / rates.n_v_ref) ** PAIR_EXPONENT for v in n_v]
    corr_s = sum(p.n_snapshots * rates.correlate_frame_s * w for p, w in zip(sims, pair))
    costs.append(StageCost("correlate", n_points, corr_s, f"{frames} frames, N_v ~ {n_v[0]:.0f}"))
    costs.append(StageCost("potential", n_points, n_points * rates.potential_s, "inversions"))
    if "mc" in study.params:
        mc = study.params_for("mc")
        sweeps = mc.n_sweeps + mc.n_tune_sweeps
        mc_s = sum(sweeps * rates.mc_sweep_s * w for w in pair)
        costs.append(StageCost("mc", n_points, mc_s, f"{sweeps} sweeps at physical N_v"))
    if "freeenergy" in study.params:
        fe = study.params_for("freeenergy")
        sweeps = 0
        if "mechanical" in fe.estimators:
            sweeps += len(fe.mechanical_mu) * (fe.n_sweeps + fe.n_tune_sweeps)
        if "npt" in fe.estimators:
            sweeps += fe.npt_sweeps + fe.n_tune_sweeps
        fe_s = sum(sweeps * rates.mc_sweep_s * w for w in pair)
        evals = 0.0
        if "paper" in fe.estimators:
            evals = len(fe.mu_grid) * sum(
                m * (v / rates.energy_eval_n_v) ** PAIR_EXPONENT
                for v, m in zip(fe.paper_n_v, fe.paper_n_mc)
            )
            fe_s += n_points * evals * rates.energy_eval_s
        costs.append(
            StageCost(
                "freeenergy",
                n_points,
                fe_s,
                f"{sweeps} sweeps + {evals:.3g} N_v-weighted evaluations",
            )
        )
    costs.append(StageCost("calibrate", 1, 1.0, "reweighting"))
    costs.append(StageCost("rheology", 1, 2.0, "flow diagram"))
    return CostEstimate(study=study.name, stages=tuple(costs), rates=rates)


def rates_path() -> Path:
    """``$XDG_CACHE_HOME/forcespace/rates-<version>-<machine>.json`` (default ``~/.cache``)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    machine = f"{platform.machine()}-{os.cpu_count()}cpu".replace(" ", "_")
    return base / "forcespace" / f"rates-{__version__}-{machine}.json"


def _best_time(func: Callable[[], Any], repeat: int = 2) -> float:
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best


def measure_rates(progress: ProgressCallback | None = None, n_ref: int = 200) -> StageRates:
    """Time short representative runs of every stage on this machine (about 15 seconds)."""
    from forcespace.correlation.g2 import CorrelationParams, pair_correlation
    from forcespace.montecarlo.box import tiling_box
    from forcespace.montecarlo.energy import total_energies
    from forcespace.montecarlo.sample import MonteCarloParams, monte_carlo
    from forcespace.potential.analytic import hard_core_potential
    from forcespace.potential.invert import PotentialParams, effective_potential
    from forcespace.suspension.params import SuspensionParams
    from forcespace.suspension.run import simulate
    from forcespace.tiling.build import TilingParams, build_tilings

    report(progress, 0, 5, "simulate")
    # 0.2 strain from a random start (a few thousand steps, a few seconds), one row per
    # step, so that the per-step cost is that of a sheared, contact-rich configuration
    sp = SuspensionParams(
        n_particles=n_ref, phi=0.78, sigma=10.0, equilibration_strain=0.2, n_snapshots=2,
        snapshot_strain_interval=0.01, record_interval=1, disp_max=3e-3,
    )  # fmt: skip
    simulate(sp.replace(equilibration_strain=0.001, n_snapshots=1))  # compile
    start = time.perf_counter()
    traj = simulate(sp)
    step_s = (time.perf_counter() - start) / max(1, len(traj.rheology.strain))

    report(progress, 1, 5, "tile")
    build_tilings(traj.snapshots[:1], TilingParams())
    tile_s = _best_time(lambda: build_tilings(traj.snapshots, TilingParams())) / len(traj.snapshots)

    report(progress, 2, 5, "correlate")
    n_v_ref = 300
    rng = np.random.default_rng(0)
    lattice = tiling_box(0.36, 15.0)
    frames = [_Frame(rng.random((n_v_ref, 2)) @ lattice.T, lattice) for _ in range(4)]
    cp = CorrelationParams(n_bootstrap=10)
    corr = pair_correlation(frames[:1], cp)
    corr_s = _best_time(lambda: pair_correlation(frames, cp)) / len(frames)

    report(progress, 3, 5, "potential")
    pot_s = _best_time(lambda: effective_potential(corr, PotentialParams()))

    report(progress, 4, 5, "mc")
    potential = hard_core_potential()
    mp = MonteCarloParams(
        n_vertices=n_v_ref, n_sweeps=20, n_tune_sweeps=0, record_every=5, n_saved_frames=1
    )
    monte_carlo(potential, mp.replace(n_sweeps=2))
    sweep_s = _best_time(lambda: monte_carlo(potential, mp)) / mp.n_sweeps
    # the seed's estimator evaluates batches of uniform configurations (total_energies);
    # timed at its largest size, where the pair sums dominate the per-batch overhead
    batch = rng.random((20, PAPER_EVAL_N_V, 2))
    total_energies(batch[:2], 0.36, 15.0, potential)
    eval_s = _best_time(lambda: total_energies(batch, 0.36, 15.0, potential)) / len(batch)
    report(progress, 5, 5, "done")
    return StageRates(
        simulate_step_s=step_s,
        n_ref=n_ref,
        tile_frame_s=tile_s,
        correlate_frame_s=corr_s,
        n_v_ref=n_v_ref,
        potential_s=pot_s,
        mc_sweep_s=sweep_s,
        energy_eval_s=eval_s,
        energy_eval_n_v=PAPER_EVAL_N_V,
        machine=f"{platform.node()} {platform.machine()} {os.cpu_count()} cpu",
        measured=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    )


@dataclasses.dataclass(frozen=True)
class _Frame:
    """A height frame (heights (N_v, 2), lattice (2, 2) columns = periods)."""

    heights: np.ndarray
    lattice: np.ndarray


def load_rates(
    path: str | Path | None = None,
    *,
    remeasure: bool = False,
    progress: ProgressCallback | None = None,
) -> StageRates:
    """Cached rates from ``path`` (default :func:`rates_path`), measured and cached if absent."""
    path = rates_path() if path is None else Path(path)
    if path.is_file() and not remeasure:
        return StageRates.from_json(path.read_text(encoding="utf-8"), str(path))
    rates = measure_rates(progress)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(rates.to_json(), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:  # a read-only cache only costs a re-measurement next time
        pass
    return rates
