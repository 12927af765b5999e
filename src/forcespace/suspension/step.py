"""One time step of the stress- or rate-controlled simulator (METHODS.md 2.2, 2.8).

The simulator is a set of functions over the frozen
:class:`~forcespace.suspension.state.State`, as jax-md's (init, step):
``sim = simulator(model, solver, integrator)``, then
``state = sim.init(positions, radii, box)``, and per step ``ev = sim.evaluate(state)``
(forces, velocities and stresses at the state, :mod:`forcespace.suspension.forces`,
which the run records) and ``state = sim.step(state, ev)``. A step is :func:`advance`
(explicit Euler update of positions, Lees-Edwards offset and tangential springs, and
the Verlet-list check) or :func:`advance_pc` (Heun). The only thing kept between calls
is the :class:`~forcespace.suspension.forces.Factorization` of the current pair list
(its pattern and symbolic analysis), reused while the Verlet list stays.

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
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from forcespace.geometry.lees_edwards import advance_offset, remap_image_shifts
from forcespace.suspension.forces import Evaluation, Factorization, evaluate
from forcespace.suspension.state import NO_CONTACT, Model, State, initial_state, rebuild


class Simulator(NamedTuple):
    """The simulator's functions over a frozen :class:`State` (module docstring)."""

    init: Callable[[np.ndarray, np.ndarray, tuple[float, float]], State]
    evaluate: Callable[..., Evaluation]  # (state, check_residual=False) -> Evaluation
    step: Callable[[State, Evaluation], State]  # (state, its evaluation) -> next state
    model: Model


def simulator(model: Model, solver: str, integrator: str = "euler") -> Simulator:
    """(init, evaluate, step) for ``model`` with linear-solver back-end ``solver`` and
    ``integrator`` 'euler' (:func:`advance`) or 'predictor_corrector' (:func:`advance_pc`).

    ``evaluate`` reuses the :class:`Factorization` while the Verlet list stays; its
    result depends on the state alone.
    """
    held: list[Factorization] = []

    def init(positions: np.ndarray, radii: np.ndarray, box: tuple[float, float]) -> State:
        return initial_state(positions, radii, box, model)

    def evaluate_state(state: State, check_residual: bool = False) -> Evaluation:
        fact = Factorization.of(state, solver, held[0] if held else None)
        held[:] = [fact]
        return evaluate(state, model, fact, check_residual)

    def step(state: State, ev: Evaluation) -> State:
        if integrator == "predictor_corrector":
            return advance_pc(state, ev, model, evaluate_state)
        return advance(state, ev, model)

    return Simulator(init, evaluate_state, step, model)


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
    contact = (base.contact_state != NO_CONTACT)[:, None]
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


def advance_pc(
    state: State, ev: Evaluation, model: Model, evaluate: Callable[[State], Evaluation]
) -> State:
    """Predictor-corrector (Heun, LF_DEM's default): Euler to x*, then the mean velocity.

    x_{n+1} = x_n + (U(x_n) + U(x*)) dt/2, likewise the offset (mean rate), the strain
    and the tangential stretch (mean slip); dt from U(x_n). Two factorizations per step;
    ``evaluate`` (a :class:`Simulator`'s) gives U(x*).
    """
    dt = ev.dt
    uv0, na0 = _na_velocity(ev, state.positions)
    slip0 = _slip_vector(ev)
    pred = _displace(state, dt, ev.shear_rate, uv0, na0, ev, slip0, model, check_list=False)
    ev1 = evaluate(pred)
    uv1, na1 = _na_velocity(ev1, pred.positions)
    rate = 0.5 * (ev.shear_rate + ev1.shear_rate)
    return _displace(
        state, dt, rate, 0.5 * (uv0 + uv1), 0.5 * (na0 + na1), ev,
        0.5 * (slip0 + _slip_vector(ev1)), model,
    )  # fmt: skip
