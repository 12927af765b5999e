"""Sampling diagnostics of a Monte Carlo chain (METHODS.md 11.3; :mod:`forcespace.stats`).

What :func:`~forcespace.montecarlo.sample.monte_carlo` reports of its recorded series
(the fields are described in :mod:`forcespace.montecarlo.sample`): statistical
inefficiencies, effective sample counts, the start of the equilibrated region, the
drift between the first and last thirds and ``converged``
(:func:`sampling_diagnostics`); and :func:`mean_energy_z`, the agreement of two chains.
"""

from __future__ import annotations

import math

import numpy as np

from forcespace.stats.equilibration import detect_equilibration, statistical_inefficiency


def inefficiency(x: np.ndarray, stuck_if_constant: bool = False) -> float:
    """Statistical inefficiency g of a recorded series (NaN if too short or not finite).

    A constant series has g = 1 (its mean is exact), or g = n with
    ``stuck_if_constant`` (a box parameter that never moved carries no information).

    >>> inefficiency(np.zeros(10)), inefficiency(np.zeros(10), stuck_if_constant=True)
    (1.0, 10.0)
    """
    x = np.asarray(x, dtype=float)
    if x.size < 2 or not np.all(np.isfinite(x)):
        return math.nan
    if stuck_if_constant and float(np.ptp(x)) == 0.0:
        return float(x.size)
    return statistical_inefficiency(x)


def drift_z(x: np.ndarray) -> float:
    """(mean of the last third - mean of the first third) / its standard error.

    Each third's error is sqrt(g var / n) with its own statistical inefficiency g;
    0 for a constant series, NaN if a third has fewer than 2 samples or x is not
    finite.

    >>> x = np.random.default_rng(0).normal(size=300)
    >>> abs(drift_z(x)) < 3, drift_z(x + np.linspace(0, 2, 300)) > 4, drift_z(np.ones(30))
    (True, True, 0.0)
    """
    x = np.asarray(x, dtype=float)
    m = x.size // 3
    if m < 2 or not np.all(np.isfinite(x)):
        return math.nan
    first, last = x[:m], x[-m:]
    var = sum(statistical_inefficiency(p) * float(p.var(ddof=1)) / m for p in (first, last))
    diff = float(last.mean() - first.mean())
    if var <= 0.0:
        return 0.0 if diff == 0.0 else math.copysign(math.inf, diff)
    return diff / math.sqrt(var)


def mean_energy_z(a: np.ndarray, b: np.ndarray) -> float:
    """z of the difference of two chains' mean energies, errors from their own tau.

    Each chain's standard error is sqrt(g Var/n) with g its statistical inefficiency
    (forcespace.stats); NaN when either error is undefined.

    >>> rng = np.random.default_rng(0)
    >>> abs(mean_energy_z(rng.normal(size=500), rng.normal(size=500))) < 3
    True
    """
    errs = []
    for x in (a, b):
        x = np.asarray(x, dtype=float)
        g = inefficiency(x)
        if x.size < 2 or not math.isfinite(g):
            return math.nan
        errs.append(float(np.var(x, ddof=1)) * g / x.size)
    total = math.sqrt(errs[0] + errs[1])
    diff = float(np.mean(a) - np.mean(b))
    if total == 0.0:
        return 0.0 if diff == 0.0 else math.copysign(math.inf, diff)
    return diff / total


def sampling_diagnostics(
    energy: np.ndarray, mu: np.ndarray, npt: bool, min_n_eff: float, max_drift: float
) -> dict[str, float | int | bool]:
    """The diagnostic fields of :class:`MonteCarloRun` for recorded ``energy`` and ``mu``."""
    n = int(np.asarray(energy).size)
    g_e = inefficiency(energy)
    g_mu = inefficiency(mu, stuck_if_constant=True) if npt else math.nan
    start = -1
    if math.isfinite(g_e):
        start = int(detect_equilibration(energy)[0])
    e_drift = drift_z(energy)
    mu_drift = drift_z(mu) if npt else math.nan
    n_eff_e, n_eff_mu = n / g_e, n / g_mu
    ok = n_eff_e >= min_n_eff and abs(e_drift) <= max_drift
    if npt:
        ok = ok and n_eff_mu >= min_n_eff and abs(mu_drift) <= max_drift
    return {
        "tau_energy": g_e,
        "tau_mu": g_mu,
        "n_eff_energy": n_eff_e,
        "n_eff_mu": n_eff_mu,
        "equilibration_start": start,
        "energy_drift": e_drift,
        "mu_drift": mu_drift,
        "converged": bool(ok),
    }
