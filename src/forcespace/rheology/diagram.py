"""Stage 7: from a grid of mu*(phi, sigma) to viscosities, flow curves and the DST flow diagram.

Inputs (all stresses in sigma0, viscosities relative, eta0 = 1):

* ``phi`` (n_phi,) packing fractions, strictly increasing;
* ``sigma`` (n_sigma,) imposed shear stresses, strictly increasing;
* ``mu_star`` (n_phi, n_sigma) the theory's friction coefficient (stage 6), NaN where
  missing, and optionally ``mu_star_err`` of the same shape;
* optionally, the simulated rheology per state point (stage 1), each (n_phi, n_sigma):
  ``eta_sim`` (relative viscosity eta_r) with ``eta_sim_err``, ``mu_sim`` (sigma_xy/P)
  with ``mu_sim_err``, and ``frictional_fraction`` (fraction of frictional contacts)
  with ``frictional_fraction_err``.

What is computed (METHODS.md 00 decision 13, sections 3 and 4; seed Eqs. 7-8, Fig. 4,
SI "Results for Viscosity"):

* mu_c = mu*(0.80, 100) unless given; states with mu* <= mu_c are jammed;
* eta(phi, sigma) = K mu* (mu* - mu_c)^-2 (or Boyer's law, exactly inverted), with K
  fitted to the simulated viscosities when they are given (else 1);
* on a fine grid in ln sigma (per phi, a PCHIP or smoothing spline of mu*(ln sigma)):
  mu, eta, the flow curve gamma_dot = sigma/eta, the slope S = d ln eta/d ln sigma,
  both sides of the seed's Eq. 8, the DST roots (S = 1, refined by brentq) and the
  DST region S > 1; phi_DST, the smallest phi where max_sigma S reaches 1;
* from the simulations directly: the same slope of a smooth ln eta_r(ln sigma), its
  DST roots (d gamma_dot/d sigma = 0) and phi_DST;
* the Wyart-Cates model fitted to the simulated viscosities (sigma*, beta from the
  frictional fraction when given), with its closed-form DST line, phi_DST and
  shear-jamming line.

>>> phi = np.array([0.76, 0.78, 0.80])
>>> sigma = np.array([1.0, 10.0, 100.0])
>>> mu = np.array([[0.40, 0.38, 0.36], [0.37, 0.33, 0.31], [0.35, 0.30, 0.28]])
>>> fd = flow_diagram(phi, sigma, mu)
>>> fd.mu_c
0.28
>>> bool(fd.jammed[2, 2]), bool(fd.jammed[0, 0])
(True, False)
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from forcespace import paper
from forcespace.errors import ParameterError
from forcespace.params import Params, require_choice, require_positive, require_range
from forcespace.progress import ProgressCallback, report
from forcespace.results import Provenance, Result
from forcespace.rheology.constitutive import ConstitutiveLaw, fit_power_prefactor, make_law
from forcespace.rheology.dst import (
    INTERPOLANTS,
    SmoothCurve,
    adjacent_slopes,
    crossings,
    dst_roots_from_slope,
    flow_curve,
    log_grid,
    pad_roots,
)
from forcespace.rheology.wyart_cates import WyartCates, fit_wyart_cates

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class RheologyParams(Params):
    """Parameters of stage 7 (defaults: METHODS.md 00 decision 13 and the seed)."""

    STAGE: ClassVar[str] = "rheology"

    law: Literal["power", "boyer"] = "power"  # constitutive law eta(mu)
    mu_c: float | None = None  # jamming friction coefficient; None: mu*(mu_c_phi, mu_c_sigma)
    mu_c_phi: float = paper.CALIBRATION_PHI  # phi of the state that defines mu_c [1]
    mu_c_sigma: float = paper.CALIBRATION_SIGMA  # sigma of the state defining mu_c [sigma0]
    # when the theory has no mu* at (mu_c_phi, mu_c_sigma): "error" stops the stage;
    # "lowest" takes the lowest finite mu* of the grid (the analogue of the SI's "lowest
    # value observed"), recorded in FlowDiagram.mu_c_source
    mu_c_missing: Literal["error", "lowest"] = "error"
    eta_prefactor: float | None = None  # K [eta0]; None: fitted to eta_sim, else 1
    mu_c_simulation: float | None = None  # mu_c for eta_sim vs mu_sim; None: min(mu_sim)
    interpolant: Literal["pchip", "spline"] = "pchip"  # smooth curve in ln sigma
    n_fine: int = 401  # points of the fine ln sigma grid
    max_roots: int = 4  # DST roots kept per phi
    fit_wyart_cates: bool = True  # fit the Wyart-Cates model when eta_sim is given
    n_phi_line: int = 121  # phi points of the Wyart-Cates DST and shear-jamming lines
    n_bootstrap: int = 100  # resamples of mu* within its errors for the DST root errors
    seed: int = 0  # of the bootstrap

    def validate(self) -> None:
        require_choice("law", self.law, ("power", "boyer"))
        require_choice("interpolant", self.interpolant, INTERPOLANTS)
        if self.mu_c is not None:
            require_range("mu_c", self.mu_c, 0.0, 1.0, lo_open=True, hi_open=True)
        if self.mu_c_simulation is not None:
            require_range("mu_c_simulation", self.mu_c_simulation, 0.0, 1.0, lo_open=True)
        require_range("mu_c_phi", self.mu_c_phi, 0.0, 0.9, lo_open=True, hi_open=True)
        require_positive("mu_c_sigma", self.mu_c_sigma)
        require_choice("mu_c_missing", self.mu_c_missing, ("error", "lowest"))
        if self.eta_prefactor is not None:
            require_positive("eta_prefactor", self.eta_prefactor)
        require_range("n_fine", self.n_fine, 16, None)
        require_range("max_roots", self.max_roots, 1, None)
        require_range("n_phi_line", self.n_phi_line, 2, None)
        require_range("n_bootstrap", self.n_bootstrap, 0, None)


@dataclasses.dataclass(frozen=True)
class FlowDiagram(Result):
    """Viscosity, flow curves and DST diagram (theory, simulation, Wyart-Cates).

    Shapes: grid arrays (n_phi, n_sigma); ``*_fine`` arrays (n_phi, n_fine) on
    ``sigma_fine``; roots (n_phi, max_roots) NaN-padded [sigma0]. Viscosities are
    relative [eta0], rates in gamma_dot0, stresses in sigma0.
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    params: RheologyParams
    phi: FloatArray
    sigma: FloatArray
    mu_star: FloatArray
    mu_star_err: FloatArray
    mu_c: float
    eta_prefactor: float
    eta: FloatArray  # theory viscosity at the grid points
    jammed: NDArray[np.bool_]  # mu* <= mu_c at the grid points
    sigma_fine: FloatArray
    mu_fine: FloatArray
    eta_fine: FloatArray
    gamma_dot_fine: FloatArray  # theory flow curves
    slope_fine: FloatArray  # S = d ln eta/d ln sigma
    dst_lhs_fine: FloatArray  # (1/mu)|d mu/d ln sigma| (seed Eq. 8)
    dst_rhs_fine: FloatArray  # (mu - mu_c)/(mu + mu_c)
    dst_region_fine: NDArray[np.bool_]  # S > 1
    dst_roots: FloatArray
    dst_roots_err: FloatArray  # bootstrap standard error of dst_roots (NaN if not resampled)
    dst_roots_stability: FloatArray  # (n_phi,) fraction of draws with the nominal root count
    max_slope: FloatArray  # (n_phi,) max over sigma of S
    phi_dst: float  # smallest phi with DST (NaN if none)
    phi_dst_err: float  # bootstrap standard error of phi_dst
    # --- simulation (None when not given) ---------------------------------------
    eta_sim: FloatArray | None = None
    eta_sim_err: FloatArray | None = None
    mu_sim: FloatArray | None = None
    mu_sim_err: FloatArray | None = None
    frictional_fraction: FloatArray | None = None
    gamma_dot_sim: FloatArray | None = None
    slope_sim_fine: FloatArray | None = None
    dst_roots_sim: FloatArray | None = None
    # smallest phi where S between two adjacent simulated stresses reaches 1 (interpolated
    # between rows): the data's own slopes, not the smooth curve's, whose end derivatives
    # overshoot on a few stresses
    phi_dst_sim: float | None = None
    mu_c_simulation: float | None = None  # mu_c of the eta_sim vs mu_sim relation
    mu_c_source: str = ""  # where mu_c came from (given, the grid point, the lowest mu*)
    sim_law_prefactor: float | None = None  # K of eta_sim = K mu_sim (mu_sim - mu_c_sim)^-2
    # --- Wyart-Cates fit ---------------------------------------------------------
    wyart_cates: WyartCates | None = None
    wyart_cates_errors: dict[str, float] | None = None
    wyart_cates_chi2: float | None = None
    # Wyart-Cates parameters the fit left on a bound of their range (not determined)
    wyart_cates_at_bound: tuple[str, ...] = ()
    eta_wc_fine: FloatArray | None = None
    dst_roots_wc: FloatArray | None = None
    phi_line: FloatArray | None = None  # (n_phi_line,)
    dst_line_wc: FloatArray | None = None  # (n_phi_line, max_roots)
    sigma_sj_wc: FloatArray | None = None  # (n_phi_line,)
    phi_dst_wc: float | None = None
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def _grid(name: str, value: ArrayLike | None, shape: tuple[int, int]) -> FloatArray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ParameterError(f"{name} has shape {arr.shape}, expected {shape}")
    return arr


