"""Intel oneMKL PARDISO for the resistance matrix: a thin ctypes binding.

PARDISO (Schenk & Gärtner 2004; the oneMKL Developer Reference, "pardiso") is a
supernodal sparse direct solver. For the real symmetric positive definite case
(``mtype = 2``) it factorizes R = L L^T and takes the UPPER triangle in CSR, which
is exactly the lower-CSC arrays of :class:`forcespace.suspension.resistance.Pattern`
read row-wise: no copy, no transposition. The three phases are used apart:

* 11, analysis (fill-reducing ordering, symbolic factorization): once per pattern;
* 22, numeric factorization: every step;
* 33, forward and backward substitution, for any number of right-hand sides.

On the 2D resistance matrices of the simulator (measured: benchmarks/bench_simulate.py,
DEPENDENCIES.md) its numeric factorization is 4-5x faster than CHOLMOD's or qdldl's
at 3N = 6000, the paper's N = 2000, because it handles the many small supernodes
of a 2D contact network well.

The library is the ``mkl`` wheel's ``libmkl_rt`` (``pip install mkl``, x86-64), found
in ``sys.prefix/lib``, by ``ctypes.util.find_library``, or at the path in the
environment variable ``FORCESPACE_MKL_RT``. Only PARDISO's own threading domain is
set to one thread (``MKL_Domain_Set_Num_Threads(1, MKL_DOMAIN_PARDISO)``), so a task
uses one core and its result is reproducible bit for bit; MKL's threading layer and
the thread counts of its other domains (BLAS, FFT, ...) are left as the process or the
environment (``MKL_THREADING_LAYER``, ``MKL_NUM_THREADS``) set them.

The binding passes 32-bit integers, so it asks MKL for its LP64 interface before any
other call (``MKL_Set_Interface_Layer``, which takes precedence over the environment
variable ``MKL_INTERFACE_LAYER``). Where MKL answers with another layer (it was fixed
to ILP64 by whatever loaded it first in the process), the library is not used:
``pardiso_available()`` is False, :func:`unavailable_reason` says why, and the
simulator's ``auto`` solver takes CHOLMOD or qdldl instead of misreading its indices.

Why a binding of its own rather than a library: ``pypardiso`` 0.4.7, timed on the same
matrices in the same runs (``benchmarks/bench_simulate.py``, 2026-12-17, 3 runs),
factorizes and solves in 1.7-2.8x the time at N = 500 and 1.7-2.0x at N = 2000
(51-58 ms against 26-31 ms): it redoes the analysis for every new matrix and copies
and compares the matrix on every call. ``pydiso`` has no wheel for Python 3.11 here.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os
import sys
from functools import cache

import numpy as np

from forcespace.errors import ConvergenceError

#: Environment variable naming libmkl_rt explicitly.
MKL_RT_VARIABLE = "FORCESPACE_MKL_RT"

_MTYPE_SPD = 2
_MKL_INTERFACE_LP64 = 0  # mkl_service.h; ILP64 is 1, the GNU variants add 2
_MKL_DOMAIN_PARDISO = 4  # mkl_types.h

#: PARDISO's error codes (oneMKL Developer Reference, pardiso, "error").
PARDISO_ERRORS = {
    -1: "input inconsistent",
    -2: "not enough memory",
    -3: "reordering problem",
    -4: "zero or negative pivot: the matrix is not positive definite",
    -5: "unclassified internal error",
    -7: "diagonal matrix is singular",
    -8: "32-bit integer overflow",
    -9: "not enough memory for out-of-core",
}


def _candidates() -> list[str]:
    explicit = os.environ.get(MKL_RT_VARIABLE)
    if explicit:
        return [explicit]
    found = []
    for pattern in ("lib/libmkl_rt.so*", "Library/bin/mkl_rt*.dll", "lib/libmkl_rt*.dylib"):
        found += sorted(glob.glob(os.path.join(sys.prefix, pattern)), key=len)
    name = ctypes.util.find_library("mkl_rt")
    if name:
        found.append(name)
    return found


_UNAVAILABLE: list[str] = []  # why the last candidate libraries were not used


@cache
def _library() -> ctypes.CDLL | None:
    """libmkl_rt, loaded once, LP64, PARDISO on one thread; None when there is none."""
    _UNAVAILABLE.clear()
    for path in _candidates():
        try:
            lib = ctypes.CDLL(path)
            lib.pardiso  # noqa: B018 - the symbol must be there
        except (OSError, AttributeError):
            continue
        lib.MKL_Set_Interface_Layer.argtypes = [ctypes.c_int]
        lib.MKL_Set_Interface_Layer.restype = ctypes.c_int
        layer = lib.MKL_Set_Interface_Layer(_MKL_INTERFACE_LP64)
        if layer & 1:  # ILP64: 64-bit indices, which this binding would misread
            _UNAVAILABLE.append(
                f"{path}: MKL's interface layer is ILP64 ({layer}), fixed before forcespace "
                "asked for LP64 (MKL_INTERFACE_LAYER or another library loaded MKL first)"
            )
            continue
        lib.MKL_Domain_Set_Num_Threads.argtypes = [ctypes.c_int, ctypes.c_int]
        lib.MKL_Domain_Set_Num_Threads(1, _MKL_DOMAIN_PARDISO)
        p_int = ctypes.POINTER(ctypes.c_int32)
        p_void = ctypes.c_void_p
        lib.pardiso.restype = None
        lib.pardiso.argtypes = [
            p_void, p_int, p_int, p_int, p_int, p_int,  # pt maxfct mnum mtype phase n
            p_void, p_void, p_void, p_void, p_int,  # a ia ja perm nrhs
            p_void, p_int, p_void, p_void, p_int,  # iparm msglvl b x error
        ]  # fmt: skip
        lib.pardisoinit.restype = None
        lib.pardisoinit.argtypes = [p_void, p_int, p_void]
        return lib
    return None


def pardiso_available() -> bool:
    """True if oneMKL's PARDISO can be loaded (the ``mkl`` wheel, or FORCESPACE_MKL_RT)."""
    return _library() is not None


