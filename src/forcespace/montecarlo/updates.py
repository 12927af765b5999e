"""The inversion's update rules in the basis of :mod:`forcespace.montecarlo.inversion`.

``"imc"``: the Newton step Delta lambda = C^-1 (<T> - T*) with C the frames' Cov(T)
shrunk towards its diagonal (Schaefer & Strimmer 2005); ``"ibi"``: its diagonal
(ideal-gas) approximation Delta lambda_b = alpha ln(<T_b>/T*_b). The inversion's module
docstring derives both.
"""

from __future__ import annotations

import numpy as np

from forcespace.errors import ParameterError


def shrunk_covariance(x: np.ndarray) -> np.ndarray:
    """Covariance of the rows of ``x`` (F, n), shrunk towards its diagonal.

    Schaefer & Strimmer (2005), target "D": the sample correlation's off-diagonal
    elements are multiplied by 1 - lambda*, lambda* = sum_{i!=j} Var(r_ij) /
    sum_{i!=j} r_ij^2 (clipped to [0, 1]); the variances are kept.

    >>> rng = np.random.default_rng(0)
    >>> c = shrunk_covariance(rng.normal(size=(50, 200)))
    >>> bool(np.abs(c - np.diag(np.diag(c))).max() < 0.1)  # 50 frames, 200 variables
    True
    """
    x = np.asarray(x, dtype=float)
    f = x.shape[0]
    if f < 3:
        raise ParameterError(f"a covariance needs at least 3 frames, got {f}")
    centred = x - x.mean(axis=0)
    sd = centred.std(axis=0, ddof=1)
    safe = np.where(sd > 0, sd, 1.0)
    z = centred / safe
    r = z.T @ z / (f - 1)
    w_mean = z.T @ z / f
    z2 = z * z
    var_r = f / (f - 1) ** 3 * (z2.T @ z2 - f * w_mean * w_mean)
    off = ~np.eye(r.shape[0], dtype=bool)
    denom = float(np.sum(r[off] ** 2))
    lam = 1.0 if denom <= 0 else float(np.clip(np.sum(var_r[off]) / denom, 0.0, 1.0))
    r_star = (1.0 - lam) * r
    np.fill_diagonal(r_star, 1.0)
    cov = r_star * np.outer(sd, sd)
    return cov


def newton_step(frames_t: np.ndarray, target_t: np.ndarray) -> np.ndarray:
    """IMC: Delta lambda = C^-1 (<T> - T*) with C the shrunk Cov(T) (module docstring).

    Basis functions that no frame ever sees (zero variance) are left unchanged.
    """
    mean = frames_t.mean(axis=0)
    cov = shrunk_covariance(frames_t)
    live = np.diag(cov) > 0
    step = np.zeros_like(mean)
    sub = cov[np.ix_(live, live)]
    sub = sub + 1e-9 * np.mean(np.diag(sub)) * np.eye(sub.shape[0])
    step[live] = np.linalg.solve(sub, (mean - target_t)[live])
    return step


def ibi_step(frames_t: np.ndarray, target_t: np.ndarray, alpha: float) -> np.ndarray:
    """IBI in the basis: Delta lambda_b = alpha ln(<T_b>/T*_b) where both are positive."""
    mean = frames_t.mean(axis=0)
    ok = (mean > 0) & (target_t > 0)
    out = np.zeros_like(mean)
    out[ok] = alpha * np.log(mean[ok] / target_t[ok])
    return out
