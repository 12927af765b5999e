"""One step: analytic limits (isolated sphere, squeeze pair), stress control, balance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcespace.suspension.params import SuspensionParams
from forcespace.suspension.resistance import CholeskySolver
from forcespace.suspension.rheology import make_snapshot
from forcespace.suspension.state import Model, initial_state, pair_terms
from forcespace.suspension.step import advance, simulator
from forcespace.units import SIGMA0


def _two(gap_x, box=40.0, **kw):
    p = SuspensionParams(n_particles=2, phi=0.1, **kw)
    m = Model.from_params(p)
    x = np.array([[-0.5 * gap_x, 0.3], [0.5 * gap_x, 0.3]])
    r = np.array([1.0, 1.0])
    return initial_state(x, r, (box, box), m), m


def test_isolated_sphere_moves_with_the_flow():
    """Far apart: U = U_inf(y) = (rate y, 0), Omega = -rate/2, no force; eta_r = 1."""
    state, m = _two(20.0, sigma=10.0)
    assert state.pair_i.size == 0
    ev = simulator(m, "qdldl").evaluate(state)
    assert ev.shear_rate == pytest.approx(10.0, rel=1e-12)  # solvent only: eta_r = 1
    u = ev.velocity.reshape(2, 3)
    assert np.allclose(u[:, 0], ev.shear_rate * state.positions[:, 1], rtol=1e-12)
    assert np.allclose(u[:, 1], 0.0, atol=1e-12)
    assert np.allclose(u[:, 2], -0.5 * ev.shear_rate, rtol=1e-12)
    snap = make_snapshot(state, ev, 10.0)
    assert np.abs(snap.drag_force).max() < 1e-12 and np.abs(snap.drag_torque).max() < 1e-12


def test_two_spheres_pushed_together_follow_reynolds():
    """Force F pushing two unit disks together: approach speed F/(1/2 + 1/(4(xi+delta)))."""

    for xi in (0.005, 0.05, 0.2):
        state, m = _two(2.0 + xi, control="rate", shear_rate=1.0)
        system = simulator(m, "qdldl").evaluate(state).system  # R at this geometry
        solver = CholeskySolver(system.pattern, "qdldl")
        solver.factor(system.matrix)
        f = 0.37
        rhs = np.zeros(6)
        rhs[0], rhs[3] = f, -f  # push 1 along +x, 2 along -x
        u = solver.solve(rhs)
        approach = u[0] - u[3]
        expected = f / (0.5 + 1.0 / (4.0 * (xi + m.delta)))
        assert approach == pytest.approx(expected, rel=1e-10)
        # and the lubrication force on the pair matches the same law
        terms = pair_terms(state, m)
        assert terms.coef[0, 0] == pytest.approx(0.25 / (xi + m.delta), rel=1e-12)


def test_stress_control_residual_and_balance(dense_state):
    """sigma_xy = target and R U = F to solver precision at every step; snapshot balance."""
    state, m, p = dense_state
    sim = simulator(m, "qdldl")
    worst_err = worst_res = 0.0
    for _ in range(200):
        ev = sim.evaluate(state, check_residual=True)
        total = ev.stress.total[1]
        worst_err = max(worst_err, abs(total - m.sigma_code) / m.sigma_code)
        worst_res = max(worst_res, ev.residual)
        before, state = state, advance(state, ev, m)
    assert worst_err < 1e-12
    assert worst_res < 1e-10
    assert (ev.contact_state != 0).sum() > 0  # contacts did form
    snap = make_snapshot(before, ev, p.sigma)
    net = snap.drag_force.copy()
    np.add.at(net, snap.pair_i, -snap.pair_force)
    np.add.at(net, snap.pair_j, snap.pair_force)
    scale = np.abs(snap.pair_force).max()
    assert np.abs(net).max() < 1e-9 * scale
    # snapshot geometry: branch vectors from positions + shifts reproduce the gaps
    dist = np.linalg.norm(snap.branch_vectors, axis=1)
    xi = 2 * dist / (snap.radii[snap.pair_i] + snap.radii[snap.pair_j]) - 2
    assert np.allclose(xi, snap.gap, atol=1e-10)
    assert np.all(snap.positions[:, 1] >= -snap.box_size[1] / 2 - 1e-12)
    assert np.all(snap.positions[:, 1] < snap.box_size[1] / 2 + 1e-12)


def test_rate_control_is_linear_in_rate():
    """Without contacts or repulsion at rest, the hydrodynamic stress is proportional to rate."""
    from .conftest import make_state

    s1, m1, _ = make_state(
        n=40, phi=0.5, seed=2, control="rate", shear_rate=1.0, lambda_repulsion=1e-6
    )
    s2, m2, _ = make_state(
        n=40, phi=0.5, seed=2, control="rate", shear_rate=3.0, lambda_repulsion=1e-6
    )
    e1 = simulator(m1, "qdldl").evaluate(s1)
    e2 = simulator(m2, "qdldl").evaluate(s2)
    h1 = e1.stress.lubrication[1] + e1.stress.solvent[1]
    h2 = e2.stress.lubrication[1] + e2.stress.solvent[1]
    assert h2 == pytest.approx(3.0 * h1, rel=1e-9)
    assert h1 > 1.0 / (6 * math.pi)  # lubrication adds to the solvent viscosity
    assert SIGMA0 == pytest.approx(1 / (6 * math.pi))


def test_lees_edwards_images_see_the_affine_flow(dense_state):
    """With U = U_inf everywhere, every pair (across the LE boundary too) sees the
    relative velocity rate * r_y x: the image velocity shift is applied once, with its sign."""
    from forcespace.suspension import kernels

    state, m, _ = dense_state
    rate = 0.7
    n = state.radii.shape[0]
    u = np.zeros((n, 3))
    u[:, 0] = rate * state.positions[:, 1]
    u[:, 2] = -0.5 * rate
    u = u.ravel()
    terms = pair_terms(state, m)
    normal, branch, active, coef = terms.normal, terms.branch, terms.active, terms.coef
    form = kernels.PairForm(state.pair_i, state.pair_j, state.shift, normal, coef, active)
    f = kernels.resistive_forces(u, rate, state.box[1], form).force
    assert (state.shift[active, 1] != 0).any()  # some pairs cross the boundary
    for k in np.flatnonzero(active):
        local = np.array([0.0, 0.0, -0.5 * rate, rate * branch[k, 1], 0.0, -0.5 * rate])
        one = kernels.PairForm(
            np.array([0]),
            np.array([1]),
            np.zeros((1, 2), dtype=np.int64),
            normal[k : k + 1],
            coef[k : k + 1],
            np.array([True]),
        )
        fk = kernels.resistive_forces(local, 0.0, 1.0, one).force
        assert np.allclose(f[k], fk[0], rtol=1e-10, atol=1e-12)


def test_implicit_springs_relax_an_overlap_monotonically():
    """Two overlapping frictionless unit disks, no flow to speak of, a step 10x the
    explicit stability limit: with linearly implicit springs the approach speed is
    2 f/(1 + 2 (X + k_n abar dt)) and the overlap shrinks without changing sign; the
    explicit scheme at the same step overshoots past contact."""
    import dataclasses

    h0 = -0.01
    kw = dict(control="rate", shear_rate=1e-9, sigma=10.0, mu_f=0.0, disp_max=0.05)
    explicit, m = _two(2.0 + h0, **kw)
    implicit_model = Model.from_params(
        SuspensionParams(n_particles=2, phi=0.1, springs="implicit", **kw)
    )
    x_c = 0.25 * 4.0 * m.kn * m.t_c  # contact dashpot X = a1 g1(1) 4 k_n t_c
    f = m.kn * 1.0 * (-h0) + 0.5  # spring k_n abar |h| plus the contact repulsion a1a2/(a1+a2)
    dt_limit = (1.0 + 2.0 * x_c) / (2.0 * m.kn)  # explicit: |1 - lambda dt| < 1 needs dt < 2x this
    dt_s = 10.0 * dt_limit
    state = dataclasses.replace(explicit, dt_last=dt_s)

    ev = simulator(implicit_model, "qdldl").evaluate(state)
    u = ev.velocity.reshape(2, 3)
    v_n = u[1, 0] - u[0, 0]
    assert v_n == pytest.approx(2.0 * f / (1.0 + 2.0 * (x_c + m.kn * dt_s)), rel=1e-9)
    assert ev.dt == pytest.approx(dt_s, rel=1e-12)  # the matrix's step is the one taken
    after = advance(state, ev, implicit_model)
    h1 = after.positions[1, 0] - after.positions[0, 0] - 2.0
    assert h0 < h1 < 0.0  # relaxed, still in contact
    assert after.dt_last == pytest.approx(ev.dt_accuracy)

    ev_e = simulator(m, "qdldl").evaluate(explicit)
    v_e = ev_e.velocity.reshape(2, 3)
    assert v_e[1, 0] - v_e[0, 0] == pytest.approx(2.0 * f / (1.0 + 2.0 * x_c), rel=1e-9)
    assert ev_e.dt > dt_limit  # disp_max lets the explicit step exceed its limit ...
    jumped = advance(explicit, ev_e, m)
    assert jumped.positions[1, 0] - jumped.positions[0, 0] - 2.0 > -h0  # ... and it overshoots


def test_spring_stiffness_goes_to_contacts_only():
    from forcespace.suspension import kernels

    coef = np.ones((4, 6))
    state = np.array([0, 1, 2, 3], dtype=np.int8)  # none, frictionless, sticking, sliding
    radii = np.array([1.0, 1.4, 1.0, 1.4, 1.0])
    pi = np.array([0, 0, 1, 2])
    pj = np.array([1, 2, 3, 4])
    kernels.add_spring_stiffness(coef, state, radii, pi, pj, 10.0, 4.0)
    abar = 0.5 * (radii[pi] + radii[pj])
    np.testing.assert_allclose(coef[:, 0], [1.0, *(1.0 + 10.0 * abar[1:])])
    np.testing.assert_allclose(coef[:, 1], [1.0, 1.0, 1.0 + 4.0 * abar[2], 1.0])
    np.testing.assert_array_equal(coef[:, 2:], 1.0)


def test_simulator_parts_compose_and_evaluate_depends_on_the_state_only(dense_state):
    """evaluate = assembly, solve, shear rate, stress parts; the simulator's cached
    factorization leaves no trace: re-evaluating an earlier state gives the same bits."""
    import dataclasses

    from forcespace.suspension import forces
    from forcespace.suspension.rheology import STRESS_PARTS
    from forcespace.suspension.state import rebuild

    state, m, _ = dense_state
    sim = simulator(m, "qdldl")
    for _ in range(30):
        state = sim.step(state, sim.evaluate(state))
    ev = sim.evaluate(state)
    later = sim.step(state, ev)
    sim.evaluate(rebuild(later, m))  # a new Verlet list, a new factorization
    again = sim.evaluate(state)
    assert np.array_equal(again.velocity, ev.velocity)
    assert np.array_equal(again.stress.as_array(), ev.stress.as_array())
    assert np.array_equal(again.system.matrix, ev.system.matrix)

    fact = forces.Factorization.of(state, "qdldl")
    system = forces.assemble_system(state, m, fact.pattern)
    solution = forces.solve_system(state, system, fact.solver)
    split = forces.split_stress(state, system, solution)
    rate = forces.shear_rate(split, m)
    assert rate == ev.shear_rate
    assert np.array_equal(split.unit_rate, ev.stress_unit_rate)
    assert float(ev.stress.total[1]) == pytest.approx(m.sigma_code, rel=1e-12)
    assert ev.stress.as_array().shape == (len(STRESS_PARTS), 3)
    assert STRESS_PARTS == ("contact", "repulsion", "lubrication", "solvent")
    with pytest.raises(dataclasses.FrozenInstanceError):
        ev.stress.contact = ev.stress.repulsion  # type: ignore[misc]
    assert np.array_equal(later.positions, advance(state, ev, m).positions)
