"""Clustering of vertices at small force scales: the seed SI fit and its measures.

The radial pair correlation near h = 0 is fitted (seed SI, "Clustering in Force
Space"; METHODS.md section 8) by

    g2(h) = 1 + C (exp(1 / (a + b h^2)) - 1),

from which the SI derives

* the peak height  H = g2(0) - 1 = C (e^{1/a} - 1);
* the clustering length  xi = sqrt((1 - a L) / (b L)),  L = ln((e^{1/a} + 1) / 2),
  which solves g2(xi) - 1 = H / 2, i.e. the **half**-width at half-maximum (the
  SI calls it the FWHM); the full width is 2 xi, and both are reported;
* the clustering intensity  I = int_0^xi g2(h) dh  (with xi the HWHM, as in the SI).

For the SI's fit C = 5.17576, a = 0.438877, b = 43.8752 these give H = 45.352,
xi = 0.059500 and I = 2.19693 (METHODS.md 8).

The fit compares each radial bin with the *annulus average* of the model,
(1/(r2^2 - r1^2)) int_{r1^2}^{r2^2} g2(sqrt(u)) du (Gauss-Legendre), so bins much
wider than xi do not bias it. Parameter errors are the weighted least-squares
covariance (errors taken as absolute); errors of H, xi and I follow from it by
linear propagation. Optionally (``resamples``) H, xi and I are also refitted on
frame-bootstrap replicas of the profile, which accounts for the correlation between
neighbouring bins (a frame with more clustering raises all of them).

The fit is bounded least squares with an analytic Jacobian, started from three
points that reproduce the data's peak and half-width exactly. Data with a
Gaussian peak drive it towards a -> 0 (the form's Gaussian limit
1 + C e^{1/a} exp(-b h^2 / a^2)), where C and a are degenerate; the fit then stops
at its evaluation limit with ``converged=False``, while H and xi stay well defined.
A fit whose optimum sits on a bound of (C, a, b) (C = 0: no peak; a at its floor
1e-2: the Gaussian limit) is a boundary value, not a least-squares minimum: it too
is reported with ``converged=False`` and a message naming the parameter.

>>> h, xi, i = clustering_measures(5.17576, 0.438877, 43.8752)
>>> round(h, 3), round(xi, 6), round(i, 5)
(45.352, 0.0595, 2.19693)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import least_squares

from forcespace.results import Result

__all__ = [
    "ClusteringFit",
    "clustering_measures",
    "fit_clustering",
    "g2_model",
    "g2_model_annulus",
]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_GL_X64, _GL_W64 = np.polynomial.legendre.leggauss(64)


def g2_model(h: np.ndarray | float, c: float, a: float, b: float) -> np.ndarray:
    """The SI fit form g2(h) = 1 + C (exp(1/(a + b h^2)) - 1)."""
    h = np.asarray(h, dtype=float)
    return 1.0 + c * np.expm1(1.0 / (a + b * h * h))


def _annulus_nodes(r_lo: np.ndarray, r_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes in u = h^2 over each annulus: (h^2 (K, 8), weights (8,)).

    The area-weighted mean over [r_lo, r_hi) of f(h) is (f(sqrt(nodes)) @ weights).
    """
    u_lo = np.asarray(r_lo, dtype=float) ** 2
    u_hi = np.asarray(r_hi, dtype=float) ** 2
    u = 0.5 * (u_hi + u_lo)[:, None] + 0.5 * (u_hi - u_lo)[:, None] * _GL_X[None, :]
    return u, 0.5 * _GL_W


def g2_model_annulus(
    r_lo: np.ndarray, r_hi: np.ndarray, c: float, a: float, b: float
) -> np.ndarray:
    """Area-weighted mean of :func:`g2_model` over annuli [r_lo, r_hi) (8-point Gauss)."""
    h2, w = _annulus_nodes(r_lo, r_hi)
    return (1.0 + c * np.expm1(1.0 / (a + b * h2))) @ w


def _lambda(a: float) -> float:
    """L = ln((e^{1/a} + 1)/2), computed without overflow."""
    return float(np.logaddexp(1.0 / a, 0.0) - math.log(2.0))


def clustering_measures(c: float, a: float, b: float) -> tuple[float, float, float]:
    """``(H, xi_hwhm, I)`` of the SI fit form (see the module docstring)."""
    peak = c * math.expm1(1.0 / a)
    lam = _lambda(a)
    xi = math.sqrt(max(1.0 - a * lam, 0.0) / (b * lam))
    h = 0.5 * xi * (_GL_X64 + 1.0)
    intensity = float(0.5 * xi * (g2_model(h, c, a, b) * _GL_W64).sum())
    return float(peak), float(xi), intensity


