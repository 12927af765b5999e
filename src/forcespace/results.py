"""Frozen result values with provenance: the common base of every stage's output.

A result is a frozen dataclass deriving from :class:`Result`. On construction every
NumPy array field is made read-only (a copy is taken only if the array was
writeable and shared), nested sequences of results become tuples, and the
instance can no longer change. Each result carries a :class:`Provenance`
(package version, stage, canonical parameters, upstream keys, seed).

Saving and loading go through :mod:`forcespace.io.hdf5` (``result.save(path)``,
``Cls.load(path)``), one HDF5 file per result, written atomically.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np

from forcespace._version import __version__


@dataclasses.dataclass(frozen=True)
class Provenance:
    """Where a result came from.

    ``params`` is the canonical JSON of the stage parameters; ``upstream`` the
    content keys of the results it was computed from.
    """

    stage: str = ""
    params: str = "{}"
    upstream: tuple[str, ...] = ()
    seed: int | None = None
    package_version: str = __version__
    created: str = ""

    @classmethod
    def make(
        cls,
        stage: str,
        params: Any = None,
        upstream: tuple[str, ...] = (),
        seed: int | None = None,
    ) -> Provenance:
        """Provenance stamped now; ``params`` may be a :class:`~forcespace.params.Params`."""
        text = params.canonical_json() if hasattr(params, "canonical_json") else str(params or "{}")
        now = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        return cls(stage=stage, params=text, upstream=tuple(upstream), seed=seed, created=now)


def freeze_array(value: Any) -> Any:
    """Return a read-only view of an array (scalars and other objects pass through)."""
    if isinstance(value, np.ndarray):
        if value.flags.writeable:
            value = value.copy() if value.base is not None else value
            value.setflags(write=False)
        return value
    if isinstance(value, list):
        return tuple(freeze_array(v) for v in value)
    return value


@dataclasses.dataclass(frozen=True)
class Result:
    """Base of every stage result: frozen, arrays read-only, saved as one HDF5 file.

    Subclasses set ``SCHEMA_VERSION`` and bump it whenever their fields change.
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            frozen = freeze_array(value)
            if frozen is not value:
                object.__setattr__(self, field.name, frozen)

    def save(self, path: str | Path) -> Path:
        """Write atomically to ``path`` (HDF5); returns the path."""
        from forcespace.io.hdf5 import save_result

        return save_result(self, path)

    @classmethod
    def load(cls, path: str | Path) -> Self:
        """Load a complete result of this type; raises DataFormatError naming the file."""
        from forcespace.io.hdf5 import load_result

        return load_result(path, cls)
