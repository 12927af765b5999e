"""Wyart-Cates (PRL 112, 098302, 2014) model in the form of Singh et al. (J. Rheol. 62, 457, 2018).

METHODS.md 3.1, with sigma the shear stress in sigma0:

    f(sigma)        = exp[-(sigma*/sigma)^beta]                  (frictional fraction)
    phi_J(sigma)    = f phi_J^mu + (1 - f) phi_J^0
    eta_r(phi, sigma) = alpha_s [1 - phi/phi_J(sigma)]^-2

The DST boundary d gamma_dot/d sigma = 0 is d ln eta_r/d ln sigma = 1 with

    d ln eta_r/d ln sigma = 2 phi (phi_J^0 - phi_J^mu) beta (sigma*/sigma)^beta f
                            / [phi_J (phi_J - phi)],

and the shear-jamming line (phi_J^mu < phi < phi_J^0) is phi = phi_J(sigma):
sigma_SJ = sigma* [-ln((phi_J^0 - phi)/(phi_J^0 - phi_J^mu))]^(-1/beta).

>>> wc = WyartCates(phi_j0=0.84, phi_jmu=0.79, sigma_star=1.0, beta=1.0, alpha_s=1.0)
>>> round(float(wc.eta_r(0.5, 1e-9)), 4)   # frictionless branch (1 - 0.5/0.84)^-2
6.1038
>>> bool(np.isinf(wc.sigma_sj(0.79)))
True
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, least_squares, minimize_scalar

from forcespace.errors import ConvergenceError, ParameterError
from forcespace.params import Params, require_positive, require_range
from forcespace.rheology.dst import crossings

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class WyartCates(Params):
    """Parameters of the Wyart-Cates / Singh model (METHODS.md 3.1); defaults: 2D guesses (3.2)."""

    phi_j0: float = 0.84  # frictionless jamming fraction phi_J^0 [1]
    phi_jmu: float = 0.80  # frictional jamming fraction phi_J^mu [1]
    sigma_star: float = 1.0  # onset stress of friction [sigma0]
    beta: float = 1.0  # stretching exponent of f(sigma) [1]
    alpha_s: float = 1.0  # viscosity prefactor [eta0]

    def validate(self) -> None:
        require_range("phi_j0", self.phi_j0, 0.0, 1.0, lo_open=True, hi_open=True)
        require_range("phi_jmu", self.phi_jmu, 0.0, self.phi_j0, lo_open=True, hi_open=True)
        require_positive("sigma_star", self.sigma_star)
        require_positive("beta", self.beta)
        require_positive("alpha_s", self.alpha_s)

    def frictional_fraction(self, sigma: ArrayLike) -> FloatArray:
        """f(sigma) = exp[-(sigma*/sigma)^beta]."""
        sigma = np.asarray(sigma, dtype=float)
        return np.exp(-((self.sigma_star / sigma) ** self.beta))

    def phi_j(self, sigma: ArrayLike) -> FloatArray:
        """phi_J(sigma) = f phi_J^mu + (1 - f) phi_J^0."""
        f = self.frictional_fraction(sigma)
        return f * self.phi_jmu + (1.0 - f) * self.phi_j0

    def eta_r(self, phi: ArrayLike, sigma: ArrayLike) -> FloatArray:
        """alpha_s [1 - phi/phi_J(sigma)]^-2, +inf at and above jamming."""
        phi = np.asarray(phi, dtype=float)
        pj = self.phi_j(sigma)
        gap = 1.0 - phi / pj
        with np.errstate(divide="ignore"):
            return np.where(gap > 0, self.alpha_s / np.where(gap > 0, gap, 1.0) ** 2, np.inf)

    def slope(self, phi: ArrayLike, sigma: ArrayLike) -> FloatArray:
        """Closed form d ln eta_r / d ln sigma (NaN where jammed)."""
        phi = np.asarray(phi, dtype=float)
        sigma = np.asarray(sigma, dtype=float)
        f = self.frictional_fraction(sigma)
        pj = self.phi_j(sigma)
        x = (self.sigma_star / sigma) ** self.beta
        num = 2.0 * phi * (self.phi_j0 - self.phi_jmu) * self.beta * x * f
        with np.errstate(divide="ignore", invalid="ignore"):
            out = num / (pj * (pj - phi))
        return np.where(pj > phi, out, np.nan)

    def dst_roots(
        self, phi: float, sigma_range: tuple[float, float], n_grid: int = 400
    ) -> FloatArray:
        """Stresses in ``sigma_range`` where the closed-form condition slope = 1 holds."""
        lo, hi = math.log(sigma_range[0]), math.log(sigma_range[1])
        x = np.linspace(lo, hi, n_grid)
        g = self.slope(phi, np.exp(x)) - 1.0
        return np.exp(crossings(x, g, lambda t: float(self.slope(phi, math.exp(t))) - 1.0))

    def phi_dst(self, sigma_range: tuple[float, float] = (1e-4, 1e4)) -> float:
        """The smallest phi with a DST root: max over sigma of the slope equals 1.

        NaN if even phi -> phi_J^mu has none in ``sigma_range``.
        """
        lo, hi = math.log(sigma_range[0]), math.log(sigma_range[1])

        def excess(phi: float) -> float:
            grid = np.linspace(lo, hi, 400)
            s = np.nan_to_num(self.slope(phi, np.exp(grid)), nan=np.inf)
            k = int(np.argmax(s))
            a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
            best = minimize_scalar(
                lambda t: -float(self.slope(phi, math.exp(t))), bounds=(a, b), method="bounded"
            )
            return max(-float(best.fun), float(s[k])) - 1.0

        top = self.phi_jmu * (1.0 - 1e-9)
        if excess(top) < 0:
            return math.nan
        if excess(1e-6) > 0:
            return 0.0
        return float(brentq(excess, 1e-6, top, xtol=1e-10))

    def sigma_sj(self, phi: ArrayLike) -> FloatArray:
        """Shear-jamming stress sigma_SJ(phi); NaN outside [phi_J^mu, phi_J^0], inf at phi_J^mu."""
        phi = np.asarray(phi, dtype=float)
        r = (self.phi_j0 - phi) / (self.phi_j0 - self.phi_jmu)
        inside = (phi >= self.phi_jmu) & (phi < self.phi_j0)
        with np.errstate(divide="ignore", invalid="ignore"):
            arg = -np.log(np.where(inside, r, 0.5))
            out = self.sigma_star * arg ** (-1.0 / self.beta)
        return np.where(inside, out, np.nan)


@dataclasses.dataclass(frozen=True)
class WyartCatesFit:
    """A fitted model with the standard errors of its parameters and the fit's chi^2."""

    model: WyartCates
    errors: dict[str, float]
    chi2_per_dof: float
    n_points: int
    # parameters the fit left on a bound of their range (least_squares' active_mask):
    # their values say where the range ends, not what the data determine
    at_bound: tuple[str, ...] = ()


