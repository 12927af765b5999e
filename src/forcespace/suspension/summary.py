"""Steady-state averages of simulations (stage ``summarize``).

The recorded rheology rows (:class:`~forcespace.suspension.rheology.Rheology`) are
averaged over time, weighted by each row's time step, over a steady-state window
(:func:`steady_mask`):

* ``window = "detected"`` (default): the window starts where the equilibration
  detection of Chodera (J. Chem. Theory Comput. 12, 1799 (2016); pymbar's
  ``detect_equilibration``, :func:`forcespace.stats.detect_equilibration`) puts it, on
  the shear-rate and the pressure rows (the later of the two starts), never before
  ``strain_min`` if that is set, the start searched over the first half of the rows (on
  a short series the last few dozen rows look uncorrelated and would win); the start
  used is reported (``steady_start_strain``);
* ``window = "fixed"``: from ``strain_min`` (default: the run's
  ``equilibration_strain``) on, or the second half of the run when that leaves fewer
  than ``2 n_blocks`` rows (the behaviour before the detection existed).

Every average is a ratio of weighted sums, R = sum w a / sum w b: a time average
<x> = sum x dt / sum dt, eta_r = <sigma_xy>/<gamma_dot> (solvent included) and
mu = <sigma_xy>/<P>, with the tension-positive Cauchy stress P = -(sigma_xx +
sigma_yy)/2 (decision 5). Its error is the block jackknife of that ratio
(:func:`forcespace.stats.block_jackknife_ratio`), which keeps the correlation of
numerator and denominator. The blocks are at least ``block_inefficiencies``
statistical inefficiencies g long (pymbar's estimator, of the rows of the linearized
eta_r and mu series w (a - R b)): near jamming the slow fluctuations span much of a run,
and blocks shorter than g understate the error several-fold (issue 17 item 5a; two
N = 500 trajectories at (0.78, 10) gave eta_r 1282 +- 111 and 812 +- 61 with 0.25-strain
blocks). With several replicas the pooled rows are blocked one after the other, and the
errors are at least the replica-to-replica standard error (:func:`replica_ratio`).
``n_independent`` = sum over replicas of N_rows / g says how many independent samples
the averages rest on.

A second estimate of mu, ``mu_strain`` = <sigma_xy/P>_gamma, is the mean of the per-row
ratio weighted by each row's strain step gamma_dot dt: LF_DEM's output rows are equally
spaced in strain, and its tables average sigma_xy/P over them (issue 17 item 5c). The
two differ through the fluctuations of P (under stress control sigma_xy is fixed, and
<1/P> >= 1/<P>) and through the weights (strain favours the fast stretches, time the
slow ones). ``mu`` is the one the report shows (docs/lfdem.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from forcespace.datachecks import require_finite
from forcespace.errors import ParameterError
from forcespace.params import Params, require_range
from forcespace.results import Provenance, Result
from forcespace.stats import block_jackknife_ratio, detect_equilibration, statistical_inefficiency

if TYPE_CHECKING:
    from forcespace.suspension.run import Trajectory

__all__ = [
    "WINDOWS",
    "SimulatedRheology",
    "SummaryParams",
    "mean_of_ratios",
    "replica_ratio",
    "replica_weighted_mean",
    "steady_mask",
    "summarize",
    "time_weighted_mean",
]


Rows = Sequence[np.ndarray]
"""One array of rows per replica (their steady windows, in replica order)."""

WINDOWS = ("detected", "fixed")
"""How the steady-state window starts (module docstring)."""


@dataclasses.dataclass(frozen=True)
class SummaryParams(Params):
    """How the steady state of a simulation is averaged (stage ``summarize``)."""

    STAGE: ClassVar[str] = "summarize"

    n_blocks: int = 10  # jackknife blocks of the errors (at most; see block_inefficiencies)
    # 'fixed' window: its start; None: the run's equilibration strain. 'detected': the
    # earliest start the detection may choose; None: the run's start
    strain_min: float | None = None
    # errors at least the replica-to-replica standard error (2+ replicas; False: the
    # jackknife of the pooled rows only)
    replica_scatter: bool = True
    # 'detected': the window starts where the equilibration detection finds the steady
    # state; 'fixed': at strain_min (the behaviour before the detection existed)
    window: str = "detected"
    # every jackknife block at least this many statistical inefficiencies g of the rows
    # long (fewer blocks, at least 2, if the run is short); 0: n_blocks blocks always
    block_inefficiencies: float = 2.0

    def validate(self) -> None:
        require_range("n_blocks", self.n_blocks, 2, None)
        require_range("block_inefficiencies", self.block_inefficiencies, 0.0, None)
        if self.window not in WINDOWS:
            raise ParameterError(f"window={self.window!r} must be one of {WINDOWS}")
        if not isinstance(self.replica_scatter, bool):
            raise ParameterError(f"replica_scatter={self.replica_scatter!r} must be true or false")
        if self.strain_min is not None:
            require_range("strain_min", self.strain_min, 0.0, None)


@dataclasses.dataclass(frozen=True)
class SimulatedRheology(Result):
    """Steady-state averages of one simulation (time-weighted, errors by batch means).

    eta_r = <sigma_xy>/<gamma_dot> (solvent included); mu = <sigma_xy>/<P> with the
    tension-positive Cauchy stress, P = -(sigma_xx + sigma_yy)/2 (decision 5), time
    weighted; mu_strain = <sigma_xy/P> weighted by strain, LF_DEM's estimator (module
    docstring; nan in a summary written before it existed).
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
    mu_strain: float = math.nan  # <sigma_xy/P> sampled in strain (LF_DEM's tables)
    mu_strain_err: float = math.nan
    # strain where the averaging window starts (the latest of the replicas'); nan in a
    # summary written before it was recorded
    steady_start_strain: float = math.nan
    n_independent: float = math.nan  # sum over replicas of rows / g (module docstring)
    n_blocks_used: int = 0  # jackknife blocks of the errors (0: not recorded)

    SCHEMA_VERSION: ClassVar[int] = 1


