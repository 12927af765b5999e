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


@needs_mkl
def test_an_ilp64_environment_is_not_misread():
    """MKL_INTERFACE_LAYER=ILP64 in the environment: the binding asks for LP64 first
    (which takes precedence), so PARDISO is used and solves right; where MKL was fixed to
    ILP64 before (a first MKL_Set_Interface_Layer(1)), PARDISO is refused with a reason
    and the auto solver falls back."""
    import os
    import subprocess
    import sys

    script = (
        "import numpy as np, scipy.sparse as sp\n"
        "from forcespace.suspension import mkl_pardiso as m\n"
        "from forcespace.suspension.resistance import resolve_solver\n"
        "import sys\n"
        "if sys.argv[1] == 'fixed':\n"
        "    import ctypes\n"
        "    ctypes.CDLL(m._candidates()[0]).MKL_Set_Interface_Layer(1)\n"
        "if not m.pardiso_available():\n"
        "    print('refused', resolve_solver('auto'), m.unavailable_reason())\n"
        "    raise SystemExit\n"
        "a = sp.random(60, 60, density=0.1, random_state=1)\n"
        "a = (a @ a.T + 60 * sp.eye(60)).tocsr()\n"
        "up = sp.triu(a).tocsr(); up.sort_indices()\n"
        "f = m.PardisoCholesky(up.indptr, up.indices)\n"
        "f.factor(up.data)\n"
        "b = np.arange(60.0)\n"
        "print('solved', float(np.abs(a @ f.solve(b) - b).max()))\n"
    )
    env = {**os.environ, "MKL_INTERFACE_LAYER": "ILP64"}
    for mode in ("env", "fixed"):
        out = subprocess.run(
            [sys.executable, "-c", script, mode], env=env, capture_output=True, text=True,
            check=True,
        ).stdout.split()  # fmt: skip
        if mode == "env":
            assert out[0] == "solved" and float(out[1]) < 1e-9, out
        else:
            assert out[:2] in (["refused", "cholmod"], ["refused", "qdldl"]), out
            assert "ILP64" in " ".join(out)


@needs_mkl
def test_only_pardiso_is_set_to_one_thread():
    """Loading the binding sets PARDISO's domain to one thread and leaves the process's
    other MKL domains as the environment set them (MKL_NUM_THREADS=2: BLAS stays at 2),
    where switching MKL's threading layer to sequential would have made them 1."""
    import os
    import subprocess
    import sys

    script = (
        "import ctypes\n"
        "from forcespace.suspension import mkl_pardiso as m\n"
        "lib = m._library()\n"
        "lib.MKL_Domain_Get_Max_Threads.argtypes = [ctypes.c_int]\n"
        "print(lib.MKL_Domain_Get_Max_Threads(1), lib.MKL_Domain_Get_Max_Threads(4))\n"
    )
    env = {**os.environ, "MKL_NUM_THREADS": "2", "MKL_DYNAMIC": "FALSE"}
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["2", "1"], out
