"""Oracle T6 of METHODS.md 1.7: the projection route and the height-LSQ route agree.

METHODS.md 1.2 ("Equivalent height formulation"): the balance projection f~ equals
the least-squares solution of

    min over {h_nu} (one per face) and Gamma_1, Gamma_2 of
        sum_e | h_L(e) - h_R(e) - f_e + winding_e . Gamma |^2,

with winding_e the lattice translation between the copies of the two faces of e
(METHODS.md 1.4). Here the height LSQ is solved independently (dense lstsq) on the
planar network the library builds, with the faces and walk images from
``trace_faces``, and compared with ``ForceTiling.edge_force`` and ``.lattice``.
"""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.tiling.build import TilingParams, build_tiling
from forcespace.tiling.faces import trace_faces
from forcespace.tiling.network import giant_component, network_from_snapshot, reflect_network_y
from forcespace.tiling.planarize import planarize

from .helpers import random_frame

RAW = TilingParams(scale="fixed")  # force scale 1: forces in F0, as measured


def _library_network(snap):
    """The planar giant-component network exactly as build._raw_tiling builds it (RAW)."""
    net = network_from_snapshot(snap, RAW.min_force)
    net = reflect_network_y(net)
    net, _ = planarize(net)
    net, _, _ = giant_component(net)
    return net


def _windings(net, faces):
    """Left/right face of each edge and winding_e = copy(L) - copy(R) in Z^2.

    Half-edge 2e is e forward (tail -> head) with face L on its left; its twin 2e + 1
    has R on its left. Drawing L in its base copy (walk start in the cell), the head
    of e lies at image n_in(2e) + n_e, which is the tail of the twin at image
    n_in(2e + 1) within R's walk, so R's copy is n_in(2e) + n_e - n_in(2e + 1).
    """
    fwd, bwd = 2 * np.arange(net.n_edges), 2 * np.arange(net.n_edges) + 1
    left, right = faces.face[fwd], faces.face[bwd]
    winding = faces.n_in[bwd] - faces.n_in[fwd] - net.shift
    return left, right, winding


def _height_lsq(left, right, winding, n_faces, force, with_periods=True):
    """Solve the height LSQ densely; returns (g, heights, periods as columns)."""
    n_e = left.shape[0]
    n_col = n_faces - 1 + (2 if with_periods else 0)
    a = np.zeros((n_e, n_col))
    rows = np.arange(n_e)
    # face 0 pinned to height 0: column k - 1 is face k
    np.add.at(a, (rows[left > 0], left[left > 0] - 1), 1.0)
    np.add.at(a, (rows[right > 0], right[right > 0] - 1), -1.0)
    if with_periods:
        a[:, n_faces - 1 :] = winding
    sol, *_ = np.linalg.lstsq(a, force, rcond=None)  # x and y: two right-hand sides
    g = a @ sol
    heights = np.vstack([np.zeros((1, 2)), sol[: n_faces - 1]])
    periods = sol[n_faces - 1 :].T if with_periods else np.zeros((2, 2))
    return g, heights, periods


@pytest.mark.parametrize("le_fraction", [0.37, 0.0])
def test_height_lsq_equals_projection(le_fraction):
    """T6: g_e = h_L - h_R + winding_e . Gamma from the LSQ is f~, and Gamma is the lattice."""
    snap = random_frame(le_fraction=le_fraction)
    t = build_tiling(snap, RAW)
    net = _library_network(snap)
    # the same planar network as the tiling's (edge order included)
    np.testing.assert_array_equal(net.tail, t.edge_tail)
    np.testing.assert_array_equal(net.head, t.edge_head)
    np.testing.assert_array_equal(net.shift, t.edge_shift)
    faces = trace_faces(net)
    assert faces.n_faces == t.n_v
    left, right, winding = _windings(net, faces)
    assert np.any(winding != 0)

    f = net.force  # measured (unbalanced) pair forces, by tail on head
    f_t = t.edge_force
    scale = float(np.max(np.abs(f_t)))
    g, _, periods = _height_lsq(left, right, winding, faces.n_faces, f)

    # the test can fail: the drag makes f differ from f~ by far more than the tolerance
    assert np.max(np.abs(f - f_t)) > 1e-2 * scale
    # T6: the height route gives the projection's balanced forces
    assert np.max(np.abs(g - f_t)) < 1e-9 * scale
    # and g is exactly balanced (it is a flow: B g = 0)
    assert np.max(np.abs(net.net_force(g))) < 1e-9 * scale
    # the fitted periods are the tiling's lattice Gamma(a1), Gamma(a2)
    lattice = t.lattice.copy()
    if t.lattice_flipped:
        lattice[:, 1] *= -1.0
    np.testing.assert_allclose(periods, lattice, rtol=0, atol=1e-9 * np.max(np.abs(lattice)))
    assert np.linalg.matrix_rank(periods) == 2

    # the windings matter: without the periods the fit is not the projection
    g0, _, _ = _height_lsq(left, right, winding, faces.n_faces, f, with_periods=False)
    assert np.max(np.abs(g0 - f_t)) > 1e-3 * scale
