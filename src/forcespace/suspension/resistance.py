"""The sparse 3N x 3N resistance matrix: fixed pattern, compiled assembly, Cholesky back-ends.

R = R_Stokes + sum over listed pairs of the 6 x 6 pair block of the dissipative form
D = X v_n^2 + A v_s^2 + 2 B v_s v_q + C v_q^2 (see :mod:`forcespace.suspension.laws`):

    R_pair = X e_n e_n^T + A e_s e_s^T + B (e_s e_q^T + e_q e_s^T) + C e_q e_q^T,

on the unknowns (U1x, U1y, Omega_1, U2x, U2y, Omega_2), with e_n = (-n, 0, n, 0),
e_s = (-t, -c1, t, -c2), e_q = (0, 0, -1, 0, 0, 1). R is symmetric and positive
definite (the Stokes drag a_i, (4/3) a_i^3 is on the diagonal; each pair form is
positive semi-definite).

Storage: the LOWER triangle in CSC (CHOLMOD's convention). The pattern holds every
pair of the Verlet list (entries of inactive pairs are explicit zeros), so it is
fixed while the list is; the symbolic analysis is done once per list. PARDISO
reads the same arrays as the upper triangle in CSR; qdldl gets the upper triangle
in CSC through a fixed permutation of the same data array.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit

from forcespace.errors import ConvergenceError, ParameterError


def cholmod_available() -> bool:
    """True if scikit-sparse's CHOLMOD can be imported."""
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


#: Below this N, qdldl's simplicial LDL^T beats CHOLMOD's supernodal refactorization
#: (measured: 1.95 vs 2.15 ms at 3N = 1500; 14.8 vs 10.4 ms at 3N = 6000; DEPENDENCIES.md).
CHOLMOD_MIN_PARTICLES = 1000

#: The back-ends of :class:`CholeskySolver`.
BACKENDS = ("pardiso", "cholmod", "qdldl", "splu")


def resolve_solver(name: str, n_particles: int | None = None) -> str:
    """The back-end to use; checks an explicit choice.

    'auto' is oneMKL PARDISO when it is installed (the fastest at every N measured:
    0.33, 1.06, 5.2 ms per factorization and solve at N = 200, 500, 2000, against
    qdldl's 0.49, 2.2, 24 and CHOLMOD's 20-33 ms at N = 2000; DEPENDENCIES.md), else
    CHOLMOD when scikit-sparse is installed and N >= CHOLMOD_MIN_PARTICLES (or N
    unknown), else qdldl (always installable).
    """
    from forcespace.suspension.mkl_pardiso import pardiso_available, unavailable_reason

    if name == "auto":
        if pardiso_available():
            return "pardiso"
        small = n_particles is not None and n_particles < CHOLMOD_MIN_PARTICLES
        return "cholmod" if cholmod_available() and not small else "qdldl"
    if name == "cholmod" and not cholmod_available():
        raise ParameterError("solver='cholmod' but scikit-sparse is not installed")
    if name == "pardiso" and not pardiso_available():
        raise ParameterError(f"solver='pardiso' but it cannot be used: {unavailable_reason()}")
    if name not in BACKENDS:
        choices = ", ".join(repr(b) for b in ("auto", *BACKENDS))
        raise ParameterError(f"solver={name!r} must be one of {choices}")
    return name


