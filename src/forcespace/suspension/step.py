"""One time step of the stress- or rate-controlled simulator (METHODS.md 2.2, 2.8).

A step is :func:`evaluate` (forces and velocities at the current state: the two
solves U_H, U_RC with one factorization, the shear rate from the stress condition)
followed by :func:`advance` (explicit Euler update of positions, Lees-Edwards offset
and tangential springs, and the Verlet-list check). The state is a frozen value;
:class:`Engine` only caches the pattern and the symbolic factorization of the
current pair list.

Contact springs (``springs``): "explicit" evaluates the spring forces at the start
of the step (LF_DEM). Their stiffness then bounds the step: a contact's normal and
tangential modes relax at rates k abar / X_c and k_t abar / A_c (X_c, A_c the contact
dashpot's coefficients), and explicit Euler needs dt below about twice their inverse,
so the adaptive step settles at that bound whatever disp_max is (measured:
benchmarks/timestep_convergence.py). "implicit" takes the springs linearly implicit
(backward Euler on their linearization): with dt_s the step size,

    F_spring(x + U dt_s) ~ F_spring(x) - dt_s K U,
    K: k_n abar on the squeeze mode, k_t abar on the slip mode of sticking contacts,

so (R + dt_s K) U = F(x): K dt_s is added to the contact pairs' X and A and the whole
stress-controlled solve, the rate and the stresses go through unchanged (the spring
increment is counted with the contact's resistive force). dt_s is the previous step's
disp_max / v_max (the state's ``dt_last``); the step taken is min(dt_s, disp_max /
v_max), so the matrix never assumes a shorter step than the one taken. Both schemes
are first order and agree as dt -> 0.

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

from forcespace.errors import ConvergenceError, ParameterError
from forcespace.geometry.lees_edwards import advance_offset, remap_image_shifts, sheared_box_cell
from forcespace.geometry.neighbors import neighbor_pairs
from forcespace.suspension import kernels
from forcespace.suspension.kernels import PairForm, PairLaw, PairTerms
from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.resistance import CholeskySolver, Pattern, assemble
from forcespace.suspension.snapshot import ContactState
from forcespace.units import SIGMA0

# ContactState.NONE as a plain int: numpy compares an int8 array with it 6x faster
# than with the IntEnum member (8 us per comparison at E ~ 600)
_NO_CONTACT = int(ContactState.NONE)


@dataclasses.dataclass(frozen=True)
class Model:
    """The numbers of the force laws and of the control, in code units."""

    kn: float
    kt: float
    mu_f: float
    t_c: float
    delta: float
    gap_max: float
    debye: float
    tangential: bool
    sigma_code: float  # imposed sigma_xy [F0/a^2] (nan in rate control)
    shear_rate: float  # imposed rate (nan in stress control)
    disp_max: float
    skin: float
    implicit_springs: bool = False
    stresslet: bool = False  # lubrication_stress == "stresslet"
    radii_sum: bool = False  # lubrication_distance == "radii_sum"

    @classmethod
    def from_params(cls, p: SuspensionParams) -> Model:
        """Model of a parameter set (k_n resolved, sigma converted to F0/a^2)."""
        kn = p.resolved_kn()
        return cls(
            kn=kn,
            kt=p.kt_ratio * kn,
            mu_f=p.mu_f,
            t_c=p.contact_relaxation_time,
            delta=p.lub_regularization,
            gap_max=p.lub_max_gap,
            debye=p.lambda_repulsion,
            tangential=p.lubrication == "tangential",
            sigma_code=p.sigma * SIGMA0 if p.stress_controlled else math.nan,
            shear_rate=math.nan if p.stress_controlled else float(p.shear_rate),
            disp_max=p.disp_max,
            skin=p.skin,
            implicit_springs=p.springs == "implicit",
            stresslet=p.lubrication_stress == "stresslet",
            radii_sum=p.lubrication_distance == "radii_sum",
        )

    def pair_law(self) -> PairLaw:
        """The force-law constants the compiled kernels read."""
        return PairLaw(
            self.kn, self.kt, self.mu_f, self.t_c, self.delta, self.gap_max, self.debye,
            self.tangential,
        )  # fmt: skip

    def list_cutoff(self, a_max: float) -> float:
        """Verlet-list cutoff: the largest interaction range (1 + gap_max/2)(2 a_max) + skin."""
        return (1.0 + 0.5 * self.gap_max) * 2.0 * a_max + self.skin


@dataclasses.dataclass(frozen=True)
class State:
    """Complete dynamical state (with the Verlet list), enough to continue bit for bit."""

    positions: np.ndarray  # (N, 2) [a], not wrapped between list rebuilds
    radii: np.ndarray  # (N,)
    box: tuple[float, float]  # (L_x, L_y)
    le_offset: float  # in [0, L_x)
    time: float
    strain: float
    step: int
    pair_i: np.ndarray  # (E,) int64
    pair_j: np.ndarray  # (E,) int64
    shift: np.ndarray  # (E, 2) int64
    xi_t: np.ndarray  # (E, 2) tangential stretch [a]
    contact_state: np.ndarray  # (E,) int8 ContactState
    disp_na: np.ndarray  # (N, 2) non-affine displacement since the last rebuild [a]
    strain_rebuild: float  # strain at the last rebuild
    dt_last: float = 0.0  # disp_max / v_max of the last step (implicit springs' dt_s)

    @property
    def cell_matrix(self) -> np.ndarray:
        """(2, 2) cell with columns a1, a2 (Lees-Edwards, geometry.lees_edwards)."""
        return sheared_box_cell(self.box[0], self.box[1], self.le_offset).matrix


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
    stress: dict  # part -> (xx, xy, yy) [F0/a^2]
    residual: float  # max |R U - F| / max |F|
    max_overlap: float  # largest -h [a]
    # sigma_H: the rate-proportional stress at unit rate, solvent included (xx, xy, yy)
    # [F0/a^2]; its xy part over SIGMA0 is the hydrodynamic relative viscosity
    stress_unit_rate: np.ndarray


def build_pairs(
    positions: np.ndarray, radii: np.ndarray, box: tuple[float, float], offset: float, model: Model
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Wrap positions into the centred cell and build the Verlet list.

    Returns (wrapped positions, i, j, shift) with pairs closer than their own range
    (1 + gap_max/2)(a_i + a_j) + skin.
    """
    cell = sheared_box_cell(box[0], box[1], offset)
    wrapped, _ = cell.wrap_with_shift(positions, centred=True)
    r_cut = model.list_cutoff(float(radii.max()))
    if r_cut >= cell.inscribed_radius:  # no self-images, one image per pair
        raise ParameterError(
            f"cell (L_x={box[0]:.3g}, L_y={box[1]:.3g}) too small for the interaction range "
            f"{r_cut:.3g}: increase n_particles"
        )
    nl = neighbor_pairs(wrapped, cell, r_cut)
    dist = nl.distance
    keep = dist < (1.0 + 0.5 * model.gap_max) * (radii[nl.i] + radii[nl.j]) + model.skin
    return (
        np.ascontiguousarray(wrapped),
        np.ascontiguousarray(nl.i[keep]),
        np.ascontiguousarray(nl.j[keep]),
        np.ascontiguousarray(nl.shift[keep]),
    )


