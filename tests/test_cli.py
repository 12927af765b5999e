"""The command line: discovery, --version/--help, one-line errors, `forcespace run`."""

from __future__ import annotations

import importlib
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import forcespace.commands
from forcespace import __version__
from forcespace.cli import Command, all_commands, build_parser, main
from forcespace.errors import ParameterError

ROOT = Path(__file__).resolve().parent.parent
COMMAND_MODULES = sorted(
    m.name for m in pkgutil.iter_modules(forcespace.commands.__path__) if not m.name.startswith("_")
)


def test_version(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"forcespace {__version__}"


def test_console_script_is_installed() -> None:
    exe = shutil.which("forcespace", path=str(Path(sys.executable).parent))
    assert exe is not None, "the forcespace console script is not installed in this venv"
    out = subprocess.run([exe, "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"forcespace {__version__}"


@pytest.mark.parametrize("name", COMMAND_MODULES)
def test_every_command_module_imports_and_has_help(name: str, capsys) -> None:
    module = importlib.import_module(f"forcespace.commands.{name}")
    for attr in ("NAME", "HELP", "add_arguments", "run"):
        assert hasattr(module, attr), f"forcespace.commands.{name} lacks {attr}"
    assert isinstance(module.HELP, str) and module.HELP
    with pytest.raises(SystemExit) as info:
        main([module.NAME, "--help"])
    assert info.value.code == 0
    assert module.NAME in capsys.readouterr().out


def test_no_command_is_a_usage_error(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main([])
    assert info.value.code == 2
    assert "usage: forcespace" in capsys.readouterr().err


def test_all_commands_lists_every_command_module() -> None:
    names = {importlib.import_module(f"forcespace.commands.{m}").NAME for m in COMMAND_MODULES}
    assert [c.name for c in all_commands()] == sorted(names)


def _good(args) -> int:
    if args.fail:
        raise ParameterError("phi=1.2 must lie in (0, 0.9)\n  (second line)")
    print("good ran")
    return 0


GOOD = Command(
    "good", "a command that works", lambda p: p.add_argument("--fail", action="store_true"), _good
)


def test_forcespace_error_is_one_line_and_exit_2(capsys) -> None:
    assert main(["good"], commands=(GOOD,)) == 0
    assert capsys.readouterr().out.strip() == "good ran"
    assert main(["good", "--fail"], commands=(GOOD,)) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == "forcespace: error: phi=1.2 must lie in (0, 0.9) (second line)\n"
    assert "a command that works" in build_parser((GOOD,)).format_help()


@pytest.fixture
def toy_pipeline(monkeypatch):
    """``main`` with ``forcespace run`` bound to the toy stages of tests/study."""
    monkeypatch.syspath_prepend(str(ROOT / "tests" / "study"))
    from toy_study_stages import toy_cli

    return toy_cli()


def test_run_toy_study(tmp_path, toy_pipeline, capsys) -> None:
    study = tmp_path / "toy.toml"
    study.write_text("seed = 3\n[grid]\nphi = [0.5, 0.6]\nsigma = [1]\n[sample]\nn = 4\n")
    args = ["run", str(study), "--root", str(tmp_path / "out"), "--scheduler", "serial"]
    main = toy_pipeline
    assert main([*args, "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("toy: 5 tasks computed, 0 already done (serial)")
    assert main([*args, "--no-progress"]) == 0
    assert "toy: 0 tasks computed, 5 already done" in capsys.readouterr().out
    assert main([*args, "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "toy: 5 tasks, 5 done, 0 to do"
    assert all(line.startswith("done  ") for line in lines[:-1])
    assert main([*args, "--status"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].split() == ["state", "point", "sample", "square"]
    assert table[1].split() == ["phi0.5_sigma1", "done", "done"]
    assert table[-3:-1] == ["study-wide: summary done", "5 of 5 tasks done"]
    assert table[-1].startswith("task time: sample ") and "(2 tasks)" in table[-1]
    # one state point only (as a SLURM array job would), with the progress bar on stderr
    (tmp_path / "out" / "results" / "square").rename(tmp_path / "old_square")
    assert main([*args, "--point", "1"]) == 0
    captured = capsys.readouterr()
    assert "toy: 1 tasks computed, 1 already done" in captured.out
    assert "sample 1/1 | square 1/1" in captured.err


def test_run_with_a_failing_point_finishes_the_rest_and_exits_1(
    tmp_path, toy_pipeline, monkeypatch, capsys
) -> None:
    from toy_study_stages import JAMMING_STAGES, toy_cli

    main = toy_cli(JAMMING_STAGES)
    study = tmp_path / "toy.toml"
    study.write_text("seed = 3\n[grid]\nphi = [0.5]\nsigma = [1, 10]\n[sample]\nn = 4\n")
    args = ["run", str(study), "--root", str(tmp_path / "out"), "--scheduler", "serial"]
    assert main([*args, "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "1 task(s) failed, 2 downstream not run" in err and "toy jam at phi0.5_sigma10" in err
    assert "--status" in err and "--partial" in err
    assert main([*args, "--status"]) == 0
    out = capsys.readouterr().out
    assert "failed: sample[phi0.5_sigma10]: toy jam at phi0.5_sigma10" in out
    assert "phi0.5_sigma1 " in out and "done" in out
    # --fail-fast: the first failure is the error (exit 2, one line)
    assert main([*args, "--no-progress", "--fail-fast"]) == 2
    assert capsys.readouterr().err.startswith("forcespace: error: toy jam at phi0.5_sigma10")


def test_run_bad_study_is_one_line(tmp_path, toy_pipeline, capsys) -> None:
    study = tmp_path / "bad.toml"
    study.write_text("[grid]\nphi = [0.5]\nsigma = [1]\n[sample]\nn = -2\n")
    main = toy_pipeline
    assert main(["run", str(study), "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "bad.toml" in err and "n=-2 must lie in [1, 1000000]" in err
    assert main(["run", str(study), "--point", "5", "--root", str(tmp_path)]) == 2


@pytest.mark.parametrize("flag", ["--sigma-box", "--sigma"])
def test_mc_takes_sigma_box_from_its_params_file_and_the_flag_wins(
    tmp_path, capsys, flag: str
) -> None:
    """``[mc] sigma_box`` (the documented key of the field sigma) in --params, then the
    flag (``--sigma`` still read), which overrides it (issue 15 item 4)."""
    import json

    from forcespace.montecarlo.sample import MonteCarloRun

    params = tmp_path / "mc.toml"
    params.write_text(
        "[mc]\nsigma_box = 10.0\nn_vertices = 8\nn_sweeps = 2\nn_tune_sweeps = 0\n"
        "record_every = 1\nn_saved_frames = 1\nmu_init = 0.5\n"
    )
    out = tmp_path / "mc.h5"
    argv = ["mc", "zero", "-o", str(out), "--params", str(params), "--no-progress"]
    assert main(argv) == 0
    assert json.loads(MonteCarloRun.load(out).provenance.params)["sigma"] == 10.0
    assert main([*argv, flag, "12", "--force"]) == 0
    assert json.loads(MonteCarloRun.load(out).provenance.params)["sigma"] == 12.0
    capsys.readouterr()


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed")
    out = subprocess.run(
        [ruff, "check", "src", "tests", "benchmarks"], cwd=ROOT, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stdout + out.stderr
