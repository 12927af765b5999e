"""The DST condition on a smooth interpolant in ln sigma, and flow curves.

Under imposed shear stress sigma the flow curve is gamma_dot(sigma) = sigma/eta(sigma)
and the DST boundary is d gamma_dot/d sigma = 0, i.e. (METHODS.md 3.1 and 4.1)

    S(sigma) = d ln eta / d ln sigma = 1;

DST (a negative slope of the flow curve, the S-shaped branch) is where S > 1.
With the seed's law eta = K mu (mu - mu_c)^-2 (seed Eq. 7) this becomes the seed's
Eq. 8,

    (sigma/mu) |d mu/d sigma| = (mu - mu_c)/(mu + mu_c),   with d mu/d sigma < 0,

(:func:`seed_dst_condition`). The discrete values mu(sigma_k) of one packing
fraction are interpolated in x = ln sigma, either with a shape-preserving PCHIP
(no overshoot: monotone data give a monotone interpolant) or with a cubic smoothing
spline weighted by the errors (chi^2 ~ n), so that noise does not create roots.

>>> sigma = np.array([1.0, 10.0, 100.0])
>>> curve = SmoothCurve.fit(np.log(sigma), np.log(sigma) * 0 + 2.0)
>>> float(curve(np.log(5.0)))
2.0
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator, UnivariateSpline
from scipy.optimize import brentq

from forcespace.errors import ParameterError

FloatArray = NDArray[np.float64]
INTERPOLANTS = ("pchip", "spline")


@dataclasses.dataclass(frozen=True)
class SmoothCurve:
    """A C1 interpolant y(x) with its derivative, built from (x_k, y_k, err_k).

    ``kind="pchip"``: Fritsch-Carlson monotone cubic (scipy PchipInterpolator).
    ``kind="spline"``: cubic smoothing spline with weights 1/err and smoothing
    s = n (expected chi^2), falling back to PCHIP when errors are missing or n < 4.
    """

    func: PchipInterpolator | UnivariateSpline
    deriv: PchipInterpolator | UnivariateSpline
    x_min: float
    x_max: float

    @classmethod
    def fit(
        cls,
        x: ArrayLike,
        y: ArrayLike,
        err: ArrayLike | None = None,
        kind: str = "pchip",
    ) -> SmoothCurve:
        """Fit the interpolant to finite points of y(x); x must be strictly increasing."""
        if kind not in INTERPOLANTS:
            raise ParameterError(f"interpolant={kind!r} must be one of {INTERPOLANTS}")
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        ok = np.isfinite(x) & np.isfinite(y)
        e = None
        if err is not None:
            e = np.asarray(err, dtype=float)
            ok &= np.isfinite(e)
        x, y = x[ok], y[ok]
        if x.size < 2:
            raise ParameterError("a smooth curve needs at least two finite points")
        if np.any(np.diff(x) <= 0):
            raise ParameterError("sigma must be strictly increasing")
        use_spline = kind == "spline" and e is not None and x.size >= 4 and np.all(e[ok] > 0)
        if use_spline:
            assert e is not None
            spl = UnivariateSpline(x, y, w=1.0 / e[ok], k=3, s=float(x.size))
            return cls(spl, spl.derivative(), float(x[0]), float(x[-1]))
        p = PchipInterpolator(x, y, extrapolate=False)
        return cls(p, p.derivative(), float(x[0]), float(x[-1]))

    def __call__(self, x: ArrayLike) -> FloatArray:
        """y(x); NaN outside [x_min, x_max]."""
        return self._clip(x, self.func)

    def derivative(self, x: ArrayLike) -> FloatArray:
        """dy/dx; NaN outside [x_min, x_max]."""
        return self._clip(x, self.deriv)

    def _clip(self, x: ArrayLike, f: PchipInterpolator | UnivariateSpline) -> FloatArray:
        x = np.asarray(x, dtype=float)
        inside = (x >= self.x_min) & (x <= self.x_max)
        out = np.full(x.shape, np.nan)
        out[inside] = f(x[inside])
        return out


def seed_dst_condition(mu: ArrayLike, dmu_dlnsigma: ArrayLike, mu_c: float) -> FloatArray:
    """Seed Eq. 8 as LHS - RHS: (1/mu)|d mu/d ln sigma| - (mu - mu_c)/(mu + mu_c).

    Positive inside the DST region where also d mu/d ln sigma < 0 (then it equals
    the sign of S - 1 for eta = K mu (mu - mu_c)^-2; see :func:`viscosity_slope`).
    """
    mu = np.asarray(mu, dtype=float)
    d = np.asarray(dmu_dlnsigma, dtype=float)
    return np.abs(d) / mu - (mu - mu_c) / (mu + mu_c)


def viscosity_slope(law: object, mu: ArrayLike, dmu_dlnsigma: ArrayLike) -> FloatArray:
    """S = d ln eta/d ln sigma = (d ln eta/d mu)(d mu/d ln sigma) for a law of mu."""
    return law.dlneta_dmu(mu) * np.asarray(dmu_dlnsigma, dtype=float)  # type: ignore[attr-defined]


def crossings(x: FloatArray, g: FloatArray, func: object = None) -> FloatArray:
    """Zeros of g(x) sampled on a fine grid: sign changes, refined by brentq if ``func``.

    ``func`` (callable x -> g) refines each bracket; otherwise linear interpolation.
    NaN samples break brackets. Where ``func`` does not bracket the root itself (not
    finite at an end, e.g. a viscosity law evaluated at mu = mu_c exactly, or no sign
    change through round-off) the bracket's linear interpolation is kept.

    >>> x = np.linspace(0.1, 3.0, 30)
    >>> np.round(crossings(x, np.sin(x * 2)), 3).tolist()
    [1.571]
    """
    x = np.asarray(x, dtype=float)
    g = np.asarray(g, dtype=float)
    roots = []
    for k in range(x.size - 1):
        a, b = g[k], g[k + 1]
        if not (np.isfinite(a) and np.isfinite(b)):
            continue
        if a == 0.0 and k > 0:
            continue
        if a == 0.0:
            roots.append(x[k])
        elif a * b < 0:
            linear = x[k] - a * (x[k + 1] - x[k]) / (b - a)
            if callable(func):
                roots.append(_refined(func, x[k], x[k + 1], linear))
            else:
                roots.append(linear)
    return np.asarray(roots, dtype=float)


def _refined(func: object, lo: float, hi: float, fallback: float) -> float:
    """brentq's root of ``func`` in [lo, hi], or ``fallback`` where func does not bracket it."""
    f_lo, f_hi = float(func(lo)), float(func(hi))  # type: ignore[operator]
    if not (np.isfinite(f_lo) and np.isfinite(f_hi) and f_lo * f_hi < 0):
        return fallback
    try:
        return float(brentq(lambda t: float(func(t)), lo, hi, xtol=1e-12))  # type: ignore[operator]
    except ValueError:  # NaN inside the bracket
        return fallback


