"""Crash safety: a study killed with SIGKILL at random moments, then resumed.

A ``forcespace run`` process of the tiny study is killed (SIGKILL, no clean-up
possible) three times at random moments; after every kill, every ``*.h5`` under
``results/`` must load as a complete result (nothing half-written is ever visible
under a result's name). The study is then resumed to the end, and every result
must equal, field by field and bit for bit, the result of the uninterrupted run
(``tiny_root``), creation times aside.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from forcespace.io.hdf5 import load_result
from forcespace.report.load import open_study
from forcespace.studies import study_path

from .helpers import same_result

N_KILLS = 3


def _start(study: Path, root: Path) -> subprocess.Popen[bytes]:
    cmd = [
        sys.executable,
        "-m",
        "forcespace.cli",
        "run",
        str(study),
        "--root",
        str(root),
        "--scheduler",
        "serial",
        "--no-progress",
        "--no-report",
    ]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _visible_results(root: Path) -> list[Path]:
    return sorted((root / "results").rglob("*.h5")) if (root / "results").is_dir() else []


def test_killed_and_resumed_study_equals_uninterrupted_run(tiny_root: Path, tmp_path: Path) -> None:
    root = tmp_path / "crashed"
    root.mkdir()
    study = root / "study.toml"
    shutil.copyfile(study_path("tiny"), study)
    rng = np.random.default_rng(20240601)
    kills = 0
    seen_counts = []
    for _ in range(N_KILLS):
        proc = _start(study, root)
        time.sleep(float(rng.uniform(0.7, 2.5)))
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            kills += 1
        proc.wait(timeout=60)
        visible = _visible_results(root)
        seen_counts.append(len(visible))
        for path in visible:  # no incomplete result is ever visible as a result
            load_result(path)
    assert kills >= 2, f"only {kills} kills landed before the study finished; kill earlier"
    proc = _start(study, root)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err.decode()

    reference = open_study(tiny_root)
    resumed = open_study(root)
    assert [t.key for t in resumed.tasks] == [t.key for t in reference.tasks]
    for ref_task, task in zip(reference.tasks, resumed.tasks):
        diffs = same_result(load_result(ref_task.path), load_result(task.path), task.label)
        assert not diffs, diffs[:5]
    assert seen_counts == sorted(seen_counts)  # progress is never lost