def _axis(name: str, value: ArrayLike, lo: float, hi: float) -> FloatArray:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.size < 2 or np.any(np.diff(arr) <= 0):
        raise ParameterError(f"{name} must hold at least two strictly increasing values")
    for v in arr:
        require_range(name, float(v), lo, hi, lo_open=True, hi_open=True)
    return arr


def mu_c_at_point(
    phi: FloatArray, sigma: FloatArray, mu_star: FloatArray, params: RheologyParams
) -> float:
    """mu*(mu_c_phi, mu_c_sigma) on the grid, NaN where the grid has none."""
    i = np.flatnonzero(np.isclose(phi, params.mu_c_phi, rtol=0, atol=1e-9))
    j = np.flatnonzero(np.isclose(sigma, params.mu_c_sigma, rtol=1e-9))
    return float(mu_star[i[0], j[0]]) if i.size and j.size else math.nan


def select_mu_c(
    phi: FloatArray, sigma: FloatArray, mu_star: FloatArray, params: RheologyParams
) -> float:
    """mu_c = params.mu_c, or mu*(mu_c_phi, mu_c_sigma) read from the grid (decision 13)."""
    if params.mu_c is not None:
        return params.mu_c
    at_point = mu_c_at_point(phi, sigma, mu_star, params)
    if not math.isfinite(at_point) and params.mu_c_missing == "lowest":
        if np.any(np.isfinite(mu_star)):
            return float(np.nanmin(mu_star))
    if not math.isfinite(at_point):
        raise ParameterError(
            f"mu_c: the grid has no mu* at (phi={params.mu_c_phi}, sigma={params.mu_c_sigma}); "
            'give mu_c explicitly (or mu_c_missing = "lowest")'
        )
    return at_point


