"""Helpers of the end-to-end tests: comparing results, hashing folders."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from forcespace.results import Provenance

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def same_result(a: Any, b: Any, where: str = "result") -> list[str]:
    """Differences between two results (values, arrays, nested), ignoring creation times."""
    if isinstance(a, Provenance) and isinstance(b, Provenance):
        a, b = dataclasses.replace(a, created=""), dataclasses.replace(b, created="")
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        if type(a) is not type(b):
            return [f"{where}: {type(a).__name__} != {type(b).__name__}"]
        out: list[str] = []
        for field in dataclasses.fields(a):
            out += same_result(
                getattr(a, field.name), getattr(b, field.name), f"{where}.{field.name}"
            )
        return out
    if isinstance(a, (tuple, list)):
        if not isinstance(b, (tuple, list)) or len(a) != len(b):
            return [f"{where}: sequences of different lengths"]
        return [d for k, (x, y) in enumerate(zip(a, b)) for d in same_result(x, y, f"{where}[{k}]")]
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape or x.dtype != y.dtype:
            return [f"{where}: shape/dtype {x.shape} {x.dtype} != {y.shape} {y.dtype}"]
        equal = np.array_equal(x, y, equal_nan=x.dtype.kind in "fc")
        return [] if equal else [f"{where}: arrays differ"]
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return []
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def folder_hashes(root: Path) -> dict[str, str]:
    """SHA-256 of every file under ``root`` (relative path -> digest)."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }
