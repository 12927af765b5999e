"""Bad studies fail with one clear line naming the cause, exit status 2, and touch nothing.

Cases: unknown keys (top level and in a stage table), impossible grids (phi out of
(0, 0.9), a negative stress, a repeated point), a missing upstream result, a
corrupt HDF5 result (garbage bytes; a complete-marked file with a field removed).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import pytest

from forcespace.cli import main
from forcespace.report.load import find_study_file, open_study
from forcespace.studies import study_path

from .helpers import folder_hashes


def _fails(capsys: pytest.CaptureFixture[str], args: list[str], *needles: str) -> str:
    status = main(args)
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("forcespace: error: ")
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _study_with(tmp_path: Path, old: str, new: str) -> Path:
    text = study_path("tiny").read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("old", "new", "needles"),
    [
        ('name = "tiny"', 'name = "tiny"\ncolour = "red"', ("unknown key colour",)),
        ("n_particles = 40", "n_particle = 40", ("simulate.n_particle",)),
        ("phi = [0.76, 0.8]", "phi = [0.76, 0.95]", ("phi=0.95",)),
        ("sigma = [10, 100]", "sigma = [10, -1]", ("sigma",)),
        ("sigma = [10, 100]", "sigma = [10, 10]", ("appears twice",)),
        ("n_sweeps = 20\nn_tune", "n_sweeps = -3\nn_tune", ("n_sweeps",)),
    ],
)
def test_invalid_study_files(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, old: str, new: str, needles: tuple
) -> None:
    study = _study_with(tmp_path, old, new)
    root = tmp_path / "root"
    _fails(capsys, ["run", str(study), "--root", str(root), "--no-progress"], "bad.toml", *needles)
    assert not (root / "results").exists()  # nothing was started


def test_missing_upstream_result(capsys: pytest.CaptureFixture[str], study_copy: Path) -> None:
    results = open_study(study_copy)
    victim = results.task("tile", results.grid[1]).path
    victim.unlink()
    before = folder_hashes(study_copy)
    _fails(capsys, ["report", str(study_copy)], victim.name, "tile[phi0.76_sigma100]")
    assert folder_hashes(study_copy) == before


def test_corrupt_result_file(capsys: pytest.CaptureFixture[str], study_copy: Path) -> None:
    results = open_study(study_copy)
    victim = results.task("correlate", results.grid[0]).path
    victim.write_bytes(b"this is not HDF5" * 100)
    before = folder_hashes(study_copy)
    _fails(capsys, ["report", str(study_copy)], victim.name)
    assert folder_hashes(study_copy) == before


def test_malformed_complete_result_stops_the_run(
    capsys: pytest.CaptureFixture[str], study_copy: Path
) -> None:
    results = open_study(study_copy)
    calibrate = results.task("calibrate").path
    rheology = results.task("rheology").path
    with h5py.File(calibrate, "r+") as handle:  # still marked complete, a field is gone
        del handle["mu_star"]
    rheology.unlink()  # so that the run needs the damaged upstream result
    before = folder_hashes(study_copy)
    study = study_copy / "study.toml"
    _fails(
        capsys,
        ["run", str(study), "--root", str(study_copy), "--scheduler", "serial", "--no-progress"],
        calibrate.name,
        "mu_star",
    )
    after = folder_hashes(study_copy)
    assert after == before  # no result written, none changed
    assert not rheology.exists()


def test_report_of_a_folder_without_study_file(
    capsys: pytest.CaptureFixture[str], study_copy: Path
) -> None:
    (study_copy / "study.toml").unlink()
    _fails(capsys, ["report", str(study_copy)], "--study")
    shutil.copyfile(study_path("tiny"), study_copy / "elsewhere.toml")
    assert find_study_file(study_copy) == study_copy / "elsewhere.toml"
    shutil.copyfile(study_path("demo"), study_copy / "other.toml")
    _fails(capsys, ["report", str(study_copy)], "2 *.toml files")


def test_a_grid_too_small_for_the_flow_diagram_fails_before_any_task(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    study = _study_with(tmp_path, "sigma = [10, 100]", "sigma = [10]")
    root = tmp_path / "root"
    _fails(capsys, ["run", str(study), "--root", str(root), "--no-progress"],
           "two phi and two sigma", "has 2 and 1")  # fmt: skip
    assert not (root / "results").exists()  # nothing was started