def _phi_threshold(
    phi: FloatArray, max_slope: FloatArray, usable: NDArray[np.bool_] | None = None
) -> float:
    """Smallest phi where max_slope reaches 1 (linear interpolation between grid phis).

    A row whose max_slope is not finite counts as past DST (it jams), unless
    ``usable`` marks it as unknown (too few mu* to draw a curve): such rows are left
    out, and with no usable row the threshold is NaN.
    """
    if usable is not None:
        phi, max_slope = phi[usable], max_slope[usable]
        if phi.size == 0:
            return math.nan
    g = np.where(np.isfinite(max_slope), max_slope, np.inf) - 1.0
    if g[0] >= 0:
        return float(phi[0])
    roots = crossings(phi, g)
    return float(roots[0]) if roots.size else math.nan


def _row_max(values: FloatArray) -> FloatArray:
    """Max over the last axis ignoring NaN; NaN for all-NaN rows."""
    finite = np.isfinite(values)
    out = np.where(finite, values, -np.inf).max(axis=-1)
    return np.where(finite.any(axis=-1), out, np.nan)


def _theory(
    sigma: FloatArray,
    mu: FloatArray,
    mu_err: FloatArray,
    x_fine: FloatArray,
    unit_law: ConstitutiveLaw,
    kind: str,
) -> tuple[FloatArray, FloatArray, list[FloatArray]]:
    """Per phi: the smooth mu(ln sigma), its derivative, and the DST roots S = 1."""
    shape = (mu.shape[0], x_fine.size)
    mu_fine, dmu_fine = np.full(shape, np.nan), np.full(shape, np.nan)
    roots: list[FloatArray] = []
    for a in range(mu.shape[0]):
        ok = np.isfinite(mu[a])
        if ok.sum() < 2:
            roots.append(np.empty(0))
            continue
        curve = SmoothCurve.fit(np.log(sigma[ok]), mu[a, ok], mu_err[a, ok], kind)
        mu_fine[a] = curve(x_fine)
        dmu_fine[a] = curve.derivative(x_fine)
        slope_a = unit_law.dlneta_dmu(mu_fine[a]) * dmu_fine[a]

        def slope_at(t: float, c: SmoothCurve = curve) -> float:
            return float(unit_law.dlneta_dmu(c(t)) * c.derivative(t))

        roots.append(dst_roots_from_slope(x_fine, slope_a, slope_at))
    return mu_fine, dmu_fine, roots


