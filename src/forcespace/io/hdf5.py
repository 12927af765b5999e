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
the ``complete`` attribute is set last, the file is flushed and closed, given the
permissions of the user's umask (``0o666 & ~umask``, as ``open`` would; the
temporary file is private until then), then renamed onto the final name with
:func:`os.replace`. A reader refuses a file without ``complete = True``
(:class:`IncompleteResultError`), of another schema version, or with missing
fields (:class:`DataFormatError`), always naming it.

Checksums (silent corruption, a flipped bit on disk): every non-empty dataset is
written with HDF5's Fletcher32 filter (a 0-d array as a one-element dataset
tagged ``__shape__``), which HDF5 verifies on every read; every group's
attributes (where scalars live) are covered by a SHA-256 digest in
``__attrs_sha256__``. A mismatch on load is a :class:`DataFormatError` naming the
file and the dataset or group. Files written before checksums existed carry
neither and load as before. :func:`verify_result` reads a whole file, so that
every checksum is checked, without building the result.

Moved classes: a file records its classes' paths as written; a class since moved to
another module is found through :data:`MOVED_CLASSES` (old path -> today's), so older
files load unchanged.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import os
import sys
import tempfile
import threading
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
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
_DIGEST_ATTR = "__attrs_sha256__"
_SHAPE_ATTR = "__shape__"
_NOT_DIGESTED = (_DIGEST_ATTR, "complete")  # "complete" is set after the digest

#: Classes that moved to another module, by the class path older files record.
#: Files keep what they were written with; on load the old path names today's class.
MOVED_CLASSES: Mapping[str, str] = MappingProxyType(
    {  # issue 15: the stages own their result and parameter types
        "forcespace.study.pipeline:TilingSeries": "forcespace.tiling.series:TilingSeries",
        "forcespace.study.pipeline:SimulatedRheology": (
            "forcespace.suspension.summary:SimulatedRheology"
        ),
        "forcespace.study.pipeline:SummaryParams": "forcespace.suspension.summary:SummaryParams",
        "forcespace.study.pipeline:RefinedPotential": (
            "forcespace.montecarlo.data_box:RefinedPotential"
        ),
        "forcespace.study.pipeline:Calibration": "forcespace.freeenergy.calibrate:Calibration",
        "forcespace.study.pipeline:CalibrationParams": (
            "forcespace.freeenergy.calibrate:CalibrationParams"
        ),
    }
)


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
        os.chmod(tmp_name, 0o666 & ~current_umask())
        os.replace(tmp_name, path)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    return path


_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process's umask, read without changing it (Linux ``/proc``), else set and reset.

    ``tempfile.mkstemp`` creates private (0600) files; a result renamed from one
    would be unreadable to a colleague sharing the study folder.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:  # pragma: no cover - not Linux
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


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
        stored = current_class_path(str(handle.attrs.get(_CLASS_ATTR, "")))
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


def verify_result(path: str | Path) -> str:
    """Check that ``path`` is a complete, undamaged result; return its provenance stage.

    Reads every dataset (HDF5 verifies each one's Fletcher32 checksum) and checks
    every group's attribute digest, without importing or building the result's
    class. Raises :class:`DataFormatError` (or :class:`IncompleteResultError`)
    naming the file and what failed. The stage is ``""`` for a result without
    provenance.
    """
    path = Path(path)
    try:
        handle = h5py.File(path, "r")
    except (OSError, ValueError) as exc:
        raise DataFormatError(f"{path}: not a readable HDF5 file ({exc})") from exc
    with handle:
        if not bool(handle.attrs.get("complete", False)):
            raise IncompleteResultError(f"{path}: result was never marked complete")
        _check_digest(handle, path)

        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Dataset):
                _read_dataset(obj, path)
            else:
                _check_digest(obj, path)

        handle.visititems(visit)
        prov = handle.get("provenance")
        if isinstance(prov, h5py.Group):
            return str(_read_attr(prov.attrs.get("stage", ""), str))
        return ""


