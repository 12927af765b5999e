"""Error bars from resampling: block averages, the block jackknife, the bootstrap, ESS.

* Block average (Flyvbjerg & Petersen 1989): split the series into B equal
  consecutive blocks with means m_b; estimate = mean(m_b), stderr =
  std(m_b, ddof=1)/sqrt(B). Unbiased for correlated data once blocks are longer
  than the correlation time.
* Block jackknife of a ratio of weighted sums (Quenouille 1956; Efron & Stein 1981;
  for correlated series Kunsch 1989): R = sum w a / sum w b over consecutive rows split
  into B blocks; R_(b) is R without block b, and
  stderr^2 = (B - 1)/B sum_b (R_(b) - mean_b R_(b))^2. It carries the correlation of
  numerator and denominator that adding their relative errors in quadrature ignores
  (eta_r = <sigma_xy>/<gamma_dot>, mu = <sigma_xy>/<P>); with b = 1 it is the error of
  a weighted mean (a time average with w = dt).
* Bootstrap (Efron 1979) over independent frames: resample the frames with
  replacement R times; stderr = the standard deviation (ddof=1) of the R
  statistics; the estimate is the statistic of the original sample.
* Effective sample size of importance weights (Kish): n_eff = (sum w)^2 / sum w^2,
  computed from log-weights l as w = exp(l - max l), which never overflows
  (METHODS.md 6.2: report it with every reweighted estimate).

>>> import numpy as np
>>> round(effective_sample_size(np.zeros(10)), 12)
10.0
>>> round(effective_sample_size([0.0, -1e6]), 12)
1.0
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from forcespace.errors import ParameterError

__all__ = [
    "block_average",
    "block_jackknife_ratio",
    "bootstrap",
    "effective_sample_size",
]


def block_average(x: ArrayLike, n_blocks: int) -> tuple[float, float]:
    """Mean and standard error of a series from ``n_blocks`` consecutive blocks.

    x: (N,) samples. Each block holds floor(N / n_blocks) samples; the leading
    remainder (the oldest samples) is dropped. Returns ``(mean, stderr)``.

    >>> block_average([1.0, 2.0, 3.0, 4.0], 2)
    (2.5, 1.0)
    """
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise ParameterError(f"x must be a 1D series, got shape {a.shape}")
    if not (isinstance(n_blocks, int | np.integer) and n_blocks >= 2):
        raise ParameterError(f"n_blocks={n_blocks} must be an integer >= 2")
    size = a.size // n_blocks
    if size < 1:
        raise ParameterError(f"n_blocks={n_blocks} exceeds the number of samples {a.size}")
    if not np.all(np.isfinite(a)):
        raise ParameterError("x contains non-finite values")
    means = a[a.size - size * n_blocks :].reshape(n_blocks, size).mean(axis=1)
    return float(means.mean()), float(means.std(ddof=1) / np.sqrt(n_blocks))


def block_jackknife_ratio(
    numerator: ArrayLike,
    denominator: ArrayLike,
    weights: ArrayLike,
    n_blocks: int,
) -> tuple[float, float]:
    """R = sum w a / sum w b and its block-jackknife standard error over ``n_blocks``.

    numerator a, denominator b, weights w: (N,) rows in time order (e.g. each row's
    time step, or its strain step gamma_dot dt, negative where the flow ran back).
    The rows are split into ``n_blocks`` consecutive blocks (``numpy.array_split``: the
    first N mod B blocks hold one row more); leaving out block b gives R_(b). Returns
    ``(R, stderr)``.

    For a weighted mean (b = 1) of two equal blocks the error is half their difference:

    >>> block_jackknife_ratio([1.0, 1.0, 3.0, 3.0], [1.0] * 4, [1.0] * 4, 2)
    (2.0, 1.0)
    """
    a, b, w = (np.asarray(x, dtype=np.float64) for x in (numerator, denominator, weights))
    if not (a.ndim == 1 and a.shape == b.shape == w.shape):
        raise ParameterError(
            f"numerator, denominator and weights must be 1D of one length, got "
            f"{a.shape}, {b.shape}, {w.shape}"
        )
    if not (isinstance(n_blocks, int | np.integer) and n_blocks >= 2):
        raise ParameterError(f"n_blocks={n_blocks} must be an integer >= 2")
    if n_blocks > a.size:
        raise ParameterError(f"n_blocks={n_blocks} exceeds the number of rows {a.size}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(np.isfinite(w))):
        raise ParameterError("numerator, denominator and weights must be finite")
    splits = np.array_split(np.arange(a.size), n_blocks)
    top = np.array([np.sum(w[i] * a[i]) for i in splits])
    bottom = np.array([np.sum(w[i] * b[i]) for i in splits])
    ratio = float(top.sum() / bottom.sum())
    left_out = (top.sum() - top) / (bottom.sum() - bottom)
    var = (n_blocks - 1) / n_blocks * float(np.sum((left_out - left_out.mean()) ** 2))
    return ratio, math.sqrt(var)


def bootstrap(
    statistic: Callable[[np.ndarray], Any],
    samples: ArrayLike,
    n_resamples: int,
    rng: np.random.Generator,
) -> tuple[Any, Any]:
    """Bootstrap estimate and standard error of ``statistic`` over independent frames.

    samples: (n, ...) frames along axis 0; ``statistic(frames)`` returns a float or an
    array (the stderr then has its shape). Returns ``(statistic(samples), stderr)``.

    >>> import numpy as np
    >>> est, err = bootstrap(np.mean, np.arange(100.0), 500, np.random.default_rng(0))
    >>> est, bool(2.0 < err < 3.8)   # sd/sqrt(n) = 2.9
    (49.5, True)
    """
    data = np.asarray(samples)
    if data.ndim < 1 or data.shape[0] < 2:
        raise ParameterError(f"samples needs at least 2 frames along axis 0, got {data.shape}")
    if not (isinstance(n_resamples, int | np.integer) and n_resamples >= 2):
        raise ParameterError(f"n_resamples={n_resamples} must be an integer >= 2")
    if not isinstance(rng, np.random.Generator):
        raise ParameterError("rng must be a numpy.random.Generator")
    estimate = statistic(data)
    n = data.shape[0]
    values = np.array(
        [np.asarray(statistic(data[rng.integers(0, n, size=n)])) for _ in range(n_resamples)]
    )
    stderr = values.std(axis=0, ddof=1)
    if np.ndim(stderr) == 0:
        return (float(estimate) if np.ndim(estimate) == 0 else estimate), float(stderr)
    return estimate, stderr


def effective_sample_size(log_weights: ArrayLike) -> float:
    """Kish effective sample size (sum w)^2 / sum w^2 of weights w = exp(log_weights).

    Invariant under a constant shift of the log-weights; -inf entries are zero
    weights. n_eff lies in [1, n].
    """
    lw = np.asarray(log_weights, dtype=np.float64).ravel()
    if lw.size == 0:
        raise ParameterError("log_weights is empty")
    if np.any(np.isnan(lw)) or np.any(lw == np.inf):
        raise ParameterError("log_weights contains nan or +inf")
    if np.all(lw == -np.inf):
        raise ParameterError("log_weights are all -inf (every weight is zero)")
    w = np.exp(lw - np.max(lw))
    return float(w.sum() ** 2 / np.sum(w * w))
