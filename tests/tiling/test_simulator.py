"""On a forcespace snapshot: the drag recovered from the pair forces is the simulator's own."""

from __future__ import annotations

import numpy as np
import pytest

from forcespace.tiling.build import TilingParams, build_tiling
from forcespace.tiling.network import network_from_snapshot

run = pytest.importorskip("forcespace.suspension.run", reason="stage 1 not available yet")


@pytest.mark.slow
def test_recovered_drag_is_the_hydrodynamic_force():
    from forcespace.suspension.params import SuspensionParams

    params = SuspensionParams(
        n_particles=100, phi=0.76, sigma=10.0, equilibration_strain=0.05, n_snapshots=1
    )
    snap = run.simulate(params).snapshots[-1]
    net = network_from_snapshot(snap)
    body = -net.net_force()
    drag = np.zeros((snap.n_particles, 2))
    drag[net.particle] = body
    scale = np.abs(snap.drag_force).max()
    np.testing.assert_allclose(drag, snap.drag_force, atol=1e-8 * scale)
    t = build_tiling(snap, TilingParams())
    assert t.period_error < 1e-12 and t.sigma == pytest.approx(15.0)