def initial_state(
    positions: np.ndarray, radii: np.ndarray, box: tuple[float, float], model: Model
) -> State:
    """A state at rest (t = 0, strain 0, offset 0) with a fresh Verlet list."""
    pos, pi, pj, sh = build_pairs(positions, radii, box, 0.0, model)
    e = pi.shape[0]
    return State(
        positions=pos,
        radii=np.asarray(radii, dtype=np.float64),
        box=(float(box[0]), float(box[1])),
        le_offset=0.0,
        time=0.0,
        strain=0.0,
        step=0,
        pair_i=pi,
        pair_j=pj,
        shift=sh,
        xi_t=np.zeros((e, 2)),
        contact_state=np.zeros(e, dtype=np.int8),
        disp_na=np.zeros_like(pos),
        strain_rebuild=0.0,
    )


def pair_terms(state: State, model: Model) -> PairTerms:
    """Per-pair geometry, resistance coefficients and spring/repulsion forces of ``state``.

    The one call of :func:`forcespace.suspension.kernels.pair_terms` with the model's
    :class:`~forcespace.suspension.kernels.PairLaw`.
    """
    return kernels.pair_terms(
        state.positions, state.radii, state.pair_i, state.pair_j, state.shift,
        state.cell_matrix, state.xi_t, model.pair_law(),
    )  # fmt: skip


