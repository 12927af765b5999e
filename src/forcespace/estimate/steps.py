"""Steps per unit strain of a simulation: LF_DEM's counts or a fit to forcespace's own.

A :class:`StepModel` is ln n = c . (1, dphi, log10 sigma, dphi log10 sigma) with
dphi = phi - 0.78, scaled by (1e-3/disp_max)^alpha and (N/N_ref)^beta
(the :mod:`forcespace.estimate` docstring).

>>> round(lfdem_steps_per_strain(0.78, 10.0, 1e-3))
33900
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from forcespace.errors import DataFormatError, ParameterError

# ln(steps per strain) = C0 + C1 (phi - 0.78) + C2 log10(sigma), at disp_max = 1e-3 (METHODS.md 10)
_C2 = math.log(48_000 / 33_900)
_C0 = math.log(33_900) - _C2
_C1 = (_C0 - math.log(9_000)) / 0.02


def lfdem_steps_per_strain(phi: float, sigma: float, disp_max: float) -> float:
    """LF_DEM's steps per unit strain at (phi, sigma), scaled by 1e-3/disp_max
    (:func:`lfdem_step_model`)."""
    return lfdem_step_model().steps_per_strain(phi, sigma, disp_max)


@dataclasses.dataclass(frozen=True)
class StepModel:
    """Steps per unit strain: ln n = c . (1, dphi, log10 sigma, dphi log10 sigma).

    dphi = phi - 0.78, for one contact-spring scheme (``springs``).

    At ``disp_max`` = 1e-3, scaled by (1e-3/disp_max)^``disp_exponent`` and by
    (N / ``n_particles``)^``n_exponent``. The step is disp_max over the fastest speed,
    so the exponent is 1 where that speed is physical (implicit springs); with explicit
    springs the speed grows with the step (the stability bound, suspension.step) and
    the measured exponent is about 0.25.
    ``phi_range`` and ``sigma_range`` are the measured span (outside it the model
    extrapolates; :meth:`covers`).
    """

    name: str
    coef: tuple[float, float, float, float]
    n_particles: int
    n_exponent: float = 0.0
    phi_range: tuple[float, float] = (0.0, 1.0)
    sigma_range: tuple[float, float] = (0.0, math.inf)
    jammed: tuple[tuple[float, float], ...] = ()  # (phi, sigma) seen to jam at n_particles
    disp_exponent: float = 1.0
    springs: str = "explicit"
    # (phi, sigma, steps per strain at disp_max 1e-3 and n_particles): points that ran out
    # of time in the measurement, with the count over the second half of their run
    lower_bounds: tuple[tuple[float, float, float], ...] = ()

    def steps_per_strain(
        self, phi: float, sigma: float, disp_max: float, n_particles: int | None = None
    ) -> float:
        """Expected steps per unit strain at (phi, sigma) for ``disp_max`` and N."""
        if sigma <= 0 or disp_max <= 0:
            raise ParameterError(f"sigma={sigma} and disp_max={disp_max} must be positive")
        x = _step_features(phi, sigma)
        n = math.exp(float(np.dot(self.coef, x)))
        for bphi, bsigma, bound in self.lower_bounds:
            if math.isclose(bphi, phi) and math.isclose(bsigma, sigma):
                n = max(n, bound)
        n *= (1e-3 / disp_max) ** self.disp_exponent
        if n_particles is not None:
            n *= (n_particles / self.n_particles) ** self.n_exponent
        return n

    def covers(self, phi: float, sigma: float) -> bool:
        """True if (phi, sigma) lies within the measured span."""
        eps = 1e-9
        return self.phi_range[0] - eps <= phi <= self.phi_range[1] + eps and self.sigma_range[0] * (
            1 - eps
        ) <= sigma <= self.sigma_range[1] * (1 + eps)


def _step_features(phi: float, sigma: float) -> np.ndarray:
    d, ls = phi - 0.78, math.log10(sigma)
    return np.array([1.0, d, ls, d * ls])


def lfdem_step_model() -> StepModel:
    """LF_DEM's counts (METHODS.md 10): 9,000 at (0.76, 1), 33,900 at (0.78, 10), 48,000 at
    (0.78, 100); 33,500 at N = 2000 against 33,900 at N = 500, so no N dependence."""
    return StepModel("LF_DEM's counts", (_C0, _C1, _C2, 0.0), 500, 0.0, (0.76, 0.78), (1.0, 100.0))


def fit_step_model(
    table: dict[str, Any], name: str = "measured", springs: str = "explicit"
) -> StepModel:
    """Fit a :class:`StepModel` to the ``springs`` points of a steps-per-strain table.

    The table is ``benchmarks/steps_per_strain.py``'s (points without ``springs`` are
    explicit). Steady points only. With points at two or more N the N exponent is
    fitted (else 0); at two or more disp_max the disp_max exponent (else 1); the
    interaction term only with at least 5 state points (else 0).
    """
    try:
        mine = [p for p in table["points"] if p.get("springs", "explicit") == springs]
        points = [p for p in mine if p.get("status") == "steady"]
        jammed = tuple(
            dict.fromkeys(
                (float(p["phi"]), float(p["sigma"])) for p in mine if p.get("status") == "jammed"
            )
        )
        slow = [
            p for p in mine if p.get("status") == "out_of_time" and "steps_per_strain_late" in p
        ]
        rows = [
            (float(p["phi"]), float(p["sigma"]), int(p["n_particles"]),
             float(p["disp_max"]), math.log(float(p["steps_per_strain"])))
            for p in points
        ]  # fmt: skip
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFormatError(f"{name}: malformed steps-per-strain table ({exc})") from exc
    if len(rows) < 3:
        raise DataFormatError(
            f"{name}: {len(rows)} steady points with {springs} springs; a step model needs 3"
        )
    sizes = sorted({r[2] for r in rows})
    n_ref = max(sizes, key=lambda n: sum(r[2] == n for r in rows))
    design = np.array(
        [[*_step_features(r[0], r[1]), math.log(r[2] / n_ref), math.log(1e-3 / r[3])]
         for r in rows]
    )  # fmt: skip
    target = np.array([r[4] for r in rows])
    use = [0, 1, 2] + ([3] if len({(r[0], r[1]) for r in rows}) >= 5 else [])
    if len(sizes) > 1:
        use.append(4)
    if len({r[3] for r in rows}) > 1:
        use.append(5)
    else:  # one disp_max: the exponent is taken as 1
        target = target - design[:, 5]
    sol, *_ = np.linalg.lstsq(design[:, use], target, rcond=None)
    full = np.zeros(6)
    full[use] = sol
    if 5 not in use:
        full[5] = 1.0
    bounds = tuple(
        (float(p["phi"]), float(p["sigma"]),
         float(p["steps_per_strain_late"]) * (float(p["disp_max"]) / 1e-3) ** full[5]
         * (n_ref / int(p["n_particles"])) ** full[4])
        for p in slow
    )  # fmt: skip
    phis = [r[0] for r in rows]
    sigmas = [r[1] for r in rows]
    return StepModel(
        name, (float(full[0]), float(full[1]), float(full[2]), float(full[3])), n_ref,
        float(full[4]), (min(phis), max(phis)), (min(sigmas), max(sigmas)), jammed,
        float(full[5]), springs, bounds,
    )  # fmt: skip


def measured_step_model(path: str | Path | None = None, springs: str = "explicit") -> StepModel:
    """forcespace's own steady-state step counts with ``springs`` (the shipped table, or
    ``path``)."""
    if path is None:
        from importlib.resources import files

        text = (files("forcespace") / "data" / "steps_per_strain.json").read_text("utf-8")
        source = "forcespace/data/steps_per_strain.json"
    else:
        from forcespace.io.text import read_text

        text, source = read_text(path, "steps-per-strain table"), str(path)
    try:
        table = json.loads(text)
    except ValueError as exc:
        raise DataFormatError(f"{source}: not JSON ({exc})") from exc
    return fit_step_model(
        table, name=f"forcespace's counts, {springs} springs ({source})", springs=springs
    )
