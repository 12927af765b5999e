"""Balance projection (METHODS.md 1.2; oracles T2, T5) and network bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.errors import DataFormatError
from forcespace.geometry.lees_edwards import sheared_box_cell
from forcespace.tiling.network import (
    ForceNetwork,
    balance_forces,
    giant_component,
    network_from_snapshot,
    reflect_network_y,
)

from .helpers import random_frame


def _toy(tail, head, shift, force, positions, cell=None):
    cell = cell or sheared_box_cell(10.0, 10.0, 0.0)
    n = len(positions)
    return ForceNetwork(
        positions=np.asarray(positions, float),
        cell=cell,
        tail=np.asarray(tail, np.int64),
        head=np.asarray(head, np.int64),
        shift=np.asarray(shift, np.int64).reshape(-1, 2),
        force=np.asarray(force, float).reshape(-1, 2),
        particle=np.arange(n),
        edge_pair=np.arange(len(tail)),
    )


def test_balance_to_round_off():
    """T2: max |B f~| <= 1e-12 max |f| on a random network with O(1) body forces."""
    net = network_from_snapshot(random_frame())
    bal = balance_forces(net)
    assert np.max(np.abs(bal.body)) > 0.1  # the drag is not small: a real test
    assert np.max(np.abs(net.net_force(bal.force))) <= 1e-12 * np.max(np.abs(net.force))
    np.testing.assert_allclose(bal.body, -net.net_force(), atol=0)


def test_projection_is_orthogonal_and_idempotent():
    """f~ - f is orthogonal to balanced flows (f~ itself); projecting twice changes nothing."""
    net = network_from_snapshot(random_frame())
    f_t = balance_forces(net).force
    assert abs(np.sum((f_t - net.force) * f_t)) < 1e-10 * np.sum(net.force**2)
    again = balance_forces(
        ForceNetwork(**{**net.__dict__, "force": f_t})  # same graph, balanced forces
    ).force
    np.testing.assert_allclose(again, f_t, atol=1e-12 * np.max(np.abs(f_t)))


def test_zero_body_force_leaves_forces_unchanged():
    """T5: b = 0 gives f~ = f (a triangle of equal tensions plus a balanced loop)."""
    pos = [[0, 0], [2, 0], [1, 1.7]]
    f = np.array([[0.7, -0.2]] * 3)  # a constant vector around the directed cycle is balanced
    net = _toy([0, 1, 2], [1, 2, 0], [[0, 0]] * 3, f, pos)
    np.testing.assert_allclose(np.abs(net.net_force()).max(), 0, atol=1e-15)
    np.testing.assert_array_equal(balance_forces(net).force, f)


def test_bridge_carries_zero_force():
    """T5: a pendant edge (degree-1 particle) gets f~ = 0 exactly; gauge shift changes nothing."""
    pos = [[0, 0], [2, 0], [1, 1.7], [4, 0]]
    f = [[1, 0.2], [0.3, -1], [0.5, 0.5], [0.7, -0.4]]
    net = _toy([0, 1, 2, 1], [1, 2, 0, 3], [[0, 0]] * 4, f, pos)
    bal = balance_forces(net)
    assert np.all(bal.force[3] == 0.0) or np.max(np.abs(bal.force[3])) < 1e-15
    psi = bal.psi + np.array([3.0, -7.0])
    f2 = net.force + psi[net.head] - psi[net.tail]
    np.testing.assert_allclose(f2, bal.force, atol=1e-14)


def test_weighted_projection_is_balanced():
    """The weighted variant (METHODS.md 1.2) is balanced too and differs from the unweighted one."""
    net = network_from_snapshot(random_frame())
    w = 1.0 / (np.hypot(*net.force.T) + 1e-6)
    fw = balance_forces(net, w).force
    assert np.max(np.abs(net.net_force(fw))) <= 1e-11 * np.max(np.abs(net.force))
    assert not np.allclose(fw, balance_forces(net).force)


def test_giant_component_drops_isolated_parts():
    """A separate dimer and an isolated grain are dropped and counted."""
    pos = [[0, 0], [2, 0], [1, 1.7], [6, 6], [8, 6], [3, 8]]
    net = _toy([0, 1, 2, 3], [1, 2, 0, 4], [[0, 0]] * 4, np.ones((4, 2)), pos)
    giant, n_comp, n_nodes = giant_component(net)
    assert (giant.n_nodes, giant.n_edges, n_comp, n_nodes) == (3, 3, 2, 3)
    with pytest.raises(DataFormatError, match="no edge"):
        giant_component(_toy([], [], np.zeros((0, 2)), np.zeros((0, 2)), pos))


def test_reflection_keeps_branch_vectors_mirrored():
    """y -> -y mirrors every branch vector exactly, with integer shifts in the new LE cell."""
    net = network_from_snapshot(random_frame(le_fraction=0.37))
    ref = reflect_network_y(net)
    np.testing.assert_allclose(ref.branch, net.branch * [1, -1], atol=1e-10)
    np.testing.assert_allclose(ref.cell.a2[0], net.cell.matrix[0, 0] - net.cell.a2[0])
