"""Forces, velocities and stresses at one state (METHODS.md 2.2, 2.7, 2.8).

:func:`evaluate` is four parts, each a function of frozen values:
:func:`assemble_system` (R_FU and the right-hand sides b_H, F_RC: a
:class:`LinearSystem`), :func:`solve_system` (the two solves U_H, U_RC with one
factorization: a :class:`Solution`), :func:`shear_rate` (from the stress condition,
on the :class:`StressSplit` sigma = rate sigma_H + sigma_RC) and :func:`stress_parts`
(the :class:`StressParts` contact, repulsion, lubrication, solvent). The
:class:`Factorization` (R's pattern and symbolic analysis for one Verlet list) is the
one thing a caller keeps between evaluations (:func:`forcespace.suspension.step.simulator`).

Stress control (Mari et al. 2015): with R U_H = b_H (unit rate, affine drive) and
R U_RC = F_spring + F_rep, the stress splits as sigma = rate sigma_H + sigma_RC and

    rate = (sigma_target - sigma_RC,xy) / sigma_H,xy,

so the imposed sigma_xy holds at every step. Stresses are tension positive
(METHODS.md 00, decision 5): the virial -(1/A) sum sym(r (x) f_{i->j}) of every pair
force plus the solvent 2 eta0 E (= rate/(6 pi) in F0/a^2).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from forcespace.errors import ConvergenceError
from forcespace.suspension import kernels
from forcespace.suspension.kernels import PairForm, PairTerms
from forcespace.suspension.resistance import CholeskySolver, Pattern, assemble
from forcespace.suspension.state import NO_CONTACT, Model, State, pair_terms

#: 2 eta0 E-hat_xy: the solvent's shear stress at unit rate [F0/a^2]
_SOLVENT = 1.0 / (6.0 * math.pi)


@dataclasses.dataclass(frozen=True)
class StressParts:
    """The stress of one evaluated state by part (LF_DEM's StressComponent, METHODS.md 2.7).

    Each is (xx, xy, yy) [F0/a^2], tension positive, the virial -(1/A) sum sym(r (x) f):

        contact     = sigma_spring + sigma_dashpot  (the contact pairs' forces),
        repulsion   = sigma_rep,
        lubrication = rate (sigma_H - 2 eta0 E-hat) + sigma_RC,res - sigma_dashpot,
        solvent     = 2 eta0 E = (0, rate/(6 pi), 0),

    with sigma_H, sigma_RC,res of :class:`StressSplit`; with ``lubrication_stress =
    "stresslet"`` the free pairs' part is J&O's stresslet instead of the dipole at r.
    """

    contact: np.ndarray
    repulsion: np.ndarray
    lubrication: np.ndarray
    solvent: np.ndarray

    def as_array(self) -> np.ndarray:
        """(4, 3) stresses in field order (``rheology.STRESS_PARTS``)."""
        return np.array([self.contact, self.repulsion, self.lubrication, self.solvent])

    @property
    def total(self) -> np.ndarray:
        """(3,) sigma = contact + repulsion + lubrication + solvent, summed in that order."""
        return self.contact + self.repulsion + self.lubrication + self.solvent


@dataclasses.dataclass(frozen=True)
class LinearSystem:
    """R U = b at one state (METHODS.md 2.2; 2.8 steps 1-2), before the factorization.

    R_FU U_H = b_H = R_FE:E-hat + R_FU U-hat_inf at unit rate and R_FU U_RC = F_RC =
    F_spring + F_rep; with implicit springs R holds K dt_s on the contacts
    (:mod:`forcespace.suspension.step`), with ``lubrication_distance = "radii_sum"``
    the free pairs' forms at a1 + a2 and b_H their drive correction
    (:class:`_LubricationChoices`).
    """

    pattern: Pattern
    matrix: np.ndarray  # R_FU as the lower-CSC data of ``pattern``
    terms: PairTerms  # pair geometry, forms and forces R is built from
    form: PairForm  # what the resistive kernels read (coef as in ``matrix``)
    b_h: np.ndarray  # (3N,) forces and torques of the drive at unit rate
    f_rc: np.ndarray  # (3N,) spring + repulsion forces and spring torques [F0, F0 a]
    drive: np.ndarray | None  # (E, 2) radii_sum drive correction per unit rate (None: centre)
    dt_s: float  # the step the implicit springs assume (0: explicit springs)
    lub: _LubricationChoices | None  # the LF_DEM lubrication choices (None: neither)


@dataclasses.dataclass(frozen=True)
class Solution:
    """U_H = R^-1 b_H and U_RC = R^-1 F_RC, one factorization (METHODS.md 2.8 steps 1-2)."""

    u_h: np.ndarray  # (3N,) velocities at unit rate [a]
    u_rc: np.ndarray  # (3N,) rate-independent velocities [gamma_dot0 a]
    f_h: np.ndarray  # (E, 2) resistive pair forces of U_H at unit rate, drive included
    f_rc: np.ndarray  # (E, 2) resistive pair forces of U_RC [F0]


@dataclasses.dataclass(frozen=True)
class StressSplit:
    """sigma = rate sigma_H + sigma_RC (METHODS.md 2.8 step 3), each (xx, xy, yy) [F0/a^2].

    sigma_H: the resistive stress of U_H at unit rate plus the solvent 2 eta0 E-hat =
    (0, 1/(6 pi), 0); its xy part over SIGMA0 is the hydrodynamic relative viscosity.
    sigma_RC = sigma_RC,res + sigma_spring + sigma_rep, the first from U_RC's resistive
    forces.
    """

    unit_rate: np.ndarray  # sigma_H, solvent included
    resistive: np.ndarray  # sigma_RC,res
    spring: np.ndarray  # sigma_spring
    repulsion: np.ndarray  # sigma_rep

    @property
    def rate_independent(self) -> np.ndarray:
        """sigma_RC = (sigma_RC,res + sigma_spring) + sigma_rep."""
        return self.resistive + self.spring + self.repulsion


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """Everything computed at one state: velocities, rate, forces and stresses."""

    velocity: np.ndarray  # (3N,) (U_x, U_y, Omega) per particle
    shear_rate: float
    dt: float  # the step to take
    dt_accuracy: float  # disp_max / v_max
    normal: np.ndarray
    branch: np.ndarray
    gap: np.ndarray
    active: np.ndarray
    xi_t: np.ndarray  # stretch after the contact update of this step
    contact_state: np.ndarray
    slip: np.ndarray  # (E,) slip velocity v_s
    f_spring: np.ndarray  # (E, 2) by i on j (contact pairs only)
    f_dashpot: np.ndarray  # (E, 2) resistive force of contact pairs
    f_lub: np.ndarray  # (E, 2) resistive force of non-contact pairs
    f_rep: np.ndarray  # (E, 2)
    stress: StressParts  # [F0/a^2]
    residual: float  # max |R U - F| / max |F|
    max_overlap: float  # largest -h [a]
    # sigma_H: the rate-proportional stress at unit rate, solvent included (xx, xy, yy)
    # [F0/a^2]; its xy part over SIGMA0 is the hydrodynamic relative viscosity
    stress_unit_rate: np.ndarray
    system: LinearSystem  # R and the right-hand sides this evaluation solved


def assemble_system(state: State, model: Model, pattern: Pattern) -> LinearSystem:
    """R_FU, b_H and F_RC at ``state`` (METHODS.md 2.2; 2.8 steps 1-2).

    Implicit springs add K dt_s (dt_s = ``state.dt_last``) to the contacts' X and A
    before R is assembled (:mod:`forcespace.suspension.step`).
    """
    m = model
    n = state.radii.shape[0]
    terms = pair_terms(state, m)
    coef = terms.coef
    dt_s = state.dt_last if m.implicit_springs else 0.0
    if dt_s > 0.0:
        kernels.add_spring_stiffness(
            coef, terms.contact_state, state.radii, state.pair_i, state.pair_j, m.kn * dt_s,
            m.kt * dt_s,
        )  # fmt: skip
    lub = _LubricationChoices(state, m, terms) if m.radii_sum or m.stresslet else None
    if lub is not None and m.radii_sum:
        coef = lub.forms_at_contact(coef)
    form = PairForm(state.pair_i, state.pair_j, state.shift, terms.normal, coef, terms.active)
    data = assemble(state.radii, form, pattern.diag_slot, pattern.pair_slot, pattern.nnz)
    b_h = kernels.affine_rhs(state.positions, state.radii, state.box[1], form)
    drive = None
    if lub is not None and m.radii_sum:
        drive, drive_t = lub.drive_correction(form)
        b_h = b_h + kernels.gather(n, state.pair_i, state.pair_j, drive, drive_t)
    f_rc = kernels.gather(
        n, state.pair_i, state.pair_j, terms.f_spring + terms.f_rep, terms.tq_spring
    )
    return LinearSystem(pattern, data, terms, form, b_h, f_rc, drive, dt_s, lub)


def solve_system(state: State, system: LinearSystem, solver: CholeskySolver) -> Solution:
    """Factor R once, solve for U_H and U_RC together, and their resistive pair forces."""
    solver.factor(system.matrix)
    sol = solver.solve(np.column_stack((system.b_h, system.f_rc)))
    u_h = np.ascontiguousarray(sol[:, 0])
    u_rc = np.ascontiguousarray(sol[:, 1])
    ly = state.box[1]
    f_h = kernels.resistive_forces(u_h, 1.0, ly, system.form).force
    if system.drive is not None:
        f_h = f_h + system.drive
    f_rc = kernels.resistive_forces(u_rc, 0.0, ly, system.form).force
    return Solution(u_h, u_rc, f_h, f_rc)


def split_stress(state: State, system: LinearSystem, solution: Solution) -> StressSplit:
    """sigma_H and the parts of sigma_RC (METHODS.md 2.8 step 3): pair-force dipoles at r,
    or J&O's stresslets for the free pairs with ``lubrication_stress = "stresslet"``."""
    area = state.box[0] * state.box[1]
    branch = system.terms.branch
    if system.lub is not None and system.lub.model.stresslet:
        s_h, s_res = system.lub.stresslet_stresses(
            system.form, solution.u_h, solution.u_rc, solution.f_h, solution.f_rc
        )
    else:
        s_h = kernels.virial(branch, solution.f_h, area)
        s_res = kernels.virial(branch, solution.f_rc, area)
    s_h[1] += _SOLVENT
    s_spring = kernels.virial(branch, system.terms.f_spring, area)
    s_rep = kernels.virial(branch, system.terms.f_rep, area)
    return StressSplit(s_h, s_res, s_spring, s_rep)


def shear_rate(split: StressSplit, model: Model) -> float:
    """rate = (sigma_target - sigma_RC,xy) / sigma_H,xy (METHODS.md 2.8 step 4), so the
    imposed sigma_xy holds at every step; the imposed rate in rate control."""
    if math.isnan(model.sigma_code):
        return model.shear_rate
    s_h = split.unit_rate
    if not s_h[1] > 0.0:
        raise ConvergenceError(f"rate-proportional shear stress {s_h[1]} is not positive")
    return (model.sigma_code - split.rate_independent[1]) / s_h[1]


def stress_parts(
    state: State, system: LinearSystem, split: StressSplit, rate: float, f_dashpot: np.ndarray
) -> StressParts:
    """The :class:`StressParts` at ``rate``: sigma = rate sigma_H + sigma_RC by part."""
    area = state.box[0] * state.box[1]
    s_res = rate * (split.unit_rate - np.array([0.0, _SOLVENT, 0.0])) + split.resistive
    s_dash = kernels.virial(system.terms.branch, f_dashpot, area)
    return StressParts(
        contact=split.spring + s_dash,
        repulsion=split.repulsion,
        lubrication=s_res - s_dash,
        solvent=np.array([0.0, rate * _SOLVENT, 0.0]),
    )


def _time_step(
    state: State, model: Model, u: np.ndarray, rate: float, slip: np.ndarray,
    contact: np.ndarray, dt_s: float,
) -> tuple[float, float]:  # fmt: skip
    """(dt, dt_accuracy): dt_accuracy = disp_max / max(|U - rate y x|, |v_s|, |rate|), and
    dt = min(dt_accuracy, dt_s) with implicit springs (the matrix's step bounds it)."""
    uv = u.reshape(-1, 3)
    v_na = np.hypot(uv[:, 0] - rate * state.positions[:, 1], uv[:, 1]).max()
    v_slide = np.abs(slip[contact]).max() if contact.any() else 0.0
    v_max = max(v_na, v_slide, abs(rate))
    dt_accuracy = model.disp_max / v_max if v_max > 0.0 else model.disp_max
    dt = min(dt_accuracy, dt_s) if dt_s > 0.0 else dt_accuracy
    return float(dt), float(dt_accuracy)


def _residual(system: LinearSystem, u: np.ndarray, rate: float) -> float:
    """max |R U - F| / max |F| with F = rate b_H + F_RC."""
    full = system.pattern.full(system.matrix)
    rhs_total = rate * system.b_h + system.f_rc
    scale = max(np.abs(rhs_total).max(), 1e-300)
    return float(np.abs(full @ u - rhs_total).max() / scale)


def _max_overlap(state: State, gap: np.ndarray, contact: np.ndarray) -> float:
    """Largest overlap -h [a] of the contacts, h = xi (a_i + a_j)/2 (0 without contacts)."""
    if not contact.any():
        return 0.0
    radii = state.radii
    h = gap[contact] * 0.5 * (radii[state.pair_i[contact]] + radii[state.pair_j[contact]])
    return float(max(0.0, -h.min()))


def evaluate(
    state: State, model: Model, factorization: Factorization, check_residual: bool = False
) -> Evaluation:
    """Forces, velocities and shear rate at ``state`` (METHODS.md 2.8, steps 1-5).

    Assembly, solve, shear rate, then U = rate U_H + U_RC and its resistive forces,
    split into the contacts' dashpot and the free pairs' lubrication.
    ``factorization`` must belong to ``state``'s Verlet list.
    """
    system = assemble_system(state, model, factorization.pattern)
    solution = solve_system(state, system, factorization.solver)
    split = split_stress(state, system, solution)
    rate = shear_rate(split, model)
    u = rate * solution.u_h + solution.u_rc
    res = kernels.resistive_forces(u, rate, state.box[1], system.form)
    f_res = res.force
    if system.drive is not None:
        f_res = f_res + rate * system.drive
    terms = system.terms
    contact = terms.contact_state != NO_CONTACT
    f_dash = np.where(contact[:, None], f_res, 0.0)
    dt, dt_accuracy = _time_step(state, model, u, rate, res.slip, contact, system.dt_s)
    return Evaluation(
        velocity=u,
        shear_rate=float(rate),
        dt=dt,
        dt_accuracy=dt_accuracy,
        normal=terms.normal,
        branch=terms.branch,
        gap=terms.gap,
        active=terms.active,
        xi_t=terms.xi_t,
        contact_state=terms.contact_state,
        slip=res.slip,
        f_spring=terms.f_spring,
        f_dashpot=f_dash,
        f_lub=np.where(contact[:, None], 0.0, f_res),
        f_rep=terms.f_rep,
        stress=stress_parts(state, system, split, rate, f_dash),
        residual=_residual(system, u, rate) if check_residual else 0.0,
        max_overlap=_max_overlap(state, terms.gap, contact),
        stress_unit_rate=split.unit_rate,
        system=system,
    )


@dataclasses.dataclass(frozen=True)
class Factorization:
    """R's sparsity pattern for one Verlet list and the solver holding its symbolic analysis.

    The solver's numeric factor is that of the last :func:`solve_system` it served.
    """

    pair_i: np.ndarray  # the list's pair_i array: the same object while the list stays
    pattern: Pattern
    solver: CholeskySolver

    @classmethod
    def of(cls, state: State, backend: str, previous: Factorization | None = None) -> Factorization:
        """``previous`` while ``state`` keeps its Verlet list, else a new pattern and solver."""
        if previous is not None and state.pair_i is previous.pair_i:
            return previous
        pattern = Pattern(state.radii.shape[0], state.pair_i, state.pair_j)
        return cls(state.pair_i, pattern, CholeskySolver(pattern, backend))


class _LubricationChoices:
    """LF_DEM's two lubrication choices for the non-contact pairs of one evaluation.

    ``lubrication_distance = "radii_sum"``: the free pairs' forms are taken at a1 + a2
    (:func:`kernels.contact_distance_forms`) and act on non-affine velocities, and their
    strain drive is J&O's G~:E, H~:E at a1 + a2. In the absolute velocities that R acts on,
    this adds to each free pair's force, at unit rate,

        drive = F_strain(form at a1 + a2, d = a1 + a2) - F_res(U_inf-hat),

    the J&O drive minus what the form does to the imposed flow (both are zero for
    contacts, whose dashpot keeps the actual relative velocity). With the centre-distance
    form the two terms cancel exactly (the form vanishes on the affine rotation and its
    strain drive is F_res(U_inf-hat)), which is why the default needs no correction.

    ``lubrication_stress = "stresslet"``: a free pair's stress is J&O's stresslet,
    -(1/A) sym((a1 + a2) n (x) f^JO) (:func:`kernels.stresslet_forces`); contacts keep
    the dipole of their dashpot force at r.
    """

    def __init__(self, state: State, model: Model, terms: PairTerms) -> None:
        self.state = state
        self.model = model
        self.terms = terms
        self.free = terms.active & (terms.contact_state == NO_CONTACT)
        self.radii_sum = state.radii[state.pair_i] + state.radii[state.pair_j]
        self.u_inf = kernels.unit_affine_velocity(state.positions, state.radii)

    def forms_at_contact(self, coef: np.ndarray) -> np.ndarray:
        """``coef`` with the free pairs' forms at a1 + a2."""
        st, m = self.state, self.model
        return kernels.contact_distance_forms(
            coef, self.terms.gap, st.radii, st.pair_i, st.pair_j, self.free, m.delta,
            m.tangential,
        )  # fmt: skip

    def drive_correction(self, form: PairForm) -> tuple[np.ndarray, np.ndarray]:
        """(force (E, 2) by i on j, torques (E, 2)) to add per unit rate (class docstring)."""
        free_form = form._replace(active=self.free)
        ly = self.state.box[1]
        aff = kernels.resistive_forces(self.u_inf, 1.0, ly, free_form)
        drive_f, drive_t = kernels.strain_drive(form.coef, form.normal, self.radii_sum, self.free)
        return drive_f - aff.force, drive_t - aff.torque

    def stresslet_stresses(
        self, form: PairForm, u_h: np.ndarray, u_rc: np.ndarray, fh: np.ndarray, frc: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(sigma_H at unit rate without the solvent, sigma_RC) with J&O stresslets (F0/a^2)."""
        st = self.state
        lx, ly = st.box
        area = lx * ly
        coef0 = form.coef if self.model.radii_sum else self.forms_at_contact(form.coef)
        form0 = form._replace(coef=coef0, active=self.free)
        arm = self.terms.normal * self.radii_sum[:, None]
        contact = (self.terms.contact_state != NO_CONTACT)[:, None]
        branch = self.terms.branch
        f_h = kernels.stresslet_forces(u_h - self.u_inf, 1.0, ly, form0, self.radii_sum)
        f_rc = kernels.stresslet_forces(u_rc, 0.0, ly, form0, self.radii_sum)
        s_h = kernels.virial(arm, f_h, area)
        s_h += kernels.virial(branch, np.where(contact, fh, 0.0), area)
        s_rc = kernels.virial(arm, f_rc, area)
        s_rc += kernels.virial(branch, np.where(contact, frc, 0.0), area)
        return s_h, s_rc
