"""One HDF5 file per result, written atomically, loaded with schema checks.

Encoding (generic over frozen dataclasses):

* NumPy array fields become datasets;
* ``int``, ``float``, ``bool``, ``str`` fields become attributes (``None`` is
  recorded in the ``__none__`` attribute);
* nested dataclasses (parameters, sub-results, :class:`Provenance`) become groups,
  tagged with their class path;
* tuples of dataclasses become groups of numbered items; tuples of plain values
  become JSON attributes.

Atomicity: the file is written under a temporary name in the same directory,
the ``complete`` attribute is set last, the file is flushed and closed, then
renamed onto the final name with :func:`os.replace`. A reader refuses a file
without ``complete = True`` (:class:`IncompleteResultError`), of another schema
version, or with missing fields (:class:`DataFormatError`), always naming it.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, TypeVar

import h5py
import numpy as np

from forcespace.errors import DataFormatError, IncompleteResultError

T = TypeVar("T")

_CLASS_ATTR = "__class__"
_SCHEMA_ATTR = "__schema_version__"
_NONE_ATTR = "__none__"
_SEQ_ATTR = "__sequence_length__"
_JSON_PREFIX = "json:"


def save_result(result: Any, path: str | Path) -> Path:
    """Write ``result`` (a dataclass) to ``path`` atomically and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp_name, "w") as handle:
            _write_dataclass(handle, result)
            handle.attrs["complete"] = False
            handle.flush()
            handle.attrs["complete"] = True
        _fsync(tmp_name)
        os.replace(tmp_name, path)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    return path


def _fsync(name: str) -> None:
    """Flush a closed file's data to disk, so a rename never exposes unwritten data."""
    fd = os.open(name, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def load_result(path: str | Path, cls: type[T] | None = None) -> T:
    """Load a complete result from ``path``; ``cls`` checks its type if given."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: no such result file")
    try:
        handle = h5py.File(path, "r")
    except OSError as exc:
        raise DataFormatError(f"{path}: not a readable HDF5 file ({exc})") from exc
    with handle:
        if not bool(handle.attrs.get("complete", False)):
            raise IncompleteResultError(f"{path}: result was never marked complete")
        stored = str(handle.attrs.get(_CLASS_ATTR, ""))
        if cls is not None and stored != _class_path(cls):
            expected = _class_path(cls)
            raise DataFormatError(f"{path}: holds a {stored or 'unknown'}, expected {expected}")
        try:
            return _read_dataclass(handle, path)
        except DataFormatError:
            raise
        except (KeyError, TypeError, ValueError, OSError) as exc:
            raise DataFormatError(f"{path}: malformed result ({exc})") from exc


def is_complete(path: str | Path) -> bool:
    """True if ``path`` is an HDF5 result file marked complete (never raises)."""
    try:
        with h5py.File(path, "r") as handle:
            return bool(handle.attrs.get("complete", False))
    except (OSError, ValueError):
        return False


def _class_path(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _resolve_class(name: str, path: Path) -> type:
    """The dataclass named ``module:qualname``.

    Only forcespace modules are imported on demand; a class from another module
    (e.g. a user's or a test's own result type) is resolved only if that module is
    already imported, and whatever is resolved must be a dataclass.
    """
    module_name, _, qualname = name.partition(":")
    ours = module_name == "forcespace" or module_name.startswith("forcespace.")
    if not ours and module_name not in sys.modules:
        raise DataFormatError(
            f"{path}: refuses to import {module_name!r} for class {name!r} "
            "(only forcespace modules, or modules already imported, are used)"
        )
    try:
        obj: Any = importlib.import_module(module_name) if ours else sys.modules[module_name]
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise DataFormatError(f"{path}: unknown result class {name!r}") from exc
    if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
        raise DataFormatError(f"{path}: {name!r} is not a dataclass")
    return obj


def _write_dataclass(group: h5py.Group, obj: Any) -> None:
    group.attrs[_CLASS_ATTR] = _class_path(type(obj))
    group.attrs[_SCHEMA_ATTR] = int(getattr(type(obj), "SCHEMA_VERSION", 1))
    nones: list[str] = []
    for field in dataclasses.fields(obj):
        name = field.name
        value = getattr(obj, name)
        if value is None:
            nones.append(name)
        elif isinstance(value, np.ndarray):
            data = value
            if data.dtype.kind == "U":  # stored as UTF-8 bytes (h5py has no fixed UCS-4)
                data = np.char.encode(data, "utf-8")
            group.create_dataset(name, data=data, compression="gzip" if data.size > 4096 else None)
        elif dataclasses.is_dataclass(value):
            _write_dataclass(group.create_group(name), value)
        elif (
            isinstance(value, (tuple, list))
            and value
            and all(dataclasses.is_dataclass(v) for v in value)
        ):
            seq = group.create_group(name)
            seq.attrs[_SEQ_ATTR] = len(value)
            for k, item in enumerate(value):
                _write_dataclass(seq.create_group(f"item_{k:06d}"), item)
        elif isinstance(value, (bool, int, float, str, np.generic)):
            group.attrs[name] = value
        else:
            group.attrs[name] = _JSON_PREFIX + json.dumps(_jsonable(value))
    group.attrs[_NONE_ATTR] = json.dumps(nones)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _read_dataclass(group: h5py.Group, path: Path) -> Any:
    cls = _resolve_class(str(group.attrs.get(_CLASS_ATTR, "")), path)
    expected = int(getattr(cls, "SCHEMA_VERSION", 1))
    found = int(group.attrs.get(_SCHEMA_ATTR, -1))
    if found != expected:
        raise DataFormatError(
            f"{path}: {cls.__name__} has schema version {found}, this forcespace reads {expected}"
        )
    nones = set(json.loads(group.attrs.get(_NONE_ATTR, "[]")))
    values: dict[str, Any] = {}
    for field in dataclasses.fields(cls):
        if not field.init:
            continue
        name = field.name
        if name in nones:
            values[name] = None
        elif name in group and isinstance(group[name], h5py.Dataset):
            data = group[name][()]
            if isinstance(data, np.ndarray) and data.dtype.kind == "S":
                data = np.char.decode(data, "utf-8")
            values[name] = data
        elif name in group:
            sub = group[name]
            if _SEQ_ATTR in sub.attrs:
                n = int(sub.attrs[_SEQ_ATTR])
                values[name] = tuple(_read_dataclass(sub[f"item_{k:06d}"], path) for k in range(n))
            else:
                values[name] = _read_dataclass(sub, path)
        elif name in group.attrs:
            values[name] = _read_attr(group.attrs[name], field.type)
        elif field.default is not dataclasses.MISSING or (
            field.default_factory is not dataclasses.MISSING
        ):
            continue
        else:
            raise DataFormatError(f"{path}: field {name!r} of {cls.__name__} is missing")
    return cls(**values)


def _read_attr(raw: Any, annotation: Any) -> Any:
    if isinstance(raw, str) and raw.startswith(_JSON_PREFIX):
        value = json.loads(raw[len(_JSON_PREFIX) :])
        return _tuplify(value)
    if isinstance(raw, np.bool_):
        return bool(raw)
    if isinstance(raw, np.integer):
        return int(raw)
    if isinstance(raw, np.floating):
        return float(raw)
    if isinstance(raw, bytes):
        return raw.decode()
    return raw


def _tuplify(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_tuplify(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuplify(v) for k, v in value.items()}
    return value