def _bootstrap(
    phi: FloatArray,
    sigma: FloatArray,
    mu: FloatArray,
    mu_err: FloatArray,
    x_fine: FloatArray,
    unit_law: ConstitutiveLaw,
    params: RheologyParams,
    roots: list[FloatArray],
    phi_dst: float,
) -> tuple[FloatArray, float, FloatArray]:
    """Standard errors of the DST roots and phi_DST over mu* + mu_err z (z ~ N(0, 1)).

    Each nominal root is matched to the nearest root (in ln sigma) of every draw that
    has any; returns (root errors (n_phi, max_roots), phi_DST error, per-phi fraction
    of draws with as many roots as the nominal curve: a robustness diagnostic, low
    when noise in mu* creates or removes roots).
    """
    width = params.max_roots
    err = np.full((phi.size, width), np.nan)
    same = np.full(phi.size, np.nan)
    if params.n_bootstrap < 2 or not np.any(np.nan_to_num(mu_err) > 0):
        return err, math.nan, same
    rng = np.random.default_rng(params.seed)
    matched: list[list[FloatArray]] = [[] for _ in phi]
    counts = np.zeros(phi.size)
    phis = []
    for _ in range(params.n_bootstrap):
        mu_b = mu + np.nan_to_num(mu_err) * rng.standard_normal(mu.shape)
        mf, dmf, rb = _theory(sigma, mu_b, mu_err, x_fine, unit_law, params.interpolant)
        phis.append(_phi_threshold(phi, _row_max(unit_law.dlneta_dmu(mf) * dmf)))
        for a, r in enumerate(rb):
            counts[a] += r.size == roots[a].size
            nominal = np.sort(roots[a])[:width]
            if r.size and nominal.size:
                lr = np.log(r)
                near = lr[np.argmin(np.abs(lr[None, :] - np.log(nominal)[:, None]), axis=1)]
                matched[a].append(near)
    for a, d in enumerate(matched):
        if len(d) > 1:
            arr = np.array(d)
            err[a, : arr.shape[1]] = np.exp(arr.mean(axis=0)) * arr.std(axis=0, ddof=1)
    same = counts / params.n_bootstrap
    p = np.array(phis)
    p = p[np.isfinite(p)]
    phi_err = float(p.std(ddof=1)) if p.size > 1 and math.isfinite(phi_dst) else math.nan
    return err, phi_err, same


