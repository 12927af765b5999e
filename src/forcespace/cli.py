"""The ``forcespace`` command line: ``forcespace --version`` and one subcommand per module.

The subcommands are listed by name in :func:`all_commands`, one module of
:mod:`forcespace.commands` each; a module defines ``NAME``, ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int`` (docs/contracts.md). A module that
fails to import fails the CLI with its own traceback: a broken command is a bug to
see, not a command to hide.
Every :class:`~forcespace.errors.ForcespaceError` becomes one line on stderr,
``forcespace: error: ...``, and exit status 2.

Every task is single-threaded by design (one core per task; core-hours are summed
task times), so the console script sets the BLAS thread pools to one thread unless
the user has set them (Dask's workers do the same): a multi-threaded CHOLMOD beside
other tasks only oversubscribes the cores (measured: twice the step time at N = 2000
with one other task on a 2-core machine).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Callable, Sequence
from types import ModuleType

from forcespace._version import __version__
from forcespace.errors import ForcespaceError

PROG = "forcespace"
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@dataclasses.dataclass(frozen=True)
class Command:
    """One subcommand: its name, help line, arguments and handler."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]

    @classmethod
    def of(cls, module: ModuleType) -> Command:
        """The command a :mod:`forcespace.commands` module defines."""
        return cls(str(module.NAME), str(module.HELP), module.add_arguments, module.run)


def all_commands() -> tuple[Command, ...]:
    """Every subcommand, in the order ``forcespace --help`` lists them.

    Imported here, not at module level, so that :func:`main` sets the BLAS thread
    variables before the commands import NumPy.
    """
    from forcespace.commands import (
        correlate,
        demo,
        estimate,
        freeenergy,
        mc,
        potential,
        report,
        rheology,
        run,
        simulate,
        tile,
    )

    modules = (
        correlate, demo, estimate, freeenergy, mc, potential, report, rheology, run, simulate,
        tile,
    )  # fmt: skip
    return tuple(Command.of(module) for module in modules)


def build_parser(commands: Sequence[Command] | None = None) -> argparse.ArgumentParser:
    """The argument parser with one subparser per command (default: :func:`all_commands`)."""
    commands = all_commands() if commands is None else commands
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Force-space statistical theory of shear thickening in dense suspensions.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in commands:
        child = sub.add_parser(command.name, help=command.help, description=command.help)
        command.add_arguments(child)
        child.set_defaults(_run=command.run)
    return parser


def main(argv: Sequence[str] | None = None, *, commands: Sequence[Command] | None = None) -> int:
    """Entry point of the ``forcespace`` console script; returns the exit status.

    ``commands`` defaults to :func:`all_commands` (tests pass their own).
    """
    for name in BLAS_THREAD_VARIABLES:  # before the commands import numpy (module docstring)
        os.environ.setdefault(name, "1")
    parser = build_parser(commands)
    args = parser.parse_args(argv)
    try:
        status = args._run(args)
    except ForcespaceError as exc:
        message = " ".join(str(exc).split()) or type(exc).__name__
        print(f"{PROG}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    return int(status or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
