"""docs/cluster.md: the SLURM set-up it documents produces the job script it shows."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "cluster.md"


def _block_after(marker: str) -> str:
    text = DOC.read_text()
    match = re.search(re.escape(marker) + r".*?\n```python\n(.*?)```", text, re.S)
    assert match, f"no python block after {marker!r} in {DOC}"
    return match.group(1)


def test_documented_slurm_cluster_writes_the_documented_job_script() -> None:
    pytest.importorskip("dask_jobqueue")
    code = _block_after("<!-- slurm-cluster")
    code = code.replace('":8787"', "None")  # no dashboard port in tests
    namespace: dict = {}
    exec(compile(code, str(DOC), "exec"), namespace)  # works without SLURM installed
    cluster = namespace["cluster"]
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    lines = script.splitlines()
    for directive in (
        "#SBATCH -p compute",
        "#SBATCH -A myproject",
        "#SBATCH --cpus-per-task=16",
        "#SBATCH --mem=60G",
        "#SBATCH -t 04:00:00",
    ):
        assert directive in lines, f"{directive!r} missing from\n{script}"
        assert directive in DOC.read_text()
    assert "source /path/to/forcespace/.venv/bin/activate" in lines
    worker = next(line for line in lines if "distributed.cli.dask_worker" in line)
    assert "--nthreads 1" in worker and "--nworkers 16" in worker
    assert re.search(r"tcp://[\d.]+:\d+", worker)  # the address the runner is given