class Engine:
    """Caches the resistance pattern and the symbolic factorization of one pair list."""

    def __init__(self, model: Model, solver: str) -> None:
        self.model = model
        self.solver_name = solver
        self._pairs: np.ndarray | None = None
        self.pattern: Pattern | None = None
        self.solver: CholeskySolver | None = None
        self.last_data: np.ndarray | None = None  # R of the last evaluation (lower CSC data)

    def _prepare(self, state: State) -> None:
        if self.pattern is None or state.pair_i is not self._pairs:  # a new Verlet list
            self.pattern = Pattern(state.radii.shape[0], state.pair_i, state.pair_j)
            self.solver = CholeskySolver(self.pattern, self.solver_name)
            self._pairs = state.pair_i

    def evaluate(self, state: State, check_residual: bool = False) -> Evaluation:
        """Forces, velocities and shear rate at ``state`` (METHODS.md 2.8, steps 1-5)."""
        m = self.model
        self._prepare(state)
        pat, solver = self.pattern, self.solver
        lx, ly = state.box
        area = lx * ly
        n = state.radii.shape[0]
        terms = pair_terms(state, m)
        normal, branch, coef, active = terms.normal, terms.branch, terms.coef, terms.active
        f_spring, f_rep, cstate = terms.f_spring, terms.f_rep, terms.contact_state
        dt_s = state.dt_last if m.implicit_springs else 0.0
        if dt_s > 0.0:
            kernels.add_spring_stiffness(
                coef, cstate, state.radii, state.pair_i, state.pair_j, m.kn * dt_s, m.kt * dt_s
            )
        lub = _LubricationChoices(state, m, terms) if m.radii_sum or m.stresslet else None
        if m.radii_sum:
            coef = lub.forms_at_contact(coef)
        form = PairForm(state.pair_i, state.pair_j, state.shift, normal, coef, active)
        data = assemble(state.radii, form, pat.diag_slot, pat.pair_slot, pat.nnz)
        solver.factor(data)
        self.last_data = data  # for benchmarks and checks
        b_h = kernels.affine_rhs(state.positions, state.radii, ly, form)
        drive_f = None
        if m.radii_sum:
            drive_f, drive_t = lub.drive_correction(form)
            b_h = b_h + kernels.gather(n, state.pair_i, state.pair_j, drive_f, drive_t)
        f_rc = kernels.gather(n, state.pair_i, state.pair_j, f_spring + f_rep, terms.tq_spring)
        rhs = np.column_stack((b_h, f_rc))
        sol = solver.solve(rhs)
        u_h = np.ascontiguousarray(sol[:, 0])
        u_rc = np.ascontiguousarray(sol[:, 1])
        fh = kernels.resistive_forces(u_h, 1.0, ly, form).force
        if drive_f is not None:
            fh = fh + drive_f
        frc = kernels.resistive_forces(u_rc, 0.0, ly, form).force
        solvent = 1.0 / (6.0 * math.pi)  # 2 eta0 E_xy at unit rate, F0/a^2
        if m.stresslet:
            s_h, s_rc = lub.stresslet_stresses(form, u_h, u_rc, fh, frc)
        else:
            s_h = kernels.virial(branch, fh, area)
            s_rc = kernels.virial(branch, frc, area)
        s_h[1] += solvent
        s_spring = kernels.virial(branch, f_spring, area)
        s_rep = kernels.virial(branch, f_rep, area)
        s_rc_total = s_rc + s_spring + s_rep
        if math.isnan(m.sigma_code):
            rate = m.shear_rate
        else:
            if not s_h[1] > 0.0:
                raise ConvergenceError(f"rate-proportional shear stress {s_h[1]} is not positive")
            rate = (m.sigma_code - s_rc_total[1]) / s_h[1]
        u = rate * u_h + u_rc
        res = kernels.resistive_forces(u, rate, ly, form)
        f_res, slip = res.force, res.slip
        if drive_f is not None:
            f_res = f_res + rate * drive_f
        contact = cstate != _NO_CONTACT
        f_dash = np.where(contact[:, None], f_res, 0.0)
        f_lub = np.where(contact[:, None], 0.0, f_res)
        s_res = rate * (s_h - np.array([0.0, solvent, 0.0])) + s_rc
        s_dash = kernels.virial(branch, f_dash, area)
        stress = {
            "contact": s_spring + s_dash,
            "repulsion": s_rep,
            "lubrication": s_res - s_dash,
            "solvent": np.array([0.0, rate * solvent, 0.0]),
        }
        uv = u.reshape(n, 3)
        v_na = np.hypot(uv[:, 0] - rate * state.positions[:, 1], uv[:, 1]).max()
        v_slide = np.abs(slip[contact]).max() if contact.any() else 0.0
        v_max = max(v_na, v_slide, abs(rate))
        dt_accuracy = m.disp_max / v_max if v_max > 0.0 else m.disp_max
        dt = min(dt_accuracy, dt_s) if dt_s > 0.0 else dt_accuracy
        residual = 0.0
        if check_residual:
            full = pat.full(data)
            rhs_total = rate * b_h + f_rc
            scale = max(np.abs(rhs_total).max(), 1e-300)
            residual = float(np.abs(full @ u - rhs_total).max() / scale)
        overlap = 0.0
        if contact.any():  # h = xi (a_i + a_j)/2
            h = (
                terms.gap[contact]
                * 0.5
                * (state.radii[state.pair_i[contact]] + state.radii[state.pair_j[contact]])
            )
            overlap = float(max(0.0, -h.min()))
        return Evaluation(
            velocity=u,
            shear_rate=float(rate),
            dt=float(dt),
            dt_accuracy=float(dt_accuracy),
            normal=normal,
            branch=branch,
            gap=terms.gap,
            active=active,
            xi_t=terms.xi_t,
            contact_state=cstate,
            slip=slip,
            f_spring=f_spring,
            f_dashpot=f_dash,
            f_lub=f_lub,
            f_rep=f_rep,
            stress=stress,
            residual=residual,
            max_overlap=overlap,
            stress_unit_rate=s_h,
        )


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
        self.free = terms.active & (terms.contact_state == _NO_CONTACT)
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
        contact = (self.terms.contact_state != _NO_CONTACT)[:, None]
        branch = self.terms.branch
        f_h = kernels.stresslet_forces(u_h - self.u_inf, 1.0, ly, form0, self.radii_sum)
        f_rc = kernels.stresslet_forces(u_rc, 0.0, ly, form0, self.radii_sum)
        s_h = kernels.virial(arm, f_h, area)
        s_h += kernels.virial(branch, np.where(contact, fh, 0.0), area)
        s_rc = kernels.virial(arm, f_rc, area)
        s_rc += kernels.virial(branch, np.where(contact, frc, 0.0), area)
        return s_h, s_rc


def _na_velocity(ev: Evaluation, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(translational velocity (N, 2), its non-affine part U - rate y x) of an evaluation."""
    uv = ev.velocity.reshape(-1, 3)[:, :2]
    na = uv.copy()
    na[:, 0] -= ev.shear_rate * positions[:, 1]
    return uv, na


def _slip_vector(ev: Evaluation) -> np.ndarray:
    """(E, 2) slip velocity v_s t of every pair."""
    return ev.slip[:, None] * np.column_stack((-ev.normal[:, 1], ev.normal[:, 0]))


def _displace(
    state: State,
    dt: float,
    rate: float,
    velocity: np.ndarray,
    na: np.ndarray,
    base: Evaluation,
    slip_vector: np.ndarray,
    model: Model,
    check_list: bool = True,
) -> State:
    """x += velocity dt, xi_t = base.xi_t + slip dt (contacts of ``base``), offset += rate L_y dt.

    With ``check_list`` the Verlet list is rebuilt when 2 max|non-affine displacement|
    + |strain since rebuild| r_cut could exceed the skin (no pair distance changes more).
    """
    pos = state.positions + velocity * dt
    disp_na = state.disp_na + na * dt
    contact = (base.contact_state != _NO_CONTACT)[:, None]
    xi_t = np.where(contact, base.xi_t + slip_vector * dt, 0.0)
    lx, ly = state.box
    offset, wraps = advance_offset(state.le_offset, rate, ly, dt, lx)
    shift = remap_image_shifts(state.shift, wraps) if wraps else state.shift
    strain = state.strain + rate * dt
    new = dataclasses.replace(
        state,
        positions=pos,
        le_offset=offset,
        time=state.time + dt,
        strain=strain,
        step=state.step + 1,
        shift=shift,
        xi_t=xi_t,
        contact_state=base.contact_state,
        disp_na=disp_na,
        dt_last=base.dt_accuracy,
    )
    if not check_list:
        return new
    r_cut = model.list_cutoff(float(state.radii.max()))
    moved = 2.0 * math.sqrt(float((disp_na**2).sum(axis=1).max()))
    moved += abs(strain - state.strain_rebuild) * r_cut
    if moved > model.skin:
        new = rebuild(new, model)
    return new


def advance(state: State, ev: Evaluation, model: Model) -> State:
    """Explicit Euler: x += U dt, xi_t += v_s t dt, offset += rate L_y dt; Verlet check."""
    uv, na = _na_velocity(ev, state.positions)
    return _displace(state, ev.dt, ev.shear_rate, uv, na, ev, _slip_vector(ev), model)


def advance_pc(state: State, ev: Evaluation, engine: Engine) -> State:
    """Predictor-corrector (Heun, LF_DEM's default): Euler to x*, then the mean velocity.

    x_{n+1} = x_n + (U(x_n) + U(x*)) dt/2, likewise the offset (mean rate), the strain
    and the tangential stretch (mean slip); dt from U(x_n). Two factorizations per step.
    """
    model = engine.model
    dt = ev.dt
    uv0, na0 = _na_velocity(ev, state.positions)
    slip0 = _slip_vector(ev)
    pred = _displace(state, dt, ev.shear_rate, uv0, na0, ev, slip0, model, check_list=False)
    ev1 = engine.evaluate(pred)
    uv1, na1 = _na_velocity(ev1, pred.positions)
    rate = 0.5 * (ev.shear_rate + ev1.shear_rate)
    return _displace(
        state, dt, rate, 0.5 * (uv0 + uv1), 0.5 * (na0 + na1), ev,
        0.5 * (slip0 + _slip_vector(ev1)), model,
    )  # fmt: skip


def step_forward(state: State, ev: Evaluation, engine: Engine, integrator: str) -> State:
    """One step of the chosen integrator ('euler' or 'predictor_corrector')."""
    if integrator == "predictor_corrector":
        return advance_pc(state, ev, engine)
    return advance(state, ev, engine.model)


def rebuild(state: State, model: Model) -> State:
    """New Verlet list from wrapped positions; carries xi_t and states of lasting pairs."""
    cell = sheared_box_cell(state.box[0], state.box[1], state.le_offset)
    _, wrap = cell.wrap_with_shift(state.positions, centred=True)
    pos, pi, pj, sh = build_pairs(state.positions, state.radii, state.box, state.le_offset, model)
    xi_t = np.zeros((pi.shape[0], 2))
    cstate = np.zeros(pi.shape[0], dtype=np.int8)
    old = np.flatnonzero(state.contact_state != _NO_CONTACT)
    if old.size:
        oi, oj = state.pair_i[old], state.pair_j[old]
        osh = state.shift[old] + wrap[oj] - wrap[oi]
        lookup = {
            (int(a), int(b), int(c), int(d)): k
            for k, (a, b, c, d) in enumerate(zip(oi, oj, osh[:, 0], osh[:, 1]))
        }
        for k in range(pi.shape[0]):
            hit = lookup.get((int(pi[k]), int(pj[k]), int(sh[k, 0]), int(sh[k, 1])))
            if hit is not None:
                xi_t[k] = state.xi_t[old[hit]]
                cstate[k] = state.contact_state[old[hit]]
    return dataclasses.replace(
        state,
        positions=pos,
        pair_i=pi,
        pair_j=pj,
        shift=sh,
        xi_t=xi_t,
        contact_state=cstate,
        disp_na=np.zeros_like(pos),
        strain_rebuild=state.strain,
    )
