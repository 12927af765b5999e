"""Content keys and seeds: canonical, order-free, sensitive to every input."""

from __future__ import annotations

import numpy as np
import pytest
from toy_study_stages import ToyParams

from forcespace.errors import ParameterError
from forcespace.study.keys import canonical_json, content_key, derive_seed, task_key


def test_canonical_json_is_order_free_and_exact() -> None:
    a = {"x": 0.1, "y": (1, 2), "z": {"b": True, "a": None}}
    b = {"z": {"a": None, "b": True}, "y": [1, 2], "x": 0.1}
    assert canonical_json(a) == canonical_json(b) == ('{"x":0.1,"y":[1,2],"z":{"a":null,"b":true}}')
    assert canonical_json({"v": np.float64(0.1), "n": np.int64(3)}) == '{"n":3,"v":0.1}'
    # floats round-trip exactly: neighbouring doubles give different keys
    assert content_key(0.1) != content_key(np.nextafter(0.1, 1.0))


def test_unhashable_value_is_rejected() -> None:
    with pytest.raises(ParameterError, match="cannot hash"):
        canonical_json({"f": object()})


def test_task_key_changes_with_every_input() -> None:
    base = dict(
        stage="sample",
        params=ToyParams(),
        point={"phi": 0.5, "sigma": 1.0},
        upstream={},
        seed=1,
        version=1,
    )
    k0 = task_key(base["stage"], base["params"], base["point"], base["upstream"], seed=1, version=1)
    variants = [
        task_key("other", ToyParams(), base["point"], {}, seed=1),
        task_key("sample", ToyParams(n=17), base["point"], {}, seed=1),
        task_key("sample", ToyParams(), {"phi": 0.5, "sigma": 2.0}, {}, seed=1),
        task_key("sample", ToyParams(), base["point"], {"up": "abc"}, seed=1),
        task_key("sample", ToyParams(), base["point"], {}, seed=2),
        task_key("sample", ToyParams(), base["point"], {}, seed=1, version=2),
    ]
    assert len({k0, *variants}) == 7
    assert k0 == task_key("sample", ToyParams(), dict(base["point"]), {}, seed=1)


def test_derived_seeds_are_independent_of_other_points() -> None:
    keys = [content_key({"phi": 0.5, "sigma": s}) for s in (1.0, 10.0, 100.0)]
    seeds = [derive_seed(42, k) for k in keys]
    assert len(set(seeds)) == 3
    assert all(0 <= s < 2**63 for s in seeds)
    assert derive_seed(42, keys[0], salt="tile") != seeds[0]
    # deterministic, and the streams they seed differ
    assert derive_seed(42, keys[0]) == seeds[0]
    draws = [np.random.default_rng(s).random(4) for s in seeds]
    assert not np.allclose(draws[0], draws[1])
    with pytest.raises(ParameterError, match="seed=-3"):
        derive_seed(-3, keys[0])
