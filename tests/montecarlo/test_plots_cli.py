"""Plots and CLI subcommands of stages 4-5 (smoke tests on tiny inputs)."""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import matplotlib
import numpy as np

from forcespace.commands import mc as mc_command
from forcespace.montecarlo import MonteCarloParams, MonteCarloRun, monte_carlo
from forcespace.plots.montecarlo import plot_g2_comparison, plot_mu_histogram, plot_mu_trajectory
from forcespace.plots.potential import plot_potential, plot_potential_cuts
from forcespace.potential import gaussian_potential, hard_core_potential

matplotlib.use("Agg")


def test_plots_draw(tmp_path):
    import matplotlib.pyplot as plt

    v = gaussian_potential(1.0, 1.0, 4.0)
    run = monte_carlo(v, MonteCarloParams(n_vertices=30, n_sweeps=40, n_tune_sweeps=5,
                                          box_move_every=1, record_every=2))  # fmt: skip
    assert plot_potential(hard_core_potential(), h_max=2.0, n=21).get_xlabel().startswith("$h_x$")
    assert len(plot_potential_cuts(v).lines) == 5
    assert len(plot_mu_trajectory(run).lines) == 1
    plot_mu_histogram(run)
    edges = np.linspace(-2, 2, 9)
    g = SimpleNamespace(x_edges=edges, y_edges=edges, g2=np.ones((8, 8)))
    axes = plot_g2_comparison(g, g)
    assert len(axes) == 3
    plt.close("all")


def test_mc_subcommand(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    mc_command.add_arguments(parser)
    out = tmp_path / "mc.h5"
    args = parser.parse_args(
        ["zero", "-o", str(out), "--n-vertices", "20", "--n-sweeps", "20", "--n-tune-sweeps",
         "5", "--record-every", "5", "--no-progress"]
    )  # fmt: skip
    assert mc_command.run(args) == 0
    assert "N_v=20" in capsys.readouterr().out
    assert MonteCarloRun.load(out).mu.shape == (4,)


def test_potential_subcommand(tmp_path, capsys):
    from forcespace.commands import potential as potential_command
    from forcespace.correlation.g2 import CorrelationParams, pair_correlation

    rng = np.random.default_rng(0)
    lattice = np.array([[30.0, 0.0], [0.0, 30.0]])
    frames = [SimpleNamespace(heights=rng.random((200, 2)) @ lattice.T, lattice=lattice)]
    pc = pair_correlation(frames, CorrelationParams(n_bootstrap=0))
    pc_path = pc.save(tmp_path / "g2.h5")
    parser = argparse.ArgumentParser()
    potential_command.add_arguments(parser)
    out = tmp_path / "v.h5"
    args = parser.parse_args([str(pc_path), "-o", str(out), "--min-counts", "5"])
    assert potential_command.run(args) == 0
    assert "cut-off" in capsys.readouterr().out
    assert out.is_file()