def pad_roots(roots: list[FloatArray], width: int) -> FloatArray:
    """Stack ragged root lists into (n, width), NaN-padded (extra roots are dropped)."""
    out = np.full((len(roots), width), np.nan)
    for k, r in enumerate(roots):
        r = np.sort(np.asarray(r, dtype=float))[:width]
        out[k, : r.size] = r
    return out


def dst_roots_from_slope(
    ln_sigma: FloatArray, slope: FloatArray, slope_func: object = None
) -> FloatArray:
    """Stresses sigma where S(ln sigma) = 1 (the DST boundaries), from samples of S."""
    roots = crossings(
        ln_sigma,
        np.asarray(slope) - 1.0,
        None if slope_func is None else (lambda t: float(slope_func(t)) - 1.0),  # type: ignore[operator]
    )
    return np.exp(roots)


def flow_curve(sigma: ArrayLike, eta: ArrayLike) -> FloatArray:
    """Shear rate gamma_dot = sigma/eta [gamma_dot0] for stress [sigma0] and eta [eta0]."""
    sigma = np.asarray(sigma, dtype=float)
    eta = np.asarray(eta, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(np.isfinite(eta), sigma / eta, 0.0)


def log_grid(sigma: FloatArray, n_fine: int) -> FloatArray:
    """``n_fine`` points uniform in ln sigma spanning [sigma.min(), sigma.max()]."""
    sigma = np.asarray(sigma, dtype=float)
    if sigma.size < 2 or np.any(sigma <= 0):
        raise ParameterError("sigma must hold at least two positive stresses")
    return np.exp(np.linspace(np.log(sigma.min()), np.log(sigma.max()), n_fine))


def adjacent_slopes(
    sigma: ArrayLike, eta: ArrayLike, eta_err: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """S between adjacent stresses of each row, with its standard error.

    For stresses sigma_k < sigma_{k+1} of one packing fraction (independent
    simulations, so their errors add in quadrature),

        S_k = ln(eta_{k+1}/eta_k) / ln(sigma_{k+1}/sigma_k),
        err S_k = sqrt((d eta_k/eta_k)^2 + (d eta_{k+1}/eta_{k+1})^2) / ln(sigma_{k+1}/sigma_k);

    S_k >= 1 is DST between the two stresses (the shear rate sigma/eta falls).
    ``sigma`` (n_sigma,) strictly increasing [sigma0]; ``eta`` and ``eta_err``
    (n_phi, n_sigma) [eta0], NaN where a point is missing. Returns two
    (n_phi, n_sigma - 1) arrays, NaN where either end is missing.

    >>> s, e = adjacent_slopes([1.0, 10.0], [[10.0, 200.0]], [[1.0, 20.0]])
    >>> round(float(s[0, 0]), 3), round(float(e[0, 0]), 3)
    (1.301, 0.061)
    """
    sigma = np.asarray(sigma, dtype=float)
    eta = np.atleast_2d(np.asarray(eta, dtype=float))
    rel = np.atleast_2d(np.asarray(eta_err, dtype=float)) / eta
    if sigma.ndim != 1 or eta.shape[-1] != sigma.size or np.any(np.diff(sigma) <= 0):
        raise ParameterError("sigma must be strictly increasing, one per column of eta")
    d_ln_sigma = np.diff(np.log(sigma))
    with np.errstate(invalid="ignore", divide="ignore"):
        log_eta = np.where(eta > 0, np.log(eta), np.nan)
    slope = np.diff(log_eta, axis=-1) / d_ln_sigma
    err = np.hypot(rel[:, :-1], rel[:, 1:]) / d_ln_sigma
    return slope, np.where(np.isfinite(slope), err, np.nan)