class Pattern:
    """The fixed lower-CSC pattern of R for one pair list (pairs with i < j).

    ``indptr``, ``indices`` define the pattern, ``diag_slot`` (N, 3, 3) and
    ``pair_slot`` (E, 3, 3) give the data index of each block entry (-1 where the
    entry is in the upper triangle of a diagonal block).
    """

    def __init__(self, n_particles: int, pair_i: np.ndarray, pair_j: np.ndarray) -> None:
        if np.any(pair_i >= pair_j):
            raise ParameterError("pair list must have i < j (no self-images)")
        self.n = int(n_particles)
        self.indptr, self.indices, self.diag_slot, self.pair_slot = _build_pattern(
            self.n, np.ascontiguousarray(pair_i), np.ascontiguousarray(pair_j)
        )
        self.nnz = int(self.indptr[-1])
        dim = 3 * self.n
        upper = sp.csr_matrix(
            (np.arange(self.nnz, dtype=np.float64), self.indices, self.indptr), shape=(dim, dim)
        ).tocsc()
        upper.sort_indices()
        self.upper_perm = upper.data.astype(np.int64)
        self.upper_indices = upper.indices
        self.upper_indptr = upper.indptr

    def lower(self, data: np.ndarray) -> sp.csc_matrix:
        """The lower triangle of R as a scipy CSC matrix (shares ``data``)."""
        dim = 3 * self.n
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(dim, dim))

    def upper(self, data: np.ndarray) -> sp.csc_matrix:
        """The upper triangle of R in CSC (qdldl's convention)."""
        dim = 3 * self.n
        return sp.csc_matrix(
            (data[self.upper_perm], self.upper_indices, self.upper_indptr), shape=(dim, dim)
        )

    def full(self, data: np.ndarray) -> sp.csc_matrix:
        """The whole symmetric R (for checks and the splu back-end)."""
        low = self.lower(data)
        return (low + low.T - sp.diags(low.diagonal())).tocsc()


@njit(cache=True)
def _build_pattern(n, pair_i, pair_j):  # pragma: no cover - compiled
    e = pair_i.shape[0]
    # neighbours of higher index per particle, sorted, deduplicated
    count = np.zeros(n + 1, dtype=np.int64)
    for k in range(e):
        count[pair_i[k] + 1] += 1
    for p in range(n):
        count[p + 1] += count[p]
    nb = np.empty(e, dtype=np.int64)
    fill = count[:-1].copy()
    for k in range(e):
        nb[fill[pair_i[k]]] = pair_j[k]
        fill[pair_i[k]] += 1
    nuniq = np.zeros(n, dtype=np.int64)
    for p in range(n):
        seg = np.sort(nb[count[p] : count[p + 1]])
        m = 0
        for q in range(seg.shape[0]):
            if m == 0 or seg[q] != nb[count[p] + m - 1]:
                nb[count[p] + m] = seg[q]
                m += 1
        nuniq[p] = m
    dim = 3 * n
    indptr = np.zeros(dim + 1, dtype=np.int64)
    for p in range(n):
        for b in range(3):
            c = 3 * p + b
            indptr[c + 1] = indptr[c] + (3 - b) + 3 * nuniq[p]
    nnz = indptr[dim]
    indices = np.empty(nnz, dtype=np.int32)
    diag_slot = -np.ones((n, 3, 3), dtype=np.int64)
    for p in range(n):
        for b in range(3):
            c = 3 * p + b
            s = indptr[c]
            for a in range(b, 3):
                indices[s] = 3 * p + a
                diag_slot[p, a, b] = s
                s += 1
            for q in range(nuniq[p]):
                for a in range(3):
                    indices[s] = 3 * nb[count[p] + q] + a
                    s += 1
    pair_slot = np.empty((e, 3, 3), dtype=np.int64)
    for k in range(e):
        p = pair_i[k]
        q = pair_j[k]
        rank = 0
        for m in range(nuniq[p]):
            if nb[count[p] + m] == q:
                rank = m
                break
        for b in range(3):
            base = indptr[3 * p + b] + (3 - b) + 3 * rank
            for a in range(3):
                pair_slot[k, a, b] = base + a  # row 3q + a, column 3p + b
    return indptr, indices, diag_slot, pair_slot


