"""The resistance matrix: symmetric positive definite, solved alike by every back-end."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.suspension.kernels import PairForm
from forcespace.suspension.mkl_pardiso import pardiso_available
from forcespace.suspension.resistance import (
    CholeskySolver,
    Pattern,
    assemble,
    cholmod_available,
    resolve_solver,
)
from forcespace.suspension.state import pair_terms
from forcespace.suspension.step import simulator

from .conftest import make_state

BACKENDS = (
    ["qdldl", "splu"]
    + (["cholmod"] if cholmod_available() else [])
    + (["pardiso"] if pardiso_available() else [])
)


def _matrix(state, m):
    pat = Pattern(state.radii.shape[0], state.pair_i, state.pair_j)
    out = pair_terms(state, m)
    form = PairForm(state.pair_i, state.pair_j, state.shift, out.normal, out.coef, out.active)
    data = assemble(state.radii, form, pat.diag_slot, pat.pair_slot, pat.nnz)
    return pat, data


def _contact_state():
    state, m, _ = make_state(n=40, phi=0.75, seed=5)
    sim = simulator(m, "qdldl")
    for _ in range(150):  # let contacts form
        state = sim.step(state, sim.evaluate(state))
    return state, m


def test_matrix_is_symmetric_positive_definite():
    state, m = _contact_state()
    pat, data = _matrix(state, m)
    full = pat.full(data).toarray()
    assert np.abs(full - full.T).max() == 0.0
    eig = np.linalg.eigvalsh(full)
    assert eig.min() > 0.0
    # the pair terms are present: the matrix is not just the Stokes drag
    assert eig.max() > 10.0 * state.radii.max() ** 3


def test_upper_triangle_permutation_matches_lower():
    state, m = _contact_state()
    pat, data = _matrix(state, m)
    low = pat.lower(data).toarray()
    up = pat.upper(data).toarray()
    assert np.array_equal(up, low.T)


@pytest.mark.parametrize("backend", BACKENDS)
def test_backends_solve_to_precision(backend):
    state, m = _contact_state()
    pat, data = _matrix(state, m)
    full = pat.full(data)
    b = np.random.default_rng(0).normal(size=(full.shape[0], 2))
    solver = CholeskySolver(pat, backend)
    for scale in (1.0, 2.0):  # refactorization with the same symbolic analysis
        solver.factor(data * scale)
        x = solver.solve(b)
        res = np.abs(full @ x * scale - b).max() / np.abs(b).max()
        assert res < 1e-10


def test_resolve_solver():
    assert resolve_solver("auto") in ("pardiso", "cholmod", "qdldl")
    if pardiso_available():  # the fastest back-end wins at every size
        assert resolve_solver("auto", 200) == resolve_solver("auto", 2000) == "pardiso"
    assert resolve_solver("qdldl") == "qdldl"


@pytest.mark.skipif("pardiso" not in BACKENDS, reason="oneMKL absent")
def test_pardiso_and_qdldl_give_the_same_trajectory() -> None:
    state, m, _ = make_state(n=40, phi=0.75, seed=5)
    runs = {}
    for backend in ("pardiso", "qdldl"):
        s, sim = state, simulator(m, backend)
        for _ in range(200):  # contacts form, the Verlet list is rebuilt on the way
            s = sim.step(s, sim.evaluate(s))
        runs[backend] = s
    a, b = runs["pardiso"], runs["qdldl"]
    assert a.step == b.step and np.array_equal(a.contact_state, b.contact_state)
    assert (a.contact_state != 0).any()
    np.testing.assert_allclose(a.positions, b.positions, rtol=0, atol=1e-9)
    assert a.strain == pytest.approx(b.strain, rel=1e-9)
