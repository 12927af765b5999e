"""Direct NPT sampling of the box shape, reweighted in f_p* (METHODS.md 6.3 A).

The seed's ensemble (its Eq. 6) samples A with density P(A) ~ exp(-F(A)),
F(A) = N f_p* A - N ln A + eps(A) (the Monte Carlo's box moves carry the Jacobians
that make the measure flat in A; METHODS.md 5.3). The mean-field mu* = argmin F is
therefore the mode of P(A), mapped through mu = (1 + A/sigma^2)^(-1/2). It is
estimated from the cumulants of the recorded areas,

    A* = <A> - kappa_3/(2 kappa_2)      (exact for the ideal-gas Gamma law),

with a batch-means error (the estimate on each of B consecutive blocks). Another
f' is reached without re-running by the weights

    w_n = exp(-N (f' - f_p*) A_n),

whose effective sample size measures the histogram overlap:

    n_eff = (sum w)^2 / sum w^2 / tau    (Kish, over the chain's statistical inefficiency),

with tau the statistical inefficiency of the recorded areas (1 where unknown). Below
``min_n_eff`` (default 50) the reweighted sample has no overlap with the target
ensemble: mu* and its error are then NaN, not a mode of a handful of samples with a
batch-means error that ignores the missing overlap (ideal gas, N = 200, sampled at
f = 6.5e-4 and reweighted to 8.466e-4 gave 0.3637 +- 0.0005 against the exact
0.4000, at n_eff ~ 1). Calibration solves mu*(f') = mu_target by brentq over the
f' range with n_eff >= ``min_n_eff``. The free energy per vertex on a histogram of
A is -ln P(A)/N (up to a constant), reported on the histogram's own bins
(:func:`npt_free_energy_points`): an NPT histogram is often narrower than a mu grid
spacing.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from forcespace.errors import ConvergenceError, ParameterError
from forcespace.freeenergy.ideal import box_area_array
from forcespace.freeenergy.statistics import cumulant_mode
from forcespace.montecarlo.box import mu_of_area
from forcespace.montecarlo.sample import MonteCarloParams, inefficiency, monte_carlo
from forcespace.potential.model import EffectivePotential
from forcespace.progress import ProgressCallback
from forcespace.results import Provenance, Result
from forcespace.stats import effective_sample_size

MIN_N_EFF = 50.0  # default overlap threshold of the reweighting

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class NptSamples(Result):
    """Recorded areas A_n (n,) [force units^2] of an NPT run at ``f_p_star``.

    ``tau`` is the statistical inefficiency of ``area`` (in recorded samples; NaN in
    files written before it existed, read as 1), ``converged`` the run's flag
    (:class:`~forcespace.montecarlo.sample.MonteCarloRun`).
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    area: FloatArray
    n_v: int
    sigma: float
    f_p_star: float
    box_acceptance: float
    vertex_acceptance: float
    tau: float = math.nan
    converged: bool = False
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def sample_npt(
    potential: EffectivePotential,
    template: MonteCarloParams,
    discard: float = 0.1,
    progress: ProgressCallback | None = None,
) -> NptSamples:
    """One NPT run (``template``, ensemble="npt"); the first ``discard`` fraction is dropped.

    Its seed is drawn from ``SeedSequence([template.seed, 3])`` (a stream of its own).
    """
    seed = int(np.random.SeedSequence([template.seed, 3]).generate_state(1)[0])
    params = template.replace(ensemble="npt", n_saved_frames=0, seed=seed)
    run = monte_carlo(potential, params, progress)
    start = int(discard * run.area.size)
    area = np.asarray(run.area[start:], dtype=float)
    return NptSamples(
        area=area,
        n_v=template.n_vertices,
        sigma=template.sigma,
        f_p_star=template.f_p_star,
        box_acceptance=float(run.box_acceptance),
        vertex_acceptance=float(run.vertex_acceptance),
        tau=inefficiency(area, stuck_if_constant=True),
        converged=bool(run.converged),
    )


def _log_weights(samples: NptSamples, f_p_star: float) -> FloatArray:
    return -samples.n_v * (f_p_star - samples.f_p_star) * samples.area


def npt_n_eff(samples: NptSamples, f_p_star: float | None = None) -> float:
    """Effective sample size at ``f_p_star``: Kish's of the weights over the chain's tau.

    >>> a = np.random.default_rng(0).gamma(201.0, 1 / (200 * 6.5e-4), 2000)
    >>> s = NptSamples(a, 200, 15.0, 6.5e-4, 0.4, 1.0, tau=2.0)
    >>> npt_n_eff(s), npt_n_eff(s, 8.466e-4) < 50  # no overlap with f = 8.466e-4
    (1000.0, True)
    """
    f = samples.f_p_star if f_p_star is None else f_p_star
    tau = samples.tau if math.isfinite(samples.tau) else 1.0
    return effective_sample_size(_log_weights(samples, f)) / max(tau, 1.0)


