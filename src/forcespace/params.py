"""Base class and validators for the frozen parameter sets of every stage.

Each stage's parameters are a frozen dataclass deriving from :class:`Params`.
Validation happens at construction (``__post_init__`` rejects inf and NaN in every
field, then calls :meth:`Params.validate`), so an invalid parameter set cannot
exist. :meth:`Params.from_mapping` builds one from a TOML table, rejecting unknown
keys and wrong types with a message that names the key; ranges are checked by the
helpers below, whose messages name the parameter and its allowed range.

A class may accept another key for a field (``ALIASES``, key -> field): the documented
name where the field keeps an older one, because a field's name is part of the content
key of every result computed with it (:meth:`Params.canonical_json`), so renaming it
would rename them all. The tiling-box stress is ``sigma_box`` in every table, the field
``sigma`` of the Monte Carlo and free-energy parameters included (there ``sigma`` is
still accepted; it is not the imposed shear stress sigma_xy of the grid).

>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Demo(Params):
...     phi: float = 0.78
...     def validate(self) -> None:
...         require_range("phi", self.phi, 0.0, 0.9, lo_open=True, hi_open=True)
>>> Demo.from_mapping({"phi": 0.8}).phi
0.8
>>> Demo(phi=1.2)
Traceback (most recent call last):
...
forcespace.errors.ParameterError: phi=1.2 must lie in (0.0, 0.9)
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import types
import typing
from collections.abc import Mapping
from typing import Any, ClassVar, Self

from forcespace.errors import ParameterError


@dataclasses.dataclass(frozen=True)
class Params:
    """Base of every frozen parameter set. Subclasses override :meth:`validate`."""

    STAGE: ClassVar[str] = ""
    NON_FINITE_OK: ClassVar[frozenset[str]] = frozenset()
    """Fields that may hold inf or NaN (none by default: every float must be finite)."""
    ALIASES: ClassVar[Mapping[str, str]] = {}
    """Other keys :meth:`from_mapping` accepts for a field, ``{key: field}``: the
    documented name of a field that keeps an older name for its content key."""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            if field.name not in self.NON_FINITE_OK:
                require_finite(field.name, getattr(self, field.name))
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ParameterError` if any field is out of range."""

    KEY_NEUTRAL: ClassVar[Mapping[str, object]] = {}
    """Fields added after results were keyed, each with the value that reproduces the
    behaviour from before it existed, ``{field: old value}``: :meth:`to_dict` (so every
    content key and the stored canonical JSON) leaves such a field out while it holds
    that value and that value is its default, so adding the field changed no key. A
    field whose default changes is always written, and a stored result that lacks the
    field is read with the old value (:mod:`forcespace.io.hdf5`), not the new default."""

    def to_dict(self) -> dict[str, Any]:
        """Plain-data view (nested params become dicts, tuples become lists), without the
        :attr:`KEY_NEUTRAL` fields at their old value."""
        data = _plain(dataclasses.asdict(self))
        if self.KEY_NEUTRAL:
            defaults = {f.name: f.default for f in dataclasses.fields(self)}
            for name, old in self.KEY_NEUTRAL.items():
                if data.get(name) == old and defaults[name] == old:
                    del data[name]
        return data

    def canonical_json(self) -> str:
        """Canonical JSON of the parameters (sorted keys, no whitespace), for hashing."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def replace(self, **changes: Any) -> Self:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], context: str = "") -> Self:
        """Build from a mapping (e.g. a TOML table), checking keys and types.

        ``context`` prefixes key names in error messages (e.g. ``"simulate."``). A key
        of ``ALIASES`` stands for its field (:meth:`resolve_aliases`).
        """
        mapping = cls.resolve_aliases(mapping, context)
        hints = typing.get_type_hints(cls)
        fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
        unknown = sorted(set(mapping) - set(fields))
        if unknown:
            allowed = ", ".join(sorted(cls.documented_key(name) for name in fields))
            raise ParameterError(f"unknown key {context}{unknown[0]!s}; allowed keys: {allowed}")
        values: dict[str, Any] = {}
        for name, raw in mapping.items():
            values[name] = _coerce(f"{context}{cls.documented_key(name)}", raw, hints[name])
        return cls(**values)

    @classmethod
    def resolve_aliases(cls, mapping: Mapping[str, Any], context: str = "") -> dict[str, Any]:
        """``mapping`` with each key of ``ALIASES`` replaced by its field's name.

        Refuses a mapping that gives both names of one field.

        >>> from forcespace.montecarlo.sample import MonteCarloParams
        >>> MonteCarloParams.resolve_aliases({"sigma_box": 12.0, "n_sweeps": 5})
        {'n_sweeps': 5, 'sigma': 12.0}
        >>> MonteCarloParams.from_mapping({"sigma_box": 12.0}).sigma
        12.0
        >>> MonteCarloParams.resolve_aliases({"sigma_box": 12.0, "sigma": 15.0}, "mc.")
        Traceback (most recent call last):
        ...
        forcespace.errors.ParameterError: mc.sigma_box and mc.sigma name one parameter: give one
        """
        resolved = dict(mapping)
        for key, field in cls.ALIASES.items():
            if key in resolved:
                if field in resolved:
                    raise ParameterError(
                        f"{context}{key} and {context}{field} name one parameter: give one"
                    )
                resolved[field] = resolved.pop(key)
        return resolved

    @classmethod
    def documented_key(cls, field: str) -> str:
        """The key a study file and the CLI document for ``field``: its alias if it has one.

        >>> from forcespace.freeenergy.curve import FreeEnergyParams
        >>> FreeEnergyParams.documented_key("sigma"), FreeEnergyParams.documented_key("n_v")
        ('sigma_box', 'n_v')
        """
        return next((key for key, name in cls.ALIASES.items() if name == field), field)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        return value.item()
    return value


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _coerce(key: str, raw: Any, tp: Any) -> Any:
    """Check ``raw`` against the annotation ``tp``; ints are accepted for floats."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if raw is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(key, raw, arg)
            except ParameterError as exc:
                errors.append(str(exc))
        raise ParameterError(errors[0] if errors else f"{key} has the wrong type")
    if origin is typing.Literal:
        if raw not in args:
            allowed = ", ".join(repr(a) for a in args)
            raise ParameterError(f"{key}={raw!r} must be one of {allowed}")
        return raw
    if origin is tuple:
        if not isinstance(raw, (list, tuple)):
            raise ParameterError(f"{key} must be a list, got {type(raw).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", v, args[0]) for i, v in enumerate(raw))
        if len(raw) != len(args):
            raise ParameterError(f"{key} must have {len(args)} entries, got {len(raw)}")
        return tuple(_coerce(f"{key}[{i}]", v, a) for i, (v, a) in enumerate(zip(raw, args)))
    if isinstance(tp, type) and issubclass(tp, Params):
        if not isinstance(raw, Mapping):
            raise ParameterError(f"{key} must be a table")
        return tp.from_mapping(raw, context=f"{key}.")
    if tp is float:
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise ParameterError(f"{key} must be a number, got {raw!r}")
        return float(raw)
    if tp is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ParameterError(f"{key} must be an integer, got {raw!r}")
        return raw
    if tp is bool:
        if not isinstance(raw, bool):
            raise ParameterError(f"{key} must be true or false, got {raw!r}")
        return raw
    if tp is str:
        if not isinstance(raw, str):
            raise ParameterError(f"{key} must be a string, got {raw!r}")
        return raw
    if tp is Any:
        return raw
    if not isinstance(raw, tp):
        raise ParameterError(f"{key} must be {_type_name(tp)}, got {raw!r}")
    return raw


