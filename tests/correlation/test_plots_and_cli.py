"""Plots draw from a result; ``forcespace correlate`` runs end to end on saved frames."""

from __future__ import annotations

import argparse

import matplotlib
import numpy as np
import pytest

from forcespace.commands import correlate
from forcespace.correlation.g2 import CorrelationParams, PairCorrelation, pair_correlation
from forcespace.errors import DataFormatError, ParameterError
from forcespace.plots import correlation as plots

from .helpers import TILTED, ideal_gas

matplotlib.use("Agg")

PARAMS = CorrelationParams(
    h_max=3.0, radial_max=3.0, fit_h_max=0.3, lobe_r_min=0.5, lobe_r_max=3.0, n_bootstrap=5
)


@pytest.fixture(scope="module")
def corr() -> PairCorrelation:
    rng = np.random.default_rng(30)
    return pair_correlation([ideal_gas(rng, 200, TILTED) for _ in range(3)], PARAMS, n_threads=1)


def test_plots_return_axes(corr: PairCorrelation) -> None:
    import matplotlib.pyplot as plt

    axes = plots.plot_g2_maps([corr, corr], titles=["a", "b"], extent=2.0)
    norm = axes[0].collections[0].norm
    assert len(axes) == 2 and norm.vcenter == 1.0 and axes[1].collections[0].norm is norm
    assert plots.plot_radial_fit(corr, log=True).get_xscale() == "log"
    assert plots.plot_lobe_profile(corr).get_xlim() == (0.0, 180.0)
    ax = plots.plot_measure([corr] * 4, [0.76, 0.78, 0.76, 0.78], [1, 1, 10, 10], "theta_1")
    assert len(ax.get_legend().get_texts()) == 2
    with pytest.raises(ParameterError, match="measure"):
        plots.plot_measure([corr], [0.7], [1.0], "nope")
    plt.close("all")


def _args(tmp_path, inputs, **kw) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    correlate.add_arguments(parser)
    argv = [str(p) for p in inputs] + ["-o", str(tmp_path / "g2.h5"), "--no-progress"]
    for key, value in kw.items():
        argv += [f"--{key.replace('_', '-')}", str(value)]
    return parser.parse_args(argv)


def test_correlate_command_on_npz_and_result_files(tmp_path, capsys, corr) -> None:
    rng = np.random.default_rng(31)
    folder = tmp_path / "frames"
    folder.mkdir()
    for k in range(2):
        f = ideal_gas(rng, 100, TILTED)
        np.savez(folder / f"f{k}.npz", heights=f.heights, lattice=f.lattice)
    toml = tmp_path / "p.toml"
    toml.write_text("[correlation]\nradial_max = 3.0\nlobe_r_max = 3.0\nfit_h_max = 0.3\n")
    args = _args(tmp_path, [folder], h_max=3.0, n_bootstrap=3, threads=1)
    args.params = toml
    assert correlate.run(args) == 0
    out = PairCorrelation.load(tmp_path / "g2.h5")
    assert out.n_frames == 2 and out.params.h_max == 3.0 and out.params.n_bootstrap == 3
    assert "g2 of 2 frames" in capsys.readouterr().out
    # a saved result that lacks heights is refused, naming the file
    with pytest.raises(DataFormatError, match="no heights"):
        correlate.load_frame(tmp_path / "g2.h5")
    with pytest.raises(DataFormatError, match="no such file"):
        correlate.frame_paths([tmp_path / "missing.npz"])
