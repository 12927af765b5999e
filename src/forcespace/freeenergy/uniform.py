"""The seed's free-energy estimator: uniform configurations in the unit cell (METHODS.md 6.1).

For each box shape mu and vertex number N_v, N_MC configurations s^n are drawn
uniformly in the unit square, the affinely mapped energies
U_n = U(M(mu) s^n) (:func:`forcespace.montecarlo.energy.total_energy`, all periodic
images) are computed and (SI Eq. free_energy_equation_supplemental2)

    eps(mu, N_v) = -ln[(1/N_MC) sum_n exp(-U_n)].

This is a Zwanzig perturbation from the ideal gas. Every estimate is reported with
its effective sample size n_eff = (sum w)^2/sum w^2 and its delta-method error
(:mod:`forcespace.freeenergy.statistics`); METHODS.md 6.2 explains why it fails at
large N_v (n_eff -> 1, bias ~ s sqrt(2 ln N_MC)). The seed's scaling collapse
eps = N_v^3 e(mu) is fitted (weighted least squares through the origin over the
chosen sizes) and extrapolated to the physical N_v; the fitted exponent of
|eps| ~ N_v^b is reported as a diagnostic of that collapse.

This is the paper's literal estimator, kept as a baseline. Its extrapolation is
biased even for the hard core alone (V_HC with its Fermi cut-off, no V2): the
fitted size exponent is ~2, not 3, and the extrapolated mu* came out 0.3427 +-
0.0017 against the exact 0.3547 of an independent check. Where the smallest
effective sample size of the sizes in the fit is below 100 (METHODS.md 6.2;
``FreeEnergyParams.paper_n_eff_threshold``) the stage reports the error of its mu*
as NaN and flags it (:func:`forcespace.freeenergy.curve.assemble`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from forcespace.errors import ParameterError
from forcespace.freeenergy.parallel import map_tasks
from forcespace.freeenergy.statistics import energy_ess, zwanzig, zwanzig_error
from forcespace.montecarlo.energy import total_energies
from forcespace.potential.model import EffectivePotential
from forcespace.progress import ProgressCallback
from forcespace.results import Provenance, Result

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class UniformSampling(Result):
    """Raw output of the seed's estimator; arrays (n_sizes, n_mu) unless noted.

    ``n_v`` (n_sizes,), ``n_mc`` (n_sizes,), ``mu`` (n_mu,); ``epsilon`` [1] with its
    delta-method error ``epsilon_err`` and effective sample size ``n_eff``;
    ``energy_mean`` and ``energy_std`` of U_n; ``epsilon_running``
    (n_sizes, n_mu, n_checkpoints): eps from the first ``checkpoints[c]`` samples
    (the seed's convergence check in N_MC, SI Fig. "equilibration b").
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    n_v: NDArray[np.int64]
    n_mc: NDArray[np.int64]
    mu: FloatArray
    sigma: float
    pair_counting: str
    epsilon: FloatArray
    epsilon_err: FloatArray
    n_eff: FloatArray
    energy_mean: FloatArray
    energy_std: FloatArray
    checkpoints: FloatArray
    epsilon_running: FloatArray
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def uniform_energies(
    potential: EffectivePotential,
    mu: float,
    n_v: int,
    n_mc: int,
    sigma: float,
    rng: np.random.Generator,
    pair_counting: str = "once",
) -> FloatArray:
    """U_n (n_mc,) of ``n_mc`` configurations of ``n_v`` vertices uniform in the unit cell."""
    out = np.empty(n_mc)
    if potential.cutoff <= 0:
        out[:] = 0.0
        return out
    # draw in chunks of ~2^20 coordinates: the same random stream as one draw per
    # configuration, and one cell-list geometry per chunk (total_energies)
    chunk = max(1, 2**19 // max(n_v, 1))
    for start in range(0, n_mc, chunk):
        k = min(chunk, n_mc - start)
        batch = rng.random((k, n_v, 2))
        out[start : start + k] = total_energies(batch, mu, sigma, potential, pair_counting)
    return out


def _uniform_point(
    potential: EffectivePotential,
    mu: float,
    n_v: int,
    n_mc: int,
    sigma: float,
    seed: int,
    pair_counting: str,
    checkpoints: NDArray[np.int64],
) -> tuple[float, ...]:
    """One (N_v, mu): (eps, error, n_eff, mean U, sd U, eps at each checkpoint ...)."""
    u = uniform_energies(
        potential, mu, n_v, n_mc, sigma, np.random.default_rng(seed), pair_counting
    )
    finite = u[np.isfinite(u)]
    # the smooth hard core gives finite energies up to ~1e170 (heavy tails, METHODS.md
    # 6.2): their spread may overflow to inf, which is the honest value, not a warning
    with np.errstate(over="ignore", invalid="ignore"):
        mean = float(finite.mean()) if finite.size else math.inf
        sd = float(finite.std(ddof=1)) if finite.size > 1 else math.nan
    running = [zwanzig(u[:c]) for c in checkpoints]
    return (zwanzig(u), zwanzig_error(u), energy_ess(u), mean, sd, *running)


def sample_uniform(
    potential: EffectivePotential,
    mu: FloatArray,
    n_v: tuple[int, ...],
    n_mc: tuple[int, ...],
    sigma: float,
    seed: int,
    pair_counting: str = "once",
    n_checkpoints: int = 12,
    progress: ProgressCallback | None = None,
    n_workers: int = 1,
) -> UniformSampling:
    """Run the seed's estimator for every (N_v, mu); see the module docstring.

    Each (N_v, mu) draws its configurations from its own stream of
    ``SeedSequence([seed, 1])``, so the points can run on ``n_workers`` processes.
    """
    if len(n_v) != len(n_mc):
        raise ParameterError(f"paper_n_v ({len(n_v)}) and paper_n_mc ({len(n_mc)}) differ")
    mu = np.asarray(mu, dtype=float)
    shape = (len(n_v), mu.size)
    n_min = min(n_mc)
    checkpoints = np.unique(np.geomspace(min(10, n_min), n_min, n_checkpoints).astype(np.int64))
    seeds = np.random.SeedSequence([seed, 1]).generate_state(shape[0] * shape[1])
    tasks = [
        (potential, float(m), int(nv), int(nmc), sigma, int(seeds[a * shape[1] + b]),
         pair_counting, checkpoints)
        for a, (nv, nmc) in enumerate(zip(n_v, n_mc))
        for b, m in enumerate(mu)
    ]  # fmt: skip
    rows = np.array(map_tasks(_uniform_point, tasks, n_workers, progress, "paper estimator"))
    rows = rows.reshape(*shape, -1)
    return UniformSampling(
        n_v=np.asarray(n_v, dtype=np.int64),
        n_mc=np.asarray(n_mc, dtype=np.int64),
        mu=mu,
        sigma=float(sigma),
        pair_counting=pair_counting,
        epsilon=rows[..., 0],
        epsilon_err=rows[..., 1],
        n_eff=rows[..., 2],
        energy_mean=rows[..., 3],
        energy_std=rows[..., 4],
        checkpoints=checkpoints.astype(float),
        epsilon_running=rows[..., 5:],
    )


@dataclasses.dataclass(frozen=True)
class ScalingFit:
    """eps = N_v^3 e(mu) fitted over ``fit_n_v``, extrapolated to ``n_phys`` (arrays (n_mu,))."""

    e: FloatArray
    e_err: FloatArray
    epsilon_phys: FloatArray
    epsilon_phys_err: FloatArray
    exponent: FloatArray  # b of |eps| ~ N_v^b over all sizes (3 if the collapse held)
    exponent_err: FloatArray


def scaling_fit(
    sampling: UniformSampling, fit_n_v: tuple[int, ...], n_phys: int, power: float = 3.0
) -> ScalingFit:
    """Weighted least squares eps_k = N_k^power e through the origin, k in ``fit_n_v``.

    e = sum(w N^p eps) / sum(w N^2p), w = 1/err^2; error 1/sqrt(sum w N^2p).
    """
    sizes = sampling.n_v.tolist()
    missing = [n for n in fit_n_v if n not in sizes]
    if missing:
        raise ParameterError(f"paper_fit_n_v={missing} not among paper_n_v={sizes}")
    rows = [sizes.index(n) for n in fit_n_v]
    nv = sampling.n_v[rows].astype(float)[:, None] ** power
    eps = sampling.epsilon[rows]
    err = np.maximum(sampling.epsilon_err[rows], 1e-12 * np.maximum(np.abs(eps), 1.0))
    w = 1.0 / err**2
    with np.errstate(invalid="ignore"):
        den = np.sum(w * nv**2, axis=0)
        e = np.sum(w * nv * eps, axis=0) / den
        e_err = 1.0 / np.sqrt(den)
    b, b_err = _exponents(sampling)
    return ScalingFit(e, e_err, e * n_phys**power, e_err * n_phys**power, b, b_err)


def _exponents(sampling: UniformSampling) -> tuple[FloatArray, FloatArray]:
    """Slope b (and its standard error) of ln|eps| against ln N_v, per mu."""
    x = np.log(sampling.n_v.astype(float))
    n_mu = sampling.mu.size
    b, b_err = np.full(n_mu, np.nan), np.full(n_mu, np.nan)
    if x.size < 2:
        return b, b_err
    for k in range(n_mu):
        y = np.abs(sampling.epsilon[:, k])
        ok = np.isfinite(y) & (y > 0)
        if ok.sum() < 2:
            continue
        if ok.sum() > 3:
            coef, cov = np.polyfit(x[ok], np.log(y[ok]), 1, cov=True)
            b_err[k] = math.sqrt(cov[0, 0])
        else:
            coef = np.polyfit(x[ok], np.log(y[ok]), 1)
        b[k] = coef[0]
    return b, b_err