@njit(cache=True)
def assemble(radii, form, diag_slot, pair_slot, nnz):  # pragma: no cover - compiled
    """Data array of the lower-CSC R of the pair list ``form``, with the pattern's slots.

    ``form`` is a :class:`~forcespace.suspension.kernels.PairForm`: pair normals (E, 2)
    and coefficients ``coef[e] = (X, A, B, C, c1, c2)``; inactive pairs add nothing.
    """
    pair_i, pair_j, pair_normal, coef, active = (
        form.pair_i, form.pair_j, form.normal, form.coef, form.active,
    )  # fmt: skip
    data = np.zeros(nnz)
    n = radii.shape[0]
    for p in range(n):
        a = radii[p]
        data[diag_slot[p, 0, 0]] += a
        data[diag_slot[p, 1, 1]] += a
        data[diag_slot[p, 2, 2]] += (4.0 / 3.0) * a * a * a
    vn = np.zeros(6)
    vs = np.zeros(6)
    vq = np.zeros(6)
    vq[2] = -1.0
    vq[5] = 1.0
    for k in range(pair_normal.shape[0]):
        if not active[k]:
            continue
        i = pair_i[k]
        j = pair_j[k]
        nx = pair_normal[k, 0]
        ny = pair_normal[k, 1]
        x, aa, bb, cc = coef[k, 0], coef[k, 1], coef[k, 2], coef[k, 3]
        vn[0], vn[1], vn[3], vn[4] = -nx, -ny, nx, ny
        vs[0], vs[1], vs[2], vs[3], vs[4], vs[5] = ny, -nx, -coef[k, 4], -ny, nx, -coef[k, 5]
        for col in range(6):
            for row in range(col, 6):
                val = (
                    x * vn[row] * vn[col]
                    + aa * vs[row] * vs[col]
                    + bb * (vs[row] * vq[col] + vq[row] * vs[col])
                    + cc * vq[row] * vq[col]
                )
                if row < 3:
                    data[diag_slot[i, row, col]] += val
                elif col >= 3:
                    data[diag_slot[j, row - 3, col - 3]] += val
                else:
                    data[pair_slot[k, row - 3, col]] += val
    return data


class CholeskySolver:
    """Sparse Cholesky of R with the symbolic analysis reused while the pattern is fixed.

    ``factor(data)`` refactorizes numerically; ``solve(b)`` solves R x = b for b of
    shape (3N,) or (3N, k) with the current factor.
    """

    def __init__(self, pattern: Pattern, backend: str) -> None:
        self.pattern = pattern
        self.backend = resolve_solver(backend)
        self._factor = None

    def factor(self, data: np.ndarray) -> None:
        """Numeric factorization of R with entries ``data`` (lower CSC)."""
        pat = self.pattern
        try:
            if self.backend == "pardiso":
                from forcespace.suspension.mkl_pardiso import PardisoCholesky

                if self._factor is None:
                    self._factor = PardisoCholesky(pat.indptr, pat.indices)
                self._factor.factor(data)
            elif self.backend == "cholmod":
                from sksparse.cholmod import CholmodNotPositiveDefiniteError, analyze

                low = pat.lower(data)
                try:
                    if self._factor is None:
                        try:  # nested dissection: ~7% less fill than AMD on these graphs
                            self._factor = analyze(low, ordering_method="metis")
                        except Exception:  # CHOLMOD built without METIS
                            self._factor = analyze(low)
                    self._factor.cholesky_inplace(low)
                except CholmodNotPositiveDefiniteError as exc:
                    raise ConvergenceError(
                        f"resistance matrix not positive definite: {exc}"
                    ) from exc
            elif self.backend == "qdldl":
                import qdldl

                up = pat.upper(data)
                if self._factor is None:
                    self._factor = qdldl.Solver(up, upper=True)
                else:
                    self._factor.update(up, upper=True)
            else:
                from scipy.sparse.linalg import splu

                self._factor = splu(
                    pat.full(data),
                    permc_spec="MMD_AT_PLUS_A",
                    diag_pivot_thresh=0.0,
                    options={"SymmetricMode": True},
                )
        except ValueError as exc:  # qdldl / splu report singular matrices this way
            raise ConvergenceError(f"factorization of the resistance matrix failed: {exc}") from exc

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with R x = b (b of shape (3N,) or (3N, k))."""
        if self._factor is None:
            raise ConvergenceError("solve() before factor()")
        if self.backend == "pardiso":
            return self._factor.solve(b)
        if self.backend == "qdldl" and b.ndim == 2:
            return np.column_stack([self._factor.solve(b[:, k]) for k in range(b.shape[1])])
        if self.backend == "cholmod":
            return self._factor(b)
        return self._factor.solve(b)
