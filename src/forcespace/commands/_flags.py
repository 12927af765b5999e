"""Command-line flags made from a stage's :class:`~forcespace.params.Params` fields.

A flag for a parameter field has ``default=None`` (the field's own default then
applies when the parameters are built) and a help text whose ``(default X)`` is read
from the field, so the help cannot drift from the code (issue 15 item 4: a help text
advertised 1000/4000 sweeps while the defaults were 200/1000).

>>> from forcespace.potential.invert import PotentialParams
>>> field_default(PotentialParams, "h_hc")
0.02
>>> param_help(PotentialParams, "h_hc", "hard-core scale")
'hard-core scale (default 0.02)'
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from forcespace.params import Params

__all__ = ["add_param_flag", "field_default", "param_help", "shown"]


def field_default(cls: type[Params], name: str) -> Any:
    """The default of field ``name`` of ``cls`` (its ``default_factory()`` if it has one)."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
            raise TypeError(f"{cls.__name__}.{name} has no default")
    raise TypeError(f"{cls.__name__} has no field {name!r}")


def shown(value: Any) -> str:
    """A default as the help prints it: ``repr``, a sequence as a comma list."""
    if isinstance(value, tuple | list):
        return ",".join(str(v) for v in value)
    return repr(value)


def param_help(cls: type[Params], name: str, text: str, *, none: str | None = None) -> str:
    """``text`` followed by ``(default X)``, X the field's default.

    ``none`` says what a default of None means (e.g. ``"mu*(0.80, 100)"``); it is
    refused for a field whose default is not None.
    """
    default = field_default(cls, name)
    if none is not None:
        if default is not None:
            raise TypeError(f"{cls.__name__}.{name} defaults to {default!r}, not None")
        return f"{text} (default None: {none})"
    return f"{text} (default {shown(default)})"


def add_param_flag(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    cls: type[Params],
    name: str,
    text: str,
    *,
    none: str | None = None,
    **kwargs: Any,
) -> argparse.Action:
    """Add ``--NAME`` (underscores as dashes) for field ``name`` of ``cls``.

    NAME is the field's documented key (:meth:`~forcespace.params.Params.documented_key`:
    ``--sigma-box`` for the field ``sigma`` of the Monte Carlo and free-energy
    parameters), and a field with an alias also takes its own name, not shown in the
    help (``--sigma``). Its value lands in ``args.<name>``, None unless given, so the
    field's default applies; ``kwargs`` go to
    :meth:`argparse.ArgumentParser.add_argument` (``type``, ``choices``, ``metavar``).
    """
    key = cls.documented_key(name)
    if key != name:
        kwargs.setdefault("metavar", None if "choices" in kwargs else key.upper())
    action = parser.add_argument(
        _option(key), dest=name, default=None, help=param_help(cls, name, text, none=none), **kwargs
    )
    if key != name:  # the field's own name, an undocumented alias of the option
        parser.add_argument(
            _option(name), dest=name, default=None, help=argparse.SUPPRESS, **kwargs
        )
    return action


def _option(key: str) -> str:
    return "--" + key.replace("_", "-")
