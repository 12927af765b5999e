"""Bad data named, silent corruption detected, concurrent runs computing a task once.

Every malformed input is generated here from a small valid one: the first two frames
of the LF_DEM sample (``shared/lfdem-sample``), a Trajectory built from its first
frame, and the toy study stages of ``tests/study``. Each CLI case breaks one thing (a
NaN or inf value, an extra column, a frame repeated or going backwards, a duplicated
interaction line, a truncated file, a flipped bit in a stored dataset or attribute,
an existing result at ``-o``, another study's root) and asserts exit status 2,
exactly one stderr line naming the file and the cause, and that no file of the
output folder changed. The runner tests flip a bit in a finished result (named on
stderr, moved aside and recomputed), put another stage's result at a key's path,
leave a killed writer's temporary file, and run two studies into one root at once.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import shutil
import struct
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest

from forcespace.cli import main
from forcespace.errors import DataFormatError
from forcespace.io.hdf5 import current_umask, load_result, save_result, verify_result
from forcespace.studies import study_path
from sample_paths import LFDEM_INT, LFDEM_PAR, requires_lfdem_sample

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "study"))
from toy_study_stages import TOY_REGISTRY, TOY_STAGES, ToySample

from forcespace.params import Params
from forcespace.study.config import Study, study_from_mapping
from forcespace.study.runner import (
    Stage,
    TaskContext,
    lock_path,
    plan_study,
    run_study,
)

KN = 1234.5678  # a stored attribute whose bytes are found and flipped


# --- inputs ----------------------------------------------------------------------------


def _split(text: str) -> tuple[list[str], list[list[str]]]:
    """An LF_DEM file's header lines and its frames (each: 4 header lines, then data)."""
    lines = text.splitlines(keepends=True)
    starts = [k for k, line in enumerate(lines) if line.startswith("# cumulated strain")]
    ends = [*starts[1:], len(lines)]
    return lines[: starts[0]], [lines[a:b] for a, b in zip(starts, ends)]


@dataclasses.dataclass
class Lfdem:
    """Two frames of the sample, as lists of lines, to break and write."""

    par_head: list[str]
    par: list[list[str]]
    int_head: list[str]
    int_: list[list[str]]

    def copy(self) -> Lfdem:
        return Lfdem(
            list(self.par_head),
            [list(b) for b in self.par],
            list(self.int_head),
            [list(b) for b in self.int_],
        )

    def set(self, which: str, frame: int, row: int, col: int, value: str) -> None:
        blocks = self.par if which == "par" else self.int_
        tokens = blocks[frame][4 + row].split()
        tokens[col] = value
        blocks[frame][4 + row] = " ".join(tokens) + " \n"

    def text(self, which: str) -> str:
        head, blocks = (self.par_head, self.par) if which == "par" else (self.int_head, self.int_)
        return "".join(head) + "".join(line for block in blocks for line in block)


@pytest.fixture(scope="module")
def sample() -> Lfdem:
    if not LFDEM_PAR.exists():
        pytest.skip("LF_DEM sample not available")
    par_head, par = _split(LFDEM_PAR.read_text(encoding="utf-8"))
    int_head, int_ = _split(LFDEM_INT.read_text(encoding="utf-8"))
    return Lfdem(par_head, par[:2], int_head, int_[:2])


