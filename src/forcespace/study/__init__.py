"""Studies: a grid of state points and stage parameters in one TOML file, run as cached tasks.

* :mod:`forcespace.study.config`: :class:`Study`, :class:`StatePoint`, :func:`load_study`;
* :mod:`forcespace.study.keys`: content keys and derived seeds;
* :mod:`forcespace.study.runner`: :class:`Stage`, :class:`TaskContext`, :func:`run_study`.
"""

from __future__ import annotations

from forcespace.study.config import StatePoint, Study, load_study, study_from_mapping
from forcespace.study.keys import canonical_json, content_key, derive_seed, task_key
from forcespace.study.runner import (
    Stage,
    StudyRun,
    Task,
    TaskContext,
    TaskRecord,
    execute_task,
    plan_study,
    result_path,
    run_study,
    study_tables,
)

__all__ = [
    "Stage",
    "StatePoint",
    "Study",
    "StudyRun",
    "Task",
    "TaskContext",
    "TaskRecord",
    "canonical_json",
    "content_key",
    "derive_seed",
    "execute_task",
    "load_study",
    "plan_study",
    "result_path",
    "run_study",
    "study_from_mapping",
    "study_tables",
    "task_key",
]
