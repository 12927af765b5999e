"""The force network on the Lees-Edwards torus and its balance projection.

A :class:`ForceNetwork` is a periodic graph: nodes (particles, later also virtual
crossing vertices) with positions in one periodic cell, and undirected edges
e = (i -> j) stored once with an integer image shift n_e, so that the branch
vector is ``r_e = x_j + n_e @ M.T - x_i`` (M: the cell matrix, columns a1, a2),
and the pair force f_e = f_{i->j}, the force **by i on j** (METHODS.md 1.2).

Balance projection (METHODS.md 1.2). With the incidence matrix B (B_{j,e} = +1,
B_{i,e} = -1 for e = i -> j) the net pair force on the nodes is B f and the body
force (drag) is b = -B f. The balanced forces closest to f in the (weighted)
least-squares sense are

    f~ = f + W^-1 B^T psi,    (B W^-1 B^T) psi = b,

solved component by component with the gauge psi = 0 on one node of each
component (the graph Laplacian is singular once per component). Then B f~ = 0
exactly (to round-off), bridges carry f~ = 0, and b = 0 gives f~ = f.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from forcespace.errors import DataFormatError
from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.lees_edwards import sheared_box_cell

__all__ = [
    "BalancedForces",
    "ForceNetwork",
    "SnapshotLike",
    "balance_forces",
    "giant_component",
    "laplacian",
    "network_from_snapshot",
    "reflect_network_y",
    "solve_laplacian",
]


@dataclasses.dataclass(frozen=True)
class ForceNetwork:
    """A periodic force network (internal value of the tiling stage).

    Shapes: M nodes, E edges.
    """

    positions: np.ndarray  # (M, 2) [a]
    cell: PeriodicCell  # the periodic cell (Lees-Edwards: a1 = (L_x, 0), a2 = (delta, L_y))
    tail: np.ndarray  # (E,) int64, i
    head: np.ndarray  # (E,) int64, j
    shift: np.ndarray  # (E, 2) int64, image of j in the cell basis
    force: np.ndarray  # (E, 2) [F0] force by tail on head
    particle: np.ndarray  # (M,) int64: snapshot index of each node, -1 for virtual vertices
    edge_pair: np.ndarray  # (E,) int64: index of the snapshot pair each edge came from

    @property
    def n_nodes(self) -> int:
        """Number of nodes M (particles and virtual vertices)."""
        return int(self.positions.shape[0])

    @property
    def n_edges(self) -> int:
        """Number of edges E."""
        return int(self.tail.shape[0])

    @property
    def branch(self) -> np.ndarray:
        """(E, 2) r_e = x_head + n_e @ M.T - x_tail [a]."""
        return (
            self.positions[self.head] + self.shift @ self.cell.matrix.T - self.positions[self.tail]
        )

    def net_force(self, force: np.ndarray | None = None) -> np.ndarray:
        """(M, 2) net pair force on each node, (B f)_k = sum_j f_{j->k}."""
        f = self.force if force is None else force
        out = np.zeros((self.n_nodes, 2))
        np.add.at(out, self.head, f)
        np.subtract.at(out, self.tail, f)
        return out

    def virial(self, force: np.ndarray | None = None) -> np.ndarray:
        """(2, 2) sigma~ = (1/|a1 x a2|) sum_e r_e (x) f_e, compression-positive (METHODS 1.5)."""
        f = self.force if force is None else force
        return (self.branch.T @ f) / self.cell.area


class SnapshotLike(Protocol):
    """What a tiling reads of a snapshot (stage 2's input; N particles, E pairs).

    :class:`forcespace.suspension.snapshot.Snapshot` is one, from the simulator or from
    LF_DEM files (:mod:`forcespace.io.lfdem`); the conventions are its module's (pairs
    i < j stored once with their image shift, forces by i on j).
    """

    @property
    def positions(self) -> np.ndarray: ...  # (N, 2) [a], centred cell
    @property
    def radii(self) -> np.ndarray: ...  # (N,) [a]
    @property
    def box_size(self) -> np.ndarray: ...  # (2,) (L_x, L_y) [a]
    @property
    def le_offset(self) -> float: ...  # Lees-Edwards offset [a]
    @property
    def strain(self) -> float: ...  # cumulated strain
    @property
    def shear_rate(self) -> float: ...  # [gamma_dot0]
    @property
    def sigma(self) -> float: ...  # imposed shear stress [sigma0] (nan in rate control)
    @property
    def pair_i(self) -> np.ndarray: ...  # (E,) int, i < j
    @property
    def pair_j(self) -> np.ndarray: ...  # (E,) int
    @property
    def pair_shift(self) -> np.ndarray: ...  # (E, 2) int, image of j
    @property
    def force_contact(self) -> np.ndarray: ...  # (E, 2) [F0] by i on j
    @property
    def force_repulsion(self) -> np.ndarray: ...  # (E, 2) [F0] by i on j
    @property
    def force_lubrication(self) -> np.ndarray: ...  # (E, 2) [F0] by i on j
    @property
    def drag_force(self) -> np.ndarray: ...  # (N, 2) [F0] one-body Stokes drag
    @property
    def drag_torque(self) -> np.ndarray: ...  # (N,) [F0 a]
    @property
    def n_particles(self) -> int: ...  # N
    @property
    def cell(self) -> PeriodicCell: ...  # the Lees-Edwards cell
    @property
    def pair_force(self) -> np.ndarray: ...  # (E, 2) [F0] total pair force by i on j


def network_from_snapshot(snapshot: SnapshotLike, min_force: float = 0.0) -> ForceNetwork:
    """The network of every pair whose total pair force has |f| > ``min_force`` [F0].

    Decision 6: contact, lubrication and repulsion all count.
    """
    force = np.asarray(snapshot.pair_force, dtype=np.float64)
    keep = np.flatnonzero(np.hypot(force[:, 0], force[:, 1]) > min_force)
    n = snapshot.n_particles
    return ForceNetwork(
        positions=np.asarray(snapshot.positions, dtype=np.float64),
        cell=snapshot.cell,
        tail=np.asarray(snapshot.pair_i, dtype=np.int64)[keep],
        head=np.asarray(snapshot.pair_j, dtype=np.int64)[keep],
        shift=np.asarray(snapshot.pair_shift, dtype=np.int64)[keep],
        force=force[keep],
        particle=np.arange(n, dtype=np.int64),
        edge_pair=keep.astype(np.int64),
    )


def reflect_network_y(net: ForceNetwork) -> ForceNetwork:
    """The mirror image y -> -y of a Lees-Edwards network (METHODS.md 1.4, decision 5).

    Positions and forces are reflected; the mirrored lattice is again a sheared
    box with offset -delta, and every image shift is re-expressed in its basis
    (exactly: it is the integer solution of r'_e = x'_j + n'_e @ M'.T - x'_i).
    """
    mirror = np.array([1.0, -1.0])
    m = net.cell.matrix
    new_cell = sheared_box_cell(float(m[0, 0]), float(m[1, 1]), -float(m[0, 1]))
    pos = net.positions * mirror
    branch = net.branch * mirror
    s = new_cell.fractional(branch - pos[net.head] + pos[net.tail])
    shift = np.rint(s).astype(np.int64)
    return dataclasses.replace(
        net, positions=pos, cell=new_cell, shift=shift, force=net.force * mirror
    )


def _components(net: ForceNetwork) -> tuple[int, np.ndarray]:
    m = net.n_nodes
    adj = sp.coo_matrix((np.ones(net.n_edges), (net.tail, net.head)), shape=(m, m))
    return connected_components(adj, directed=False)


def giant_component(net: ForceNetwork) -> tuple[ForceNetwork, int, int]:
    """Restrict to the largest connected component that has edges (decision 6).

    Returns ``(network, n_dropped_components, n_dropped_nodes)``; isolated nodes
    (rattlers, particles without a force) count as dropped components too.
    Raises DataFormatError if the network has no edge.
    """
    if net.n_edges == 0:
        raise DataFormatError("the force network has no edge (no pair with a non-zero force)")
    n_comp, labels = _components(net)
    sizes = np.bincount(labels, minlength=n_comp)
    giant = int(np.argmax(sizes))
    keep_node = labels == giant
    new_index = np.cumsum(keep_node) - 1
    keep_edge = keep_node[net.tail]
    out = ForceNetwork(
        positions=net.positions[keep_node],
        cell=net.cell,
        tail=new_index[net.tail[keep_edge]],
        head=new_index[net.head[keep_edge]],
        shift=net.shift[keep_edge],
        force=net.force[keep_edge],
        particle=net.particle[keep_node],
        edge_pair=net.edge_pair[keep_edge],
    )
    return out, int(n_comp - 1), int(net.n_nodes - out.n_nodes)


def laplacian(
    tail: np.ndarray, head: np.ndarray, n_nodes: int, conductance: np.ndarray | None = None
) -> sp.csc_matrix:
    """The weighted graph Laplacian B C B^T (C = diag(conductance), default 1), CSC.

    Self-loops (tail == head, an edge to the node's own image) contribute nothing.
    """
    c = np.ones(tail.shape[0]) if conductance is None else np.asarray(conductance, float)
    rows = np.concatenate([tail, head, tail, head])
    cols = np.concatenate([tail, head, head, tail])
    vals = np.concatenate([c, c, -c, -c])
    return sp.csc_matrix((vals, (rows, cols)), shape=(n_nodes, n_nodes))


def solve_laplacian(lap: sp.spmatrix, rhs: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Solve L psi = rhs (rhs (M, k)) with the gauge psi = 0 at one node per component.

    ``labels`` are the connected-component labels. Each component's right-hand side
    must sum to zero (it does for rhs = -B f); the grounded system is SPD and is
    factorized once by CHOLMOD (scikit-sparse) when available, else by SuperLU.
    """
    m = lap.shape[0]
    _, first = np.unique(labels, return_index=True)
    free = np.ones(m, dtype=bool)
    free[first] = False
    idx = np.flatnonzero(free)
    psi = np.zeros((m, rhs.shape[1]))
    if idx.size == 0:
        return psi
    reduced = lap[idx][:, idx].tocsc()
    psi[idx] = _spd_solve(reduced, rhs[idx])
    return psi


def _spd_solve(matrix: sp.csc_matrix, rhs: np.ndarray) -> np.ndarray:
    try:
        from sksparse.cholmod import cholesky
    except ImportError:  # pragma: no cover - depends on the installation
        from scipy.sparse.linalg import splu

        lu = splu(
            matrix,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        return lu.solve(rhs)
    return cholesky(matrix)(rhs)


@dataclasses.dataclass(frozen=True)
class BalancedForces:
    """The balance projection of one network (METHODS.md 1.2)."""

    force: np.ndarray  # (E, 2) f~, exactly balanced
    psi: np.ndarray  # (M, 2) gauge potential, psi = 0 on one node per component
    body: np.ndarray  # (M, 2) b = -B f, the body force (drag) removed


def balance_forces(net: ForceNetwork, weights: np.ndarray | None = None) -> BalancedForces:
    """Least-squares balanced forces: f~ = f + W^-1 B^T psi with (B W^-1 B^T) psi = b.

    ``weights`` w_e > 0 (default 1, decision 6: unweighted). METHODS.md 1.2.
    """
    body = -net.net_force()
    conductance = None if weights is None else 1.0 / np.asarray(weights, float)
    lap = laplacian(net.tail, net.head, net.n_nodes, conductance)
    _, labels = _components(net)
    psi = solve_laplacian(lap, body, labels)
    delta = psi[net.head] - psi[net.tail]
    if conductance is not None:
        delta = delta * conductance[:, None]
    return BalancedForces(force=net.force + delta, psi=psi, body=body)
