"""Every stage command's flag for a parameter field: the field's default, and says so.

A flag that sets a Params field must leave it unset by default (None, so the field's
own default applies) and print that default in its help, read from the field; a
negated switch (``--no-wyart-cates``) must default to the field's default. Issue 15
item 4: ``forcespace freeenergy --help`` advertised 1000/4000 sweeps while the
defaults were 200/1000. The checks run on each command's own parser and on the help
``forcespace COMMAND --help`` prints; every other flag whose help names a default
names its real one; and the tiling-box stress is ``--sigma-box`` in every command
(``--sigma`` is the imposed shear stress of ``forcespace simulate``).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib

import pytest

from forcespace import paper
from forcespace.cli import all_commands, build_parser
from forcespace.commands._flags import field_default, shown
from forcespace.correlation.g2 import CorrelationParams
from forcespace.freeenergy.curve import FreeEnergyParams
from forcespace.montecarlo.sample import MonteCarloParams
from forcespace.potential.invert import PotentialParams
from forcespace.rheology.diagram import RheologyParams
from forcespace.suspension.params import SuspensionParams
from forcespace.tiling.build import TilingParams

STAGE_COMMANDS = {
    "simulate": (SuspensionParams, "p_"),  # flags generated from the fields, dest p_<field>
    "tile": (TilingParams, ""),
    "correlate": (CorrelationParams, ""),
    "potential": (PotentialParams, ""),
    "mc": (MonteCarloParams, ""),
    "freeenergy": (FreeEnergyParams, ""),
    "rheology": (RheologyParams, ""),
}
NEGATED = {("rheology", "no_wyart_cates"): "fit_wyart_cates"}  # store_true switches a bool off
WORKFLOW_COMMANDS = {"demo", "estimate", "report", "run"}  # no Params of their own


def _actions(name: str) -> list[argparse.Action]:
    module = importlib.import_module(f"forcespace.commands.{name}")
    parser = argparse.ArgumentParser(prog=f"forcespace {name}")
    module.add_arguments(parser)
    return [a for a in parser._actions if a.dest != "help"]


def _field_flags(name: str) -> list[tuple[argparse.Action, str]]:
    cls, prefix = STAGE_COMMANDS[name]
    fields = {f.name for f in dataclasses.fields(cls) if f.init}
    found = []
    for action in _actions(name):
        if action.help == argparse.SUPPRESS:  # a field's undocumented alias (test below)
            continue
        dest = action.dest
        if prefix and not dest.startswith(prefix):
            continue
        field = dest[len(prefix) :]
        if field in fields:
            found.append((action, field))
    return found


@pytest.mark.parametrize("name", sorted(STAGE_COMMANDS))
def test_every_field_flag_defaults_to_the_field_and_prints_its_default(name: str) -> None:
    cls, _ = STAGE_COMMANDS[name]
    flags = _field_flags(name)
    assert flags, f"forcespace {name}: no flag sets a {cls.__name__} field"
    for action, field in flags:
        default = field_default(cls, field)
        flag = action.option_strings[0]
        assert action.default is None, (
            f"forcespace {name} {flag}: default {action.default!r} set on the flag; "
            f"leave it None so that {cls.__name__}.{field} = {default!r} applies"
        )
        assert action.help and f"default {shown(default)}" in action.help, (
            f"forcespace {name} {flag}: help {action.help!r} does not give "
            f"{cls.__name__}.{field}'s default {shown(default)}"
        )
        assert action.help.count("default") == 1, f"forcespace {name} {flag}: {action.help!r}"


@pytest.mark.parametrize(("name", "dest"), sorted(NEGATED))
def test_negated_switches_default_to_the_field(name: str, dest: str) -> None:
    cls, _ = STAGE_COMMANDS[name]
    field = NEGATED[(name, dest)]
    action = next(a for a in _actions(name) if a.dest == dest)
    default = field_default(cls, field)
    assert action.default is (not default)  # the switch off means the field's default
    assert f"default {shown(default)}" in (action.help or "")


@pytest.mark.parametrize("name", sorted(STAGE_COMMANDS))
def test_listed_flags_are_fields(name: str) -> None:
    """A command's ``_FLAGS`` (the flags it copies into its Params) are all fields."""
    cls, _ = STAGE_COMMANDS[name]
    module = importlib.import_module(f"forcespace.commands.{name}")
    fields = {f.name for f in dataclasses.fields(cls) if f.init}
    assert set(getattr(module, "_FLAGS", ())) <= fields
    dests = {a.dest for a in _actions(name)}
    assert set(getattr(module, "_FLAGS", ())) <= dests


