"""Every snippet in README.md and docs/*.md runs as written.

- Every fenced ``python`` block runs, in a fresh interpreter, from an empty folder
  holding copies of the shipped studies as ``tiny.toml``, ``demo.toml`` and
  ``paper.toml`` (the names the docs use).
- In a ``bash`` block, every command line that calls ``forcespace`` with ``--help`` or
  ``--dry-run`` runs (cheap by construction: nothing is computed), from the same kind
  of folder. A whole ``bash`` block runs when an HTML comment right before its fence
  starts with ``tested:`` (e.g. docs/lfdem.md's ``forcespace tile --lfdem``, seconds).
- A block is skipped only when an HTML comment right before its fence says why:
  ``<!-- not tested: REASON -->``, or a comment naming the test file that executes
  it (``tests/....py executes this block``). These marks are few and each gives its
  reason.

Blocks that need the LF_DEM sample (they name ``FORCESPACE_LFDEM_SAMPLE``) get it
from :mod:`sample_paths` and are skipped where it is missing.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from sample_paths import LFDEM_PAR, LFDEM_SAMPLE

REPO = Path(__file__).resolve().parents[1]
DOCS = (REPO / "README.md", *sorted((REPO / "docs").glob("*.md")))
FENCE = re.compile(r"^```([\w-]*)[ \t]*\n(.*?)^```[ \t]*$", re.M | re.S)
COMMENT_BEFORE = re.compile(r"<!--((?:(?!-->).)*)-->\s*\Z", re.S)
ELSEWHERE = re.compile(r"(tests/[\w/]+\.py) executes this block")
CHEAP = re.compile(r"(?:^|\$\()\s*forcespace\s.*(?:--help|--dry-run)\b|^\s*forcespace\s+--help\b")
TIMEOUT_S = 300


@dataclass(frozen=True)
class Block:
    """One fenced block of a doc: where it is, its language, code and the mark before it."""

    doc: Path
    line: int
    lang: str
    code: str
    mark: str  # the text of an HTML comment right before the fence, else ""

    @property
    def id(self) -> str:
        return f"{self.doc.relative_to(REPO)}:{self.line}"


def doc_blocks(doc: Path) -> list[Block]:
    """The fenced blocks of ``doc``, each with the HTML comment just before it."""
    text = doc.read_text(encoding="utf-8")
    blocks = []
    for m in FENCE.finditer(text):
        before = COMMENT_BEFORE.search(text, 0, m.start())
        line = text.count("\n", 0, m.start()) + 1
        mark = before.group(1).strip() if before else ""
        blocks.append(Block(doc, line, m.group(1), m.group(2), mark))
    return blocks


BLOCKS = [b for doc in DOCS for b in doc_blocks(doc)]
PYTHON = [b for b in BLOCKS if b.lang == "python"]
BASH = [b for b in BLOCKS if b.lang in ("bash", "sh", "shell")]


def skip_reason(block: Block) -> str | None:
    """Why ``block`` is not run here (its mark), or None."""
    if block.mark.startswith("not tested:"):
        return block.mark
    elsewhere = ELSEWHERE.search(block.mark)
    if elsewhere:
        return f"run by {elsewhere.group(1)}"
    return None


def bash_commands(code: str) -> list[str]:
    """The block's command lines (backslash continuations joined) that are cheap to run."""
    lines, current = [], ""
    for raw in code.splitlines():
        current += raw.rstrip()
        if current.endswith("\\"):
            current = current[:-1] + " "
            continue
        if CHEAP.search(current.split(" #")[0]):
            lines.append(current)
        current = ""
    return lines


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """An empty folder with the shipped studies under the names the docs use."""
    from forcespace.studies import study_path

    for name in ("tiny", "demo", "paper"):
        shutil.copyfile(study_path(name), tmp_path / f"{name}.toml")
    return tmp_path


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["FORCESPACE_LFDEM_SAMPLE"] = str(LFDEM_SAMPLE.resolve())
    env.setdefault("MPLBACKEND", "Agg")
    return env


