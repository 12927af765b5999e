"""Content keys and seeds: how a task is named and how its randomness is derived.

A task's key is the SHA-256 of the canonical JSON of everything that determines
its output (DESIGN.md, STYLE.md principle 11, signac-style)::

    key = sha256(canonical_json({stage, version, params, point, upstream keys,
                                 seed, package version major}))

Canonical JSON sorts keys, uses no whitespace and writes floats with
``repr`` (shortest round-trip form), so equal inputs give equal keys on every
machine and Python version; Python's salted ``hash()`` is never used.

Seeds (STYLE.md principle 8): a state point's stream is derived from the study
seed and the point's own content key through :class:`numpy.random.SeedSequence`,
so adding or removing a point reseeds no other point.

>>> k = content_key({"b": 1, "a": [0.5, 2]})
>>> k == content_key({"a": [0.5, 2], "b": 1}), len(k)
(True, 64)
>>> derive_seed(7, k) == derive_seed(7, k), derive_seed(7, k) == derive_seed(8, k)
(True, False)
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from forcespace._version import __version__
from forcespace.errors import ParameterError


def _plain(value: Any, where: str) -> Any:
    """Plain JSON data of ``value`` (dataclasses, tuples, numpy scalars and arrays)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        if hasattr(value, "to_dict"):
            return _plain(value.to_dict(), where)
        return _plain(dataclasses.asdict(value), where)
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), where)
    if isinstance(value, np.generic):
        return _plain(value.item(), where)
    if isinstance(value, float):
        if not math.isfinite(value):
            return repr(value)
        return value
    if value is None or isinstance(value, (bool, int, str)):
        return value
    raise ParameterError(f"{where}: cannot hash a value of type {type(value).__name__}")


def canonical_json(value: Any) -> str:
    """Canonical JSON text of ``value``: sorted keys, no whitespace, shortest floats.

    >>> canonical_json({"sigma": 10, "phi": 0.78, "tags": ("a", "b")})
    '{"phi":0.78,"sigma":10,"tags":["a","b"]}'
    """
    return json.dumps(
        _plain(value, "value"), sort_keys=True, separators=(",", ":"), allow_nan=False
    )


def content_key(value: Any) -> str:
    """SHA-256 hex digest (64 characters) of :func:`canonical_json` of ``value``."""
    return hashlib.sha256(canonical_json(value).encode("utf-8")).hexdigest()


def package_major() -> int:
    """Major version of forcespace (part of every task key)."""
    return int(__version__.split(".")[0])


def task_key(
    stage: str,
    params: Any,
    point: Any,
    upstream: Mapping[str, str | tuple[str, ...]],
    *,
    seed: int,
    version: int = 1,
) -> str:
    """Content key of one (stage, state point) task.

    ``params`` is the stage's :class:`~forcespace.params.Params`, ``point`` the state
    point (or ``None`` for a study-wide task), ``upstream`` maps each upstream stage
    to the key of its result (a tuple of keys, in grid order, for a study-wide
    consumer), ``seed`` the task's derived seed and ``version`` the stage's version
    (bumped by the stage's author to invalidate cached results).
    """
    return content_key(
        {
            "stage": stage,
            "version": int(version),
            "params": params,
            "point": point,
            "upstream": dict(upstream),
            "seed": int(seed),
            "forcespace_major": package_major(),
        }
    )


def derive_seed(study_seed: int, key: str, salt: str = "") -> int:
    """A 63-bit seed from the study seed and a content key (and an optional salt).

    The key's digest (and the salt's) feed a :class:`numpy.random.SeedSequence`
    together with the study seed; the result is a non-negative ``int`` that can
    seed ``numpy.random.default_rng``.
    """
    if isinstance(study_seed, bool) or not isinstance(study_seed, (int, np.integer)):
        raise ParameterError(f"seed must be an integer, got {study_seed!r}")
    if study_seed < 0:
        raise ParameterError(f"seed={study_seed} must lie in [0, inf)")
    digest = hashlib.sha256(f"{key}|{salt}".encode()).digest()
    words = [int.from_bytes(digest[i : i + 4], "little") for i in range(0, len(digest), 4)]
    state = np.random.SeedSequence([int(study_seed), *words]).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1])) & ((1 << 63) - 1)
