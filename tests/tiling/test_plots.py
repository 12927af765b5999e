"""The stage-2 figures draw (Agg backend) without error and return their Axes."""

from __future__ import annotations

import matplotlib.pyplot as plt

from forcespace.plots.tiling import plot_force_network, plot_tiling
from forcespace.tiling.build import build_tiling

from .helpers import random_frame


def test_fig1a_and_fig1b(tmp_path):
    snap = random_frame(n=80, seed=5)
    fig, (a, b) = plt.subplots(1, 2)
    assert plot_force_network(snap, ax=a) is a
    assert plot_tiling(build_tiling(snap), ax=b, copies=1) is b
    assert len(a.collections) == 3 and len(b.collections) >= 10
    fig.savefig(tmp_path / "fig1.png")
    plt.close(fig)