def flow_diagram(
    phi: ArrayLike,
    sigma: ArrayLike,
    mu_star: ArrayLike,
    mu_star_err: ArrayLike | None = None,
    params: RheologyParams | None = None,
    *,
    eta_sim: ArrayLike | None = None,
    eta_sim_err: ArrayLike | None = None,
    mu_sim: ArrayLike | None = None,
    mu_sim_err: ArrayLike | None = None,
    frictional_fraction: ArrayLike | None = None,
    frictional_fraction_err: ArrayLike | None = None,
    progress: ProgressCallback | None = None,
) -> FlowDiagram:
    """Viscosity and DST flow diagram from mu*(phi, sigma) (see the module docstring)."""
    params = params or RheologyParams()
    phi_a = _axis("phi", phi, 0.0, 0.9)
    sig_a = _axis("sigma", sigma, 0.0, math.inf)
    shape = (phi_a.size, sig_a.size)
    mu = _grid("mu_star", mu_star, shape)
    assert mu is not None
    mu_err = _grid("mu_star_err", mu_star_err, shape)
    mu_err = np.zeros(shape) if mu_err is None else mu_err
    eta_s = _grid("eta_sim", eta_sim, shape)
    eta_se = _grid("eta_sim_err", eta_sim_err, shape)
    mu_s = _grid("mu_sim", mu_sim, shape)
    mu_se = _grid("mu_sim_err", mu_sim_err, shape)
    fr = _grid("frictional_fraction", frictional_fraction, shape)
    fr_e = _grid("frictional_fraction_err", frictional_fraction_err, shape)

    mu_c = select_mu_c(phi_a, sig_a, mu, params)
    mu_c_source = _mu_c_source(phi_a, sig_a, mu, params, mu_c)
    unit_law = make_law(params.law, mu_c, 1.0)
    k = _eta_prefactor(params, eta_s, mu, mu_c)
    law = make_law(params.law, mu_c, k)
    scale = k if params.law == "boyer" else 1.0

    sigma_fine = log_grid(sig_a, params.n_fine)
    x_fine = np.log(sigma_fine)
    theory = _theory_part(phi_a, sig_a, mu, mu_err, x_fine, mu_c, unit_law, params, progress)
    eta_fine = law.eta(theory["mu_fine"]) * scale
    eta_grid = np.where(np.isnan(mu), np.nan, law.eta(mu) * scale)  # unknown, not jammed

    out: dict[str, object] = {}
    if eta_s is not None:
        out.update(_simulation_part(phi_a, sig_a, x_fine, eta_s, eta_se, mu_s, params))
        if params.fit_wyart_cates:
            out.update(_wyart_cates_part(phi_a, sig_a, sigma_fine, eta_s, eta_se, fr, fr_e, params))
    report(progress, 3, 3, "done")
    return FlowDiagram(
        params=params,
        phi=phi_a,
        sigma=sig_a,
        mu_star=mu,
        mu_star_err=mu_err,
        mu_c=mu_c,
        mu_c_source=mu_c_source,
        eta_prefactor=float(k),
        eta=eta_grid,
        jammed=np.asarray(mu <= mu_c),
        sigma_fine=sigma_fine,
        eta_fine=eta_fine,
        gamma_dot_fine=flow_curve(sigma_fine, eta_fine),
        eta_sim=eta_s,
        eta_sim_err=eta_se,
        mu_sim=mu_s,
        mu_sim_err=mu_se,
        frictional_fraction=fr,
        provenance=Provenance.make("rheology", params),
        **theory,  # type: ignore[arg-type]
        **out,  # type: ignore[arg-type]
    )


def _mu_c_source(
    phi: FloatArray, sigma: FloatArray, mu: FloatArray, params: RheologyParams, mu_c: float
) -> str:
    """Where mu_c came from, in words (:class:`FlowDiagram`'s ``mu_c_source``)."""
    if params.mu_c is not None:
        return "given"
    if mu_c == mu_c_at_point(phi, sigma, mu, params):
        return f"mu*({params.mu_c_phi}, {params.mu_c_sigma})"
    return "lowest finite mu* of the grid (none at the mu_c point)"


def _eta_prefactor(
    params: RheologyParams, eta_sim: FloatArray | None, mu: FloatArray, mu_c: float
) -> float:
    """The law's prefactor K: given (or 1 for Boyer's law), else fitted to eta_sim, else 1."""
    if params.eta_prefactor is not None or params.law == "boyer":
        k = params.eta_prefactor or 1.0
    elif eta_sim is not None:
        k, _ = fit_power_prefactor(eta_sim, mu, mu_c)
    else:
        k = 1.0
    return k


def _theory_part(
    phi: FloatArray,
    sigma: FloatArray,
    mu: FloatArray,
    mu_err: FloatArray,
    x_fine: FloatArray,
    mu_c: float,
    unit_law: ConstitutiveLaw,
    params: RheologyParams,
    progress: ProgressCallback | None,
) -> dict[str, object]:
    """DST from mu*: the fine-grid mu, slope S, both sides of Eq. 8, roots and phi_DST.

    Returns the theory's :class:`FlowDiagram` fields on the fine grid, except the
    viscosity (``eta_fine``, ``gamma_dot_fine``), which needs the law's prefactor.
    """
    mu_fine, dmu_fine, roots = _theory(sigma, mu, mu_err, x_fine, unit_law, params.interpolant)
    report(progress, 1, 3, "theory")
    slope_fine = unit_law.dlneta_dmu(mu_fine) * dmu_fine
    dst_region = np.nan_to_num(slope_fine, nan=-np.inf) > 1.0
    max_slope = _row_max(slope_fine)
    phi_dst = _phi_threshold(phi, max_slope, np.isfinite(mu).sum(axis=1) >= 2)
    roots_err, phi_dst_err, roots_same = _bootstrap(
        phi, sigma, mu, mu_err, x_fine, unit_law, params, roots, phi_dst
    )
    return {
        "mu_fine": mu_fine,
        "slope_fine": slope_fine,
        "dst_lhs_fine": np.abs(dmu_fine) / mu_fine,
        "dst_rhs_fine": (mu_fine - mu_c) / (mu_fine + mu_c),
        "dst_region_fine": dst_region,
        "dst_roots": pad_roots(roots, params.max_roots),
        "dst_roots_err": roots_err,
        "dst_roots_stability": roots_same,
        "max_slope": max_slope,
        "phi_dst": phi_dst,
        "phi_dst_err": phi_dst_err,
    }