@pytest.fixture(scope="module")
def trajectory(sample: Lfdem, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A valid stored Trajectory: the sample's first frame and a short rheology series."""
    from forcespace.io.lfdem import load_lfdem
    from forcespace.suspension.params import SuspensionParams
    from forcespace.suspension.rheology import Rheology
    from forcespace.suspension.run import Trajectory

    folder = tmp_path_factory.mktemp("traj")
    par, int_ = folder / "par_x.dat", folder / "int_x.dat"
    one = sample.copy()
    one.par, one.int_ = one.par[:1], one.int_[:1]
    par.write_text(one.text("par"), encoding="utf-8")
    int_.write_text(one.text("int"), encoding="utf-8")
    snap = load_lfdem(par, int_).snapshots[0]
    t = 8
    rheology = Rheology(
        strain=np.linspace(0.0, 0.7, t), time=np.linspace(0.0, 7.0, t),
        shear_rate=np.full(t, 0.1), dt=np.full(t, 1.0), sigma_parts=np.ones((t, 4, 3)),
        n_contacts=np.full(t, 400), n_frictional=np.full(t, 300), n_sliding=np.zeros(t, int),
        max_overlap=np.full(t, 0.01), stress_error=np.zeros(t), residual=np.zeros(t),
    )  # fmt: skip
    traj = Trajectory(
        params=SuspensionParams(n_particles=500, phi=0.76, sigma=10.0),
        snapshots=(snap,),
        rheology=rheology,
        kn=KN,
        max_overlap=0.01,
        overlap_ok=True,
        solver="qdldl",
    )
    return save_result(traj, folder / "traj.h5")


@dataclasses.dataclass(frozen=True)
class Case:
    """The paths one CLI case may use: ``inp`` (inputs) and ``out`` (the output folder)."""

    inp: Path
    out: Path
    sample: Lfdem
    trajectory: Path

    def lfdem(self, data: Lfdem, *, cut_par: int = 0, cut_int: int = 0) -> list[str]:
        par, int_ = self.inp / "par_s.dat", self.inp / "int_s.dat"
        for path, which, cut in ((par, "par", cut_par), (int_, "int", cut_int)):
            text = data.text(which)
            path.write_text(text[: len(text) - cut] if cut else text, encoding="utf-8")
        return ["tile", "--lfdem", str(par), str(int_), "-o", str(self.out), "--no-progress"]

    def traj(self, change: Callable[[object], object] | None = None) -> Path:
        path = self.inp / "traj.h5"
        if change is None:
            shutil.copyfile(self.trajectory, path)
        else:
            save_result(change(load_result(self.trajectory)), path)
        return path

    def tile_traj(self, path: Path) -> list[str]:
        return ["tile", str(path), "-o", str(self.out / "tilings"), "--no-progress"]


def _snap_changed(name: str, index: tuple[int, ...], value: float) -> Callable:
    def change(traj):
        snap = traj.snapshots[0]
        data = np.array(getattr(snap, name))
        data[index] = value
        return dataclasses.replace(traj, snapshots=(dataclasses.replace(snap, **{name: data}),))

    return change


def _flip(path: Path, offset: int, bit: int = 4) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 1 << bit
    path.write_bytes(bytes(data))


def _flip_dataset(path: Path, name: str) -> None:
    """Flip one bit in the middle of the stored bytes of dataset ``name``."""
    with h5py.File(path, "r") as handle:
        info = handle[name].id.get_chunk_info(0)
    _flip(path, info.byte_offset + info.size // 2)


def _flip_attribute_value(path: Path, value: float) -> None:
    """Flip one bit of the float64 attribute whose value is ``value`` (found by its bytes)."""
    blob = path.read_bytes()
    offset = blob.find(struct.pack("<d", value))
    assert offset > 0 and blob.count(struct.pack("<d", value)) == 1
    _flip(path, offset, bit=1)


# --- the cases: (id, build argv, file named, cause) -----------------------------------


def _lf(change: Callable[[Lfdem], None], **cut: int) -> Callable[[Case], list[str]]:
    def build(case: Case) -> list[str]:
        data = case.sample.copy()
        change(data)
        return case.lfdem(data, **cut)

    return build


def _dup_line(data: Lfdem, reverse: bool) -> None:
    block = data.int_[0]
    tokens = block[4 + 3].split()
    if reverse:  # the same pair, written j i with the normal and forces reversed
        tokens[0], tokens[1] = tokens[1], tokens[0]
        for c in (3, 5, 8, 10, 12, 14):
            tokens[c] = str(-float(tokens[c]))
    block.insert(4 + 10, " ".join(tokens) + " \n")


def _frames(data: Lfdem, order: tuple[int, int]) -> None:
    data.par = [list(data.par[k]) for k in order]
    data.int_ = [list(data.int_[k]) for k in order]


def _header(data: Lfdem, key: str, value: str) -> None:
    data.par_head = [
        f"# {key} {value}\n" if h.startswith(f"# {key} ") else h for h in data.par_head
    ]


def _frame_value(data: Lfdem, key: str, value: str) -> None:
    block = data.par[0]
    for k, line in enumerate(block[:4]):
        if line.startswith(f"# {key} :"):
            block[k] = f"# {key} : {value}\n"


def _drop_rows(data: Lfdem, n: int) -> None:
    data.par[-1] = data.par[-1][:-n]


def _with_existing(build: Callable[[Case], list[str]], name: str) -> Callable:
    def wrapped(case: Case) -> list[str]:
        argv = build(case)
        target = case.out / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(case.trajectory, target)
        return argv

    return wrapped


def _potential_over_existing(case: Case) -> list[str]:
    (case.out / "v.h5").write_bytes(b"an earlier result")
    return ["potential", str(case.traj()), "-o", str(case.out / "v.h5")]


def _simulate_over_existing(case: Case) -> list[str]:
    (case.out / "traj.h5").write_bytes(b"an earlier trajectory")
    argv = ["simulate", "-o", str(case.out / "traj.h5"), "--n-particles", "40"]
    return [*argv, "--phi", "0.78", "--sigma", "10", "--no-progress"]


def _root_of_another_study(case: Case) -> list[str]:
    (case.out / "study.toml").write_text('name = "another"\nseed = 1\n', encoding="utf-8")
    study = case.inp / "tiny.toml"
    study.write_text(study_path("tiny").read_text(encoding="utf-8"), encoding="utf-8")
    return ["run", str(study), "--root", str(case.out), "--no-progress", "--no-report"]


PAR_NAME, INT_NAME = "par_s.dat", "int_s.dat"

CASES: list[tuple[str, Callable[[Case], list[str]], str, str]] = [
    ("par-nan-position", _lf(lambda d: d.set("par", 0, 5, 2, "nan")), PAR_NAME,
     r"par_s\.dat:\d+: non-finite value 'nan' in column 3 \(position"),
    ("par-inf-position", _lf(lambda d: d.set("par", 1, 0, 4, "inf")), PAR_NAME,
     r"par_s\.dat:\d+: non-finite value 'inf' in column 5"),
    ("par-minus-inf-velocity", _lf(lambda d: d.set("par", 0, 7, 5, "-inf")), PAR_NAME,
     r"par_s\.dat:\d+: non-finite value '-inf' in column 6 \(velocity"),
    ("par-nan-radius", _lf(lambda d: d.set("par", 0, 2, 1, "NaN")), PAR_NAME,
     r"par_s\.dat:\d+: non-finite value 'NaN' in column 2 \(radius\)"),
    ("int-nan-lubrication", _lf(lambda d: d.set("int", 0, 3, 7, "nan")), INT_NAME,
     r"int_s\.dat:\d+: non-finite value 'nan' in column 8"),
    ("int-inf-contact-force", _lf(lambda d: d.set("int", 1, 2, 11, "inf")), INT_NAME,
     r"int_s\.dat:\d+: non-finite value 'inf' in column 12"),
    ("int-nan-normal", _lf(lambda d: d.set("int", 0, 9, 3, "nan")), INT_NAME,
     r"int_s\.dat:\d+: non-finite value 'nan' in column 4 \(normal"),
    ("frame-header-nan-rate", _lf(lambda d: _frame_value(d, "shear rate", "nan")), PAR_NAME,
     r"par_s\.dat:\d+: non-finite value in '# shear rate : nan'"),
    ("header-lx-inf", _lf(lambda d: _header(d, "Lx", "inf")), PAR_NAME,
     r"par_s\.dat: header gives np=500, Lx=inf"),
    ("int-extra-column",
     _lf(lambda d: d.int_[0].__setitem__(8, d.int_[0][8].rstrip() + " 0.5 \n")), INT_NAME,
     r"int_s\.dat:\d+: 18 columns, more than the 17 of the column legend"),
    ("par-extra-column",
     _lf(lambda d: d.par[1].__setitem__(6, d.par[1][6].rstrip() + " 1 \n")), PAR_NAME,
     r"par_s\.dat:\d+: 16 columns, more than the 15 of the column legend"),
    ("frame-repeated", _lf(lambda d: _frames(d, (0, 0))), PAR_NAME,
     r"par_s\.dat:\d+: cumulated strain 3 does not exceed the previous frame's 3 \(line \d+\)"),
    ("strain-backwards", _lf(lambda d: _frames(d, (1, 0))), PAR_NAME,
     r"par_s\.dat:\d+: cumulated strain 3 does not exceed the previous frame's 3\.1"),
    ("int-duplicated-line", _lf(lambda d: _dup_line(d, False)), INT_NAME,
     r"int_s\.dat:\d+: interaction line repeats the pair of line \d+"),
    ("int-duplicated-pair-reversed", _lf(lambda d: _dup_line(d, True)), INT_NAME,
     r"int_s\.dat:\d+: interaction line repeats the pair of line \d+"),
    ("int-truncated-last-line", _lf(lambda d: None, cut_int=40), INT_NAME,
     r"int_s\.dat:\d+: truncated last line \(\d+ of 17 columns\)"),
    ("par-truncated-last-line", _lf(lambda d: None, cut_par=30), PAR_NAME,
     r"par_s\.dat:\d+: truncated last line \(\d+ of 15 columns\)"),
    ("par-truncated-frame", _lf(lambda d: _drop_rows(d, 120)), PAR_NAME,
     r"par_s\.dat:\d+: truncated: the file ends after 380 of the last frame's 500 particle"),
    ("traj-nan-position",
     lambda c: c.tile_traj(c.traj(_snap_changed("positions", (17, 1), np.nan))), "traj.h5",
     r"traj\.h5: frame at strain 3: positions\[17, 1\] = nan: non-finite value"),
    ("traj-inf-contact-force",
     lambda c: c.tile_traj(c.traj(_snap_changed("force_contact", (5, 0), np.inf))), "traj.h5",
     r"traj\.h5: frame at strain 3: force_contact\[5, 0\] = inf: non-finite value"),
    ("traj-nan-drag",
     lambda c: c.tile_traj(c.traj(_snap_changed("drag_force", (0, 0), -np.inf))), "traj.h5",
     r"traj\.h5: frame at strain 3: drag_force\[0, 0\] = -inf: non-finite value"),
    ("traj-bit-flip-dataset",
     lambda c: c.tile_traj(_flipped(c.traj(), "/snapshots/item_000000/positions")), "traj.h5",
     r"traj\.h5: dataset /snapshots/item_000000/positions fails its checksum"),
    ("traj-bit-flip-attribute",
     lambda c: c.tile_traj(_flipped(c.traj(), None)), "traj.h5",
     r"traj\.h5: the attributes of / fail their checksum \(the file is damaged\)"),
    ("tile-output-holds-results",
     _with_existing(lambda c: c.tile_traj(c.traj()), "tilings/frame_0000.h5"), "tilings",
     r"tilings: holds results; give --force to overwrite"),
    ("potential-output-exists", _potential_over_existing, "v.h5",
     r"v\.h5: exists; give --force to overwrite"),
    ("simulate-output-exists", _simulate_over_existing, "traj.h5",
     r"traj\.h5: exists; give --force to overwrite"),
    ("root-of-another-study", _root_of_another_study, "study.toml",
     r"study\.toml: the root holds study 'another', not 'tiny'"),
]  # fmt: skip


def _flipped(path: Path, dataset: str | None) -> Path:
    if dataset is None:
        _flip_attribute_value(path, KN)
    else:
        _flip_dataset(path, dataset)
    return path


def _digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@requires_lfdem_sample
@pytest.mark.parametrize(
    ("build", "named", "cause"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_data_is_one_line_and_exit_2(
    build, named, cause, sample, trajectory, tmp_path, capsys
) -> None:
    case = Case(tmp_path / "in", tmp_path / "out", sample, trajectory)
    case.inp.mkdir()
    case.out.mkdir()
    argv = build(case)
    before = _digest(case.out)
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert named in err[0]
    assert re.search(cause, err[0]), err[0]
    assert _digest(case.out) == before


@requires_lfdem_sample
def test_the_valid_inputs_pass(sample, trajectory, tmp_path, capsys) -> None:
    """The unbroken inputs of the cases above tile (so each case fails for its one cause)."""
    case = Case(tmp_path / "in", tmp_path / "out", sample, trajectory)
    case.inp.mkdir()
    case.out.mkdir()
    assert main(case.lfdem(sample)) == 0
    assert main([*case.tile_traj(case.traj()), "--force"]) == 0
    assert "tiled 1 frames" in capsys.readouterr().out


# --- stored results: checksums, old files, a NaN in a summary's input --------------------


def test_old_files_without_checksums_still_load(tmp_path) -> None:
    """A result written before checksums (no Fletcher32, no digests) loads as before."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
    from hdf5_toy_results import make_outer

    result = make_outer(n=50)
    path = save_result(result, tmp_path / "old.h5")
    with h5py.File(path, "a") as handle:

        def strip(name: str, obj: object) -> None:
            obj.attrs.pop("__attrs_sha256__", None)
            if isinstance(obj, h5py.Group):
                for key in list(obj):
                    item = obj[key]
                    if isinstance(item, h5py.Dataset) and item.fletcher32:
                        data, attrs = item[()], dict(item.attrs)
                        del obj[key]
                        new = obj.create_dataset(key, data=data)
                        new.attrs.update(attrs)

        handle.attrs.pop("__attrs_sha256__", None)
        strip("/", handle)
        handle.visititems(strip)
        assert not any(
            isinstance(o, h5py.Dataset) and o.fletcher32
            for o in (handle[n] for n in _names(handle))
        )
    loaded = load_result(path)
    np.testing.assert_array_equal(loaded.data, result.data)
    np.testing.assert_array_equal(loaded.items[2].x, result.items[2].x)
    assert (loaded.note, loaded.count, loaded.ratio) == (result.note, result.count, result.ratio)
    assert verify_result(path) == "toy"


def _names(handle: h5py.File) -> list[str]:
    names: list[str] = []
    handle.visit(names.append)
    return names


def test_results_get_the_users_umask(tmp_path) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
    from hdf5_toy_results import make_outer

    old = os.umask(0o002)
    try:
        assert current_umask() == 0o002
        path = save_result(make_outer(n=3), tmp_path / "shared.h5")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o664  # not mkstemp's 0600


def test_summary_refuses_a_nan_in_its_time_series(trajectory, tmp_path) -> None:
    from forcespace.study.pipeline import compute_summarize
    from forcespace.suspension.summary import SummaryParams

    traj = load_result(trajectory)
    dt = np.array(traj.rheology.dt)
    dt[3] = np.nan
    bad = dataclasses.replace(traj, rheology=dataclasses.replace(traj.rheology, dt=dt))
    path = tmp_path / "results" / "simulate" / "k.h5"
    ctx = TaskContext(
        stage="summarize", params=SummaryParams(), point=None, upstream={"simulate": (bad,)},
        seed=0, key="k", upstream_paths={"simulate": (path,)},
    )  # fmt: skip
    with pytest.raises(DataFormatError, match=rf"{path}: rheology/dt\[3\] = nan: non-finite"):
        compute_summarize(ctx)


# --- the runner: a damaged result is recomputed, stale temporaries go, one lock per task ---


STAGES = TOY_STAGES


def _toy_study() -> Study:
    data = {"name": "toy", "seed": 7, "grid": {"points": [[0.5, 1], [0.6, 10]]}}
    return study_from_mapping(data, registry=TOY_REGISTRY)


def test_a_flipped_bit_is_named_and_recomputed(tmp_path) -> None:
    study, root = _toy_study(), tmp_path / "root"
    first = run_study(study, STAGES, root, scheduler="serial")
    target = first.record("square", study.grid[1]).path
    reference = target.read_bytes()
    original = load_result(target).values
    _flip_dataset(target, "/values")
    with pytest.raises(DataFormatError, match=rf"{target}: dataset /values fails its checksum"):
        load_result(target)
    lines: list[str] = []
    again = run_study(study, STAGES, root, scheduler="serial", notify=lines.append)
    assert [r.path for r in again.computed] == [target]  # only the damaged one
    assert len(lines) == 1 and str(target) in lines[0] and "checksum" in lines[0]
    assert again.damaged[0][0] == target
    assert target.with_name(target.name + ".damaged").is_file()  # kept for inspection
    np.testing.assert_array_equal(load_result(target).values, original)  # bit for bit
    assert len(target.read_bytes()) == len(reference)


def test_another_stages_result_at_a_key_is_not_done(tmp_path) -> None:
    study, root = _toy_study(), tmp_path / "root"
    first = run_study(study, STAGES, root, scheduler="serial")
    square = first.record("square", study.grid[0]).path
    shutil.copyfile(first.record("sample", study.grid[0]).path, square)
    lines: list[str] = []
    again = run_study(study, STAGES, root, scheduler="serial", notify=lines.append)
    assert [r.path for r in again.computed] == [square]
    assert lines == [
        f"{square}: holds a result of stage 'sample', not 'square' (moved to "
        f"{square.name}.damaged); recomputing it"
    ]


def test_stale_temporaries_go_and_a_live_writers_stay(tmp_path) -> None:
    from filelock import FileLock

    study, root = _toy_study(), tmp_path / "root"
    first = run_study(study, STAGES, root, scheduler="serial")
    dead, live = first.records[0], first.records[1]
    stale = dead.path.with_name(f".{dead.path.name}.abc123.tmp")
    kept = live.path.with_name(f".{live.path.name}.def456.tmp")
    side = root / "timings" / dead.stage / f"{dead.key}.999.tmp"
    for path in (stale, kept, side):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"half written")
        os.utime(path, (time.time() - 60, time.time() - 60))
    task = next(t for t in plan_study(study, STAGES, root) if t.key == live.key)
    holder = FileLock(str(lock_path(task)))
    holder.acquire()  # a live writer (another open file description: a lock of its own)
    try:
        run_study(study, STAGES, root, scheduler="serial")
    finally:
        holder.release()
    assert not stale.exists() and not side.exists()
    assert kept.exists()


CALLS_LOCK = threading.Lock()


def compute_counted(ctx: TaskContext) -> ToySample:
    """A slow toy task that records each time it is computed."""
    with CALLS_LOCK:
        with open(ctx.scratch.parents[2] / "calls.txt", "a", encoding="utf-8") as handle:
            handle.write(f"{ctx.key}\n")
    time.sleep(0.2)
    return ToySample(values=np.full(3, ctx.params.phi), phi=ctx.params.phi, sigma=1.0)


@dataclasses.dataclass(frozen=True)
class _Counted(Params):
    phi: float = 0.5
    sigma: float = 1.0


def test_two_runs_into_one_root_compute_each_task_once(tmp_path) -> None:
    stages = (Stage("count", "count", (), "point", compute_counted),)
    study = study_from_mapping(
        {"name": "count", "seed": 1, "grid": {"points": [[0.5, 1], [0.6, 1], [0.7, 1]]}},
        registry={"count": _Counted},
    )
    root = tmp_path / "root"
    errors: list[BaseException] = []

    def one_run() -> None:
        try:
            run_study(study, stages, root, scheduler="serial")
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=one_run) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(60)
    assert not errors
    calls = (root / "calls.txt").read_text(encoding="utf-8").split()
    assert sorted(calls) == sorted(t.key for t in plan_study(study, stages, root))
