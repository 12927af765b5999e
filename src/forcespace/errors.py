"""The typed error hierarchy of forcespace.

Every error the package raises on purpose derives from :class:`ForcespaceError`;
the CLI turns any of them into one line on stderr and exit status 2.
"""

from __future__ import annotations


class ForcespaceError(Exception):
    """Base class of every error forcespace raises deliberately."""


class ParameterError(ForcespaceError, ValueError):
    """A parameter is missing, of the wrong type or outside its allowed range."""


class DataFormatError(ForcespaceError):
    """A file (result, study, LF_DEM output) is missing, malformed or of another schema."""


class ConvergenceError(ForcespaceError, RuntimeError):
    """An iterative computation (solver, fit, root finder) failed to converge."""


class ShearJammedError(ConvergenceError):
    """A stress-controlled simulation stopped flowing: its strain stalled or went back."""


class ContactOverlapError(ConvergenceError):
    """Contacts overlap far past the spring model's validity: k_n is too small."""


class TaskTimeoutError(ConvergenceError):
    """A study task ran past the runner's per-task time limit."""


class IncompleteResultError(DataFormatError):
    """A result file exists but was never marked complete (e.g. its writer was killed)."""