_NAMES = ("phi_j0", "phi_jmu", "sigma_star", "beta", "alpha_s")


def fit_frictional_fraction(
    sigma: ArrayLike, fraction: ArrayLike, err: ArrayLike | None = None
) -> tuple[float, float, float, float]:
    """Fit f = exp[-(sigma*/sigma)^beta] (METHODS.md 3.2, step 1).

    Returns (sigma*, beta, error of sigma*, error of beta).
    """
    return _fit_frictional(sigma, fraction, err)[:4]


def _fit_frictional(
    sigma: ArrayLike, fraction: ArrayLike, err: ArrayLike | None
) -> tuple[float, float, float, float, tuple[str, ...]]:
    """:func:`fit_frictional_fraction` and the names of the parameters left on a bound."""
    sigma = np.asarray(sigma, dtype=float).ravel()
    fr = np.asarray(fraction, dtype=float).ravel()
    e = np.full(fr.shape, 0.02) if err is None else np.asarray(err, dtype=float).ravel()
    ok = np.isfinite(sigma) & np.isfinite(fr) & np.isfinite(e) & (sigma > 0)
    if ok.sum() < 2:
        raise ParameterError("frictional_fraction needs at least two finite points")
    s, f, w = sigma[ok], fr[ok], 1.0 / np.maximum(e[ok], 1e-3)

    def resid(p: FloatArray) -> FloatArray:
        return (np.exp(-((math.exp(p[0]) / s) ** p[1])) - f) * w

    res = least_squares(resid, [0.0, 1.0], bounds=([-12.0, 0.05], [12.0, 10.0]))
    cov = _covariance(res)
    s_star = math.exp(res.x[0])
    at_bound = tuple(n for n, a in zip(("sigma_star", "beta"), res.active_mask) if a != 0)
    return (
        s_star, float(res.x[1]), s_star * math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1]), at_bound
    )  # fmt: skip


