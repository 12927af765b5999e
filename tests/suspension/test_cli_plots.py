"""The ``forcespace simulate`` subcommand and the stage-1 plots."""

from __future__ import annotations

import argparse

import pytest

from forcespace.commands import simulate as cmd
from forcespace.errors import DataFormatError, ParameterError

ARGS = [
    "--n-particles",
    "40",
    "--phi",
    "0.7",
    "--sigma",
    "10",
    "--equilibration-strain",
    "0.02",
    "--n-snapshots",
    "2",
    "--snapshot-strain-interval",
    "0.01",
    "--no-progress",
]


def _parse(argv):
    parser = argparse.ArgumentParser()
    cmd.add_arguments(parser)
    return parser.parse_args(argv)


def test_simulate_command_writes_trajectory_and_gsd(tmp_path, capsys):
    from forcespace.suspension.run import Trajectory

    out = tmp_path / "t.h5"
    args = _parse(["-o", str(out), "--gsd", str(tmp_path / "t.gsd"), *ARGS])
    assert cmd.run(args) == 0
    traj = Trajectory.load(out)
    assert len(traj.snapshots) == 2
    assert (tmp_path / "t.gsd").exists()
    assert "eta_r=" in capsys.readouterr().out


def test_config_file_and_errors(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text("[suspension]\nn_particles = 40\nphi = 0.95\n")
    with pytest.raises(ParameterError, match="phi"):
        cmd.build_params(_parse(["-o", str(tmp_path / "x.h5"), "--config", str(cfg)]))
    with pytest.raises(DataFormatError, match=r"missing\.toml"):
        cmd.build_params(_parse(["-o", "x.h5", "--config", str(tmp_path / "missing.toml")]))
    cfg.write_text("[suspension\n")
    with pytest.raises(DataFormatError, match="invalid TOML"):
        cmd.build_params(_parse(["-o", "x.h5", "--config", str(cfg)]))
    assert not (tmp_path / "x.h5").exists()


def test_plots(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from forcespace.plots.suspension import plot_rheology, plot_snapshot
    from forcespace.suspension.params import SuspensionParams
    from forcespace.suspension.run import simulate

    traj = simulate(
        SuspensionParams(n_particles=40, phi=0.7, equilibration_strain=0.01, n_snapshots=1)
    )
    assert plot_rheology(traj).get_ylabel().startswith(r"$\eta_r")
    assert plot_snapshot(traj.snapshots[0]) is not None
