"""One f_p* for the whole grid (decision 13, stage ``calibrate``).

At the calibration point (default: the largest phi and the largest sigma of the grid,
the paper's (0.80, 100)) f_p* is chosen so that mu* equals the simulated mu there
(:func:`~forcespace.freeenergy.curve.calibrate_f_p_star`); every point's curve is then
reweighted to that f_p* (:func:`~forcespace.freeenergy.curve.reweight`), so no sampling
is repeated. Mode ``"fixed"`` takes ``f_p_star`` as given (the paper's 6.5e-4).

The corrected route (stage ``freeenergy``) and, when it ran, the paper's literal route
(stage ``paper_route``) are calibrated the same way, each with its own estimator.

The f_p* that makes f'(mu_target) = 0 makes mu_target a stationary point of f, not
necessarily its minimum: where f has another, deeper minimum (or mu_target is a
maximum), the calibrated mu* at the calibration point is not the target. That is
checked after reweighting (:func:`calibration_missed`), and every point of that route is
flagged, since all of them share the f_p* (the paper's route on the workstation study:
0.411 at (0.78, 100) against a target of 0.348).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from forcespace import paper
from forcespace.errors import ForcespaceError, ParameterError
from forcespace.freeenergy.curve import FreeEnergyCurve, calibrate_f_p_star, reweight
from forcespace.params import Params, require_choice, require_range
from forcespace.results import Provenance, Result
from forcespace.suspension.summary import SimulatedRheology

__all__ = [
    "CALIBRATION_TOLERANCE",
    "Calibration",
    "CalibrationParams",
    "calibrate_grid",
    "calibration_index",
    "calibration_missed",
]

#: Smallest |mu*(calibration point) - target| flagged as a missed calibration (it is also
#: at least 3 standard errors of that mu*).
CALIBRATION_TOLERANCE = 0.005


@dataclasses.dataclass(frozen=True)
class CalibrationParams(Params):
    """Decision 13: the f_p* of the whole grid (stage ``calibrate``)."""

    STAGE: ClassVar[str] = "calibrate"

    mode: str = "simulated_mu"  # "simulated_mu": mu*(point) = simulated mu; "fixed": f_p_star
    f_p_star: float = paper.F_P_STAR  # used when mode = "fixed" [1/force_scale^2]
    point_phi: float | None = None  # calibration point; None: the largest phi of the grid
    point_sigma: float | None = None  # None: the largest sigma of the grid [sigma0]

    def validate(self) -> None:
        require_choice("mode", self.mode, ("simulated_mu", "fixed"))
        require_range("f_p_star", self.f_p_star, 0.0, None, lo_open=True)


@dataclasses.dataclass(frozen=True)
class Calibration(Result):
    """The grid's f_p* and every point's mu* at that f_p* (arrays in grid order)."""

    mode: str
    f_p_star: float
    f_p_star_err: float
    point_phi: float  # the calibration point (nan for mode "fixed")
    point_sigma: float
    target_mu: float  # simulated mu at the calibration point (nan for "fixed")
    phi: np.ndarray  # (P,) grid order
    sigma: np.ndarray  # (P,)
    mu_star: np.ndarray  # (P,) primary estimator after reweighting
    mu_star_err: np.ndarray  # (P,)
    method: str
    # the paper's literal route (stage paper_route: bare V2, uniform sampling, N_v^3),
    # calibrated the same way with its own estimator; empty when the stage did not run
    paper_f_p_star: float = math.nan
    paper_mu_star: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    paper_mu_star_err: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    # per point: why mu* is not trustworthy ("" = no flag), corrected route then paper's
    mu_star_flag: tuple[str, ...] = ()
    paper_mu_star_flag: tuple[str, ...] = ()
    provenance: Provenance = dataclasses.field(default_factory=Provenance)

    SCHEMA_VERSION: ClassVar[int] = 1


def calibration_index(phi: np.ndarray, sigma: np.ndarray, params: CalibrationParams) -> int:
    """Grid position of the calibration point (default: the largest phi and sigma).

    >>> calibration_index(np.array([0.76, 0.8, 0.8]), np.array([10.0, 10.0, 100.0]),
    ...                   CalibrationParams())
    2
    """
    want_phi = phi.max() if params.point_phi is None else params.point_phi
    want_sigma = sigma.max() if params.point_sigma is None else params.point_sigma
    hits = np.flatnonzero(np.isclose(phi, want_phi) & np.isclose(sigma, want_sigma))
    if hits.size == 0:
        raise ParameterError(
            f"calibrate: the point (phi={want_phi}, sigma={want_sigma}) is not in the grid"
        )
    return int(hits[0])


def calibration_missed(mu_star: float, mu_star_err: float, target: float) -> str:
    """Why a calibration missed its target ("" when it did not).

    ``mu_star`` (with its error) is the calibrated curve's minimum at the calibration
    point, ``target`` the simulated mu there (NaN for mode "fixed": nothing to miss).

    >>> calibration_missed(0.3485, 1e-4, 0.3485)
    ''
    >>> calibration_missed(0.4112, math.nan, 0.3485)[:60]
    'calibration missed: mu* = 0.411 at the calibration point, wh'
    """
    if not math.isfinite(target):
        return ""
    tolerance = max(CALIBRATION_TOLERANCE, 3 * mu_star_err if math.isfinite(mu_star_err) else 0)
    if math.isfinite(mu_star) and abs(mu_star - target) <= tolerance:
        return ""
    return (
        f"calibration missed: mu* = {mu_star:.3g} at the calibration point, where the "
        f"target is {target:.3g} (its f_p* makes the target a stationary point of f, "
        "not its minimum)"
    )


def _flags(curves: Sequence[FreeEnergyCurve], k: int, target: float) -> tuple[str, ...]:
    """Each curve's own flag, with the calibration's (:func:`calibration_missed`) added."""
    missed = calibration_missed(curves[k].mu_star, curves[k].mu_star_err, target) if k >= 0 else ""
    return tuple("; ".join(f for f in (c.mu_star_flag, missed) if f) for c in curves)


def _calibrated(
    curves: Sequence[FreeEnergyCurve],
    sims: Sequence[SimulatedRheology],
    params: CalibrationParams,
    method: str | None,
) -> tuple[float, float, int, float, list[FreeEnergyCurve]]:
    """(f_p*, error, calibration index, target mu, curves reweighted to f_p*)."""
    if params.mode == "fixed":
        f, f_err, k, target = params.f_p_star, 0.0, -1, math.nan
    else:
        phi = np.array([s.phi for s in sims])
        sigma = np.array([s.sigma for s in sims])
        k = calibration_index(phi, sigma, params)
        target = sims[k].mu
        f, f_err = calibrate_f_p_star(curves[k], target, method or curves[k].params.calibrate_with)
    return f, f_err, k, target, [reweight(c, f) for c in curves]


def calibrate_grid(
    curves: Sequence[FreeEnergyCurve],
    sims: Sequence[SimulatedRheology],
    params: CalibrationParams,
    paper_curves: Sequence[FreeEnergyCurve] | None = None,
) -> Calibration:
    """One f_p* for the grid, every curve reweighted to it (decision 13).

    ``curves`` and ``sims`` (the simulations' steady states) in grid order;
    ``paper_curves``, if given, the paper's literal route, calibrated the same way
    with its own estimator (a failure there is flagged per point, not raised).
    """
    phi = np.array([s.phi for s in sims])
    sigma = np.array([s.sigma for s in sims])
    f, f_err, k, target, at_f = _calibrated(curves, sims, params, None)
    paper: dict[str, Any] = {}
    if paper_curves is not None:
        try:
            fp, _, kp, target_p, paper_at = _calibrated(paper_curves, sims, params, "paper")
        except ForcespaceError as exc:  # the literal route may not reach the target mu
            fp, paper_at = math.nan, []
            paper["paper_mu_star_flag"] = (f"calibration failed: {exc}",) * len(sims)
        if paper_at:
            paper = dict(
                paper_f_p_star=float(fp),
                paper_mu_star=np.array([c.mu_star for c in paper_at]),
                paper_mu_star_err=np.array([c.mu_star_err for c in paper_at]),
                paper_mu_star_flag=_flags(paper_at, kp, target_p),
            )
    return Calibration(
        mode=params.mode, f_p_star=float(f), f_p_star_err=float(f_err),
        point_phi=float(phi[k]) if k >= 0 else math.nan,
        point_sigma=float(sigma[k]) if k >= 0 else math.nan,
        target_mu=float(target), phi=phi, sigma=sigma,
        mu_star=np.array([c.mu_star for c in at_f]),
        mu_star_err=np.array([c.mu_star_err for c in at_f]),
        method=at_f[0].method,
        mu_star_flag=_flags(at_f, k, target),
        provenance=Provenance.make("calibrate", params),
        **paper,
    )  # fmt: skip