def _needs_sample(block: Block) -> None:
    if "FORCESPACE_LFDEM_SAMPLE" in block.code and not LFDEM_PAR.exists():
        pytest.skip(f"LF_DEM sample not found ({LFDEM_PAR})")


def _run(argv: list[str], cwd: Path, what: str) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        argv, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=TIMEOUT_S
    )
    assert proc.returncode == 0, (
        f"{what} failed (exit {proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    )
    return proc


@pytest.mark.parametrize("block", PYTHON, ids=[b.id for b in PYTHON])
def test_python_snippet_runs(block: Block, workdir: Path) -> None:
    reason = skip_reason(block)
    if reason:
        pytest.skip(reason)
    _needs_sample(block)
    _run([sys.executable, "-c", block.code], workdir, f"the python block at {block.id}")


RUN_BASH = [b for b in BASH if b.mark.startswith("tested:") or bash_commands(b.code)]


@pytest.mark.parametrize("block", RUN_BASH, ids=[b.id for b in RUN_BASH])
def test_bash_snippet_runs(block: Block, workdir: Path) -> None:
    _needs_sample(block)
    if block.mark.startswith("tested:"):
        _run(["bash", "-euo", "pipefail", "-c", block.code], workdir, f"the block at {block.id}")
        return
    for command in bash_commands(block.code):
        out = _bash(command, workdir, f"{block.id}: {command}")
        assert out.strip() or "=$(" in command, f"{block.id}: {command} printed nothing"


_OUTPUTS: dict[str, str] = {}


def _bash(command: str, cwd: Path, what: str) -> str:
    """The stdout of ``command`` (run once per session: a dry run of paper.toml takes seconds)."""
    if command not in _OUTPUTS:
        _OUTPUTS[command] = _run(["bash", "-euo", "pipefail", "-c", command], cwd, what).stdout
    return _OUTPUTS[command]


def test_the_documented_array_range_is_the_studys_last_point(workdir: Path) -> None:
    """docs/cluster.md's command prints paper.toml's last point number (31 points: 30)."""
    from forcespace.study.config import load_study
    from forcespace.study.pipeline import REGISTRY

    doc = REPO / "docs" / "cluster.md"
    command = next(c for b in doc_blocks(doc) for c in bash_commands(b.code) if "awk" in c)
    command = command.split("=$(", 1)[-1].rstrip(")")
    study = load_study(workdir / "paper.toml", registry=REGISTRY)
    assert _bash(command, workdir, command).strip() == str(len(study.grid) - 1)
    assert f"`0-{len(study.grid) - 1}`" in doc.read_text(encoding="utf-8")


def test_the_slurm_array_job_gives_each_replica_a_core() -> None:
    """docs/cluster.md's array job: --cpus-per-task = paper.toml's replicas, local workers."""
    from forcespace.studies import study_path
    from forcespace.study.config import load_study
    from forcespace.study.pipeline import REGISTRY

    replicas = load_study(study_path("paper"), registry=REGISTRY).replicas
    doc = REPO / "docs" / "cluster.md"
    scripts = [b.code for b in doc_blocks(doc) if "$SLURM_ARRAY_TASK_ID" in b.code]
    assert scripts, "no array job script in docs/cluster.md"
    for script in scripts:
        assert f"#SBATCH --cpus-per-task={replicas}" in script
        assert "--scheduler local" in script and '--workers "$SLURM_CPUS_PER_TASK"' in script
        assert "--scheduler serial" not in script


def test_marks_are_few_and_give_a_reason() -> None:
    """Each skipped block says why; and the docs do not skip more than a few."""
    skipped = [b for b in BLOCKS if skip_reason(b)]
    for b in skipped:
        reason = skip_reason(b) or ""
        assert len(reason.partition(":")[2].strip()) >= 20 or reason.startswith("run by "), b.id
    for b in skipped:
        elsewhere = ELSEWHERE.search(b.mark)
        if elsewhere:
            assert (REPO / elsewhere.group(1)).is_file(), f"{b.id}: {elsewhere.group(1)} missing"
    assert len(skipped) <= 4, [b.id for b in skipped]
    assert PYTHON and RUN_BASH  # the extraction found the blocks
