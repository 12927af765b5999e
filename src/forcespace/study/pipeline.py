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
and returns a :class:`~forcespace.results.Result`; the runner writes it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from forcespace.datachecks import require_finite
from forcespace.errors import ForcespaceError, ParameterError
from forcespace.params import Params, require_choice, require_range
from forcespace.results import Provenance, Result
from forcespace.study.config import STAGE_PARAMS
from forcespace.study.runner import Stage, TaskContext

# --------------------------------------------------------------------------- results


@dataclasses.dataclass(frozen=True)
class TilingSeries(Result):
    """Stage-2 result of one state point: the tilings of all its snapshots."""

    tilings: tuple  # tuple[ForceTiling, ...]
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION: ClassVar[int] = 1

    @property
    def mean_n_v(self) -> float:
        """Mean number of vertices over the frames."""
        return float(np.mean([t.n_v for t in self.tilings]))

    @property
    def mean_sigma(self) -> float:
        """Mean Gamma_yy over the frames [force_scale] (sigma_box under decision 7)."""
        return float(np.mean([t.sigma for t in self.tilings]))

    def frame_table(self) -> dict[str, np.ndarray]:
        """Per-frame summary columns (strain, N_v, A, P-script, N1-script, rho_v, mu, ...)."""
        names = ("strain", "n_v", "area", "sigma", "pressure", "n1", "rho_v", "mu",
                 "stress_ratio", "n_crossings", "drag_correction", "torque_asymmetry")  # fmt: skip
        return {n: np.array([getattr(t, n) for t in self.tilings], dtype=float) for n in names}


@dataclasses.dataclass(frozen=True)
class SummaryParams(Params):
    """How the steady state of a simulation is averaged (stage ``summarize``)."""

    STAGE: ClassVar[str] = "summarize"

    n_blocks: int = 10  # batch means for the errors
    strain_min: float | None = None  # start of the average; None: the equilibration strain
    # errors at least the replica-to-replica standard error (2+ replicas; False: batch
    # means of the pooled rows only)
    replica_scatter: bool = True

    def validate(self) -> None:
        require_range("n_blocks", self.n_blocks, 2, None)
        if not isinstance(self.replica_scatter, bool):
            raise ParameterError(f"replica_scatter={self.replica_scatter!r} must be true or false")
        if self.strain_min is not None:
            require_range("strain_min", self.strain_min, 0.0, None)


@dataclasses.dataclass(frozen=True)
class SimulatedRheology(Result):
    """Steady-state averages of one simulation (time-weighted, errors by batch means).

    eta_r = <sigma_xy>/<gamma_dot> (solvent included); mu = sigma_xy/P with the
    tension-positive Cauchy stress, P = -(sigma_xx + sigma_yy)/2 (decision 5).
    """

    phi: float
    sigma: float  # imposed [sigma0]
    eta_r: float
    eta_r_err: float
    shear_rate: float  # [gamma_dot0]
    shear_rate_err: float
    mu: float
    mu_err: float
    pressure: float  # [sigma0]
    pressure_err: float
    n1: float  # [sigma0]
    n1_err: float
    frictional_fraction: float  # frictional contacts / interacting contacts
    frictional_fraction_err: float
    contacts_per_particle: float
    max_overlap: float  # [a]
    strain_span: float  # strain averaged over
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION: ClassVar[int] = 1


@dataclasses.dataclass(frozen=True)
class RefinedPotential(Result):
    """The potential used downstream (Monte Carlo, free energy) and its IBI history."""

    potential: Result  # EffectivePotential
    refined: bool  # False: the bare potential (n_iterations = 0)
    history: Result | None = None  # InversionHistory (chi2 of the data g2 per iteration)
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION: ClassVar[int] = 1


@dataclasses.dataclass(frozen=True)
class CalibrationParams(Params):
    """Decision 13: the f_p* of the whole grid (stage ``calibrate``)."""

    STAGE: ClassVar[str] = "calibrate"

    mode: str = "simulated_mu"  # "simulated_mu": mu*(point) = simulated mu; "fixed": f_p_star
    f_p_star: float = 6.5e-4  # used when mode = "fixed" [1/force_scale^2]
    point_phi: float | None = None  # calibration point; None: the largest phi of the grid
    point_sigma: float | None = None  # None: the largest sigma of the grid [sigma0]

    def validate(self) -> None:
        require_choice("mode", self.mode, ("simulated_mu", "fixed"))
        require_range("f_p_star", self.f_p_star, 0.0, None, lo_open=True)