def time_weighted_mean(values: np.ndarray, dt: np.ndarray, n_blocks: int) -> tuple[float, float]:
    """(sum v dt / sum dt, its block-jackknife standard error over ``n_blocks`` blocks).

    >>> time_weighted_mean(np.array([1.0, 1.0, 3.0, 3.0]), np.array([1.0, 1.0, 1.0, 1.0]), 2)
    (2.0, 1.0)
    """
    return block_jackknife_ratio(values, np.ones_like(values), dt, n_blocks)


def replica_ratio(
    numerators: Rows, denominators: Rows, weights: Rows, n_blocks: int, scatter: bool = True
) -> tuple[float, float]:
    """sum w a / sum w b over several replicas' rows pooled, and its standard error.

    The error is the block jackknife of the pooled rows
    (:func:`forcespace.stats.block_jackknife_ratio`, the replicas one after the other)
    or, with two replicas or more and ``scatter``, the standard error of the replicas'
    own ratios if that is larger: independent trajectories see the slow fluctuations
    that blocks of one short run miss (at N = 500 two-strain runs scatter about twice
    their batch-means errors).

    >>> ones = np.ones(4)
    >>> replica_ratio([2 * ones, 6 * ones], [2 * ones, 2 * ones], [ones, ones], 2)
    (2.0, 1.0)
    """
    ratio, err = block_jackknife_ratio(
        np.concatenate(numerators), np.concatenate(denominators), np.concatenate(weights),
        n_blocks,
    )  # fmt: skip
    if scatter and len(numerators) > 1:
        own = [np.sum(w * a) / np.sum(w * b) for a, b, w in zip(numerators, denominators, weights)]
        err = max(err, float(np.std(own, ddof=1) / math.sqrt(len(own))))
    return ratio, err


