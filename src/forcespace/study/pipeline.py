"""The paper's pipeline as a graph of stages for :func:`forcespace.study.runner.run_study`.

Per state point (phi, sigma), the simulation once per replica (``[grid] replicas``,
independent trajectories run in parallel that share the point's snapshots)::

    simulate[#r] -> tile -> correlate -> potential -> refine -> mc
                  \\                                 \\-> freeenergy
                   \\-> (N_v, sigma_box used by mc and freeenergy)
    simulate -> summarize (steady-state rheology of the simulation)

Over the whole grid::

    {freeenergy, summarize} -> calibrate (f_p*, reweighted mu*) -> rheology (flow diagram)

What the pipeline decides, so that every stage sees the physical state:

* ``refine`` is optional iterative Boltzmann inversion (off by default: the paper's
  bare potential goes through unchanged);
* the Monte Carlo and the free energy run at the state point's physical number of
  vertices (the rounded mean N_v of its tilings) and at its tiling box
  sigma = mean Gamma_yy (decision 7 makes this sigma_box = 15);
* f_p* is calibrated once for the grid (decision 13): at the calibration point
  (default: the largest phi and the largest sigma of the grid, the paper's
  (0.80, 100)), mu* must equal the simulated mu there; every point's curve is then
  reweighted to that f_p* (:func:`forcespace.freeenergy.curve.reweight`), so no
  sampling is repeated.

Each compute function is pure: it gets a :class:`~forcespace.study.runner.TaskContext`
and returns a :class:`~forcespace.results.Result`; the runner writes it. This module
only wires: each compute function checks the types of its parameters and upstream
results (:func:`stage_params`, :func:`upstream_one`, :func:`upstream_all`) and calls
its stage's own function, where the physics and the result types live:
:mod:`forcespace.suspension.summary` (steady-state averages, replica pooling),
:mod:`forcespace.tiling.series` (a point's tilings and its box),
:mod:`forcespace.montecarlo.data_box` (refine and mc at the data's box),
:mod:`forcespace.freeenergy.calibrate` (f_p* of the grid) and
:mod:`forcespace.rheology.grid` (the points on the flow diagram's grid).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from forcespace.correlation.g2 import CorrelationParams
from forcespace.errors import DataFormatError, ForcespaceError, ParameterError
from forcespace.freeenergy.calibrate import CalibrationParams
from forcespace.freeenergy.curve import FreeEnergyParams
from forcespace.montecarlo.inversion import RefineParams
from forcespace.montecarlo.sample import MonteCarloParams
from forcespace.params import Params
from forcespace.potential.invert import PotentialParams
from forcespace.results import Result
from forcespace.rheology.diagram import RheologyParams
from forcespace.study.runner import Stage, TaskContext, study_tables
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.summary import SummaryParams
from forcespace.tiling.build import TilingParams

if TYPE_CHECKING:
    from forcespace.study.config import Study

T = TypeVar("T")
P = TypeVar("P", bound=Params)
R = TypeVar("R", bound=Result)

# ------------------------------------------------------------------- typed seams


def _checked(value: object, cls: type[T], what: str, error: type[ForcespaceError]) -> T:
    """``value`` if it is a ``cls``; else ``error`` naming ``what`` and both types."""
    if not isinstance(value, cls):
        raise error(f"{what} is a {type(value).__name__}, expected {cls.__name__}")
    return value


def stage_params(ctx: TaskContext, cls: type[P]) -> P:
    """The task's parameters as the stage's own class (its :class:`Stage`'s ``params``)."""
    return _checked(ctx.params, cls, f"{ctx.stage}: the parameters", ParameterError)


def stage_params_of(study: Study, stage: str, cls: type[P]) -> P:
    """A study's parameters of ``stage`` (at its first point) as the stage's own class."""
    params = study.params_for(stage, study.grid[0])
    return _checked(params, cls, f"{stage}: the parameters", ParameterError)


def upstream_one(ctx: TaskContext, stage: str, cls: type[R]) -> R:
    """The one result of upstream ``stage``, checked to be a ``cls``."""
    what = f"{ctx.stage}: upstream {stage}"
    return _checked(ctx.upstream[stage], cls, what, DataFormatError)


def upstream_all(ctx: TaskContext, stage: str, cls: type[R]) -> tuple[R, ...]:
    """The results of upstream ``stage`` (replicas, or points in grid order), each a ``cls``."""
    value = ctx.upstream[stage]
    what = f"{ctx.stage}: upstream {stage}"
    values = value if isinstance(value, tuple) else (value,)
    return tuple(_checked(v, cls, what, DataFormatError) for v in values)


def upstream_labels(ctx: TaskContext, stage: str, n: int) -> tuple[str, ...]:
    """The files upstream ``stage``'s ``n`` results came from (else the stage's name)."""
    paths = ctx.upstream_paths.get(stage)
    return tuple(str(p) for p in paths) if paths else (stage,) * n


# ----------------------------------------------------------------- compute functions


def task_seed(ctx: TaskContext) -> int:
    """The stage's seed: the task's derived seed mixed with the table's own ``seed``.

    The derived seed makes every state point independent (and stable when points are
    added); the table's ``seed`` still lets a user draw a different realization.
    """
    own = int(getattr(ctx.params, "seed", 0))
    return int(np.random.SeedSequence([ctx.seed, own]).generate_state(1)[0] % (2**31))


def replica_snapshots(n_snapshots: int, replica: int | None, n_replicas: int) -> int:
    """Replica ``replica``'s share of a point's ``n_snapshots`` (the first ones take the rest).

    >>> [replica_snapshots(200, r, 3) for r in range(3)]
    [67, 67, 66]
    """
    if replica is None or n_replicas == 1:
        return n_snapshots
    return n_snapshots // n_replicas + (1 if replica < n_snapshots % n_replicas else 0)


def compute_simulate(ctx: TaskContext) -> Result:
    """Stage 1: simulate one replica of the state point (seed from study, point, replica).

    Each replica is equilibrated on its own and records its share of the point's
    snapshots (:func:`replica_snapshots`). The run checkpoints into the task's scratch
    folder every ``checkpoint_interval`` strain, so a killed study resumes a long
    simulation where it stopped (bit for bit the same trajectory as an uninterrupted
    run).
    """
    from forcespace.suspension.run import simulate

    table = stage_params(ctx, SuspensionParams)
    params = table.replace(
        seed=task_seed(ctx),
        n_snapshots=replica_snapshots(table.n_snapshots, ctx.replica, ctx.n_replicas),
    )
    checkpoint = None
    if ctx.scratch is not None:
        ctx.scratch.mkdir(parents=True, exist_ok=True)
        checkpoint = ctx.scratch / "checkpoint.h5"
    return simulate(params, progress=ctx.progress, checkpoint=checkpoint)


def compute_summarize(ctx: TaskContext) -> Result:
    """The point's steady-state averages (:func:`forcespace.suspension.summary.summarize`).

    Its replicas are pooled, the errors at least their scatter; a non-finite stored
    series is named by its file.
    """
    from forcespace.suspension.run import Trajectory
    from forcespace.suspension.summary import summarize

    trajs = upstream_all(ctx, "simulate", Trajectory)
    point = ctx.point
    return summarize(
        trajs, stage_params(ctx, SummaryParams),
        phi=float(point.phi) if point else None, sigma=float(point.sigma) if point else None,
        labels=upstream_labels(ctx, "simulate", len(trajs)), upstream=(ctx.key,),
    )  # fmt: skip


def compute_tile(ctx: TaskContext) -> Result:
    """Stage 2: one force tiling per snapshot (all replicas, in order), one force scale."""
    from forcespace.results import Provenance
    from forcespace.suspension.run import Trajectory
    from forcespace.tiling.build import build_tilings
    from forcespace.tiling.series import TilingSeries

    trajs = upstream_all(ctx, "simulate", Trajectory)
    paths = upstream_labels(ctx, "simulate", len(trajs))
    snapshots = tuple(s for traj in trajs for s in traj.snapshots)
    labels = [
        f"{path}: snapshots/item_{k:06d}"
        for traj, path in zip(trajs, paths)
        for k in range(len(traj.snapshots))
    ]
    params = stage_params(ctx, TilingParams)
    tilings = build_tilings(snapshots, params, progress=ctx.progress, labels=labels)
    return TilingSeries(tilings=tilings, provenance=Provenance.make("tile", params))


def compute_correlate(ctx: TaskContext) -> Result:
    """Stage 3: g2(h) of the tiling vertices over all frames of the point."""
    from forcespace.correlation.g2 import pair_correlation
    from forcespace.tiling.series import TilingSeries

    series = upstream_one(ctx, "tile", TilingSeries)
    params = stage_params(ctx, CorrelationParams)
    return pair_correlation(series.tilings, params, progress=ctx.progress)


def compute_potential(ctx: TaskContext) -> Result:
    """Stage 4: the effective pair potential from g2."""
    from forcespace.correlation.g2 import PairCorrelation
    from forcespace.potential.invert import effective_potential

    target = upstream_one(ctx, "correlate", PairCorrelation)
    return effective_potential(target, stage_params(ctx, PotentialParams))


def compute_refine(ctx: TaskContext) -> Result:
    """The potential that reproduces the point's g2, at the data's own box (METHODS.md 11)."""
    from forcespace.correlation.g2 import PairCorrelation
    from forcespace.montecarlo.data_box import refine_at_data_box
    from forcespace.potential.model import EffectivePotential
    from forcespace.tiling.series import TilingSeries

    return refine_at_data_box(
        upstream_one(ctx, "potential", EffectivePotential),
        upstream_one(ctx, "correlate", PairCorrelation),
        upstream_one(ctx, "tile", TilingSeries),
        stage_params(ctx, RefineParams), task_seed(ctx), ctx.progress,
    )  # fmt: skip


def compute_mc(ctx: TaskContext) -> Result:
    """Stage 5: Monte Carlo of the vertex gas at the data's own box (the paper's Fig. 2c test).

    :func:`forcespace.montecarlo.data_box.sample_at_data_box`; the report shows per
    point the run's ``g2_chi2`` against the point's g2 and the f_p* that makes the
    data's box the free-energy minimum
    (:func:`forcespace.freeenergy.mechanical.implied_f_p_star`).
    """
    from forcespace.correlation.g2 import PairCorrelation
    from forcespace.montecarlo.data_box import RefinedPotential, sample_at_data_box
    from forcespace.tiling.series import TilingSeries

    return sample_at_data_box(
        upstream_one(ctx, "refine", RefinedPotential).potential,
        upstream_one(ctx, "correlate", PairCorrelation),
        upstream_one(ctx, "tile", TilingSeries),
        stage_params(ctx, MonteCarloParams), task_seed(ctx), ctx.progress,
    )  # fmt: skip


def compute_freeenergy(ctx: TaskContext) -> Result:
    """Stage 6: f(mu) and mu* at the physical N_v and sigma (f_p* calibrated later).

    The mechanical route's nodes are centred on the point's own tiling-box mu
    (:func:`forcespace.freeenergy.mechanical.centred_nodes`).
    """
    from forcespace.freeenergy.curve import free_energy
    from forcespace.freeenergy.mechanical import centred_nodes
    from forcespace.montecarlo.data_box import RefinedPotential
    from forcespace.tiling.series import TilingSeries, data_mu, physical_box

    series = upstream_one(ctx, "tile", TilingSeries)
    n_v, sigma = physical_box(series)
    params = stage_params(ctx, FreeEnergyParams).replace(n_v=n_v, sigma=sigma, seed=task_seed(ctx))
    params = params.replace(
        mechanical_mu=centred_nodes(params.mechanical_mu, data_mu(series, 0.0, 1.0))
    )
    potential = upstream_one(ctx, "refine", RefinedPotential).potential
    return free_energy(potential, params, progress=ctx.progress)


def compute_paper_route(ctx: TaskContext) -> Result:
    """The paper's literal route to mu*, beside the corrected one (issue 13, item 5).

    The bare potential V2 = -ln(g2/g2bar) (not the inverted one), the paper's
    uniform-sampling estimator with its N_v^3 extrapolation to the physical N_v, and
    the table's pair counting (the paper sums over i != j: ``"seed_double"``). Only the
    estimator is forced; everything else comes from the ``[paper_route]`` table.
    """
    from forcespace.freeenergy.curve import free_energy
    from forcespace.potential.model import EffectivePotential
    from forcespace.tiling.series import TilingSeries, physical_box

    n_v, sigma = physical_box(upstream_one(ctx, "tile", TilingSeries))
    params = stage_params(ctx, FreeEnergyParams).replace(
        n_v=n_v, sigma=sigma, seed=task_seed(ctx), estimators=("paper",),
        calibrate_with="paper", calibrate_mu=None,
    )  # fmt: skip
    potential = upstream_one(ctx, "potential", EffectivePotential)
    return free_energy(potential, params, progress=ctx.progress)


def compute_calibrate(ctx: TaskContext) -> Result:
    """Decision 13: one f_p* for the grid (:func:`forcespace.freeenergy.calibrate.calibrate_grid`).

    The paper's literal route is calibrated too when its stage ran.
    """
    from forcespace.freeenergy.calibrate import calibrate_grid
    from forcespace.freeenergy.curve import FreeEnergyCurve
    from forcespace.suspension.summary import SimulatedRheology

    paper = None
    if "paper_route" in ctx.upstream:
        paper = upstream_all(ctx, "paper_route", FreeEnergyCurve)
    return calibrate_grid(
        upstream_all(ctx, "freeenergy", FreeEnergyCurve),
        upstream_all(ctx, "summarize", SimulatedRheology),
        stage_params(ctx, CalibrationParams),
        paper,
    )


def check_rheology_grid(study: Study) -> None:
    """The flow diagram needs two phi and two sigma values at least (before any task)."""
    phis = {p.phi for p in study.grid}
    sigmas = {p.sigma for p in study.grid}
    if len(phis) < 2 or len(sigmas) < 2:
        raise ParameterError(
            f"grid: the flow diagram (stage rheology) needs at least two phi and two sigma "
            f"values, the grid has {len(phis)} and {len(sigmas)}"
        )


def check_frames(study: Study) -> None:
    """The tilings (and every stage after them) need a snapshot at each state point."""

    n = stage_params_of(study, "simulate", SuspensionParams).n_snapshots
    if n < 1:
        raise ParameterError(
            f"simulate.n_snapshots={n}: the stages after the simulation (tile, correlate, "
            "potential, mc, freeenergy, rheology) need at least one snapshot per state point"
        )


def compute_rheology(ctx: TaskContext) -> Result:
    """Stage 7: viscosity, DST boundary and flow diagram beside the simulations.

    The calibrated mu* and the simulations' steady states go onto the (phi, sigma)
    grid (:func:`forcespace.rheology.grid.grid_axes`; NaN where a point is missing).
    """
    from forcespace.freeenergy.calibrate import Calibration
    from forcespace.rheology.diagram import flow_diagram
    from forcespace.rheology.grid import grid_axes, place_on_grid
    from forcespace.suspension.summary import SimulatedRheology

    cal = upstream_one(ctx, "calibrate", Calibration)
    sims = upstream_all(ctx, "summarize", SimulatedRheology)
    phis, sigmas, flat = grid_axes(cal.phi, cal.sigma)
    shape = (phis.size, sigmas.size)

    def grid(values: list[float] | np.ndarray) -> np.ndarray:
        return place_on_grid(values, flat, shape)

    return flow_diagram(
        phis, sigmas, grid(cal.mu_star), grid(cal.mu_star_err), stage_params(ctx, RheologyParams),
        eta_sim=grid([s.eta_r for s in sims]), eta_sim_err=grid([s.eta_r_err for s in sims]),
        mu_sim=grid([s.mu for s in sims]), mu_sim_err=grid([s.mu_err for s in sims]),
        frictional_fraction=grid([s.frictional_fraction for s in sims]),
        frictional_fraction_err=grid([s.frictional_fraction_err for s in sims]),
        progress=ctx.progress,
    )  # fmt: skip


# ---------------------------------------------------------------------------- graph

PIPELINE: tuple[Stage, ...] = (
    Stage("simulate", "simulate", (), "replica", compute_simulate, params=SuspensionParams),
    Stage(
        "summarize", "summarize", ("simulate",), "point", compute_summarize, version=2,
        params=SummaryParams,
    ),
    Stage(
        "tile", "tile", ("simulate",), "point", compute_tile, check=check_frames,
        params=TilingParams,
    ),
    Stage(
        "correlate", "correlate", ("tile",), "point", compute_correlate,
        params=CorrelationParams,
    ),
    Stage(
        "potential", "potential", ("correlate",), "point", compute_potential,
        params=PotentialParams,
    ),
    Stage(
        "refine", "refine", ("potential", "correlate", "tile"), "point", compute_refine, version=2,
        params=RefineParams,
    ),
    Stage(
        "mc", "mc", ("refine", "tile", "correlate"), "point", compute_mc, version=2,
        params=MonteCarloParams,
    ),
    Stage(
        "freeenergy", "freeenergy", ("refine", "tile"), "point", compute_freeenergy, version=3,
        params=FreeEnergyParams,
    ),
    Stage(
        "paper_route", "paper_route", ("potential", "tile"), "point", compute_paper_route,
        params=FreeEnergyParams,
    ),
    Stage(
        "calibrate", "calibrate", ("freeenergy", "summarize", "paper_route"), "study",
        compute_calibrate, version=2, params=CalibrationParams,
    ),
    Stage(
        "rheology", "rheology", ("calibrate", "summarize"), "study", compute_rheology, version=3,
        check=check_rheology_grid, params=RheologyParams,
    ),
)  # fmt: skip
"""The whole study, in dependency order: each stage's table, parameter class and compute
function (the report's figures of each stage: :data:`forcespace.report.figures.FIGURES`)."""

REGISTRY: Mapping[str, type[Params]] = study_tables(PIPELINE)
"""Study table -> parameter class, from :data:`PIPELINE` (the default of
:func:`forcespace.study.config.load_study`)."""
