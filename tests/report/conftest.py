"""The report tests share the end-to-end tests' finished tiny study (``tiny_root``: run
by ``forcespace run`` and reported by ``forcespace report``, as a user would)."""

from __future__ import annotations

from e2e.conftest import study_copy, tiny_root

__all__ = ["study_copy", "tiny_root"]