def require_finite(name: str, value: Any) -> None:
    """Raise ParameterError if ``value`` (a number, or a list or tuple of them) is inf or NaN.

    :class:`Params` applies it to every field before :meth:`Params.validate`, so no
    parameter set holds a non-finite number unless its class lists the field in
    ``NON_FINITE_OK`` (an ``inf`` step count or stiffness fails hours later otherwise).

    >>> require_finite("kn", float("inf"))
    Traceback (most recent call last):
    ...
    forcespace.errors.ParameterError: kn=inf must be a finite number
    """
    if isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            require_finite(f"{name}[{i}]", item)
    elif isinstance(value, numbers.Real) and not isinstance(value, numbers.Integral):
        if not math.isfinite(float(value)):
            raise ParameterError(f"{name}={value} must be a finite number")


def require_range(
    name: str,
    value: float,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> None:
    """Raise ParameterError unless lo <= value <= hi (open ends excluded)."""
    if isinstance(value, float) and math.isnan(value):
        raise ParameterError(f"{name} is NaN")
    ok = True
    if lo is not None:
        ok &= value > lo if lo_open else value >= lo
    if hi is not None:
        ok &= value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo}"
        hi_s = "inf" if hi is None else f"{hi}"
        raise ParameterError(f"{name}={value} must lie in {left}{lo_s}, {hi_s}{right}")


def require_positive(name: str, value: float) -> None:
    """Raise ParameterError unless value > 0."""
    require_range(name, value, 0.0, None, lo_open=True)


def require_choice(name: str, value: Any, choices: tuple[Any, ...]) -> None:
    """Raise ParameterError unless value is one of ``choices``."""
    if value not in choices:
        allowed = ", ".join(repr(c) for c in choices)
        raise ParameterError(f"{name}={value!r} must be one of {allowed}")