def test_freeenergy_help_gives_the_sweeps_the_code_uses() -> None:
    """The case the issue found (help 1000 / 4000, code 200 / 1000): now the fields'."""
    helps = {a.dest: a.help for a in _actions("freeenergy")}
    params = FreeEnergyParams()
    assert f"(default {params.n_sweeps})" in helps["n_sweeps"]
    assert f"(default {params.npt_sweeps})" in helps["npt_sweeps"]
    assert "4000" not in helps["npt_sweeps"]


def test_every_command_is_checked() -> None:
    """A new command is either a stage command (its Params checked above) or listed."""
    names = {c.name for c in all_commands()}
    assert names == set(STAGE_COMMANDS) | WORKFLOW_COMMANDS


def _printed_help(name: str) -> str:
    """``forcespace NAME --help`` as printed, whitespace collapsed (lines wrap anywhere)."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return " ".join(sub.choices[name].format_help().split())


@pytest.mark.parametrize("name", sorted(STAGE_COMMANDS))
def test_printed_help_gives_every_field_default(name: str) -> None:
    cls, _ = STAGE_COMMANDS[name]
    printed = _printed_help(name)
    for action, field in _field_flags(name):
        flag = action.option_strings[0]
        assert f"default {shown(field_default(cls, field))}" in printed, (name, flag)
        assert flag in printed


@pytest.mark.parametrize("name", sorted(STAGE_COMMANDS))
def test_field_flags_are_named_by_the_documented_key(name: str) -> None:
    """``--KEY`` with KEY the field's documented key (``sigma_box`` for mc's ``sigma``)."""
    cls, prefix = STAGE_COMMANDS[name]
    for action, field in _field_flags(name):
        key = cls.documented_key(field)
        assert action.option_strings[0] == "--" + key.replace("_", "-"), (name, field)
    for action in _actions(name):
        if action.help == argparse.SUPPRESS:  # the alias takes the field's own name
            field = action.dest[len(prefix) :]
            assert cls.documented_key(field) != field
            assert action.option_strings == ["--" + field.replace("_", "-")]


@pytest.mark.parametrize("name", sorted(STAGE_COMMANDS | dict.fromkeys(WORKFLOW_COMMANDS)))
def test_other_flags_that_name_a_default_name_theirs(name: str) -> None:
    """A flag with a default of its own (not a field's) and a help that names a default
    names that value (e.g. demo --root, estimate --steps)."""
    cls = STAGE_COMMANDS.get(name, (None, ""))[0]
    fields = {f.name for f in dataclasses.fields(cls)} if cls else set()
    for action in _actions(name):
        if action.dest in fields or isinstance(action, argparse._StoreTrueAction):
            continue
        if action.default is None or "default" not in (action.help or ""):
            continue
        assert str(action.default) in action.help, (name, action.option_strings, action.help)


@pytest.mark.parametrize("name", ["mc", "freeenergy", "tile"])
def test_the_tiling_box_stress_is_sigma_box_everywhere(name: str) -> None:
    cls, _ = STAGE_COMMANDS[name]
    flags = {a.option_strings[0]: f for a, f in _field_flags(name)}
    field = flags["--sigma-box"]
    assert field_default(cls, field) is paper.SIGMA_BOX
    assert "--sigma" not in _printed_help(name).replace("--sigma-box", "")


@pytest.mark.parametrize("name", ["mc", "freeenergy"])
def test_the_old_sigma_flag_still_sets_the_box(name: str) -> None:
    module = importlib.import_module(f"forcespace.commands.{name}")
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    common = ["POT", "-o", "out.h5"]
    assert parser.parse_args([*common, "--sigma", "12"]).sigma == 12.0
    assert parser.parse_args([*common, "--sigma-box", "12"]).sigma == 12.0
    assert parser.parse_args(common).sigma is None


def test_simulate_sigma_is_the_imposed_stress() -> None:
    helps = {a.option_strings[0]: a.help for a in _actions("simulate") if a.option_strings}
    assert "imposed shear stress" in helps["--sigma"]
    assert "--sigma-box" not in helps


def test_run_and_report_share_the_report_points_flag() -> None:
    """`forcespace run --report-points` reaches the report it builds as `report --points`."""
    parser = build_parser()
    run = parser.parse_args(["run", "demo", "--report-points", "representative"])
    report = parser.parse_args(["report", "somewhere", "--points", "representative"])
    assert run.points == report.points == "representative"
    assert parser.parse_args(["run", "demo"]).points == "all"
    assert parser.parse_args(["report", "somewhere"]).points == "all"