@dataclasses.dataclass(frozen=True)
class ClusteringFit(Result):
    """The SI clustering fit of the radial g2 with its derived measures.

    Lengths are in force-space units (those of the heights); H and I are
    dimensionless and [force scale] respectively.
    """

    c: float  # C
    a: float
    b: float  # [1/force scale^2]
    c_err: float
    a_err: float
    b_err: float
    covariance: np.ndarray  # (3, 3) of (C, a, b)
    peak_height: float  # H = C (e^{1/a} - 1)
    peak_height_err: float
    xi_hwhm: float  # xi of the SI formula: half-width at half-maximum [force scale]
    xi_hwhm_err: float
    xi_fwhm: float  # 2 xi, the full width at half-maximum [force scale]
    xi_fwhm_err: float
    intensity: float  # I = int_0^xi g2 dh [force scale]
    intensity_err: float
    fit_h_max: float  # bins with r_hi <= fit_h_max were fitted [force scale]
    chi2: float
    dof: int
    converged: bool
    message: str = ""
    peak_height_boot_err: float = float("nan")  # frame-bootstrap error of H (NaN: not made)
    xi_hwhm_boot_err: float = float("nan")  # frame-bootstrap error of xi
    intensity_boot_err: float = float("nan")  # frame-bootstrap error of I

    SCHEMA_VERSION = 1

    @classmethod
    def failed(cls, fit_h_max: float, message: str) -> ClusteringFit:
        """A fit that could not be made: every number NaN, ``converged=False``."""
        nan = float("nan")
        return cls(
            *(nan,) * 6,
            np.full((3, 3), nan),
            *(nan,) * 8,
            fit_h_max=fit_h_max,
            chi2=nan,
            dof=0,
            converged=False,
            message=message,
        )


def _initial_guesses(r: np.ndarray, y: np.ndarray) -> list[tuple[float, float, float]]:
    """Starting points that match the data's peak H0 and half-width xi0 for several a.

    For given a: C = H0 / (e^{1/a} - 1) and b = (1/L(a) - a) / xi0^2 reproduce H0 and
    xi0 exactly (module docstring), so each start is already close to the data.
    """
    peak = max(float(y[0]) - 1.0, 1e-3)
    below = np.nonzero(y - 1.0 < 0.5 * peak)[0]
    xi0 = float(r[below[0]]) if below.size else float(r[-1])
    xi0 = max(xi0, 1e-3 * float(r[-1]))
    guesses = []
    for a in (0.2, 0.5, 1.5):
        c = peak / math.expm1(1.0 / a)
        b = max((1.0 / _lambda(a) - a) / (xi0 * xi0), 1e-3)
        guesses.append((c, a, b))
    return guesses


_LOWER = np.array([0.0, 1e-2, 1e-6])
_UPPER = np.array([np.inf, 1e3, np.inf])
_NAMES = ("C", "a", "b")


def _on_bounds(sol_x: np.ndarray, active_mask: np.ndarray) -> tuple[str, ...]:
    """Names of the parameters at a bound (scipy's ``active_mask``, or within 1e-9 rel.)."""
    near_lo = sol_x <= _LOWER + 1e-9 * np.maximum(np.abs(_LOWER), 1e-12)
    near_hi = np.isfinite(_UPPER) & (sol_x >= _UPPER * (1 - 1e-9))
    hit = (np.asarray(active_mask) != 0) | near_lo | near_hi
    return tuple(n for n, h in zip(_NAMES, hit) if h)


def _least_squares(
    r_lo: np.ndarray,
    r_hi: np.ndarray,
    y: np.ndarray,
    sig: np.ndarray,
    starts: list[tuple[float, float, float]],
    max_nfev: int = 400,
) -> tuple[float, np.ndarray, np.ndarray, bool, tuple[str, ...]] | None:
    """Best (chi2, popt, pcov, converged, bound) over the starting points, or None.

    Bounded trust-region least squares (scipy ``least_squares``, ``trf``) on the
    weighted residuals; pcov = (J^T J)^-1 at the optimum. A start that hits
    ``max_nfev`` still counts, with ``converged=False``. ``bound`` names the
    parameters of the best point that sit on a bound (:func:`_on_bounds`).
    """

    h2, w = _annulus_nodes(r_lo, r_hi)

    def residuals(p: np.ndarray) -> np.ndarray:
        u = 1.0 / (p[1] + p[2] * h2)
        return ((1.0 + p[0] * np.expm1(u)) @ w - y) / sig

    def jacobian(p: np.ndarray) -> np.ndarray:
        # d/dC = e^u - 1, d/da = -C e^u u^2, d/db = -C e^u u^2 h^2, annulus-averaged
        u = 1.0 / (p[1] + p[2] * h2)
        g = p[0] * np.exp(u) * u * u
        cols = (np.expm1(u) @ w, -(g @ w), -((g * h2) @ w))
        return np.column_stack(cols) / sig[:, None]

    best: tuple[float, np.ndarray, np.ndarray, bool, tuple[str, ...]] | None = None
    for p0 in starts:
        x0 = np.clip(np.asarray(p0, dtype=float), _LOWER, _UPPER - 1e-9)
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                sol = least_squares(
                    residuals,
                    x0,
                    jac=jacobian,
                    bounds=(_LOWER, _UPPER),
                    x_scale="jac",
                    max_nfev=max_nfev,
                )
        except ValueError:
            continue
        chi2 = float(2.0 * sol.cost)
        try:
            pcov = np.linalg.inv(sol.jac.T @ sol.jac)
        except np.linalg.LinAlgError:
            continue
        if np.all(np.isfinite(pcov)) and np.isfinite(chi2) and (best is None or chi2 < best[0]):
            best = (chi2, sol.x, pcov, bool(sol.status > 0), _on_bounds(sol.x, sol.active_mask))
    return best