def unavailable_reason() -> str:
    """Why PARDISO is not used ("" when it is available)."""
    if _library() is not None:
        return ""
    return "; ".join(_UNAVAILABLE) or "oneMKL PARDISO not found: pip install mkl"


class PardisoCholesky:
    """L L^T of a symmetric positive definite matrix given by its upper-CSR pattern.

    ``indptr``, ``indices`` (zero-based, columns increasing in each row, diagonal
    present) fix the pattern; :meth:`factor` takes the values, :meth:`solve` any
    number of right-hand sides. The analysis runs at the first :meth:`factor`.
    ``ordering`` is PARDISO's iparm[1]: 0 minimum degree (default: 8 ms analysis at
    3N = 6000 against 30-110 ms for METIS, for the same factorization time), 2 METIS.
    """

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, ordering: int = 0) -> None:
        lib = _library()
        if lib is None:
            raise ImportError(unavailable_reason())
        self._lib = lib
        self.n = int(indptr.shape[0] - 1)
        self._ia = np.ascontiguousarray(indptr, dtype=np.int32)
        self._ja = np.ascontiguousarray(indices, dtype=np.int32)
        if int(indptr[-1]) != self._ja.shape[0]:
            raise ValueError("indptr[-1] must equal len(indices)")
        self._pt = np.zeros(64, dtype=np.int64)
        self._iparm = np.zeros(64, dtype=np.int32)
        # addresses of the arrays that live as long as the object (taken once: cheap calls)
        self._addr = tuple(a.ctypes.data for a in (self._pt, self._ia, self._ja, self._iparm))
        lib.pardisoinit(self._addr[0], ctypes.byref(ctypes.c_int32(_MTYPE_SPD)), self._addr[3])
        self._iparm[0] = 1  # these values, not the defaults
        self._iparm[1] = ordering
        self._iparm[26] = 0  # no matrix checker (the pattern is built correct)
        self._iparm[34] = 1  # zero-based indices
        self._data: np.ndarray | None = None  # the values of the current factor, if any
        self._analysed = False

    def _call(
        self, phase: int, data: np.ndarray, b: np.ndarray | None = None, nrhs: int = 1
    ) -> np.ndarray:
        """One PARDISO call; ``b`` holds ``nrhs`` right-hand sides one after the other."""
        if b is None:
            b = np.zeros(self.n)
        x = np.zeros_like(b)
        error = ctypes.c_int32(0)
        one = ctypes.c_int32(1)
        pt, ia, ja, iparm = self._addr
        self._lib.pardiso(
            pt, ctypes.byref(one), ctypes.byref(one), ctypes.byref(ctypes.c_int32(_MTYPE_SPD)),
            ctypes.byref(ctypes.c_int32(phase)), ctypes.byref(ctypes.c_int32(self.n)),
            data.ctypes.data, ia, ja, None, ctypes.byref(ctypes.c_int32(nrhs)), iparm,
            ctypes.byref(ctypes.c_int32(0)), b.ctypes.data, x.ctypes.data, ctypes.byref(error),
        )  # fmt: skip
        if error.value != 0:
            cause = PARDISO_ERRORS.get(error.value, "unknown error")
            raise ConvergenceError(f"PARDISO phase {phase} failed ({error.value}: {cause})")
        return x

    def factor(self, data: np.ndarray) -> None:
        """Numeric factorization for the values ``data`` (the pattern's order)."""
        data = np.ascontiguousarray(data, dtype=np.float64)
        if data.shape[0] != self._ja.shape[0]:
            raise ValueError(f"{data.shape[0]} values for a pattern of {self._ja.shape[0]}")
        if not self._analysed:
            self._call(11, data)
            self._analysed = True
        self._data = None
        self._call(22, data)
        self._data = data  # PARDISO may read the values again in phase 33

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with A x = b, for b of shape (n,) or (n, k)."""
        if self._data is None:
            raise ConvergenceError("solve() before a successful factor()")
        b = np.asarray(b, dtype=np.float64)
        if b.shape[0] != self.n:
            raise ValueError(f"right-hand side of length {b.shape[0]} for n = {self.n}")
        if b.ndim == 1:
            return self._call(33, self._data, np.ascontiguousarray(b))
        # PARDISO takes several right-hand sides column-major: (k, n) in C order
        x = self._call(33, self._data, np.ascontiguousarray(b.T), nrhs=b.shape[1])
        return np.ascontiguousarray(x.T)

    def release(self) -> None:
        """Free PARDISO's internal memory (also done when the object is collected)."""
        if self._analysed:
            self._analysed, self._data = False, None
            dummy = np.zeros(1)
            try:
                self._call(-1, dummy)
            except ConvergenceError:  # nothing more to do on a failed release
                pass

    def __del__(self) -> None:
        if getattr(self, "_analysed", False) and sys is not None and not sys.is_finalizing():
            self.release()