def _simulation_part(
    phi: FloatArray,
    sigma: FloatArray,
    x_fine: FloatArray,
    eta: FloatArray,
    eta_err: FloatArray | None,
    mu_sim: FloatArray | None,
    params: RheologyParams,
) -> dict[str, object]:
    """DST directly from the simulated viscosity: S = d ln eta_r/d ln sigma = 1.

    The roots and the fine slope come from the smooth curve through ln eta_r(ln sigma);
    phi_dst_sim from the slopes between adjacent simulated stresses
    (:func:`~forcespace.rheology.dst.adjacent_slopes`): on three stresses with secant
    slopes 0.32 and 0.83, PCHIP's end derivative is 1.1, which is no DST in the data.
    """
    slope = np.full((phi.size, x_fine.size), np.nan)
    roots: list[FloatArray] = []
    for a in range(phi.size):
        ok = np.isfinite(eta[a]) & (eta[a] > 0)
        if ok.sum() < 2:
            roots.append(np.empty(0))
            continue
        rel = None if eta_err is None else eta_err[a, ok] / eta[a, ok]
        curve = SmoothCurve.fit(np.log(sigma[ok]), np.log(eta[a, ok]), rel, params.interpolant)
        slope[a] = curve.derivative(x_fine)
        roots.append(dst_roots_from_slope(x_fine, slope[a], curve.derivative))
    adjacent = adjacent_slopes(sigma, eta, np.zeros_like(eta) if eta_err is None else eta_err)[0]
    out: dict[str, object] = {
        "gamma_dot_sim": flow_curve(sigma[None, :], eta),
        "slope_sim_fine": slope,
        "dst_roots_sim": pad_roots(roots, params.max_roots),
        "phi_dst_sim": _phi_threshold(phi, _row_max(adjacent)),
    }
    if mu_sim is not None and np.any(np.isfinite(mu_sim)):
        mu_c_sim = params.mu_c_simulation
        if mu_c_sim is None:
            mu_c_sim = float(np.nanmin(mu_sim))
        good = mu_sim > mu_c_sim
        if np.any(good & np.isfinite(eta)):
            out["sim_law_prefactor"] = fit_power_prefactor(eta, mu_sim, mu_c_sim)[0]
        out["mu_c_simulation"] = mu_c_sim
    return out


def _wyart_cates_part(
    phi: FloatArray,
    sigma: FloatArray,
    sigma_fine: FloatArray,
    eta: FloatArray,
    eta_err: FloatArray | None,
    fr: FloatArray | None,
    fr_err: FloatArray | None,
    params: RheologyParams,
) -> dict[str, object]:
    """Wyart-Cates fitted to eta_sim, with its DST and shear-jamming lines."""
    fit = fit_wyart_cates(phi, sigma, eta, eta_err, fr, fr_err)
    wc = fit.model
    rng = (float(sigma_fine[0]), float(sigma_fine[-1]))
    phi_line = np.linspace(phi[0], phi[-1], params.n_phi_line)
    return {
        "wyart_cates": wc,
        "wyart_cates_errors": dict(fit.errors),
        "wyart_cates_chi2": fit.chi2_per_dof,
        "wyart_cates_at_bound": fit.at_bound,
        "eta_wc_fine": wc.eta_r(phi[:, None], sigma_fine[None, :]),
        "dst_roots_wc": pad_roots([wc.dst_roots(p, rng) for p in phi], params.max_roots),
        "phi_line": phi_line,
        "dst_line_wc": pad_roots([wc.dst_roots(p, rng) for p in phi_line], params.max_roots),
        "sigma_sj_wc": wc.sigma_sj(phi_line),
        "phi_dst_wc": wc.phi_dst(rng),
    }
