"""Stage 6: the free energy f(mu; phi, sigma) of the vertex gas and its minimum mu*.

Seed Eq. 6: f(mu) = f_p* A(mu) - ln A(mu) + eps(mu, N_v)/N_v along the box family
A = sigma^2 (1/mu^2 - 1) (METHODS.md 5.3); mu* = argmin f is the theory's
macroscopic friction coefficient. Three estimators run side by side
(METHODS.md 00 decision 12, section 6):

* ``"paper"`` (:mod:`~forcespace.freeenergy.uniform`): uniform configurations,
  eps = -ln <exp(-U)>, sizes N_v in ``paper_n_v`` with effective sample sizes, the
  N_v^3 collapse fitted over ``paper_fit_n_v`` and extrapolated to ``n_v``;
* ``"mechanical"`` (:mod:`~forcespace.freeenergy.mechanical`), the production route:
  NVT runs at ``n_v`` on the nodes ``mechanical_mu``, root of
  <dU/dmu> = N A'(1/A - f_p*), f(mu) by thermodynamic integration;
* ``"npt"`` (:mod:`~forcespace.freeenergy.npt`): one NPT run at ``n_v``, mu* from
  the mode of P(A), reweighted in f_p*.

Calibration (decision 13): with ``calibrate_mu`` set, f_p* is chosen so that the
``calibrate_with`` estimator gives mu* = calibrate_mu at this state point (the seed
does this at phi = 0.80, sigma = 100); every estimator is then evaluated at that
f_p*. Otherwise ``f_p_star`` is used. ``calibrate_with`` is also the primary
estimator: the curve's ``mu_star`` is its value, NaN included (never another
estimator's), and ``mu_star_flag`` says why a value is missing or doubtful
(:func:`assemble`). :func:`reweight` re-evaluates a curve at
another f_p* without sampling again (exact for "paper" and "mechanical", by
reweighting for "npt").

>>> from forcespace.potential.analytic import zero_potential
>>> p = FreeEnergyParams(n_v=50, estimators=("mechanical",), mechanical_mu=(0.33, 0.38),
...                      n_sweeps=20, n_tune_sweeps=0, record_every=5)
>>> round(free_energy(zero_potential(), p).mu_star, 4)
0.3572
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from typing import ClassVar, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from forcespace import paper
from forcespace.errors import ParameterError
from forcespace.freeenergy.ideal import (
    box_area_array,
    f_p_star_for,
    ideal_free_energy,
    ideal_mu_star,
)
from forcespace.freeenergy.mechanical import (
    MechanicalSamples,
    fit_p_ex,
    mechanical_estimate,
    mechanical_f_p_star,
    mechanical_free_energy,
    sample_bracketing,
)
from forcespace.freeenergy.minimum import free_energy_per_vertex, minimize_free_energy
from forcespace.freeenergy.npt import (
    NptSamples,
    npt_f_p_star,
    npt_free_energy_points,
    npt_mu_star,
    sample_npt,
)
from forcespace.freeenergy.uniform import UniformSampling, sample_uniform, scaling_fit
from forcespace.montecarlo.sample import MonteCarloParams
from forcespace.params import Params, require_choice, require_positive, require_range
from forcespace.potential.model import EffectivePotential
from forcespace.progress import ProgressCallback
from forcespace.results import Provenance, Result

FloatArray = NDArray[np.float64]
ESTIMATORS = ("mechanical", "npt", "paper")


@dataclasses.dataclass(frozen=True)
class FreeEnergyParams(Params):
    """Parameters of stage 6 (defaults: the seed and METHODS.md 00 decisions 10-13)."""

    STAGE: ClassVar[str] = "freeenergy"
    # sigma_box is the documented key of sigma (the field keeps its name: it is in the
    # content keys of results; forcespace.params)
    ALIASES: ClassVar[Mapping[str, str]] = {"sigma_box": "sigma"}
    KEY_NEUTRAL: ClassVar[Mapping[str, object]] = {"mechanical_extend": 0}

    sigma: float = paper.SIGMA_BOX  # sigma_box = Gamma_yy = -Gamma_xx of the box [force units]
    n_v: int = paper.N_V  # physical number of vertices N_v
    f_p_star: float = paper.F_P_STAR  # [1/force units^2] (start value if calibrating)
    calibrate_mu: float | None = None  # fit f_p* so that mu* equals this (decision 13)
    calibrate_with: Literal["mechanical", "npt", "paper"] = "mechanical"  # also the primary
    estimators: tuple[str, ...] = ESTIMATORS
    pair_counting: Literal["once", "seed_double"] = "once"
    mu_grid: tuple[float, ...] = tuple(round(0.25 + 0.02 * k, 2) for k in range(11))
    # the seed's estimator
    paper_n_v: tuple[int, ...] = paper.EPSILON_N_V
    paper_n_mc: tuple[int, ...] = paper.EPSILON_N_MC
    paper_fit_n_v: tuple[int, ...] = paper.EPSILON_FIT_N_V
    paper_power: float = paper.EPSILON_POWER  # the seed's eps = N_v^3 e(mu)
    paper_n_eff_threshold: float = 100.0  # smallest fit-size n_eff with an error (6.2)
    # Monte Carlo (mechanical and NPT routes), see MonteCarloParams
    mechanical_mu: tuple[float, ...] = (0.27, 0.30, 0.33, 0.36, 0.39, 0.42, 0.45)
    mechanical_degree: int = 2
    # rounds of two nodes added beyond the span where the root lies, 2^k spacings apart,
    # until it is inside (mechanical.sample_bracketing); 0: the nodes as given (the
    # behaviour before 2026-12-17)
    mechanical_extend: int = 3
    n_sweeps: int = 200  # production sweeps per NVT node (dU/dmu is self-averaging)
    n_tune_sweeps: int = 100  # tuning and equilibration sweeps before recording
    record_every: int = 5
    vertex_step: float = 0.1
    npt_sweeps: int = 1000
    npt_discard: float = 0.1  # fraction of the NPT series dropped as equilibration
    npt_n_eff_threshold: float = 50.0  # reweighted NPT n_eff below which mu* is NaN
    box_move_every: int = 1  # NPT box moves every this many sweeps
    box_moves_per_sweep: int = 4  # NPT box moves each time (see montecarlo.sample)
    n_blocks: int = 10  # batch means
    n_resample: int = 200  # resamples for the paper route's error on mu*
    seed: int = 0

    def validate(self) -> None:
        require_positive("sigma", self.sigma)
        require_range("n_v", self.n_v, 2, None)
        require_positive("f_p_star", self.f_p_star)
        if self.calibrate_mu is not None:
            require_range("calibrate_mu", self.calibrate_mu, 0.0, 1.0, lo_open=True, hi_open=True)
        require_choice("calibrate_with", self.calibrate_with, ESTIMATORS)
        if not self.estimators:
            raise ParameterError("estimators must name at least one of " + ", ".join(ESTIMATORS))
        for e in self.estimators:
            require_choice("estimators", e, ESTIMATORS)
        if self.calibrate_mu is not None and self.calibrate_with not in self.estimators:
            raise ParameterError(f"calibrate_with={self.calibrate_with!r} is not in estimators")
        require_choice("pair_counting", self.pair_counting, ("once", "seed_double"))
        require_range("mechanical_extend", self.mechanical_extend, 0, None)
        for name in ("mu_grid", "mechanical_mu"):
            grid = getattr(self, name)
            if len(grid) < 2 or any(b <= a for a, b in itertools.pairwise(grid)):
                raise ParameterError(f"{name} must hold at least two increasing values")
            for m in grid:
                require_range(name, m, 0.0, 1.0, lo_open=True, hi_open=True)
        if len(self.paper_n_v) != len(self.paper_n_mc) or not self.paper_n_v:
            raise ParameterError("paper_n_v and paper_n_mc must be non-empty and of equal length")
        for n in (*self.paper_n_v, *self.paper_n_mc):
            require_range("paper_n_v/paper_n_mc", n, 2, None)
        missing = [n for n in self.paper_fit_n_v if n not in self.paper_n_v]
        if missing or not self.paper_fit_n_v:
            raise ParameterError(f"paper_fit_n_v={self.paper_fit_n_v} must be among paper_n_v")
        require_range("mechanical_degree", self.mechanical_degree, 0, 3)
        for name in (
            "n_sweeps", "npt_sweeps", "record_every", "box_move_every", "box_moves_per_sweep",
        ):  # fmt: skip
            require_range(name, getattr(self, name), 1, None)
        require_range("paper_n_eff_threshold", self.paper_n_eff_threshold, 0.0, None)
        require_range("npt_n_eff_threshold", self.npt_n_eff_threshold, 0.0, None)
        require_range("n_tune_sweeps", self.n_tune_sweeps, 0, None)
        require_positive("vertex_step", self.vertex_step)
        require_range("npt_discard", self.npt_discard, 0.0, 0.9)
        require_range("n_blocks", self.n_blocks, 2, None)
        require_range("n_resample", self.n_resample, 0, None)

    def mc_params(self, ensemble: str, n_sweeps: int, f_p_star: float) -> MonteCarloParams:
        """The Monte Carlo parameters of the mechanical ("nvt") or NPT route."""
        return MonteCarloParams(
            n_vertices=self.n_v,
            sigma=self.sigma,
            f_p_star=f_p_star,
            mu_init=ideal_mu_star(f_p_star, self.sigma),
            ensemble=ensemble,  # type: ignore[arg-type]
            n_sweeps=n_sweeps,
            n_tune_sweeps=self.n_tune_sweeps,
            box_move_every=self.box_move_every,
            box_moves_per_sweep=self.box_moves_per_sweep,
            vertex_step=self.vertex_step,
            pair_counting=self.pair_counting,
            record_every=self.record_every,
            n_saved_frames=0,
            seed=self.seed,
        )


@dataclasses.dataclass(frozen=True)
class FreeEnergyCurve(Result):
    """f(mu) and mu* of one state point by each estimator (arrays (n_mu,) on ``mu``).

    ``mu_star``/``mu_star_err`` are those of ``method``, the ``calibrate_with``
    estimator, even when NaN; ``mu_star_flag`` is "" when that value is fine and
    otherwise a short reason (each estimator's own in ``<name>_mu_star_flag``):
    "outside the sampled mu range [lo, hi]" (mechanical), "n_eff = ... < 50" (NPT
    reweighting without overlap), "N_v^3 extrapolation, n_eff ~ ..." (paper: value
    kept, error NaN), "... did not run". ``f_*`` are free energies per vertex with
    their minimum on the grid set to 0 (NaN where the estimator does not reach),
    except ``npt_f``, given on the NPT histogram's own points ``npt_f_mu`` (a
    histogram is often narrower than a grid spacing; files written before
    ``npt_f_mu`` existed hold ``npt_f`` on ``mu``). Paper route:
    ``paper_mu_star_by_size`` (n_sizes,) is each size's own minimum (no
    extrapolation); ``paper_min_n_eff`` the smallest effective sample size of the
    sizes used in the fit. Mechanical route: ``mechanical_epsilon`` is eps(mu) at
    ``n_v`` integrated from the ideal gas (A -> inf) through the virial-form fit of
    p_ex, reliable only when the nodes reach dilute boxes (small mu); the
    differences in ``mechanical_f`` are not.
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    params: FreeEnergyParams
    f_p_star: float
    f_p_star_err: float
    calibrated: bool
    mu: FloatArray
    area: FloatArray
    f_ideal: FloatArray
    mu_star: float
    mu_star_err: float
    method: str
    paper: UniformSampling | None = None
    paper_e: FloatArray | None = None
    paper_e_err: FloatArray | None = None
    paper_epsilon_phys: FloatArray | None = None
    paper_epsilon_phys_err: FloatArray | None = None
    paper_exponent: FloatArray | None = None
    paper_f: FloatArray | None = None
    paper_mu_star: float | None = None
    paper_mu_star_err: float | None = None
    paper_mu_star_by_size: FloatArray | None = None
    paper_min_n_eff: float | None = None
    mechanical: MechanicalSamples | None = None
    mechanical_epsilon: FloatArray | None = None  # absolute eps(mu) by TI from the ideal gas
    mechanical_f: FloatArray | None = None
    mechanical_mu_star: float | None = None
    mechanical_mu_star_err: float | None = None
    npt: NptSamples | None = None
    npt_f: FloatArray | None = None
    npt_mu_star: float | None = None
    npt_mu_star_err: float | None = None
    npt_n_eff: float | None = None
    npt_f_mu: FloatArray | None = None
    mu_star_flag: str = ""
    paper_mu_star_flag: str = ""
    mechanical_mu_star_flag: str = ""
    npt_mu_star_flag: str = ""
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    def estimates(self) -> dict[str, tuple[float, float]]:
        """{estimator: (mu*, error)} for the estimators that ran."""
        out = {}
        for name in ESTIMATORS:
            value = getattr(self, f"{name}_mu_star")
            if value is not None:
                out[name] = (float(value), float(getattr(self, f"{name}_mu_star_err")))
        return out