def replica_weighted_mean(
    values: Rows, dt: Rows, n_blocks: int, scatter: bool = True
) -> tuple[float, float]:
    """Time-weighted mean of several replicas' rows pooled, and its standard error
    (:func:`replica_ratio` with denominator 1).

    >>> ones, twos = np.ones(4), 2.0 * np.ones(4)
    >>> replica_weighted_mean([ones, twos], [np.ones(4), np.ones(4)], 2)
    (1.5, 0.5)
    """
    return replica_ratio(values, [np.ones_like(v) for v in values], dt, n_blocks, scatter)


def mean_of_ratios(
    numerators: Rows, denominators: Rows, weights: Rows, n_blocks: int, scatter: bool = True
) -> tuple[float, float]:
    """<a/b>_w, the weighted mean of the per-row ratios, and its error, replicas pooled.

    As :func:`replica_weighted_mean` of the ratios a/b with the weights w (for LF_DEM's
    mu, a = sigma_xy, b = P, w = gamma_dot dt, the strain of each row). Unlike
    <a>/<b> it is the mean of what each row says.

    >>> a, b = [np.array([1.0, 2.0])], [np.array([1.0, 4.0])]
    >>> mean_of_ratios(a, b, [np.ones(2)], 2)[0], float(np.sum(a[0]) / np.sum(b[0]))
    (0.75, 0.6)
    """
    ratios = [np.asarray(x, dtype=float) / np.asarray(y, dtype=float)
              for x, y in zip(numerators, denominators)]  # fmt: skip
    return replica_weighted_mean(ratios, weights, n_blocks, scatter)


def steady_mask(traj: Trajectory, params: SummaryParams) -> np.ndarray:
    """(T,) bool: the rows of one trajectory's rheology in the averaging window.

    ``window = "fixed"``: from ``params.strain_min`` (default: the run's
    ``equilibration_strain``) on; the second half of the run when that leaves fewer
    than ``2 n_blocks`` rows. ``"detected"``: from the later of the equilibration starts
    detected on the shear-rate and pressure rows at strain >= ``strain_min`` (default
    0), searched over the first half of those rows (module docstring).
    """
    rh = traj.rheology
    if params.window == "fixed":
        start = traj.params.equilibration_strain if params.strain_min is None else params.strain_min
        mask = rh.strain >= start
        if mask.sum() < 2 * params.n_blocks:
            mask = rh.strain >= 0.5 * rh.strain[-1]
        return mask
    floor = 0.0 if params.strain_min is None else params.strain_min
    rows = np.flatnonzero(rh.strain >= floor)
    if rows.size < 2 * params.n_blocks:  # too short to detect anything: the second half
        return rh.strain >= 0.5 * rh.strain[-1]
    half = rows.size // 2 + 1  # candidate starts: the first half of the rows
    t0 = max(
        detect_equilibration(series[rows], max_start=half)[0]
        for series in (rh.shear_rate, rh.pressure)
    )
    first = rows[t0]
    mask = np.zeros(rh.strain.size, dtype=bool)
    mask[first:] = True
    return mask