# the fit's variables: ln sigma* and ln alpha_s, the others as they are
_TO_X = {
    "phi_j0": lambda v: v,
    "phi_jmu": lambda v: v,
    "sigma_star": math.log,
    "beta": lambda v: v,
    "alpha_s": math.log,
}
_FROM_X = {
    "phi_j0": lambda v: v,
    "phi_jmu": lambda v: v,
    "sigma_star": math.exp,
    "beta": lambda v: v,
    "alpha_s": math.exp,
}


def _fit_points(
    phi: FloatArray, sigma: FloatArray, eta_r: ArrayLike, eta_err: ArrayLike | None
) -> tuple[FloatArray, NDArray[np.bool_], tuple[FloatArray, ...]]:
    """The sigma grid, the usable points' mask and their (phi, sigma, ln eta_r, weight)."""
    eta = np.asarray(eta_r, dtype=float)
    if eta.shape != (phi.size, sigma.size):
        raise ParameterError(f"eta_r has shape {eta.shape}, expected {(phi.size, sigma.size)}")
    pp, ss = np.meshgrid(phi, sigma, indexing="ij")
    rel = np.full(eta.shape, 0.05) if eta_err is None else np.asarray(eta_err) / eta
    ok = np.isfinite(eta) & (eta > 0) & np.isfinite(rel) & (rel > 0)
    if ok.sum() < 3:
        raise ParameterError("eta_r needs at least three finite points for a Wyart-Cates fit")
    return ss, ok, (pp[ok], ss[ok], np.log(eta[ok]), 1.0 / rel[ok])


def _model_values(fixed: dict[str, float], free: list[str], p: FloatArray) -> dict[str, float]:
    """The model's five parameters: ``fixed`` and the ``free`` ones from the fit's ``p``."""
    vals = dict(fixed)
    vals.update({n: _FROM_X[n](float(v)) for n, v in zip(free, p)})
    return vals


def _log_eta_residuals(
    v: dict[str, float], x_phi: FloatArray, x_sig: FloatArray, y: FloatArray, w: FloatArray
) -> FloatArray:
    """Weighted residuals of ln eta_r = ln alpha_s - 2 ln(1 - phi/phi_J(sigma)) at ``v``."""
    f = np.exp(-((v["sigma_star"] / x_sig) ** v["beta"]))
    pj = f * min(v["phi_jmu"], v["phi_j0"] - 1e-6) + (1 - f) * v["phi_j0"]
    gap = np.maximum(1.0 - x_phi / pj, 1e-8)
    return (math.log(v["alpha_s"]) - 2.0 * np.log(gap) - y) * w


