"""Toy result types for the HDF5 store tests (importable by the writer subprocess)."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from forcespace.params import Params, require_range
from forcespace.results import Provenance, Result


@dataclasses.dataclass(frozen=True)
class ToyStoreParams(Params):
    n: int = 3
    width: float = 0.5
    mode: str = "once"

    def validate(self) -> None:
        require_range("n", self.n, 1, None)


@dataclasses.dataclass(frozen=True)
class Inner(Result):
    SCHEMA_VERSION = 2
    x: np.ndarray
    label: str
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


@dataclasses.dataclass(frozen=True)
class Outer(Result):
    SCHEMA_VERSION = 3
    data: np.ndarray  # float64 (n, 2)
    ints: np.ndarray  # int64
    names: np.ndarray  # unicode strings
    count: int
    ratio: float
    flag: bool
    note: str
    maybe: float | None
    params: ToyStoreParams
    inner: Inner
    items: tuple[Inner, ...]
    pair: tuple[float, ...]
    table: dict
    provenance: Provenance = dataclasses.field(default_factory=Provenance)


def make_outer(n: int = 5, seed: int = 0) -> Outer:
    rng = np.random.default_rng(seed)
    items = tuple(Inner(x=rng.random(k + 1), label=f"item {k}") for k in range(3))
    return Outer(
        data=rng.random((n, 2)),
        ints=np.arange(n, dtype=np.int64),
        names=np.array(["alpha", "béta", "c"]),
        count=n,
        ratio=0.25,
        flag=True,
        note="a note",
        maybe=None,
        params=ToyStoreParams(n=4, width=0.1),
        inner=Inner(x=np.linspace(0, 1, 7), label="inner"),
        items=items,
        pair=(1.5, -2.0),
        table={"a": 1, "b": [1, 2]},
        provenance=Provenance.make("toy", ToyStoreParams(), ("k1", "k2"), seed=seed),
    )


def writer_main() -> None:
    """Write one large result to argv[1] (size argv[2]), then wait to be killed."""
    from forcespace.io.hdf5 import save_result

    target, n = sys.argv[1], int(sys.argv[2])
    big = make_outer(n=n)
    print("writing", flush=True)
    save_result(big, target)
    print("saved", flush=True)
    sys.stdin.read()  # wait to be killed
