"""Where the tests find the real LF_DEM sample frames (data forcespace did not make).

The folder named by ``FORCESPACE_LFDEM_SAMPLE``, else ``../shared/lfdem-sample``
beside the repository (as laid out for every session and for CI), else the
workplace's ``/work/shared/lfdem-sample``. Where none exists the tests that need it
are skipped, with the searched places in the reason.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


CANDIDATES = tuple(
    Path(p)
    for p in (
        os.environ.get("FORCESPACE_LFDEM_SAMPLE", ""),
        REPO.parent / "shared" / "lfdem-sample",
        "/work/shared/lfdem-sample",
    )
    if str(p)
)


def lfdem_sample_dir() -> Path:
    """The first candidate folder holding the sample's ``par_`` file (else the first)."""
    for folder in CANDIDATES:
        if (folder / "par_D2N500VF0.76_stress10r.dat").is_file():
            return folder
    return CANDIDATES[0]


LFDEM_SAMPLE = lfdem_sample_dir()
LFDEM_PAR = LFDEM_SAMPLE / "par_D2N500VF0.76_stress10r.dat"
LFDEM_INT = LFDEM_SAMPLE / "int_D2N500VF0.76_stress10r.dat"

requires_lfdem_sample = pytest.mark.skipif(
    not LFDEM_PAR.exists(),
    reason="LF_DEM sample not found in " + ", ".join(str(p) for p in CANDIDATES),
)
"""Marker for the tests that read the sample."""
