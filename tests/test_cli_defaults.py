"""Every stage command's flag for a parameter field: the field's default, and says so.

A flag that sets a Params field must leave it unset by default (None, so the field's
own default applies) and print that default in its help, read from the field; a
negated switch (``--no-wyart-cates``) must default to the field's default. Issue 15
item 4: ``forcespace freeenergy --help`` advertised 1000/4000 sweeps while the
defaults were 200/1000.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib

import pytest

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
