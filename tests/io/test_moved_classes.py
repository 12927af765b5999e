"""Result classes that moved module (issue 15): files naming the old path still load."""

from __future__ import annotations

import dataclasses
import math

import h5py
import pytest

from forcespace.io.hdf5 import (
    MOVED_CLASSES,
    _attrs_digest,
    _class_path,
    _resolve_class,
    load_result,
    save_result,
)
from forcespace.suspension.summary import SimulatedRheology


@pytest.mark.parametrize("old", sorted(MOVED_CLASSES))
def test_every_moved_class_resolves_to_its_new_home(old: str, tmp_path) -> None:
    cls = _resolve_class(old, tmp_path / "x.h5")
    assert dataclasses.is_dataclass(cls)
    assert _class_path(cls) == MOVED_CLASSES[old]


def test_a_file_written_under_the_old_class_path_loads_as_today_s_class(tmp_path) -> None:
    fields = [f.name for f in dataclasses.fields(SimulatedRheology) if f.name != "provenance"]
    value = SimulatedRheology(**{name: 0.25 + k for k, name in enumerate(fields)})
    path = save_result(value, tmp_path / "old.h5")
    with h5py.File(path, "r+") as handle:  # as the pipeline module wrote it before the move
        handle.attrs["__class__"] = "forcespace.study.pipeline:SimulatedRheology"
        handle.attrs["__attrs_sha256__"] = _attrs_digest(handle)
    assert load_result(path) == value
    loaded = SimulatedRheology.load(path)  # the class check accepts the old path
    assert loaded == value and math.isfinite(loaded.eta_r)