def npt_mu_star(
    samples: NptSamples,
    f_p_star: float | None = None,
    n_blocks: int = 10,
    min_n_eff: float = MIN_N_EFF,
) -> tuple[float, float, float]:
    """(mu*, error, n_eff) at ``f_p_star`` (default: the sampled one) by reweighting.

    mu* and its error are NaN when n_eff (:func:`npt_n_eff`) is below ``min_n_eff``.
    """
    f = samples.f_p_star if f_p_star is None else f_p_star
    a = samples.area
    if a.size < 3 * n_blocks:
        raise ParameterError(f"NPT run has {a.size} samples; need at least {3 * n_blocks}")
    n_eff = npt_n_eff(samples, f)
    if not n_eff >= min_n_eff:
        return math.nan, math.nan, n_eff
    lw = _log_weights(samples, f)
    w = np.exp(lw - lw.max())
    a_star = cumulant_mode(a, w)
    m = a.size // n_blocks
    blocks = []
    for b in range(n_blocks):
        sl = slice(b * m, (b + 1) * m)
        if w[sl].sum() > 0:
            blocks.append(mu_of_area(max(cumulant_mode(a[sl], w[sl]), 1e-12), samples.sigma))
    err = float(np.std(blocks, ddof=1) / math.sqrt(len(blocks))) if len(blocks) > 1 else math.inf
    return mu_of_area(max(a_star, 1e-12), samples.sigma), err, n_eff


def npt_f_p_star(
    samples: NptSamples, mu_target: float, min_n_eff: float = MIN_N_EFF
) -> tuple[float, float]:
    """f' with mu*(f') = mu_target by reweighting; returns (f', n_eff at f').

    Raises ConvergenceError when the target lies outside the reweightable range.
    """
    a = samples.area
    # f' shifts of +-k/(N sd(A)) move <A> by about k sd(A): scan out to the overlap limit
    scale = 1.0 / (samples.n_v * max(float(a.std()), 1e-12))
    shifts = np.linspace(-6.0, 6.0, 121) * scale
    ok = [s for s in shifts if npt_n_eff(samples, samples.f_p_star + s) >= min_n_eff]
    if not ok:
        raise ConvergenceError("NPT calibration: no f_p* with enough overlap")
    lo, hi = samples.f_p_star + min(ok), samples.f_p_star + max(ok)

    def g(f: float) -> float:
        return npt_mu_star(samples, f, n_blocks=3, min_n_eff=0.0)[0] - mu_target

    if g(lo) * g(hi) > 0:
        raise ConvergenceError(
            f"NPT calibration: mu_target={mu_target} outside the reweightable range "
            f"[{g(hi) + mu_target:.4f}, {g(lo) + mu_target:.4f}]; rerun at another f_p*"
        )
    f = float(brentq(g, lo, hi, xtol=1e-12 * samples.f_p_star))
    return f, npt_n_eff(samples, f)


def npt_free_energy_points(
    samples: NptSamples,
    f_p_star: float | None = None,
    n_bins: int = 40,
    min_n_eff: float = MIN_N_EFF,
) -> tuple[FloatArray, FloatArray]:
    """(mu, f) on the (reweighted) histogram's own occupied bins, mu increasing; min f 0.

    f = -ln P(A)/N per vertex at the bin centres A_k, mu_k = mu(A_k); both empty when
    the reweighted n_eff is below ``min_n_eff`` (no overlap).

    >>> a = np.random.default_rng(0).gamma(3001.0, 1 / (3000 * 6.5e-4), 4000)
    >>> mu, f = npt_free_energy_points(NptSamples(a, 3000, 15.0, 6.5e-4, 0.4, 1.0, tau=1.0))
    >>> bool(np.all(np.diff(mu) > 0)), float(f.min()), bool(np.ptp(mu) < 0.02)
    (True, 0.0, True)
    """
    f = samples.f_p_star if f_p_star is None else f_p_star
    if not npt_n_eff(samples, f) >= min_n_eff:
        return np.zeros(0), np.zeros(0)
    lw = _log_weights(samples, f)
    w = np.exp(lw - lw.max())
    hist, edges = np.histogram(samples.area, bins=n_bins, weights=w, density=True)
    centres = 0.5 * (edges[1:] + edges[:-1])
    keep = hist > 0
    fa = -np.log(hist[keep]) / samples.n_v
    mu = np.array([mu_of_area(a, samples.sigma) for a in centres[keep]])
    order = np.argsort(mu)
    return mu[order], fa[order] - fa.min()


def npt_free_energy(
    samples: NptSamples, mu: FloatArray, f_p_star: float | None = None, n_bins: int = 40
) -> FloatArray:
    """f(mu) = -ln P(A(mu))/N from a (reweighted) histogram of A; NaN where empty; min 0.

    Interpolated onto ``mu``: only where the histogram spans several points of ``mu``
    (else one finite value); :func:`npt_free_energy_points` keeps the histogram's bins.
    """
    f = samples.f_p_star if f_p_star is None else f_p_star
    lw = _log_weights(samples, f)
    w = np.exp(lw - lw.max())
    hist, edges = np.histogram(samples.area, bins=n_bins, weights=w, density=True)
    centres = 0.5 * (edges[1:] + edges[:-1])
    with np.errstate(divide="ignore"):
        fa = -np.log(hist) / samples.n_v
    area = box_area_array(mu, samples.sigma)
    good = np.isfinite(fa)
    out = np.interp(area, centres[good], fa[good], left=np.nan, right=np.nan)
    return out - np.nanmin(out) if np.any(np.isfinite(out)) else out