@dataclasses.dataclass(frozen=True)
class Calibration(Result):
    """The grid's f_p* and every point's mu* at that f_p* (arrays in grid order)."""

    mode: str
    f_p_star: float
    f_p_star_err: float
    point_phi: float  # the calibration point (nan for mode "fixed")
    point_sigma: float
    target_mu: float  # simulated mu at the calibration point (nan for "fixed")
    phi: np.ndarray  # (P,) grid order
    sigma: np.ndarray  # (P,)
    mu_star: np.ndarray  # (P,) primary estimator after reweighting
    mu_star_err: np.ndarray  # (P,)
    method: str
    # the paper's literal route (stage paper_route: bare V2, uniform sampling, N_v^3),
    # calibrated the same way with its own estimator; empty when the stage did not run
    paper_f_p_star: float = math.nan
    paper_mu_star: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    paper_mu_star_err: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    # per point: why mu* is not trustworthy ("" = no flag), corrected route then paper's
    mu_star_flag: tuple[str, ...] = ()
    paper_mu_star_flag: tuple[str, ...] = ()
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION: ClassVar[int] = 1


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

    params = ctx.params.replace(
        seed=task_seed(ctx),
        n_snapshots=replica_snapshots(ctx.params.n_snapshots, ctx.replica, ctx.n_replicas),
    )
    checkpoint = None
    if ctx.scratch is not None:
        ctx.scratch.mkdir(parents=True, exist_ok=True)
        checkpoint = ctx.scratch / "checkpoint.h5"
    return simulate(params, progress=ctx.progress, checkpoint=checkpoint)


def time_weighted_mean(values: np.ndarray, dt: np.ndarray, n_blocks: int) -> tuple[float, float]:
    """(sum v dt / sum dt, its batch-means standard error over ``n_blocks`` blocks).

    Each block's own time-weighted mean enters the error; the leftover rows of an
    uneven split go to the last blocks, so every row is used exactly once.

    >>> time_weighted_mean(np.array([1.0, 1.0, 3.0, 3.0]), np.array([1.0, 1.0, 1.0, 1.0]), 2)
    (2.0, 1.0)
    """
    blocks = np.array_split(np.arange(values.size), n_blocks)
    means = np.array([np.sum(values[b] * dt[b]) / np.sum(dt[b]) for b in blocks])
    mean = float(np.sum(values * dt) / np.sum(dt))
    return mean, float(np.std(means, ddof=1) / math.sqrt(len(blocks)))


def _steady_mask(traj: Result, params: SummaryParams) -> np.ndarray:
    """Rows of one trajectory's rheology in the averaging window."""
    rh = traj.rheology
    start = traj.params.equilibration_strain if params.strain_min is None else params.strain_min
    mask = rh.strain >= start
    if mask.sum() < 2 * params.n_blocks:
        mask = rh.strain >= 0.5 * rh.strain[-1]
    return mask


def replica_weighted_mean(
    values: Sequence[np.ndarray], dt: Sequence[np.ndarray], n_blocks: int, scatter: bool = True
) -> tuple[float, float]:
    """Time-weighted mean of several replicas' rows pooled, and its standard error.

    The error is the batch-means one of the pooled rows (:func:`time_weighted_mean`)
    or, with two replicas or more and ``scatter``, the standard error of the replicas'
    own means if that is larger: independent trajectories see the slow fluctuations that blocks
    of one short run miss (at N = 500 two-strain runs scatter about twice their
    batch-means errors).

    >>> ones, twos = np.ones(4), 2.0 * np.ones(4)
    >>> replica_weighted_mean([ones, twos], [np.ones(4), np.ones(4)], 2)
    (1.5, 0.5)
    """
    v_all, dt_all = np.concatenate(values), np.concatenate(dt)
    mean, err = time_weighted_mean(v_all, dt_all, n_blocks)
    if scatter and len(values) > 1:
        means = [np.sum(v * w) / np.sum(w) for v, w in zip(values, dt)]
        err = max(err, float(np.std(means, ddof=1) / math.sqrt(len(means))))
    return mean, err


