"""Heights of the voids: integration of the balanced forces over the dual graph.

METHODS.md 1.4. The height rule, for every half-edge h = (i -> j) with face L on
its left and R on its right, is

    h_L - h_R = f~_{i->j}        (force by i on j).

A breadth-first search over the faces gives every face F a copy index t_F in Z^2
(the lattice translation of the copy it is drawn in) and a height. Crossing h from
F to G = face(twin h):

    t_G = t_F + n_in(h) + n_h - n_in(twin h),    h_G = h_F - f~_h.

For each non-tree crossing with dt = t_G(pred) - t_G the mismatch must be
dt . (Gamma_1, Gamma_2): zero for dt = 0 (closure around contractible loops, i.e.
force balance) and the height lattice periods Gamma_k = Gamma(a_k) otherwise,
which are solved for by least squares; the residual measures the closure.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numba import njit

from forcespace.errors import DataFormatError
from forcespace.tiling.faces import Faces

__all__ = ["Heights", "integrate_heights"]


@dataclasses.dataclass(frozen=True)
class Heights:
    """Heights of the faces and the two lattice periods of the height field."""

    heights: np.ndarray  # (F, 2) one height per face, in its copy t_F
    copy: np.ndarray  # (F, 2) int64 copy index t_F of each face
    periods: np.ndarray  # (2, 2) columns Gamma(a1), Gamma(a2)
    closure_error: float  # max |mismatch - dt . Gamma| over all dual edges (absolute)


@njit(cache=True)
def _bfs(face_order, face_offsets, face, n_in, hshift, hforce, n_faces):  # pragma: no cover
    heights = np.zeros((n_faces, 2))
    copy = np.zeros((n_faces, 2), dtype=np.int64)
    seen = np.zeros(n_faces, dtype=np.bool_)
    queue = np.empty(n_faces, dtype=np.int64)
    reached = 0
    n_first = 0
    for root in range(n_faces):
        if seen[root]:
            continue
        seen[root] = True
        queue[reached] = root
        head = reached
        reached += 1
        while head < reached:
            f = queue[head]
            head += 1
            for k in range(face_offsets[f], face_offsets[f + 1]):
                h = face_order[k]
                tw = h ^ 1
                g = face[tw]
                if seen[g]:
                    continue
                seen[g] = True
                copy[g, 0] = copy[f, 0] + n_in[h, 0] + hshift[h, 0] - n_in[tw, 0]
                copy[g, 1] = copy[f, 1] + n_in[h, 1] + hshift[h, 1] - n_in[tw, 1]
                heights[g, 0] = heights[f, 0] - hforce[h, 0]
                heights[g, 1] = heights[f, 1] - hforce[h, 1]
                queue[reached] = g
                reached += 1
        if root == 0:
            n_first = reached
    return heights, copy, n_first


def integrate_heights(faces: Faces, shift: np.ndarray, force: np.ndarray) -> Heights:
    """Integrate the height rule over the dual graph (METHODS.md 1.4).

    ``shift`` (E, 2) int64 and ``force`` (E, 2) are the edges' image shifts and
    balanced forces f~ (by tail on head). Raises DataFormatError if the dual graph
    is disconnected or the windings do not span the lattice.
    """
    n_half = faces.face.shape[0]
    hshift = np.empty((n_half, 2), dtype=np.int64)
    hshift[0::2], hshift[1::2] = shift, -shift
    hforce = np.empty((n_half, 2))
    hforce[0::2], hforce[1::2] = force, -force
    order = np.argsort(faces.face, kind="stable")
    offsets = np.zeros(faces.n_faces + 1, dtype=np.int64)
    np.cumsum(np.bincount(faces.face, minlength=faces.n_faces), out=offsets[1:])
    heights, copy, n_first = _bfs(
        order, offsets, faces.face, faces.n_in, hshift, hforce, faces.n_faces
    )
    if n_first != faces.n_faces:
        raise DataFormatError(
            f"the dual graph is disconnected ({n_first} of {faces.n_faces} faces reached)"
        )
    f_of = faces.face
    g_of = f_of[np.arange(n_half) ^ 1]
    twin = np.arange(n_half) ^ 1
    dt = copy[f_of] + faces.n_in + hshift - faces.n_in[twin] - copy[g_of]
    mismatch = heights[f_of] - hforce - heights[g_of]
    winding = np.any(dt != 0, axis=1)
    dt_f = dt.astype(np.float64)
    if not winding.any() or np.linalg.matrix_rank(dt_f[winding]) < 2:
        raise DataFormatError(
            "the force network's cycles do not wind around both directions of the torus"
        )
    sol, *_ = np.linalg.lstsq(dt_f[winding], mismatch[winding], rcond=None)
    # sol rows are Gamma_1, Gamma_2 (as row vectors)
    residual = mismatch - dt_f @ sol
    closure = float(np.max(np.abs(residual))) if n_half else 0.0
    return Heights(heights=heights, copy=copy, periods=sol.T.copy(), closure_error=closure)
