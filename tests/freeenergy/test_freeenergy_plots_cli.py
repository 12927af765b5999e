"""Plots of stage 6 draw without error; ``forcespace freeenergy`` runs end to end."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import pytest

from forcespace.commands import freeenergy as cmd
from forcespace.freeenergy.curve import FreeEnergyCurve
from forcespace.plots import freeenergy as plots
from forcespace.potential.analytic import gaussian_potential


def test_cli_then_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pot = gaussian_potential(0.3, 2.0, 8.0, spacing=0.2).save(tmp_path / "v.h5")
    toml = tmp_path / "fe.toml"
    toml.write_text(
        "[freeenergy]\nmu_grid = [0.3, 0.33, 0.36, 0.39, 0.42]\npaper_n_v = [16, 32]\n"
        "paper_n_mc = [40, 40]\npaper_fit_n_v = [32]\nmechanical_mu = [0.3, 0.36, 0.42]\n"
        "n_tune_sweeps = 10\nrecord_every = 2\nbox_move_every = 1\n"
    )
    out = tmp_path / "fe.h5"
    parser = argparse.ArgumentParser()
    cmd.add_arguments(parser)
    args = parser.parse_args(
        [str(pot), "-o", str(out), "--params", str(toml), "--n-v", "32", "--n-sweeps", "40",
         "--npt-sweeps", "600", "--no-progress"]
    )  # fmt: skip
    assert cmd.run(args) == 0
    assert "mu* =" in capsys.readouterr().out
    curve = FreeEnergyCurve.load(out)
    assert set(curve.estimates()) == {"paper", "mechanical", "npt"}
    for fn in (
        plots.plot_epsilon, plots.plot_free_energy, plots.plot_nv_scaling,
        plots.plot_convergence, plots.plot_mechanical,
    ):  # fmt: skip
        fig, ax = plt.subplots()
        assert fn(curve, ax=ax) is ax
        plt.close(fig)
