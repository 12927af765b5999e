"""Steady-state averages of simulations (stage ``summarize``).

The recorded rheology rows (:class:`~forcespace.suspension.rheology.Rheology`) are
averaged over time, weighted by each row's time step, from the steady-state start
(the run's ``equilibration_strain``, or ``SummaryParams.strain_min``) to the end; with
fewer than ``2 n_blocks`` rows there, over the second half of the run. The errors are
batch means over ``n_blocks`` blocks (:func:`time_weighted_mean`); with several
replicas, their windows are pooled and the errors are at least the replica-to-replica
standard error (:func:`replica_weighted_mean`).

Ratios: eta_r = <sigma_xy>/<gamma_dot> (solvent included) and mu = <sigma_xy>/<P>, with
the tension-positive Cauchy stress P = -(sigma_xx + sigma_yy)/2 (decision 5); their
errors add the relative errors of the two means in quadrature.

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

if TYPE_CHECKING:
    from forcespace.suspension.run import Trajectory

__all__ = [
    "SimulatedRheology",
    "SummaryParams",
    "mean_of_ratios",
    "replica_weighted_mean",
    "steady_mask",
    "summarize",
    "time_weighted_mean",
]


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

    SCHEMA_VERSION: ClassVar[int] = 1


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


def mean_of_ratios(
    numerators: Sequence[np.ndarray],
    denominators: Sequence[np.ndarray],
    weights: Sequence[np.ndarray],
    n_blocks: int,
    scatter: bool = True,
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

    From ``params.strain_min`` (default: the run's ``equilibration_strain``) on; the
    second half of the run when that leaves fewer than ``2 n_blocks`` rows.
    """
    rh = traj.rheology
    start = traj.params.equilibration_strain if params.strain_min is None else params.strain_min
    mask = rh.strain >= start
    if mask.sum() < 2 * params.n_blocks:
        mask = rh.strain >= 0.5 * rh.strain[-1]
    return mask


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
    """Steady-state averages of one state point's replicas (batch means over their windows).

    The replicas' steady windows (:func:`steady_mask`) are pooled one after the other,
    so the batch-means blocks mostly lie within one replica, and the errors are at
    least the replica-to-replica standard errors (:func:`replica_weighted_mean`).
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
    strain_steps = [r * w for r, w in zip(per_replica("shear_rate"), dt)]
    mu_g, mu_g_e = mean_of_ratios(
        per_replica("sigma_xy"), per_replica("pressure"), strain_steps, n_blocks,
        params.replica_scatter,
    )  # fmt: skip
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
        mu_strain=float(mu_g), mu_strain_err=float(mu_g_e),
    )  # fmt: skip
