"""Plots of stage 7 draw without error; the grid reader and ``forcespace rheology`` CLI."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from forcespace.commands import rheology as cmd
from forcespace.errors import DataFormatError
from forcespace.plots import rheology as plots
from forcespace.rheology.diagram import FlowDiagram, flow_diagram
from forcespace.rheology.grid import load_grid
from forcespace.rheology.wyart_cates import WyartCates

WC = WyartCates(phi_j0=0.84, phi_jmu=0.795, sigma_star=2.0, beta=1.2, alpha_s=1.5)
PHI = np.array([0.76, 0.78, 0.79, 0.80])
SIGMA = np.array([0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0])


def _rows() -> list[str]:
    rows = ["phi,sigma,mu_star,mu_star_err,eta_sim,mu_sim,frictional_fraction"]
    for phi in PHI:
        for s in SIGMA:
            mu = 0.29 + 0.1 / (1 + s / 5) * (0.8 - phi + 0.02) / 0.06
            eta = float(WC.eta_r(phi, s)) if phi < 0.795 else float("nan")
            mu_sim = mu + 0.01
            frac = float(WC.frictional_fraction(s))
            rows.append(f"{phi},{s},{mu},0.002,{'' if np.isnan(eta) else eta},{mu_sim},{frac}")
    return rows


@pytest.fixture(scope="module")
def grid_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("grid") / "grid.csv"
    path.write_text("\n".join(_rows()) + "\n")
    return path


def test_grid_reader(grid_csv: Path, tmp_path: Path) -> None:
    grid = load_grid(grid_csv)
    assert grid["mu_star"].shape == (4, 8)
    np.testing.assert_array_equal(grid["phi"], PHI)
    assert np.isnan(grid["eta_sim"][3]).all()
    bad = tmp_path / "bad.csv"
    bad.write_text("phi,sigma,mu_star\n0.78,10,abc\n")
    with pytest.raises(DataFormatError, match="line 2"):
        load_grid(bad)
    bad.write_text("phi,sigma\n0.78,10\n")
    with pytest.raises(DataFormatError, match="mu_star"):
        load_grid(bad)


def test_cli_and_plots(grid_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    cmd.add_arguments(parser)
    out = tmp_path / "fd.h5"
    assert cmd.run(parser.parse_args([str(grid_csv), "-o", str(out)])) == 0
    assert "phi_DST" in capsys.readouterr().out
    fd = FlowDiagram.load(out)
    assert fd.wyart_cates is not None and fd.mu_c == pytest.approx(fd.mu_star[3, 7])
    for fn in (
        plots.plot_mu_star, plots.plot_dst_condition, plots.plot_viscosity, plots.plot_eta_vs_mu,
        plots.plot_flow_curves, plots.plot_flow_diagram, plots.plot_mu_comparison,
    ):  # fmt: skip
        fig, ax = plt.subplots()
        assert fn(fd, ax=ax) is ax
        plt.close(fig)


def test_plots_without_simulation() -> None:
    fd = flow_diagram(
        np.array([0.78, 0.80]), np.array([1.0, 10.0, 100.0]),
        np.array([[0.40, 0.36, 0.33], [0.37, 0.32, 0.30]]),
    )  # fmt: skip
    ax = plots.plot_flow_diagram(fd)
    assert ax is not None
    with pytest.raises(ValueError, match="simulated"):
        plots.plot_mu_comparison(fd)
    plt.close("all")
