"""Malformed command-line inputs: one line naming the file or key and the cause, exit 2.

Generated from small valid inputs (the shipped ``tiny`` study, a stage TOML, a saved
ForceTiling, an analytic potential, LF_DEM-like text), each case breaks one thing:
a file that is not UTF-8, an output path that is a file or cannot be written, a
result of the wrong type, a parameter that is inf or NaN or leaves nothing to
compute, a state point out of range. Every case asserts exit status 2, exactly one
stderr line that names what is wrong, and that no file of the input and output
folders changed (same names, same bytes).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from forcespace.cli import main
from forcespace.studies import study_path

TINY = study_path("tiny").read_text(encoding="utf-8")


@dataclasses.dataclass(frozen=True)
class Inputs:
    """The valid inputs of one case (under ``inp``) and its output folder ``out``."""

    inp: Path
    out: Path

    @property
    def study(self) -> Path:
        return self.inp / "tiny.toml"

    @property
    def tiling(self) -> Path:
        return self.inp / "tiling.h5"

    @property
    def potential(self) -> Path:
        return self.inp / "potential.h5"

    @property
    def a_file(self) -> Path:
        """A plain file in the output folder (a bad parent or a bad folder)."""
        return self.out / "existing.txt"

    def write(self, name: str, data: bytes | str) -> Path:
        path = self.inp / name
        path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
        return path


@pytest.fixture(scope="module")
def saved_results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    """A small ForceTiling, the analytic zero potential and a trajectory without
    snapshots, saved once (their bytes)."""
    from forcespace.potential.analytic import zero_potential
    from forcespace.suspension.params import SuspensionParams
    from forcespace.suspension.run import simulate
    from forcespace.tiling.build import TilingParams, build_tiling
    from forcespace.tiling.synthetic import random_snapshot

    folder = tmp_path_factory.mktemp("results")
    snap = random_snapshot(60, np.random.default_rng(3))
    tiling = build_tiling(snap, TilingParams()).save(folder / "tiling.h5")
    potential = zero_potential().save(folder / "potential.h5")
    params = SuspensionParams(
        n_particles=16, phi=0.5, equilibration_strain=0.002, n_snapshots=0, solver="splu"
    )
    empty = simulate(params).save(folder / "empty.h5")
    return {
        "tiling.h5": tiling.read_bytes(),
        "potential.h5": potential.read_bytes(),
        "empty.h5": empty.read_bytes(),
    }


@pytest.fixture
def inputs(tmp_path: Path, saved_results: dict[str, bytes]) -> Inputs:
    inp, out = tmp_path / "in", tmp_path / "out"
    inp.mkdir()
    out.mkdir()
    case = Inputs(inp, out)
    case.write("tiny.toml", TINY)
    for name, data in saved_results.items():
        case.write(name, data)
    case.a_file.write_text("not a folder\n", encoding="utf-8")
    (out / "kept.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    return case


def _tree(*folders: Path) -> dict[str, str]:
    """Every file under ``folders``: relative name -> sha256 of its bytes."""
    out = {}
    for folder in folders:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                out[str(path.relative_to(folder.parent))] = hashlib.sha256(
                    path.read_bytes()
                ).hexdigest()
    return out


def _study(c: Inputs, old: str, new: str) -> Path:
    assert old in TINY, old
    return c.write("bad.toml", TINY.replace(old, new, 1))


LATIN1 = b"# caf\xe9 au lait\n"
RANDOM = bytes(np.random.default_rng(7).integers(0, 256, 300, dtype=np.uint8))
LFDEM_HEAD = "# LF_DEM version v1\n# np 2\n# Lx 10\n# Ly 0\n# Lz 10\n"

Case = tuple[Callable[[Inputs], list[str]], tuple[str, ...]]

CASES: dict[str, Case] = {
    # --- not UTF-8: the file and the byte offset -----------------------------------
    "study latin-1 comment": (
        lambda c: ["run", str(c.write("s.toml", TINY.encode() + LATIN1)), "--root", str(c.out)],
        ("s.toml", "not UTF-8", f"offset {len(TINY.encode()) + 5}"),
    ),
    "study random bytes": (
        lambda c: ["run", str(c.write("s.toml", RANDOM)), "--root", str(c.out), "--dry-run"],
        ("s.toml", "not UTF-8", "offset"),
    ),
    "study latin-1 for --status": (
        lambda c: ["run", str(c.write("s.toml", LATIN1 + TINY.encode())), "--status"],
        ("s.toml", "not UTF-8", "offset 5"),
    ),
    "simulate --config latin-1": (
        lambda c: [
            "simulate",
            "-o",
            str(c.out / "t.h5"),
            "--config",
            str(c.write("c.toml", b"n_particles = 40\n" + LATIN1)),
        ],
        ("c.toml", "not UTF-8", "offset 22", "line 2"),
    ),
    "correlate --params random bytes": (
        lambda c: [
            "correlate",
            str(c.tiling),
            "-o",
            str(c.out / "g2.h5"),
            "--params",
            str(c.write("p.toml", RANDOM)),
        ],
        ("p.toml", "not UTF-8"),
    ),
    "mc --params latin-1": (
        lambda c: [
            "mc",
            "zero",
            "-o",
            str(c.out / "mc.h5"),
            "--params",
            str(c.write("p.toml", LATIN1)),
        ],
        ("p.toml", "not UTF-8", "offset 5"),
    ),
    "freeenergy --params latin-1": (
        lambda c: [
            "freeenergy",
            str(c.potential),
            "-o",
            str(c.out / "f.h5"),
            "--params",
            str(c.write("p.toml", LATIN1)),
        ],
        ("p.toml", "not UTF-8"),
    ),
    "LF_DEM par file latin-1": (
        lambda c: [
            "tile",
            "-o",
            str(c.out / "tilings"),
            "--lfdem",
            str(c.write("par_x.dat", LFDEM_HEAD.encode() + LATIN1)),
            str(c.write("int_x.dat", LFDEM_HEAD)),
        ],
        ("par_x.dat", "not UTF-8", f"offset {len(LFDEM_HEAD) + 5}", "line 6"),
    ),
    "LF_DEM int file random bytes": (
        lambda c: [
            "tile",
            "-o",
            str(c.out / "tilings"),
            "--lfdem",
            str(c.write("par_x.dat", LFDEM_HEAD)),
            str(c.write("int_x.dat", RANDOM)),
        ],
        ("int_x.dat", "not UTF-8"),
    ),
    # --- output paths that cannot be written ---------------------------------------
    "tile -o under a file": (
        lambda c: ["tile", str(c.tiling), "-o", str(c.a_file / "tilings")],
        ("existing.txt", "is a file, not a folder"),
    ),
    "tile -o is a file": (
        lambda c: ["tile", str(c.tiling), "-o", str(c.a_file)],
        ("existing.txt", "is a file, not a folder"),
    ),
    "run --root is a file": (
        lambda c: ["run", str(c.study), "--root", str(c.a_file), "--no-progress"],
        ("existing.txt", "is a file, not a folder"),
    ),
    "run --root under a file": (
        lambda c: ["run", str(c.study), "--root", str(c.a_file / "root"), "--no-progress"],
        ("existing.txt", "is a file, not a folder"),
    ),
    "run --dry-run --root is a file": (
        lambda c: ["run", str(c.study), "--root", str(c.a_file), "--dry-run"],
        ("existing.txt", "is a file, not a folder"),
    ),
    "demo --root is a file": (
        lambda c: ["demo", "--study", "tiny", "--root", str(c.a_file), "--no-progress"],
        ("existing.txt", "is a file, not a folder"),
    ),
    "simulate -o under a file": (
        lambda c: ["simulate", "-o", str(c.a_file / "t.h5"), "--n-particles", "20"],
        ("existing.txt", "is a file, not a folder"),
    ),
    "simulate -o is a folder": (
        lambda c: ["simulate", "-o", str(c.out), "--n-particles", "20"],
        ("out", "is a folder, not a file"),
    ),
    "simulate --checkpoint under a file": (
        lambda c: [
            "simulate",
            "-o",
            str(c.out / "t.h5"),
            "--checkpoint",
            str(c.a_file / "ck.h5"),
        ],
        ("ck.h5", "is a file, not a folder"),
    ),
    "potential -o under a file": (
        lambda c: ["potential", str(c.tiling), "-o", str(c.a_file / "v.h5")],
        ("existing.txt", "is a file, not a folder"),
    ),
    "mc -o under a file": (
        lambda c: ["mc", "zero", "-o", str(c.a_file / "deep" / "mc.h5")],
        ("existing.txt", "is a file, not a folder"),
    ),
    "rheology -o under a file": (
        lambda c: [
            "rheology",
            str(c.write("g.csv", "phi,sigma,mu_star\n")),
            "-o",
            str(c.a_file / "d.h5"),
        ],
        ("existing.txt", "is a file, not a folder"),
    ),
    # --- a result of the wrong type ------------------------------------------------
    "potential given a ForceTiling": (
        lambda c: ["potential", str(c.tiling), "-o", str(c.out / "v.h5")],
        ("tiling.h5", "ForceTiling", "PairCorrelation"),
    ),
    "mc given a ForceTiling": (
        lambda c: ["mc", str(c.tiling), "-o", str(c.out / "mc.h5"), "--no-progress"],
        ("tiling.h5", "ForceTiling", "EffectivePotential"),
    ),
    "freeenergy given a ForceTiling": (
        lambda c: ["freeenergy", str(c.tiling), "-o", str(c.out / "f.h5"), "--no-progress"],
        ("tiling.h5", "ForceTiling", "EffectivePotential"),
    ),
    "tile given a potential": (
        lambda c: ["tile", str(c.potential), "-o", str(c.out / "tilings"), "--no-progress"],
        ("potential.h5", "EffectivePotential", "Trajectory"),
    ),
    "correlate given a potential": (
        lambda c: ["correlate", str(c.potential), "-o", str(c.out / "g2.h5"), "--no-progress"],
        ("potential.h5", "EffectivePotential", "ForceTiling"),
    ),
    # --- values from which no result can come --------------------------------------
    "simulate --sigma inf": (
        lambda c: ["simulate", "-o", str(c.out / "t.h5"), "--sigma", "inf"],
        ("sigma=inf", "finite"),
    ),
    "simulate --kn inf": (
        lambda c: ["simulate", "-o", str(c.out / "t.h5"), "--kn", "inf"],
        ("kn=inf", "finite"),
    ),
    "simulate --equilibration-strain inf": (
        lambda c: ["simulate", "-o", str(c.out / "t.h5"), "--equilibration-strain", "inf"],
        ("equilibration_strain=inf", "finite"),
    ),
    "simulate --phi nan": (
        lambda c: ["simulate", "-o", str(c.out / "t.h5"), "--phi", "nan"],
        ("phi=nan", "finite"),
    ),
    "simulate zero strain": (
        lambda c: [
            "simulate",
            "-o",
            str(c.out / "t.h5"),
            "--equilibration-strain",
            "0",
            "--n-snapshots",
            "1",
        ],
        ("equilibration_strain=0", "no strain"),
    ),
    "simulate --config kn = inf": (
        lambda c: [
            "simulate",
            "-o",
            str(c.out / "t.h5"),
            "--config",
            str(c.write("c.toml", "kn = inf\n")),
        ],
        ("c.toml", "kn=inf", "finite"),
    ),
    "study kn = inf": (
        lambda c: [
            "run",
            str(_study(c, "n_particles = 40", "n_particles = 40\nkn = inf")),
            "--root",
            str(c.out / "root"),
            "--no-progress",
        ],
        ("bad.toml", "kn=inf", "finite"),
    ),
    "study equilibration_strain = inf": (
        lambda c: [
            "run",
            str(_study(c, "equilibration_strain = 0.05", "equilibration_strain = inf")),
            "--root",
            str(c.out / "root"),
            "--no-progress",
        ],
        ("bad.toml", "equilibration_strain=inf", "finite"),
    ),
    "study n_snapshots = 0": (
        lambda c: [
            "run",
            str(_study(c, "n_snapshots = 3", "n_snapshots = 0")),
            "--root",
            str(c.out / "root"),
            "--no-progress",
        ],
        ("simulate.n_snapshots=0", "at least one snapshot"),
    ),
    "study nan in a mu grid": (
        lambda c: [
            "run",
            str(_study(c, "mechanical_mu = [0.1, 0.3,", "mechanical_mu = [0.1, nan,")),
            "--root",
            str(c.out / "root"),
            "--dry-run",
        ],
        ("bad.toml", "mechanical_mu[1]=nan", "finite"),
    ),
    "tile --sigma-box inf": (
        lambda c: ["tile", str(c.tiling), "-o", str(c.out / "tilings"), "--sigma-box", "inf"],
        ("sigma_box=inf", "finite"),
    ),
    "mc --f-p-star nan": (
        lambda c: ["mc", "zero", "-o", str(c.out / "mc.h5"), "--f-p-star", "nan"],
        ("f_p_star=nan", "finite"),
    ),
    "correlate --h-max inf": (
        lambda c: ["correlate", str(c.tiling), "-o", str(c.out / "g2.h5"), "--h-max", "inf"],
        ("h_max=inf", "finite"),
    ),
    "potential --h-co inf": (
        lambda c: ["potential", str(c.tiling), "-o", str(c.out / "v.h5"), "--h-co", "inf"],
        ("h_co=inf", "finite"),
    ),
    "rheology --mu-c inf": (
        lambda c: [
            "rheology",
            str(c.write("g.csv", "phi,sigma,mu_star\n")),
            "-o",
            str(c.out / "d.h5"),
            "--mu-c",
            "inf",
        ],
        ("mu_c=inf", "finite"),
    ),
    # --- the command line ----------------------------------------------------------
    "run --dry-run --point out of range": (
        lambda c: ["run", str(c.study), "--root", str(c.out), "--dry-run", "--point", "99"],
        ("--point 99", "[0, 3]", "4 state points"),
    ),
    "run --status --point negative": (
        lambda c: ["run", str(c.study), "--root", str(c.out), "--status", "--point", "-1"],
        ("--point -1", "[0, 3]"),
    ),
    "run --point out of range": (
        lambda c: ["run", str(c.study), "--root", str(c.out), "--point", "4", "--no-progress"],
        ("--point 4", "[0, 3]"),
    ),
    "run an unknown study name": (
        lambda c: ["run", "no-such-study", "--dry-run"],
        ("no-such-study", "no such study file", "demo, paper, tiny"),
    ),
    "run --workers 0": (
        lambda c: ["run", str(c.study), "--root", str(c.out / "root"), "--workers", "0"],
        ("--workers=0", "at least 1"),
    ),
    "demo --workers -2": (
        lambda c: ["demo", "--root", str(c.out / "demo"), "--workers", "-2"],
        ("--workers=-2", "at least 1"),
    ),
    "tile a trajectory without snapshots": (
        lambda c: ["tile", str(_empty_trajectory(c)), "-o", str(c.out / "tilings")],
        ("empty.h5", "no snapshot to tile"),
    ),
}


def _empty_trajectory(c: Inputs) -> Path:
    """A valid trajectory file that holds a rheology series but no snapshot."""
    return c.inp / "empty.h5"


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_input_is_one_line_and_exit_2(
    name: str, inputs: Inputs, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(inputs.inp)  # a default ./<study name> root lands in the input folder
    make_args, needles = CASES[name]
    args = make_args(inputs)
    before = _tree(inputs.inp, inputs.out)
    status = main(args)
    err = capsys.readouterr().err
    assert status == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("forcespace: error: "), err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert "Traceback" not in err
    assert _tree(inputs.inp, inputs.out) == before


def test_permission_denied_on_the_output_folder(
    inputs: Inputs, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A folder without write permission (simulated: the tests may run as root)."""
    locked = inputs.out / "locked"
    locked.mkdir()
    real_access = os.access

    def access(path: os.PathLike | str, mode: int, **kwargs: object) -> bool:
        if Path(path) == locked and mode & os.W_OK:
            return False
        return real_access(path, mode, **kwargs)

    monkeypatch.setattr(os, "access", access)
    before = _tree(inputs.inp, inputs.out)
    for args in (
        ["tile", str(inputs.tiling), "-o", str(locked / "tilings")],
        ["potential", str(inputs.tiling), "-o", str(locked / "v.h5")],
        ["run", str(inputs.study), "--root", str(locked), "--no-progress"],
    ):
        assert main(args) == 2
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1 and "permission denied on" in lines[0] and "locked" in lines[0]
    assert _tree(inputs.inp, inputs.out) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores folder permissions")
def test_permission_denied_for_real(inputs: Inputs, capsys: pytest.CaptureFixture[str]) -> None:
    locked = inputs.out / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert main(["tile", str(inputs.tiling), "-o", str(locked / "tilings")]) == 2
        assert "permission denied on" in capsys.readouterr().err
    finally:
        locked.chmod(0o700)