def free_energy(
    potential: EffectivePotential,
    params: FreeEnergyParams | None = None,
    progress: ProgressCallback | None = None,
    n_workers: int = 1,
) -> FreeEnergyCurve:
    """Sample every requested estimator, calibrate f_p* if asked, and assemble the curve.

    ``n_workers`` processes share the independent tasks (the paper's (N_v, mu) points,
    the mechanical route's nodes); the result does not depend on it.
    """
    params = params or FreeEnergyParams()
    paper = mech = npt = None
    if "paper" in params.estimators:
        paper = sample_uniform(
            potential, np.asarray(params.mu_grid), params.paper_n_v, params.paper_n_mc,
            params.sigma, params.seed, params.pair_counting, progress=progress,
            n_workers=n_workers,
        )  # fmt: skip
    if "mechanical" in params.estimators:
        template = params.mc_params("nvt", params.n_sweeps, params.f_p_star)
        mech = sample_bracketing(
            potential, params.mechanical_mu, template, params.f_p_star,
            params.mechanical_degree, params.mechanical_extend, params.n_blocks, progress,
            n_workers,
        )  # fmt: skip
    if "npt" in params.estimators:
        template = params.mc_params("npt", params.npt_sweeps, params.f_p_star)
        npt = sample_npt(potential, template, params.npt_discard, progress)
    curve = assemble(params, params.f_p_star, paper, mech, npt)
    if params.calibrate_mu is None:
        return curve
    f, f_err = calibrate_f_p_star(curve, params.calibrate_mu, params.calibrate_with)
    return assemble(params, f, paper, mech, npt, f_p_star_err=f_err, calibrated=True)


