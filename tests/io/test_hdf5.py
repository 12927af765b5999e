"""The HDF5 result store: exact round trips, schema checks, and atomicity under SIGKILL."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from hdf5_toy_results import Inner, Outer, ToyStoreParams, make_outer

from forcespace.errors import DataFormatError, IncompleteResultError
from forcespace.io.hdf5 import is_complete, load_result

HERE = Path(__file__).parent
WRITER = (
    f"import sys; sys.path.insert(0, {str(HERE)!r}); import hdf5_toy_results as m; m.writer_main()"
)


def test_round_trip_of_nested_result(tmp_path) -> None:
    original = make_outer()
    path = original.save(tmp_path / "sub" / "outer.h5")
    assert path.is_file() and is_complete(path)
    loaded = Outer.load(path)
    for name in ("data", "ints", "names"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(original, name))
        assert getattr(loaded, name).dtype == getattr(original, name).dtype
        assert not getattr(loaded, name).flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        loaded.data[0, 0] = 1.0
    assert (loaded.count, loaded.ratio, loaded.flag, loaded.note) == (5, 0.25, True, "a note")
    assert type(loaded.count) is int and type(loaded.flag) is bool
    assert loaded.maybe is None
    assert loaded.params == ToyStoreParams(n=4, width=0.1)
    assert loaded.pair == (1.5, -2.0)
    assert loaded.table == {"a": 1, "b": (1, 2)}
    assert isinstance(loaded.items, tuple) and len(loaded.items) == 3
    for a, b in zip(loaded.items, original.items):
        assert isinstance(a, Inner) and a.label == b.label
        np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(loaded.inner.x, original.inner.x)
    assert loaded.provenance == original.provenance
    assert loaded.provenance.upstream == ("k1", "k2")
    # loading without the class also works, and a wrong expected class is refused
    assert isinstance(load_result(path), Outer)
    with pytest.raises(DataFormatError, match=r"outer.h5: holds a .*Outer, expected .*Inner"):
        load_result(path, Inner)
    # only temporary names were used: nothing else is left in the folder
    assert sorted(p.name for p in path.parent.iterdir()) == ["outer.h5"]


def test_schema_version_mismatch_names_the_file(tmp_path, monkeypatch) -> None:
    path = make_outer().save(tmp_path / "old.h5")
    monkeypatch.setattr(Outer, "SCHEMA_VERSION", 4)
    with pytest.raises(DataFormatError, match=r"old.h5: Outer has schema version 3, .* reads 4"):
        Outer.load(path)
    monkeypatch.setattr(Inner, "SCHEMA_VERSION", 9)  # a nested result's schema is checked too
    monkeypatch.setattr(Outer, "SCHEMA_VERSION", 3)
    with pytest.raises(DataFormatError, match=r"old.h5: Inner has schema version 2"):
        Outer.load(path)


def test_missing_field_names_file_and_field(tmp_path) -> None:
    path = make_outer().save(tmp_path / "cut.h5")
    with h5py.File(path, "a") as handle:
        del handle["data"]
        del handle["items"]["item_000001"].attrs["label"]
    with pytest.raises(DataFormatError, match=r"cut.h5: field 'data' of Outer is missing"):
        Outer.load(path)
    with h5py.File(path, "a") as handle:
        handle["data"] = np.zeros((5, 2))
    with pytest.raises(DataFormatError, match=r"cut.h5: field 'label' of Inner is missing"):
        Outer.load(path)


def test_corrupt_incomplete_and_foreign_files(tmp_path) -> None:
    good = make_outer(n=50_000).save(tmp_path / "good.h5")
    blob = good.read_bytes()
    for name, content in [
        ("garbage.h5", b"this is not hdf5" * 100),
        ("empty.h5", b""),
        ("truncated.h5", blob[: len(blob) // 2]),
    ]:
        bad = tmp_path / name
        bad.write_bytes(content)
        assert not is_complete(bad)
        with pytest.raises(DataFormatError, match=re.escape(name)):
            Outer.load(bad)
    with pytest.raises(DataFormatError, match=r"nothing\.h5: no such result file"):
        load_result(tmp_path / "nothing.h5")

    with h5py.File(good, "a") as handle:
        handle.attrs["complete"] = False
    assert not is_complete(good)
    with pytest.raises(IncompleteResultError, match=r"good\.h5: result was never marked complete"):
        Outer.load(good)

    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as handle:
        handle.attrs["complete"] = True
        handle.attrs["__class__"] = "not_imported_anywhere_xyz:Evil"
    with pytest.raises(DataFormatError, match=r"foreign\.h5: refuses to import"):
        load_result(foreign)
    with h5py.File(foreign, "a") as handle:
        handle.attrs["__class__"] = "os:system"  # imported, but not a dataclass
    with pytest.raises(DataFormatError, match="is not a dataclass"):
        load_result(foreign)


def _writer(target: Path, n: int) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", WRITER, str(target), str(n)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )


def test_writer_killed_mid_write_leaves_nothing_complete(tmp_path) -> None:
    n = 600_000  # ~10 MB of float64 data, gzip-compressed: a write of a few tenths of a second
    calibration = _writer(tmp_path / "calibration.h5", n)
    assert calibration.stdout.readline().strip() == "writing"
    start = time.monotonic()
    assert calibration.stdout.readline().strip() == "saved"
    write_time = time.monotonic() - start
    calibration.kill()
    calibration.wait(timeout=30)
    expected = Outer.load(tmp_path / "calibration.h5")

    rng = np.random.default_rng(2024)
    mid_write = 0
    for trial in range(6):
        target = tmp_path / f"trial{trial}" / "result.h5"
        target.parent.mkdir()
        proc = _writer(target, n)
        assert proc.stdout.readline().strip() == "writing"
        time.sleep(rng.uniform(0.0, 0.8 * write_time))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        if target.exists():  # the write finished before the kill: then it must be whole
            loaded = Outer.load(target)
            np.testing.assert_array_equal(loaded.data, expected.data)
        else:
            mid_write += 1
        for leftover in target.parent.iterdir():
            if leftover != target:
                assert leftover.name.startswith(".result.h5.") and leftover.suffix == ".tmp"
                assert not is_complete(leftover)
                with pytest.raises(DataFormatError):
                    Outer.load(leftover)
    assert mid_write >= 3, f"only {mid_write} of 6 kills hit a write in progress"
