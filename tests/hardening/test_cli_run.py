"""``forcespace run`` does what a user expects: the root of a kept study.toml, --point in
--dry-run and --status, shipped study names, a first progress line that says what it does."""

from __future__ import annotations

import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest

from forcespace.cli import main

TESTS = Path(__file__).resolve().parent.parent
TOY = 'name = "toy"\nseed = 3\n[grid]\nphi = [0.5, 0.6]\nsigma = [1]\n[sample]\nn = 4\n'


@pytest.fixture
def toy_main(monkeypatch: pytest.MonkeyPatch) -> Callable[[Sequence[str]], int]:
    """``forcespace`` with ``run`` bound to the toy stages of tests/study."""
    monkeypatch.syspath_prepend(str(TESTS / "study"))
    from toy_study_stages import toy_cli

    return toy_cli()


@pytest.fixture
def toy_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys, toy_main) -> Path:
    """A finished toy study in ``tmp_path/finished`` with its study.toml kept there."""
    study = tmp_path / "toy.toml"
    study.write_text(TOY, encoding="utf-8")
    root = tmp_path / "finished"
    args = ["run", str(study), "--root", str(root), "--scheduler", "serial", "--no-progress"]
    assert toy_main(args) == 0
    shutil.copy(study, root / "study.toml")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    capsys.readouterr()
    return root


def test_dry_run_and_status_of_a_kept_study_toml_read_its_folder(
    toy_root: Path, toy_main, capsys
) -> None:
    study = str(toy_root / "study.toml")
    assert toy_main(["run", study, "--dry-run"]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[-1] == "toy: 5 tasks, 5 done, 0 to do"
    assert f"results under {toy_root.resolve()}" in captured.err
    assert toy_main(["run", study, "--status"]) == 0
    assert "5 of 5 tasks done" in capsys.readouterr().out
    assert not (Path.cwd() / "toy").exists()  # nothing looked for in ./toy


def test_dry_run_prints_point_numbers_and_respects_point(toy_root: Path, toy_main, capsys) -> None:
    study = str(toy_root / "study.toml")
    assert toy_main(["run", study, "--dry-run"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()[:-1]]
    assert {(r[1], r[2].split("[")[-1]) for r in rows if r[1] != "-"} == {
        ("0", "phi0.5_sigma1]"),
        ("1", "phi0.6_sigma1]"),
    }
    assert [r[2] for r in rows if r[1] == "-"] == ["summary"]
    assert toy_main(["run", study, "--dry-run", "--point", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "toy: 2 tasks, 2 done, 0 to do"
    assert all(line.split()[1] == "1" for line in lines[:-1])
    assert toy_main(["run", study, "--status", "--point", "0"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert [row.split()[0] for row in table[1:-2]] == ["phi0.5_sigma1"]
    assert "2 of 2 tasks done" in table


def test_first_progress_line_says_what_it_does(
    tmp_path: Path, toy_root: Path, toy_main, capsys
) -> None:
    args = ["run", str(tmp_path / "toy.toml"), "--root", str(tmp_path / "fresh")]
    assert toy_main([*args, "--scheduler", "serial"]) == 0
    err = capsys.readouterr().err
    assert "starting 5 tasks (a first run compiles the numba kernels" in err
    assert "it/s" not in err and "<" not in err  # no extrapolated remaining time


def test_run_accepts_a_shipped_study_name(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", "tiny", "--dry-run"]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[-1].startswith("tiny: ")
    assert f"results under {tmp_path.resolve() / 'tiny'}" in captured.err
    assert list(tmp_path.iterdir()) == []  # a dry run writes nothing


def test_a_study_copy_that_differs_only_in_comments_is_the_same_study(tmp_path) -> None:
    """keep_study_file(replace=False), as `forcespace demo` calls it: a root whose
    study.toml differs from the study only in comments (the demo's file after an upgrade
    that reworded them) is replaced; one with other tables is refused."""
    from forcespace.commands._config import keep_study_file
    from forcespace.errors import ParameterError

    study = tmp_path / "s.toml"
    study.write_text('# new wording\nname = "x"\n\n[grid]\npoints = [[0.7, 1]]\n')
    root = tmp_path / "root"
    root.mkdir()
    (root / "study.toml").write_text('name = "x"  # old\n[grid]\npoints = [[0.7, 1.0]]\n')
    copy = keep_study_file(study, root, replace=False)
    assert copy.read_text() == study.read_text()
    (root / "study.toml").write_text('name = "x"\n[grid]\npoints = [[0.8, 1]]\n')
    with pytest.raises(ParameterError, match="holds another study"):
        keep_study_file(study, root, replace=False)
