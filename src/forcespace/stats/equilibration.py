"""Correlated time series: statistical inefficiency, equilibration detection, subsampling.

Definitions (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989); Chodera et al.,
J. Chem. Theory Comput. 3, 26 (2007); Chodera, J. Chem. Theory Comput. 12, 1799
(2016)), computed by pymbar 4's ``timeseries`` module where it fits:

* normalized fluctuation autocorrelation
  C(t) = <dx_k dx_{k+t}>_k / <dx^2>, dx = x - mean(x), averaged over the N - t pairs;
* statistical inefficiency g = 1 + 2 sum_{t=1}^{N-1} (1 - t/N) C(t), the sum cut at
  the first t > ``mintime`` with C(t) <= 0; g >= 1. N/g is the number of effectively
  independent samples, and the variance of the mean is g Var(x)/N.
  For AR(1), x_t = rho x_{t-1} + noise: g = (1 + rho)/(1 - rho);
* equilibration: the start t0 that maximizes N_eff(t0) = (N - t0)/g(x[t0:]).

:func:`statistical_inefficiency` and :func:`subsample_indices` call pymbar
(``timeseries.statistical_inefficiency``, ``subsample_correlated_data``).
:func:`detect_equilibration` evaluates the same g with one FFT per candidate start
instead of pymbar's lag-by-lag loop: pymbar's ``detect_equilibration`` was measured 3x
(N = 1000) to 17x (N = 5000, g ~ 100) slower on AR(1) series, returns float32, and counts
N - t0 + 1 samples; the tests check that both find the same t0 and g.

>>> import numpy as np
>>> statistical_inefficiency(np.random.default_rng(0).normal(size=5000)) < 1.2
True
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import ArrayLike

from forcespace.errors import ParameterError

# pymbar logs a caution about correlation times and a JAX banner at import (to stderr
# through logging's last-resort handler); a library must not print, so keep its
# warnings below ERROR quiet. A user who configures logging still sees them at INFO.
logging.getLogger("pymbar").setLevel(logging.ERROR)
from pymbar import timeseries as _pymbar_timeseries  # noqa: E402

__all__ = [
    "autocorrelation",
    "detect_equilibration",
    "statistical_inefficiency",
    "subsample_indices",
]


def _series(x: ArrayLike, name: str = "x") -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise ParameterError(f"{name} must be a 1D time series, got shape {a.shape}")
    if a.size < 2:
        raise ParameterError(f"{name} needs at least 2 samples, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} contains non-finite values")
    return a


def autocorrelation(x: ArrayLike) -> np.ndarray:
    """Normalized fluctuation autocorrelation C(t), t = 0..N-1 (C(0) = 1), by FFT.

    C(t) = sum_{k<N-t} dx_k dx_{k+t} / ((N - t) <dx^2>); all zeros after C(0) for a
    constant series.
    """
    a = _series(x)
    n = a.size
    dx = a - a.mean()
    var = float(np.mean(dx * dx))
    size = 1 << (2 * n - 1).bit_length()
    f = np.fft.rfft(dx, size)
    s = np.fft.irfft(f * np.conj(f), size)[:n]
    c = np.zeros(n)
    c[0] = 1.0
    if var > 0.0:
        c[1:] = s[1:] / ((n - np.arange(1, n)) * var)
    return c


def statistical_inefficiency(x: ArrayLike, *, mintime: int = 3) -> float:
    """Statistical inefficiency g >= 1 of a time series (1 for a constant series).

    g = 1 + 2 sum_{t=1}^{T} (1 - t/N) C(t), where T + 1 is the first lag > ``mintime``
    with C(t) <= 0 (pymbar's ``timeseries.statistical_inefficiency``, which this calls).

    Each of n iid values repeated k times gives C(t) = 1 - t/k (t < k), so g = k:

    >>> import numpy as np
    >>> x = np.repeat(np.random.default_rng(0).normal(size=20000), 4)
    >>> round(statistical_inefficiency(x))
    4
    """
    a = _series(x)
    if float(np.mean((a - a.mean()) ** 2)) == 0.0:  # pymbar refuses a constant series
        return 1.0
    return float(_pymbar_timeseries.statistical_inefficiency(a, mintime=mintime))


def _inefficiency_fft(a: np.ndarray, mintime: int) -> float:
    """:func:`statistical_inefficiency` of a checked series from one FFT (same g)."""
    n = a.size
    c = autocorrelation(a)[1:]
    t = np.arange(1, n)
    stop = np.flatnonzero((c <= 0.0) & (t > mintime))
    end = int(stop[0]) if stop.size else n - 1
    g = 1.0 + 2.0 * float(np.sum((1.0 - t[:end] / n) * c[:end]))
    return max(g, 1.0)


def detect_equilibration(
    x: ArrayLike, *, nskip: int | None = None, mintime: int = 3, max_start: int | None = None
) -> tuple[int, float, float]:
    """The start of the equilibrated region: ``(t0, g, n_eff)`` (Chodera 2016).

    t0 maximizes N_eff(t0) = (N - t0) / g(x[t0:]) over t0 = 0, nskip, 2 nskip, ...
    < min(N - 1, ``max_start``); g is the statistical inefficiency of x[t0:],
    n_eff = N_eff(t0). ``nskip`` defaults to max(1, N // 1000) (1000 candidate starts at
    most). ``max_start`` (default: none) keeps the search off the tail of a short series,
    where a few dozen samples look uncorrelated (g = 1) and out-count the whole
    correlated series: on N = 240 rows with g ~ 10, N_eff = 29 from the last 29 rows
    beats 24 from all of them (measured on forcespace's N = 200 runs at sigma = 1).

    >>> import numpy as np
    >>> x = np.r_[np.full(50, 10.0), np.random.default_rng(1).normal(size=950)]
    >>> 45 <= detect_equilibration(x)[0] <= 80
    True
    """
    a = _series(x)
    n = a.size
    step = max(1, n // 1000) if nskip is None else int(nskip)
    if step < 1:
        raise ParameterError(f"nskip={nskip} must be >= 1")
    stop = n - 1 if max_start is None else max(1, min(n - 1, int(max_start)))
    best = (0, 1.0, -math.inf)
    for t0 in range(0, stop, step):
        g = _inefficiency_fft(a[t0:], mintime)
        n_eff = (n - t0) / g
        if n_eff > best[2]:
            best = (t0, g, n_eff)
    return best


def subsample_indices(n: int, g: float) -> np.ndarray:
    """Indices 0, g, 2g, ... (rounded, unique) of effectively independent samples.

    pymbar's ``timeseries.subsample_correlated_data`` for a series of length ``n``.

    >>> subsample_indices(10, 2.5).tolist()
    [0, 2, 5, 8]
    """
    if n < 0:
        raise ParameterError(f"n={n} must be >= 0")
    if not (math.isfinite(g) and g >= 1.0):
        raise ParameterError(f"g={g} must be a statistical inefficiency >= 1")
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    idx = _pymbar_timeseries.subsample_correlated_data(np.zeros(n), g=g)
    return np.asarray(idx, dtype=np.int64)
