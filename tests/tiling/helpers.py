"""Shared helpers for the tiling tests: small synthetic snapshots, cached per session."""

from __future__ import annotations

import functools

import numpy as np

from forcespace.suspension.snapshot import Snapshot
from forcespace.tiling.network import balance_forces, network_from_snapshot
from forcespace.tiling.synthetic import random_snapshot, snapshot_from_forces


@functools.lru_cache(maxsize=16)
def random_frame(n: int = 200, seed: int = 1, le_fraction: float = 0.37, gap_max: float = 0.5):
    """A relaxed bidisperse packing with random forces (cached: relaxation costs ~0.1 s)."""
    return random_snapshot(n, np.random.default_rng(seed), le_fraction=le_fraction, gap_max=gap_max)


def balanced_copy(snap: Snapshot) -> Snapshot:
    """The same configuration with its pair forces replaced by their balanced projection."""
    net = network_from_snapshot(snap)
    f = balance_forces(net).force
    full = np.zeros((snap.pair_i.shape[0], 2))
    full[net.edge_pair] = f
    return snapshot_from_forces(
        np.asarray(snap.positions),
        np.asarray(snap.radii),
        snap.cell,
        (snap.pair_i, snap.pair_j, snap.pair_shift),
        full,
        shear_rate=snap.shear_rate,
        sigma=snap.sigma,
    )