def fit_wyart_cates(
    phi: ArrayLike,
    sigma: ArrayLike,
    eta_r: ArrayLike,
    eta_err: ArrayLike | None = None,
    frictional_fraction: ArrayLike | None = None,
    frictional_err: ArrayLike | None = None,
    initial: WyartCates | None = None,
) -> WyartCatesFit:
    """Fit the model to simulated viscosities eta_r(phi_i, sigma_j) (METHODS.md 3.2).

    ``phi`` (n_phi,), ``sigma`` (n_sigma,), ``eta_r`` (n_phi, n_sigma) with NaN for
    missing points (jammed or not run). Residuals are in ln eta_r, weighted by the
    relative errors (default 5%). If the frictional fraction (n_phi, n_sigma) is
    given, sigma* and beta are first fitted to it and held fixed; otherwise all five
    parameters are fitted to the viscosities.
    """
    phi = np.asarray(phi, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    ss, ok, (x_phi, x_sig, y, w) = _fit_points(phi, sigma, eta_r, eta_err)
    init = initial or WyartCates(
        phi_j0=min(0.95, max(0.84, phi.max() + 0.03)),
        phi_jmu=min(phi.max() + 0.01, 0.9),
        sigma_star=float(np.sqrt(sigma.min() * sigma.max())) / 10.0,
    )
    fixed: dict[str, float] = {}
    fixed_err: dict[str, float] = {}
    fixed_at_bound: tuple[str, ...] = ()
    if frictional_fraction is not None:
        s_star, beta, ds, db, fixed_at_bound = _fit_frictional(
            ss, frictional_fraction, frictional_err
        )
        fixed = {"sigma_star": s_star, "beta": beta}
        fixed_err = {"sigma_star": ds, "beta": db}
    free = [n for n in _NAMES if n not in fixed]
    bounds = {
        "phi_j0": (x_phi.max() + 1e-4, 0.99),
        "phi_jmu": (0.3, 0.99),
        "sigma_star": (-12.0, 12.0),
        "beta": (0.05, 10.0),
        "alpha_s": (-10.0, 10.0),
    }

    def resid(p: FloatArray) -> FloatArray:
        return _log_eta_residuals(_model_values(fixed, free, p), x_phi, x_sig, y, w)

    p0 = np.array([_TO_X[n](getattr(init, n)) for n in free])
    lo = np.array([bounds[n][0] for n in free])
    hi = np.array([bounds[n][1] for n in free])
    p0 = np.clip(p0, lo + 1e-9, hi - 1e-9)
    res = least_squares(resid, p0, bounds=(lo, hi), x_scale="jac")
    if not res.success:
        raise ConvergenceError(f"Wyart-Cates fit did not converge: {res.message}")
    vals = _model_values(fixed, free, res.x)
    vals["phi_jmu"] = min(vals["phi_jmu"], vals["phi_j0"] - 1e-6)
    cov = _covariance(res)
    dof = max(int(ok.sum()) - len(free), 1)
    errors = dict(fixed_err)
    for k, n in enumerate(free):
        sd = math.sqrt(max(cov[k, k], 0.0))
        errors[n] = sd * vals[n] if n in ("sigma_star", "alpha_s") else sd
    at_bound = fixed_at_bound + tuple(n for n, a in zip(free, res.active_mask) if a != 0)
    return WyartCatesFit(
        model=WyartCates(**vals),
        errors=errors,
        chi2_per_dof=float(np.sum(res.fun**2) / dof),
        n_points=int(ok.sum()),
        at_bound=tuple(n for n in _NAMES if n in at_bound),
    )


def _covariance(res: object) -> FloatArray:
    """(J^T J)^-1 scaled by chi^2/dof (pseudo-inverse for degenerate fits)."""
    jac = res.jac  # type: ignore[attr-defined]
    dof = max(jac.shape[0] - jac.shape[1], 1)
    scale = float(np.sum(res.fun**2) / dof)  # type: ignore[attr-defined]
    return np.linalg.pinv(jac.T @ jac) * max(scale, 1e-300)
