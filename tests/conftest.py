"""Shared pytest set-up: a headless matplotlib backend for every test."""

from __future__ import annotations

import os

# Set before any test module imports matplotlib (the plots and the report need no display).
os.environ.setdefault("MPLBACKEND", "Agg")
