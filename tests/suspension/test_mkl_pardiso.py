"""The oneMKL PARDISO binding: exact solves, clear failures, one thread, reproducible."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from forcespace.errors import ConvergenceError, ParameterError
from forcespace.suspension import mkl_pardiso
from forcespace.suspension.mkl_pardiso import PardisoCholesky, pardiso_available
from forcespace.suspension.resistance import resolve_solver

needs_mkl = pytest.mark.skipif(not pardiso_available(), reason="oneMKL (pip install mkl) absent")


def _spd(n=300, seed=1, shift=3.0):
    a = sp.random(n, n, density=0.02, random_state=seed)
    return sp.csr_matrix(a @ a.T + shift * sp.eye(n))


def _upper(a):
    up = sp.triu(a).tocsr()
    up.sort_indices()
    return up


@needs_mkl
def test_solves_one_and_several_right_hand_sides():
    a = _spd()
    up = _upper(a)
    f = PardisoCholesky(up.indptr, up.indices)
    f.factor(up.data)
    b = np.random.default_rng(0).normal(size=(a.shape[0], 3))
    x = f.solve(b)
    assert x.shape == b.shape
    assert np.abs(a @ x - b).max() < 1e-12 * np.abs(b).max()
    # each column is its own system: the (n, k) <-> column-major layout is right
    for k in range(3):
        assert np.allclose(f.solve(b[:, k]), x[:, k], rtol=0, atol=1e-13)


@needs_mkl
def test_refactorization_reuses_the_analysis_and_is_bit_reproducible():
    a = _spd()
    up = _upper(a)
    f = PardisoCholesky(up.indptr, up.indices)
    b = np.random.default_rng(1).normal(size=a.shape[0])
    f.factor(up.data)
    x1 = f.solve(b)
    f.factor(2.0 * up.data)  # same pattern, new values
    assert np.allclose(f.solve(b), 0.5 * x1, rtol=1e-12, atol=0)
    f.factor(up.data)
    assert np.array_equal(f.solve(b), x1)  # one thread: bit for bit
    g = PardisoCholesky(up.indptr, up.indices)
    g.factor(up.data)
    assert np.array_equal(g.solve(b), x1)


@needs_mkl
def test_indefinite_matrix_is_a_convergence_error():
    up = _upper(_spd() - 10.0 * sp.eye(300))
    f = PardisoCholesky(up.indptr, up.indices)
    with pytest.raises(ConvergenceError, match="not positive definite"):
        f.factor(up.data)
    with pytest.raises(ConvergenceError, match="before a successful factor"):
        f.solve(np.ones(300))


@needs_mkl
def test_bad_shapes_are_refused():
    up = _upper(_spd())
    f = PardisoCholesky(up.indptr, up.indices)
    with pytest.raises(ValueError, match="values for a pattern"):
        f.factor(up.data[:-1])
    f.factor(up.data)
    with pytest.raises(ValueError, match="right-hand side of length"):
        f.solve(np.ones(299))
    f.release()
    with pytest.raises(ConvergenceError):
        f.solve(np.ones(300))


def test_missing_library_is_reported(monkeypatch):
    monkeypatch.setenv(mkl_pardiso.MKL_RT_VARIABLE, "/nonexistent/libmkl_rt.so")
    mkl_pardiso._library.cache_clear()
    try:
        assert not pardiso_available()
        with pytest.raises(ParameterError, match="pip install mkl"):
            resolve_solver("pardiso")
        assert resolve_solver("auto") in ("cholmod", "qdldl")
        with pytest.raises(ImportError, match="pip install mkl"):
            PardisoCholesky(np.array([0, 1]), np.array([0]))
    finally:
        monkeypatch.delenv(mkl_pardiso.MKL_RT_VARIABLE)
        mkl_pardiso._library.cache_clear()