def _attrs_digest(group: h5py.Group) -> str:
    """SHA-256 of a group's attributes (names, dtypes and bytes as h5py reads them back)."""
    sha = hashlib.sha256()
    for name in sorted(group.attrs):
        if name in _NOT_DIGESTED:
            continue
        value = group.attrs[name]
        sha.update(name.encode("utf-8") + b"\0")
        if isinstance(value, str):
            sha.update(b"str:" + value.encode("utf-8"))
        elif isinstance(value, bytes):
            sha.update(b"bytes:" + value)
        else:
            arr = np.asarray(value)
            sha.update(f"{arr.dtype.str}{arr.shape}:".encode() + arr.tobytes())
        sha.update(b"\0")
    return sha.hexdigest()


def _check_digest(group: h5py.Group, path: Path) -> None:
    """A group's attributes against their stored digest (absent in older files: no check)."""
    stored = group.attrs.get(_DIGEST_ATTR)
    if stored is None:
        return
    if _read_attr(stored, str) != _attrs_digest(group):
        raise DataFormatError(
            f"{path}: the attributes of {group.name} fail their checksum (the file is damaged)"
        )


def _read_dataset(dset: h5py.Dataset, path: Path) -> Any:
    """A dataset's data; a failed read (a Fletcher32 mismatch) names the file and dataset."""
    try:
        data = dset[()]
    except OSError as exc:
        raise DataFormatError(
            f"{path}: dataset {dset.name} fails its checksum or cannot be read ({exc}): "
            "the file is damaged"
        ) from exc
    shape = dset.attrs.get(_SHAPE_ATTR)
    if shape is not None:  # a 0-d array stored as one element (Fletcher32 needs chunks)
        data = np.asarray(data).reshape(tuple(json.loads(_read_attr(shape, str))))
    return data


def _class_path(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def current_class_path(name: str) -> str:
    """Today's ``module:qualname`` of a class path a file records (:data:`MOVED_CLASSES`).

    >>> current_class_path("forcespace.study.pipeline:TilingSeries")
    'forcespace.tiling.series:TilingSeries'
    """
    return MOVED_CLASSES.get(name, name)


def _resolve_class(name: str, path: Path) -> type:
    """The dataclass named ``module:qualname`` (or where it moved: :data:`MOVED_CLASSES`).

    Only forcespace modules are imported on demand; a class from another module
    (e.g. a user's or a test's own result type) is resolved only if that module is
    already imported, and whatever is resolved must be a dataclass.
    """
    module_name, _, qualname = current_class_path(name).partition(":")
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
            _write_dataset(group, name, data)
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
    group.attrs[_DIGEST_ATTR] = _attrs_digest(group)


def _write_dataset(group: h5py.Group, name: str, data: np.ndarray) -> None:
    """One array as a dataset with a Fletcher32 checksum (an empty one holds no data)."""
    if data.size == 0:
        group.create_dataset(name, data=data)
        return
    if data.ndim == 0:  # a scalar dataset cannot be chunked, so it has no filters
        dset = group.create_dataset(name, data=data.reshape(1), fletcher32=True)
        dset.attrs[_SHAPE_ATTR] = "[]"
        return
    compression = "gzip" if data.size > 4096 else None
    group.create_dataset(name, data=data, compression=compression, fletcher32=True)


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
            data = _read_dataset(group[name], path)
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
        elif name in getattr(cls, "KEY_NEUTRAL", {}):
            values[name] = cls.KEY_NEUTRAL[name]  # written before the field existed
        elif field.default is not dataclasses.MISSING or (
            field.default_factory is not dataclasses.MISSING
        ):
            continue
        else:
            raise DataFormatError(f"{path}: field {name!r} of {cls.__name__} is missing")
    _check_digest(group, path)  # after the fields: a missing one is named as such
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