def _derived_errors(popt: np.ndarray, pcov: np.ndarray) -> np.ndarray:
    """Errors of (H, xi, I) from the covariance of (C, a, b), central-difference Jacobian."""
    jac = np.empty((3, 3))
    for k in range(3):
        step = 1e-6 * max(abs(popt[k]), 1e-12)
        up, down = popt.copy(), popt.copy()
        up[k] += step
        down[k] -= step
        jac[:, k] = (np.array(clustering_measures(*up)) - np.array(clustering_measures(*down))) / (
            2 * step
        )
    return np.sqrt(np.maximum(np.einsum("ik,kl,il->i", jac, pcov, jac), 0.0))


def _bootstrap_errors(
    r_lo: np.ndarray,
    r_hi: np.ndarray,
    sig: np.ndarray,
    popt: np.ndarray,
    resamples: np.ndarray | None,
    use: np.ndarray,
) -> np.ndarray:
    """Scatter of (H, xi, I) over the replicas refitted from ``popt`` (NaN: under 2 fits)."""
    boot_err = np.full(3, np.nan)
    if resamples is not None and len(resamples) >= 2:
        start = [tuple(float(v) for v in popt)]
        measures = []
        for replica in np.asarray(resamples, dtype=float)[:, use]:
            fit = _least_squares(r_lo, r_hi, replica, sig, start, max_nfev=20)
            if fit is not None:
                measures.append(clustering_measures(*fit[1]))
        if len(measures) >= 2:
            boot_err = np.std(np.array(measures), axis=0, ddof=1)
    return boot_err


def fit_clustering(
    r_edges: np.ndarray,
    g2: np.ndarray,
    g2_err: np.ndarray,
    fit_h_max: float,
    resamples: np.ndarray | None = None,
) -> ClusteringFit:
    """Fit the SI form to the radial g2 on the bins ending at or below ``fit_h_max``.

    ``r_edges`` (K + 1,), ``g2`` and ``g2_err`` (K,). Bins with zero or non-finite
    error are skipped. Several starting points are tried and the lowest chi^2 kept;
    if none converges the result is :meth:`ClusteringFit.failed`.
    ``resamples`` (B, K): optional bootstrap replicas of ``g2`` (e.g. frames drawn
    with replacement); each is refitted from the best fit, and the scatter of H,
    xi and I over the replicas gives the ``*_boot_err`` fields, which include the
    correlations between bins that the covariance errors ignore.
    """
    r_edges = np.asarray(r_edges, dtype=float)
    g2 = np.asarray(g2, dtype=float)
    g2_err = np.asarray(g2_err, dtype=float)
    use = (r_edges[1:] <= fit_h_max * (1 + 1e-12)) & np.isfinite(g2) & np.isfinite(g2_err)
    use &= g2_err > 0
    r_lo, r_hi = r_edges[:-1][use], r_edges[1:][use]
    y, sig = g2[use], g2_err[use]
    if y.size < 4:
        return ClusteringFit.failed(fit_h_max, f"only {y.size} usable bins below {fit_h_max}")
    best = _least_squares(r_lo, r_hi, y, sig, _initial_guesses(0.5 * (r_lo + r_hi), y))
    if best is None:
        return ClusteringFit.failed(fit_h_max, "least squares did not converge")
    chi2, popt, pcov, converged, bound = best
    notes = [] if converged else ["stopped at the evaluation limit"]
    if bound:  # a boundary value, not a least-squares minimum
        notes.append(
            "on its bound: " + ", ".join(f"{n} = {popt[_NAMES.index(n)]:.6g}" for n in bound)
        )
    converged = converged and not bound
    message = "; ".join(notes)
    c, a, b = (float(v) for v in popt)
    values = np.array(clustering_measures(c, a, b))
    derived_err = _derived_errors(popt, pcov)
    perr = np.sqrt(np.maximum(np.diag(pcov), 0.0))
    boot_err = _bootstrap_errors(r_lo, r_hi, sig, popt, resamples, use)
    return ClusteringFit(
        c=c,
        a=a,
        b=b,
        c_err=float(perr[0]),
        a_err=float(perr[1]),
        b_err=float(perr[2]),
        covariance=np.asarray(pcov, dtype=float),
        peak_height=float(values[0]),
        peak_height_err=float(derived_err[0]),
        xi_hwhm=float(values[1]),
        xi_hwhm_err=float(derived_err[1]),
        xi_fwhm=float(2 * values[1]),
        xi_fwhm_err=float(2 * derived_err[1]),
        intensity=float(values[2]),
        intensity_err=float(derived_err[2]),
        fit_h_max=float(fit_h_max),
        chi2=chi2,
        dof=int(y.size - 3),
        converged=converged,
        message=message,
        peak_height_boot_err=float(boot_err[0]),
        xi_hwhm_boot_err=float(boot_err[1]),
        intensity_boot_err=float(boot_err[2]),
    )