#: The rheology time series a summary averages (checked finite first).
_SUMMARY_SERIES = (
    "strain", "dt", "shear_rate", "sigma_parts", "n_contacts", "n_frictional",
)  # fmt: skip


def compute_summarize(ctx: TaskContext) -> Result:
    """Steady-state averages of the simulation (batch means over the recorded window).

    With several replicas, their steady windows are pooled (one after the other, so
    the batch-means blocks mostly lie within one replica), and the errors are at least
    the replica-to-replica standard errors (:func:`replica_weighted_mean`).
    """
    trajs = tuple(ctx.upstream["simulate"])
    paths = ctx.upstream_paths.get("simulate") or ("simulate",) * len(trajs)
    for t, path in zip(trajs, paths):  # a NaN in a stored series must not reach a summary
        for name in _SUMMARY_SERIES:
            require_finite(getattr(t.rheology, name), f"{path}: rheology/{name}")
    traj = trajs[0]
    params: SummaryParams = ctx.params  # type: ignore[assignment]
    masks = [_steady_mask(t, params) for t in trajs]

    def per_replica(name: str) -> list[np.ndarray]:
        return [getattr(t.rheology, name)[m] for t, m in zip(trajs, masks)]

    n_rows = sum(int(m.sum()) for m in masks)
    n_blocks = max(2, min(params.n_blocks, n_rows // 2))
    dt = per_replica("dt")

    def weighted(values: list[np.ndarray]) -> tuple[float, float]:
        """Time-weighted mean of the replicas' ``values`` pooled, with its error."""
        return replica_weighted_mean(values, dt, n_blocks, params.replica_scatter)

    sxy, sxy_e = weighted(per_replica("sigma_xy"))
    rate, rate_e = weighted(per_replica("shear_rate"))
    press, press_e = weighted(per_replica("pressure"))
    n1, n1_e = weighted(per_replica("n1"))
    eta = sxy / rate
    eta_e = abs(eta) * math.hypot(sxy_e / sxy, rate_e / rate)
    mu = sxy / press
    mu_e = abs(mu) * math.hypot(sxy_e / sxy, press_e / press)
    contacts, frictional = per_replica("n_contacts"), per_replica("n_frictional")
    frac = [np.where(c > 0, f / np.maximum(c, 1), 0.0) for c, f in zip(contacts, frictional)]
    fr, fr_e = weighted(frac)
    zc, _ = weighted([2.0 * c / traj.params.n_particles for c in contacts])
    point = ctx.point
    return SimulatedRheology(
        phi=float(point.phi) if point else float(traj.params.phi),
        sigma=float(point.sigma) if point else float(traj.params.sigma or math.nan),
        eta_r=float(eta), eta_r_err=float(eta_e), shear_rate=float(rate),
        shear_rate_err=float(rate_e), mu=float(mu), mu_err=float(mu_e),
        pressure=float(press), pressure_err=float(press_e), n1=float(n1), n1_err=float(n1_e),
        frictional_fraction=float(fr), frictional_fraction_err=float(fr_e),
        contacts_per_particle=float(zc), max_overlap=float(max(t.max_overlap for t in trajs)),
        strain_span=float(sum(
            t.rheology.strain[m][-1] - t.rheology.strain[m][0] for t, m in zip(trajs, masks)
        )),
        provenance=Provenance.make("summarize", params, (ctx.key,)),
    )  # fmt: skip


def compute_tile(ctx: TaskContext) -> Result:
    """Stage 2: one force tiling per snapshot (all replicas, in order), one force scale."""
    from forcespace.tiling.build import build_tilings

    trajs = ctx.upstream["simulate"]
    paths = ctx.upstream_paths.get("simulate") or ("simulate",) * len(trajs)
    snapshots = tuple(s for traj in trajs for s in traj.snapshots)
    labels = [
        f"{path}: snapshots/item_{k:06d}"
        for traj, path in zip(trajs, paths)
        for k in range(len(traj.snapshots))
    ]
    tilings = build_tilings(snapshots, ctx.params, progress=ctx.progress, labels=labels)
    return TilingSeries(tilings=tilings, provenance=Provenance.make("tile", ctx.params))


def compute_correlate(ctx: TaskContext) -> Result:
    """Stage 3: g2(h) of the tiling vertices over all frames of the point."""
    from forcespace.correlation.g2 import pair_correlation

    series = ctx.upstream["tile"]
    return pair_correlation(series.tilings, ctx.params, progress=ctx.progress)


def compute_potential(ctx: TaskContext) -> Result:
    """Stage 4: the effective pair potential from g2."""
    from forcespace.potential.invert import effective_potential

    return effective_potential(ctx.upstream["correlate"], ctx.params)


def physical_box(series: TilingSeries) -> tuple[int, float]:
    """(N_v, sigma): the point's rounded mean number of vertices and mean Gamma_yy."""
    return max(2, round(series.mean_n_v)), series.mean_sigma


def data_mu(series: TilingSeries, lo: float, hi: float) -> float:
    """The tiling box parameter mu of the data, from the mean area: A = sigma^2 (1/mu^2 - 1).

    Clipped into (lo, hi) (the Monte Carlo's allowed mu range).
    """
    sigma = series.mean_sigma
    area = float(np.mean([t.area for t in series.tilings]))
    mu = 1.0 / math.sqrt(1.0 + area / sigma**2)
    eps = 1e-6 * (hi - lo)
    return float(min(max(mu, lo + eps), hi - eps))


def data_box_mc(series: TilingSeries, mc: Any = None) -> Any:
    """Monte Carlo parameters at the data's own box: N_v, sigma_box and the mean area.

    ``mc`` (a MonteCarloParams) supplies everything else; default: its defaults.
    """
    from forcespace.montecarlo.sample import MonteCarloParams

    mc = MonteCarloParams() if mc is None else mc
    n_v, sigma = physical_box(series)
    return mc.replace(n_vertices=n_v, sigma=sigma, mu_init=data_mu(series, mc.mu_min, mc.mu_max))


def compute_refine(ctx: TaskContext) -> Result:
    """Invert the point's g2 into the potential that reproduces it (METHODS.md 11).

    ``n_iterations = 0`` passes the paper's bare V2 through. Otherwise inverse Monte
    Carlo (or IBI) at the data's own box, the first chain started from the data's own
    vertices (:func:`forcespace.montecarlo.inversion.invert_potential`).
    """
    from forcespace.montecarlo.inversion import data_configuration, invert_potential

    params = ctx.params
    bare = ctx.upstream["potential"]
    if params.n_iterations == 0:
        return RefinedPotential(potential=bare, refined=False)
    series = ctx.upstream["tile"]
    seed = task_seed(ctx)
    mc = data_box_mc(series).replace(seed=seed)
    start = data_configuration(series.tilings, mc.n_vertices, seed)
    best, history = invert_potential(
        bare, ctx.upstream["correlate"], mc, params, progress=ctx.progress, initial_s=start
    )
    return RefinedPotential(potential=best, refined=True, history=history)


def compute_mc(ctx: TaskContext) -> Result:
    """Stage 5: Monte Carlo of the vertex gas at the data's own box (the paper's Fig. 2c test).

    N_v, sigma_box and mu are the point's (the mean tiling area); the chain starts from
    the data's own vertices, and a second chain from a random gas gives
    ``starts_energy_z`` (do two starts agree?). With ``ensemble = "nvt"`` it samples
    the gas at the data's density, the fair comparison of g2. The report shows per
    point the run's ``g2_chi2`` against the point's g2 (on the comparison bins of the
    RefineParams defaults) and the f_p* that makes the data's box the free-energy
    minimum (:func:`implied_f_p_star`, from its <dU/dmu>).
    """
    from forcespace.montecarlo.compare import comparison_bins, sampled_g2_chi2
    from forcespace.montecarlo.inversion import RefineParams, data_configuration
    from forcespace.montecarlo.sample import mean_energy_z, monte_carlo

    series = ctx.upstream["tile"]
    seed = task_seed(ctx)
    params = data_box_mc(series, ctx.params).replace(seed=seed)
    start = data_configuration(series.tilings, params.n_vertices, seed)
    potential = ctx.upstream["refine"].potential
    run = monte_carlo(potential, params, ctx.progress, initial_s=start)
    other = monte_carlo(potential, params.replace(seed=seed + 1, n_saved_frames=0))
    run = dataclasses.replace(
        run, starts_energy_z=mean_energy_z(run.energy / params.n_vertices,
                                           other.energy / params.n_vertices),
    )  # fmt: skip
    if params.ensemble != "nvt" or run.heights.shape[0] < 2:
        return run
    cmp = RefineParams()
    target = ctx.upstream["correlate"]
    bins = comparison_bins(target, cmp.rebin, cmp.r_min, cmp.r_max, cmp.min_counts)
    chi2, _ = sampled_g2_chi2(run, target, bins, cmp.n_blocks, seed)
    return dataclasses.replace(
        run, g2_chi2=chi2.chi2_per_dof, g2_chi2_bins=chi2.n_bins,
        g2_chi2_transposed=chi2.transposed, g2_chi2_mirrored=chi2.mirrored,
    )  # fmt: skip


def implied_f_p_star(run: Any) -> tuple[float, float]:
    """(f_p*, error) that makes an NVT run's box the minimum of f (METHODS.md 6.3 B).

    F(A) = N f A - N ln A + eps(A) is stationary at A = A(mu) when
    f = 1/A - <dU/dmu>/(N A'(mu)): the vertex gas's pressure per vertex, beta P/N_v.
    """
    from forcespace.freeenergy.mechanical import box_f_p_star
    from forcespace.stats import block_average

    p = run.params
    d = np.asarray(run.du_dmu, dtype=float)
    mean, err = block_average(d, 10) if d.size >= 20 else (float(d.mean()), math.nan)
    return box_f_p_star(mean, err, p.n_vertices, p.mu_init, p.sigma)


def compute_freeenergy(ctx: TaskContext) -> Result:
    """Stage 6: f(mu) and mu* at the physical N_v and sigma (f_p* calibrated later)."""
    from forcespace.freeenergy.curve import free_energy

    series = ctx.upstream["tile"]
    n_v, sigma = physical_box(series)
    params = ctx.params.replace(n_v=n_v, sigma=sigma, seed=task_seed(ctx))
    params = params.replace(mechanical_mu=data_centred_nodes(params.mechanical_mu, series))
    return free_energy(ctx.upstream["refine"].potential, params, progress=ctx.progress)


def data_centred_nodes(nodes: Sequence[float], series: TilingSeries) -> tuple[float, ...]:
    """The mechanical route's nodes moved to bracket the point's own tiling-box mu.

    The table's ``mechanical_mu`` gives how many nodes and their span; they are
    centred on the data's mu (where the root lies when the theory is right; a root
    outside the span is reported as such, never extrapolated).

    >>> from types import SimpleNamespace as N
    >>> series = N(mean_sigma=15.0, tilings=[N(area=15.0**2 * (1 / 0.5**2 - 1))])
    >>> data_centred_nodes((0.25, 0.35, 0.45), series)
    (0.4, 0.5, 0.6)
    """
    from forcespace.freeenergy.mechanical import bracketing_nodes

    half = 0.5 * (max(nodes) - min(nodes))
    return bracketing_nodes(data_mu(series, 0.0, 1.0), half, len(nodes))


def compute_paper_route(ctx: TaskContext) -> Result:
    """The paper's literal route to mu*, beside the corrected one (issue 13, item 5).

    The bare potential V2 = -ln(g2/g2bar) (not the inverted one), the paper's
    uniform-sampling estimator with its N_v^3 extrapolation to the physical N_v, and
    the table's pair counting (the paper sums over i != j: ``"seed_double"``). Only the
    estimator is forced; everything else comes from the ``[paper_route]`` table.
    """
    from forcespace.freeenergy.curve import free_energy

    n_v, sigma = physical_box(ctx.upstream["tile"])
    params = ctx.params.replace(
        n_v=n_v, sigma=sigma, seed=task_seed(ctx), estimators=("paper",),
        calibrate_with="paper", calibrate_mu=None,
    )  # fmt: skip
    return free_energy(ctx.upstream["potential"], params, progress=ctx.progress)


def _calibration_index(phi: np.ndarray, sigma: np.ndarray, params: CalibrationParams) -> int:
    want_phi = phi.max() if params.point_phi is None else params.point_phi
    want_sigma = sigma.max() if params.point_sigma is None else params.point_sigma
    hits = np.flatnonzero(np.isclose(phi, want_phi) & np.isclose(sigma, want_sigma))
    if hits.size == 0:
        raise ParameterError(
            f"calibrate: the point (phi={want_phi}, sigma={want_sigma}) is not in the grid"
        )
    return int(hits[0])


def _calibrated(
    curves: Sequence[Any], sims: Sequence[Any], params: CalibrationParams, method: str | None
) -> tuple[float, float, int, float, list[Any]]:
    """(f_p*, error, calibration index, target mu, curves reweighted to f_p*)."""
    from forcespace.freeenergy.curve import calibrate_f_p_star, reweight

    if params.mode == "fixed":
        f, f_err, k, target = params.f_p_star, 0.0, -1, math.nan
    else:
        phi = np.array([s.phi for s in sims])
        sigma = np.array([s.sigma for s in sims])
        k = _calibration_index(phi, sigma, params)
        target = sims[k].mu
        f, f_err = calibrate_f_p_star(curves[k], target, method or curves[k].params.calibrate_with)
    return f, f_err, k, target, [reweight(c, f) for c in curves]


def compute_calibrate(ctx: TaskContext) -> Result:
    """Decision 13: one f_p* for the grid, every curve reweighted to it.

    The corrected route (stage ``freeenergy``) and, when it ran, the paper's literal
    route (stage ``paper_route``) are calibrated the same way, each with its own
    estimator, so the report can show the two side by side.
    """
    params: CalibrationParams = ctx.params  # type: ignore[assignment]
    curves = ctx.upstream["freeenergy"]
    sims = ctx.upstream["summarize"]
    phi = np.array([s.phi for s in sims])
    sigma = np.array([s.sigma for s in sims])
    f, f_err, k, target, at_f = _calibrated(curves, sims, params, None)
    paper: dict[str, Any] = {}
    if "paper_route" in ctx.upstream:
        try:
            fp, _, _, _, paper_at = _calibrated(ctx.upstream["paper_route"], sims, params, "paper")
        except ForcespaceError as exc:  # the literal route may not reach the target mu
            fp, paper_at = math.nan, []
            paper["paper_mu_star_flag"] = (f"calibration failed: {exc}",) * len(sims)
        if paper_at:
            paper = dict(
                paper_f_p_star=float(fp),
                paper_mu_star=np.array([c.mu_star for c in paper_at]),
                paper_mu_star_err=np.array([c.mu_star_err for c in paper_at]),
                paper_mu_star_flag=tuple(getattr(c, "mu_star_flag", "") for c in paper_at),
            )
    return Calibration(
        mode=params.mode, f_p_star=float(f), f_p_star_err=float(f_err),
        point_phi=float(phi[k]) if k >= 0 else math.nan,
        point_sigma=float(sigma[k]) if k >= 0 else math.nan,
        target_mu=float(target), phi=phi, sigma=sigma,
        mu_star=np.array([c.mu_star for c in at_f]),
        mu_star_err=np.array([c.mu_star_err for c in at_f]),
        method=at_f[0].method,
        mu_star_flag=tuple(getattr(c, "mu_star_flag", "") for c in at_f),
        provenance=Provenance.make("calibrate", params),
        **paper,
    )  # fmt: skip


def grid_axes(phi: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(phi axis, sigma axis, index (P,) -> flat position) of the points in the product
    of their phi and sigma values; cells without a point stay NaN downstream (a grid
    with a point dropped, e.g. one that shear-jams).

    >>> grid_axes(np.array([0.76, 0.76, 0.8]), np.array([10.0, 100.0, 10.0]))[2].tolist()
    [0, 1, 2]
    """
    phis = np.unique(phi)
    sigmas = np.unique(sigma)
    flat = np.searchsorted(phis, phi) * sigmas.size + np.searchsorted(sigmas, sigma)
    if np.unique(flat).size != flat.size:
        raise ParameterError("rheology: the grid holds the same (phi, sigma) point twice")
    return phis, sigmas, flat


def check_rheology_grid(study: Any) -> None:
    """The flow diagram needs two phi and two sigma values at least (before any task)."""
    phis = {p.phi for p in study.grid}
    sigmas = {p.sigma for p in study.grid}
    if len(phis) < 2 or len(sigmas) < 2:
        raise ParameterError(
            f"grid: the flow diagram (stage rheology) needs at least two phi and two sigma "
            f"values, the grid has {len(phis)} and {len(sigmas)}"
        )


def check_frames(study: Any) -> None:
    """The tilings (and every stage after them) need a snapshot at each state point."""
    n = study.params_for("simulate", study.grid[0]).n_snapshots
    if n < 1:
        raise ParameterError(
            f"simulate.n_snapshots={n}: the stages after the simulation (tile, correlate, "
            "potential, mc, freeenergy, rheology) need at least one snapshot per state point"
        )


def compute_rheology(ctx: TaskContext) -> Result:
    """Stage 7: viscosity, DST boundary and flow diagram beside the simulations."""
    from forcespace.rheology.diagram import flow_diagram

    cal: Calibration = ctx.upstream["calibrate"]  # type: ignore[assignment]
    sims = ctx.upstream["summarize"]
    phis, sigmas, flat = grid_axes(cal.phi, cal.sigma)
    shape = (phis.size, sigmas.size)

    def grid(values: list[float] | np.ndarray) -> np.ndarray:
        out = np.full(phis.size * sigmas.size, np.nan)
        out[flat] = values
        return out.reshape(shape)

    return flow_diagram(
        phis, sigmas, grid(cal.mu_star), grid(cal.mu_star_err), ctx.params,
        eta_sim=grid([s.eta_r for s in sims]), eta_sim_err=grid([s.eta_r_err for s in sims]),
        mu_sim=grid([s.mu for s in sims]), mu_sim_err=grid([s.mu_err for s in sims]),
        frictional_fraction=grid([s.frictional_fraction for s in sims]),
        frictional_fraction_err=grid([s.frictional_fraction_err for s in sims]),
        progress=ctx.progress,
    )  # fmt: skip


# ---------------------------------------------------------------------------- graph

PIPELINE: tuple[Stage, ...] = (
    Stage("simulate", "simulate", (), "replica", compute_simulate),
    Stage("summarize", "summarize", ("simulate",), "point", compute_summarize, version=2),
    Stage("tile", "tile", ("simulate",), "point", compute_tile, check=check_frames),
    Stage("correlate", "correlate", ("tile",), "point", compute_correlate),
    Stage("potential", "potential", ("correlate",), "point", compute_potential),
    Stage("refine", "refine", ("potential", "correlate", "tile"), "point", compute_refine, 2),
    Stage("mc", "mc", ("refine", "tile", "correlate"), "point", compute_mc, version=2),
    Stage("freeenergy", "freeenergy", ("refine", "tile"), "point", compute_freeenergy),
    Stage("paper_route", "paper_route", ("potential", "tile"), "point", compute_paper_route),
    Stage(
        "calibrate",
        "calibrate",
        ("freeenergy", "summarize", "paper_route"),
        "study",
        compute_calibrate,
        version=2,
    ),
    Stage(
        "rheology",
        "rheology",
        ("calibrate", "summarize"),
        "study",
        compute_rheology,
        version=2,
        check=check_rheology_grid,
    ),
)
"""The whole study, in dependency order."""

REGISTRY: Mapping[str, str] = MappingProxyType(
    {
        **STAGE_PARAMS,
        "summarize": "forcespace.study.pipeline:SummaryParams",
        "refine": "forcespace.montecarlo.inversion:RefineParams",
        "calibrate": "forcespace.study.pipeline:CalibrationParams",
        "paper_route": "forcespace.freeenergy.curve:FreeEnergyParams",
    }
)
"""Study table -> parameter class, for :func:`forcespace.study.config.load_study`."""
