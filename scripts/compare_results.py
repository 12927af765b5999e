"""Are two study roots' results bit-identical? (a refactor's check, issue 15)

    forcespace run tiny --root /tmp/before --scheduler serial --no-progress   # old commit
    forcespace run tiny --root /tmp/after --scheduler serial --no-progress    # new commit
    python scripts/compare_results.py /tmp/before /tmp/after

Compares every dataset (dtype, shape, bytes, filters) and every attribute of every
result file under ``results/``, matched by path (content keys). Ignored: the
provenance timestamp ``created``, the attribute digests (they cover the class path
and the timestamp) and ``__class__`` where the pair is a listed move
(:data:`forcespace.io.hdf5.MOVED_CLASSES`, reported with counts). Every 'before' file
is also loaded with today's code, as its own class and as the 'after' file's class.
Exit status 1 if anything differs.
"""

import sys
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from forcespace.io.hdf5 import MOVED_CLASSES, load_result

IGNORED = {"created", "__attrs_sha256__"}


def same_value(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, (np.generic,)) or isinstance(b, np.generic):
        return type(a) is type(b) and np.asarray(a).tobytes() == np.asarray(b).tobytes()
    return type(a) is type(b) and a == b


def compare(before: Path, after: Path, moves: dict[tuple[str, str], int]) -> list[str]:
    problems = []
    with h5py.File(before, "r") as fa, h5py.File(after, "r") as fb:
        names_a: list[str] = []
        names_b: list[str] = []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        if names_a != names_b:
            return [f"{before.name}: object names differ"]
        for name in ["/", *names_a]:
            oa, ob = fa[name], fb[name]
            if type(oa) is not type(ob):
                problems.append(f"{name}: kind differs")
                continue
            if isinstance(oa, h5py.Dataset):
                da, db = oa[()], ob[()]
                if not same_value(np.asarray(da), np.asarray(db)):
                    problems.append(f"{name}: data differ")
                if oa.compression != ob.compression or oa.fletcher32 != ob.fletcher32:
                    problems.append(f"{name}: filters differ")
            keys_a, keys_b = set(oa.attrs), set(ob.attrs)
            if keys_a != keys_b:
                problems.append(f"{name}: attribute names differ {keys_a ^ keys_b}")
            for key in sorted(keys_a & keys_b - IGNORED):
                va, vb = oa.attrs[key], ob.attrs[key]
                if key == "__class__" and va != vb:
                    moves.setdefault((str(va), str(vb)), 0)
                    moves[(str(va), str(vb))] += 1
                    if MOVED_CLASSES.get(str(va)) != str(vb):
                        problems.append(f"{name}: class {va} -> {vb} is not a listed move")
                    continue
                if not same_value(va, vb):
                    problems.append(f"{name}: attribute {key} differs: {va!r} vs {vb!r}")
    return problems


def n_datasets(path: Path) -> int:
    """How many datasets a file holds."""
    names: list[str] = []
    with h5py.File(path, "r") as handle:
        handle.visit(names.append)
        return sum(isinstance(handle[n], h5py.Dataset) for n in names)


def main(root_a: str, root_b: str) -> int:
    ra, rb = Path(root_a) / "results", Path(root_b) / "results"
    files_a = sorted(p.relative_to(ra) for p in ra.rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(rb) for p in rb.rglob("*") if p.is_file())
    if files_a != files_b:
        print("file sets differ:", set(files_a) ^ set(files_b))
        return 1
    moves: dict[tuple[str, str], int] = {}
    n_bad = n_sets = 0
    for rel in files_a:
        problems = compare(ra / rel, rb / rel, moves)
        n_sets += n_datasets(ra / rel)
        old = load_result(ra / rel)  # the old class path, read by today's code
        new = load_result(rb / rel)
        if type(old) is not type(new):
            problems.append(f"loads as {type(old).__name__}, after: {type(new).__name__}")
        type(new).load(ra / rel)  # the class check of Cls.load accepts the old path
        for p in problems:
            print(f"{rel}: {p}")
        n_bad += bool(problems)
    print(f"{len(files_a)} result files, {n_sets} datasets; files differing: {n_bad}")
    for (a, b), n in sorted(moves.items()):
        print(f"  class path {a} -> {b}: {n} group(s)")
    return 1 if n_bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