def reweight(curve: FreeEnergyCurve, f_p_star: float) -> FreeEnergyCurve:
    """The same samples evaluated at another f_p* (e.g. one calibrated elsewhere)."""
    require_positive("f_p_star", f_p_star)
    return assemble(curve.params, f_p_star, curve.paper, curve.mechanical, curve.npt)


def calibrate_f_p_star(
    curve: FreeEnergyCurve, mu_target: float, method: str | None = None
) -> tuple[float, float]:
    """(f_p*, error) making ``mu_target`` the minimum by ``method`` (decision 13).

    mechanical: f = 1/A(mu_t) - p_ex(mu_t); paper: f = 1/A - eps'(mu_t)/(N A');
    npt: reweighting (error = NaN: the overlap n_eff is reported instead).
    """
    method = method or curve.method
    require_range("mu_target", mu_target, 0.0, 1.0, lo_open=True, hi_open=True)
    p = curve.params
    if method == "mechanical" and curve.mechanical is not None:
        fit = fit_p_ex(curve.mechanical, p.mechanical_degree)
        if not fit.mu_lo <= mu_target <= fit.mu_hi:
            raise ParameterError(f"calibrate_mu={mu_target} outside mechanical_mu range")
        return mechanical_f_p_star(fit, mu_target, p.sigma)
    if method == "npt" and curve.npt is not None:
        return npt_f_p_star(curve.npt, mu_target, p.npt_n_eff_threshold)[0], math.nan
    if method == "paper" and curve.paper_epsilon_phys is not None:
        spline = CubicSpline(curve.mu, curve.paper_epsilon_phys)
        d_eps = float(spline(mu_target, 1))
        return f_p_star_for(mu_target, d_eps, p.n_v, p.sigma), math.nan
    raise ParameterError(f"calibrate_with={method!r}: that estimator did not run")


