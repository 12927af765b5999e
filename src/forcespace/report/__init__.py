"""The study report: one self-contained HTML page of a study's figures and numbers.

:func:`build_report` (``forcespace report STUDY_DIR``) reads the results a study's
run wrote, draws the stage plot modules' figures and the summary figures, and
writes ``<root>/report/index.html`` (see :mod:`forcespace.report.build`).
"""

from __future__ import annotations

from forcespace.report.build import build_report, software_versions
from forcespace.report.load import StudyResults, collect_summary, open_study
from forcespace.report.summary import StudySummary

__all__ = [
    "StudyResults",
    "StudySummary",
    "build_report",
    "collect_summary",
    "open_study",
    "software_versions",
]
