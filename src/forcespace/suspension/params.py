"""Parameters of the dense-suspension simulator (stage 1).

Defaults are METHODS.md section 00, decisions 1-5, and section 2.9 (the seed's
LF_DEM parameter set). Units: lengths [a], forces [F0], stresses [sigma0],
rates [gamma_dot0], stiffnesses [F0/a].

>>> p = SuspensionParams(n_particles=500, phi=0.78, sigma=10.0)
>>> round(p.resolved_kn(), 1)
2000.0
>>> SuspensionParams(phi=0.95)
Traceback (most recent call last):
...
forcespace.errors.ParameterError: phi=0.95 must lie in (0.0, 0.9)
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, Literal

import numpy as np

from forcespace.errors import ParameterError
from forcespace.params import Params, require_choice, require_positive, require_range
from forcespace.suspension.resistance import BACKENDS

#: LF_DEM reference stiffnesses k_n [F0/a] at sigma/sigma0 = 1, 10, 100 (METHODS.md 00, decision 3).
KN_REFERENCE_SIGMA = (1.0, 10.0, 100.0)
KN_REFERENCE_VALUE = (1000.0, 2000.0, 10000.0)


def automatic_kn(sigma: float) -> float:
    """k_n [F0/a] for a stress sigma [sigma0]: LF_DEM's reference values, log-log interpolated.

    log k_n is piecewise linear in log sigma through (1, 1000), (10, 2000), (100, 10000),
    extrapolated with the end slopes (METHODS.md 00, decision 3).

    >>> automatic_kn(1.0), automatic_kn(100.0)
    (1000.0, 10000.0)
    """
    require_positive("sigma", sigma)
    ls = np.log10(np.asarray(KN_REFERENCE_SIGMA))
    lk = np.log10(np.asarray(KN_REFERENCE_VALUE))
    x = math.log10(sigma)
    if x <= ls[0]:
        slope = (lk[1] - lk[0]) / (ls[1] - ls[0])
        y = lk[0] + slope * (x - ls[0])
    elif x >= ls[-1]:
        slope = (lk[-1] - lk[-2]) / (ls[-1] - ls[-2])
        y = lk[-1] + slope * (x - ls[-1])
    else:
        y = float(np.interp(x, ls, lk))
    return float(round(10.0**y, 9))


@dataclasses.dataclass(frozen=True)
class SuspensionParams(Params):
    """Everything that defines a stage-1 run (a frozen value; see METHODS.md section 2).

    ``control = "stress"`` (the paper's protocol) imposes ``sigma``; ``control = "rate"``
    imposes ``shear_rate`` (then ``sigma`` only sets the automatic k_n).

    The two lubrication choices default to LF_DEM's since their defaults changed
    (issue 17 item 5b), so every parameter set writes them into its key; a stored result
    that predates the fields was made with forcespace's former choices
    (:attr:`KEY_NEUTRAL`, read back by :mod:`forcespace.io.hdf5`):

    >>> SuspensionParams().to_dict()["lubrication_stress"]
    'stresslet'
    >>> SuspensionParams(lubrication_stress="dipole").to_dict()["lubrication_stress"]
    'dipole'
    """

    STAGE: ClassVar[str] = "suspension"

    n_particles: int = 500  # N, bidisperse 1 : 1.4 radii, equal total area per species
    phi: float = 0.78  # area fraction sum(pi a_i^2)/(L_x L_y), in (0, 0.9)
    control: Literal["stress", "rate"] = "stress"
    sigma: float = 10.0  # imposed shear stress [sigma0] (stress control; k_n scale)
    shear_rate: float = 1.0  # imposed shear rate [gamma_dot0] (rate control only)
    mu_f: float = 1.0  # Coulomb friction coefficient (static = dynamic)
    lambda_repulsion: float = 0.02  # Debye length of the repulsion [a]
    kn: float | None = None  # normal contact stiffness [F0/a]; None: automatic_kn(sigma)
    kt_ratio: float = 0.5  # k_t / k_n
    contact_relaxation_time: float = 1e-3  # t_c; normal dashpot 4 k_n t_c [1/gamma_dot0]
    lub_max_gap: float = 0.5  # lubrication range in reduced gap xi
    lub_regularization: float = 1e-3  # delta in 1/(xi + delta)
    lubrication: Literal["tangential", "normal"] = "tangential"
    disp_max: float = 1e-3  # largest non-affine displacement per step [a]
    skin: float = 0.3  # Verlet skin of the pair list [a] (smaller: less fill in R)
    equilibration_strain: float = 1.0  # strain run before the first snapshot
    n_snapshots: int = 10  # snapshots recorded after equilibration
    snapshot_strain_interval: float = 0.1  # strain between snapshots
    record_interval: int = 20  # steps between two rows of the rheology time series
    max_overlap: float = 0.03  # largest allowed overlap / a (warning and flag above)
    seed: int = 0  # seed of the initial configuration
    solver: Literal["auto", "pardiso", "cholmod", "qdldl", "splu"] = "auto"
    integrator: Literal["euler", "predictor_corrector"] = "euler"
    # contact springs in the step: "explicit" (LF_DEM's) or "implicit" (linearly implicit:
    # their stiffness k dt enters the resistance matrix, which lifts the stability limit
    # dt < ~2 A/(k abar) that the explicit springs put on the step; step.py)
    springs: Literal["explicit", "implicit"] = "explicit"
    checkpoint_interval: float = 0.5  # strain between checkpoints (when a path is given)
    # Two lubrication choices where forcespace and LF_DEM differ (issue 17, item 5b;
    # docs/lfdem.md "forcespace's model against LF_DEM's"). Defaults: LF_DEM's, measured
    # there; "dipole" and "centre" are forcespace's former choices (before 2026-12-17).
    # lubrication_stress: the stress of a non-contact pair, "stresslet" Jeffrey & Onishi's
    # (1984) leading stresslet S = -G~ V - H~ W + M:E of the non-affine velocities
    # (LF_DEM's), which equals the dipole of its pair force at a1 + a2 (laws.py), or
    # "dipole" -sym(r (x) f)/A of the pair force at the centre distance r. Contacts: dipole.
    lubrication_stress: Literal["dipole", "stresslet"] = "stresslet"
    # lubrication_distance: where a non-contact pair's lubrication geometry is taken.
    # "radii_sum": at a1 + a2, J&O's at-contact tensors as LF_DEM uses them (the strain
    # drive G~:E, H~:E at a1 + a2 and the lever arms a_k acting on non-affine velocities);
    # "centre": at r, the form invariant under rigid motion of the pair at every gap, so
    # the affine drive is that of the relative velocity gamma_dot r E.n.
    lubrication_distance: Literal["centre", "radii_sum"] = "radii_sum"

    #: The values of results stored before these fields existed (Params.KEY_NEUTRAL).
    KEY_NEUTRAL: ClassVar[dict[str, object]] = {
        "lubrication_stress": "dipole",
        "lubrication_distance": "centre",
    }

    def validate(self) -> None:
        """Check every field; messages name the parameter and its allowed range."""
        if isinstance(self.n_particles, bool) or not isinstance(self.n_particles, int):
            raise ParameterError(f"n_particles={self.n_particles!r} must be an integer")
        if self.n_particles < 2:
            raise ParameterError(f"n_particles={self.n_particles} must be at least 2")
        require_range("phi", self.phi, 0.0, 0.9, lo_open=True, hi_open=True)
        require_choice("control", self.control, ("stress", "rate"))
        require_positive("sigma", self.sigma)
        require_positive("shear_rate", self.shear_rate)
        require_range("mu_f", self.mu_f, 0.0, None)
        require_positive("lambda_repulsion", self.lambda_repulsion)
        if self.kn is not None:
            require_positive("kn", self.kn)
        require_range("kt_ratio", self.kt_ratio, 0.0, None)
        require_positive("contact_relaxation_time", self.contact_relaxation_time)
        require_range("lub_max_gap", self.lub_max_gap, 0.0, 1.0, lo_open=True)
        require_range("lub_regularization", self.lub_regularization, 0.0, 0.1, lo_open=True)
        require_choice("lubrication", self.lubrication, ("tangential", "normal"))
        require_range("disp_max", self.disp_max, 0.0, 0.05, lo_open=True)
        require_range("skin", self.skin, 0.05, 5.0)
        require_range("equilibration_strain", self.equilibration_strain, 0.0, None)
        if self.n_snapshots < 0:
            raise ParameterError(f"n_snapshots={self.n_snapshots} must be >= 0")
        require_positive("snapshot_strain_interval", self.snapshot_strain_interval)
        if self.total_strain <= 0:
            raise ParameterError(
                f"equilibration_strain=0 with n_snapshots={self.n_snapshots}: the run spans "
                "no strain (no rheology, no sheared frame); give a positive equilibration_strain"
            )
        if self.record_interval < 1:
            raise ParameterError(f"record_interval={self.record_interval} must be >= 1")
        require_positive("max_overlap", self.max_overlap)
        require_choice("solver", self.solver, ("auto", *BACKENDS))
        require_choice("integrator", self.integrator, ("euler", "predictor_corrector"))
        require_choice("springs", self.springs, ("explicit", "implicit"))
        require_positive("checkpoint_interval", self.checkpoint_interval)
        require_choice("lubrication_stress", self.lubrication_stress, ("dipole", "stresslet"))
        require_choice("lubrication_distance", self.lubrication_distance, ("centre", "radii_sum"))

    @property
    def stress_controlled(self) -> bool:
        """True when the shear stress is imposed."""
        return self.control == "stress"

    def resolved_kn(self) -> float:
        """k_n [F0/a]: the user's value, or :func:`automatic_kn` of ``sigma``."""
        if self.kn is not None:
            return float(self.kn)
        return automatic_kn(self.sigma)

    @property
    def total_strain(self) -> float:
        """Equilibration plus the strain spanned by the snapshots."""
        return self.equilibration_strain + max(self.n_snapshots - 1, 0) * (
            self.snapshot_strain_interval
        )