def _row_inefficiency(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> float:
    """Statistical inefficiency of the rows of R = sum w a / sum w b: the g of the
    linearized series w (a - R b), whose mean carries R's fluctuation (delta method)."""
    ratio = float(np.sum(w * a) / np.sum(w * b))
    z = w * (a - ratio * b)
    return statistical_inefficiency(z) if z.size >= 2 else 1.0


#: The rheology time series a summary averages (checked finite first).
SUMMARY_SERIES = (
    "strain", "dt", "shear_rate", "sigma_parts", "n_contacts", "n_frictional",
)  # fmt: skip


def summarize(
    trajectories: Sequence[Trajectory],
    params: SummaryParams,
    *,
    phi: float | None = None,
    sigma: float | None = None,
    labels: Sequence[str] | None = None,
    upstream: tuple[str, ...] = (),
) -> SimulatedRheology:
    """Steady-state averages of one state point's replicas (jackknife over their windows).

    The replicas' steady windows (:func:`steady_mask`) are pooled one after the other,
    so the jackknife blocks mostly lie within one replica, and the errors are at
    least the replica-to-replica standard errors (:func:`replica_ratio`).
    ``phi`` and ``sigma`` [sigma0] label the result (default: the first trajectory's
    parameters); ``labels`` name each trajectory in the error for a non-finite stored
    series (default ``"simulate"``); ``upstream`` goes into the provenance.
    """
    trajs = tuple(trajectories)
    names = ("simulate",) * len(trajs) if labels is None else labels
    for t, label in zip(trajs, names):  # a NaN in a stored series must not reach a summary
        for name in SUMMARY_SERIES:
            require_finite(getattr(t.rheology, name), f"{label}: rheology/{name}")
    traj = trajs[0]
    masks = [steady_mask(t, params) for t in trajs]

    def per_replica(name: str) -> list[np.ndarray]:
        return [getattr(t.rheology, name)[m] for t, m in zip(trajs, masks)]

    n_rows = sum(int(m.sum()) for m in masks)
    dt = per_replica("dt")
    sxy_r, rate_r = per_replica("sigma_xy"), per_replica("shear_rate")
    press_r = per_replica("pressure")
    # the rows' statistical inefficiency: of eta_r's and mu's linearized series, per replica
    g_rows = [
        max(_row_inefficiency(s, r, w), _row_inefficiency(s, p, w))
        for s, r, p, w in zip(sxy_r, rate_r, press_r, dt)
    ]
    n_blocks = max(2, min(params.n_blocks, n_rows // 2))
    if params.block_inefficiencies > 0.0:
        longest = params.block_inefficiencies * max(g_rows)
        n_blocks = max(2, min(n_blocks, int(n_rows / longest)))
    n_indep = float(sum(int(m.sum()) / g for m, g in zip(masks, g_rows)))
    start = max(float(t.rheology.strain[m][0]) for t, m in zip(trajs, masks))

    def weighted(values: list[np.ndarray]) -> tuple[float, float]:
        """Time-weighted mean of the replicas' ``values`` pooled, with its error."""
        return replica_weighted_mean(values, dt, n_blocks, params.replica_scatter)

    def ratio(top: list[np.ndarray], bottom: list[np.ndarray]) -> tuple[float, float]:
        """<top>/<bottom>, time-weighted, replicas pooled, with its jackknife error."""
        return replica_ratio(top, bottom, dt, n_blocks, params.replica_scatter)

    rate, rate_e = weighted(rate_r)
    press, press_e = weighted(press_r)
    n1, n1_e = weighted(per_replica("n1"))
    eta, eta_e = ratio(sxy_r, rate_r)
    mu, mu_e = ratio(sxy_r, press_r)
    strain_steps = [r * w for r, w in zip(rate_r, dt)]
    mu_g, mu_g_e = mean_of_ratios(sxy_r, press_r, strain_steps, n_blocks, params.replica_scatter)
    contacts, frictional = per_replica("n_contacts"), per_replica("n_frictional")
    frac = [np.where(c > 0, f / np.maximum(c, 1), 0.0) for c, f in zip(contacts, frictional)]
    fr, fr_e = weighted(frac)
    zc, _ = weighted([2.0 * c / traj.params.n_particles for c in contacts])
    return SimulatedRheology(
        phi=float(traj.params.phi if phi is None else phi),
        sigma=float((traj.params.sigma or math.nan) if sigma is None else sigma),
        eta_r=float(eta), eta_r_err=float(eta_e), shear_rate=float(rate),
        shear_rate_err=float(rate_e), mu=float(mu), mu_err=float(mu_e),
        pressure=float(press), pressure_err=float(press_e), n1=float(n1), n1_err=float(n1_e),
        frictional_fraction=float(fr), frictional_fraction_err=float(fr_e),
        contacts_per_particle=float(zc), max_overlap=float(max(t.max_overlap for t in trajs)),
        strain_span=float(sum(
            t.rheology.strain[m][-1] - t.rheology.strain[m][0] for t, m in zip(trajs, masks)
        )),
        provenance=Provenance.make("summarize", params, upstream),
        mu_strain=float(mu_g), mu_strain_err=float(mu_g_e), steady_start_strain=start,
        n_independent=n_indep, n_blocks_used=int(n_blocks),
    )  # fmt: skip