def assemble(
    params: FreeEnergyParams,
    f_p_star: float,
    paper: UniformSampling | None,
    mech: MechanicalSamples | None,
    npt: NptSamples | None,
    f_p_star_err: float = 0.0,
    calibrated: bool = False,
) -> FreeEnergyCurve:
    """All estimates at ``f_p_star`` from the raw samples of each estimator.

    ``method`` is ``params.calibrate_with`` and ``mu_star`` its value, whether or not
    it is finite; no other estimator stands in for it.
    """
    mu = np.asarray(params.mu_grid, dtype=float)
    fields: dict[str, object] = {}
    if paper is not None:
        fields.update(_paper_part(params, paper, f_p_star))
    if mech is not None:
        fit = fit_p_ex(mech, params.mechanical_degree)
        m_star, m_err, m_flag = mechanical_estimate(fit, f_p_star, params.sigma)
        inside = (mu >= fit.mu_lo) & (mu <= fit.mu_hi)
        fields.update(
            mechanical=mech,
            mechanical_epsilon=np.where(inside, fit.epsilon(mu, params.n_v), np.nan),
            mechanical_f=mechanical_free_energy(fit, mu, f_p_star, params.sigma),
            mechanical_mu_star=m_star,
            mechanical_mu_star_err=m_err,
            mechanical_mu_star_flag=m_flag,
        )
    if npt is not None:
        n_blocks = min(params.n_blocks, max(2, npt.area.size // 3))
        threshold = params.npt_n_eff_threshold
        n_star, n_err, n_eff = npt_mu_star(npt, f_p_star, n_blocks, threshold)
        n_flag = ""
        if not n_eff >= threshold:
            n_flag = f"n_eff = {n_eff:.3g} < {threshold:g}"
            if f_p_star != npt.f_p_star:
                n_flag += f" (no overlap with the sampled f_p* = {npt.f_p_star:.4g})"
        elif math.isfinite(npt.tau) and not npt.converged:
            n_flag = "NPT chain not converged (drift or n_eff < min_n_eff)"
        f_mu, f_npt = npt_free_energy_points(npt, f_p_star, min_n_eff=threshold)
        fields.update(
            npt=npt,
            npt_f=f_npt,
            npt_f_mu=f_mu,
            npt_mu_star=n_star,
            npt_mu_star_err=n_err,
            npt_n_eff=n_eff,
            npt_mu_star_flag=n_flag,
        )
    method = params.calibrate_with
    if f"{method}_mu_star" in fields:
        star = float(fields[f"{method}_mu_star"])  # type: ignore[arg-type]
        star_err = float(fields[f"{method}_mu_star_err"])  # type: ignore[arg-type]
        flag = str(fields.get(f"{method}_mu_star_flag", ""))
    else:
        star, star_err, flag = math.nan, math.nan, f"{method} did not run"
    f_id = ideal_free_energy(mu, f_p_star, params.sigma)
    return FreeEnergyCurve(
        params=params,
        f_p_star=float(f_p_star),
        f_p_star_err=float(f_p_star_err),
        calibrated=calibrated,
        mu=mu,
        area=box_area_array(mu, params.sigma),
        f_ideal=f_id - f_id.min(),
        mu_star=star,
        mu_star_err=star_err,
        method=method,
        mu_star_flag=flag,
        provenance=Provenance.make("freeenergy", params, seed=params.seed),
        **fields,  # type: ignore[arg-type]
    )


def _paper_part(
    params: FreeEnergyParams, paper: UniformSampling, f_p_star: float
) -> dict[str, object]:
    """The seed's N_v^3 extrapolation, its f(mu) at n_v and each size's own minimum.

    Kept as the paper's literal option, and biased: even for the hard core alone
    (V_HC, no V2) the fitted size exponent is ~2, not 3, and the extrapolated mu* was
    0.3427 +- 0.0017 against the exact 0.3547 of an independent check. When the
    smallest effective sample size of the sizes in the fit is below
    ``params.paper_n_eff_threshold`` (100, METHODS.md 6.2) the error of mu* is NaN
    (the value is kept) and the flag says so.
    """
    fit = scaling_fit(paper, params.paper_fit_n_v, params.n_v, params.paper_power)
    mu = paper.mu
    eps_phys = fit.epsilon_phys
    f_phys = free_energy_per_vertex(mu, eps_phys, f_p_star, params.sigma, params.n_v)
    star, err = minimize_free_energy(
        mu, eps_phys, fit.epsilon_phys_err, f_p_star, params.sigma, params.n_v,
        params.n_resample, params.seed,
    )  # fmt: skip
    by_size = np.array(
        [
            minimize_free_energy(mu, paper.epsilon[k], None, f_p_star, params.sigma, int(n))[0]
            for k, n in enumerate(paper.n_v)
        ]
    )
    rows = [paper.n_v.tolist().index(n) for n in params.paper_fit_n_v]
    min_n_eff = float(np.nanmin(paper.n_eff[rows]))
    flag = ""
    if not min_n_eff >= params.paper_n_eff_threshold:
        err = math.nan
        extrapolated = any(n != params.n_v for n in params.paper_fit_n_v)
        flag = f"n_eff ~ {min_n_eff:.2g} < {params.paper_n_eff_threshold:g}"
        if extrapolated:
            flag = f"N_v^{params.paper_power:g} extrapolation, {flag}"
    if not math.isfinite(star):
        flag = "; ".join(x for x in ("no minimum inside the mu grid", flag) if x)
    finite = f_phys[np.isfinite(f_phys)]
    return {
        "paper": paper,
        "paper_e": fit.e,
        "paper_e_err": fit.e_err,
        "paper_epsilon_phys": eps_phys,
        "paper_epsilon_phys_err": fit.epsilon_phys_err,
        "paper_exponent": fit.exponent,
        "paper_f": f_phys - (finite.min() if finite.size else 0.0),
        "paper_mu_star": star,
        "paper_mu_star_err": err,
        "paper_mu_star_by_size": by_size,
        "paper_min_n_eff": min_n_eff,
        "paper_mu_star_flag": flag,
    }
