"""The command line: discovery, --version/--help, one-line errors, `forcespace run`."""

from __future__ import annotations

import importlib
import pkgutil
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import forcespace.commands
from forcespace import __version__
from forcespace.cli import build_parser, discover_commands, main
from forcespace.commands import run as run_command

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


@pytest.fixture
def fake_commands(tmp_path, monkeypatch) -> str:
    """A command package with a good, a failing and a broken module."""
    pkg = tmp_path / "fake_fs_commands"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "good.py").write_text(
        textwrap.dedent(
            """
            from forcespace.errors import ParameterError
            NAME = "good"
            HELP = "a command that works"
            def add_arguments(parser):
                parser.add_argument("--fail", action="store_true")
            def run(args):
                if args.fail:
                    raise ParameterError("phi=1.2 must lie in (0, 0.9)\\n  (second line)")
                print("good ran")
                return 0
            """
        )
    )
    (pkg / "broken_cmd.py").write_text("import forcespace.no_such_module\n")
    (pkg / "incomplete.py").write_text("NAME = 'incomplete'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return "fake_fs_commands"


def test_broken_module_does_not_break_the_cli(fake_commands, capsys) -> None:
    commands = {c.name: c for c in discover_commands(fake_commands)}
    assert set(commands) == {"good", "broken-cmd", "incomplete"}
    assert "No module named 'forcespace.no_such_module'" in commands["broken-cmd"].error
    assert "does not define HELP, add_arguments, run" in commands["incomplete"].error
    assert main(["good"], package=fake_commands) == 0
    assert capsys.readouterr().out.strip() == "good ran"
    assert main(["broken-cmd", "x", "--y"], package=fake_commands) == 2
    err = capsys.readouterr().err
    assert err.startswith("forcespace: error: command 'broken-cmd' is unavailable")
    assert "No module named" in err
    help_text = build_parser(discover_commands(fake_commands)).format_help()
    assert "unavailable" in help_text


def test_forcespace_error_is_one_line_and_exit_2(fake_commands, capsys) -> None:
    assert main(["good", "--fail"], package=fake_commands) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == "forcespace: error: phi=1.2 must lie in (0, 0.9) (second line)\n"


def test_run_without_pipeline_is_a_clear_error(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(run_command, "PIPELINE_MODULE", "forcespace.study.no_pipeline_here")
    assert main(["run", str(tmp_path / "s.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "the full pipeline is not defined yet" in err


@pytest.fixture
def toy_pipeline(monkeypatch) -> None:
    monkeypatch.syspath_prepend(str(ROOT / "tests" / "study"))
    monkeypatch.setattr(run_command, "PIPELINE_MODULE", "toy_study_stages")


def test_run_toy_study(tmp_path, toy_pipeline, capsys) -> None:
    study = tmp_path / "toy.toml"
    study.write_text("seed = 3\n[grid]\nphi = [0.5, 0.6]\nsigma = [1]\n[sample]\nn = 4\n")
    args = ["run", str(study), "--root", str(tmp_path / "out"), "--scheduler", "serial"]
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
    import toy_study_stages

    monkeypatch.setattr(toy_study_stages, "PIPELINE", toy_study_stages.JAMMING_STAGES)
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
    assert main(["run", str(study), "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "bad.toml" in err and "n=-2 must lie in [1, 1000000]" in err
    assert main(["run", str(study), "--point", "5", "--root", str(tmp_path)]) == 2


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed")
    out = subprocess.run(
        [ruff, "check", "src", "tests", "benchmarks"], cwd=ROOT, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stdout + out.stderr
