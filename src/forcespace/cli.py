"""The ``forcespace`` command line: ``forcespace --version`` and one subcommand per module.

Subcommands are the modules of :mod:`forcespace.commands`, discovered with
:mod:`pkgutil`; each defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int`` (docs/contracts.md). A module that fails to import does not
break the CLI: its subcommand is listed as unavailable and, when invoked, reports
the import error. Every :class:`~forcespace.errors.ForcespaceError` becomes one
line on stderr, ``forcespace: error: ...``, and exit status 2.

Every task is single-threaded by design (one core per task; core-hours are summed
task times), so the console script sets the BLAS thread pools to one thread unless
the user has set them (Dask's workers do the same): a multi-threaded CHOLMOD beside
other tasks only oversubscribes the cores (measured: twice the step time at N = 2000
with one other task on a 2-core machine).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import os
import pkgutil
import sys
import traceback
from collections.abc import Callable, Sequence
from types import ModuleType

from forcespace._version import __version__
from forcespace.errors import ForcespaceError

PROG = "forcespace"
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_REQUIRED = ("NAME", "HELP", "add_arguments", "run")


@dataclasses.dataclass(frozen=True)
class Command:
    """One discovered subcommand: its module, or why it is unavailable."""

    name: str
    module_name: str
    module: ModuleType | None
    error: str = ""


def discover_commands(package: str = "forcespace.commands") -> tuple[Command, ...]:
    """Import every module of ``package`` (sorted by name), recording failures."""
    pkg = importlib.import_module(package)
    commands = []
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module_name = f"{package}.{info.name}"
        fallback = info.name.replace("_", "-")
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:  # a broken module must not break the whole CLI
            line = traceback.format_exception_only(type(exc), exc)[-1].strip()
            commands.append(Command(fallback, module_name, None, line))
            continue
        missing = [attr for attr in _REQUIRED if not hasattr(module, attr)]
        if missing:
            error = f"{module_name} does not define {', '.join(missing)}"
            commands.append(Command(fallback, module_name, None, error))
            continue
        commands.append(Command(str(module.NAME), module_name, module))
    return tuple(commands)


def _unavailable(command: Command) -> Callable[[argparse.Namespace], int]:
    def run(args: argparse.Namespace) -> int:
        raise ForcespaceError(
            f"command {command.name!r} is unavailable: {command.module_name} "
            f"failed to load ({command.error})"
        )

    return run


def build_parser(commands: Sequence[Command] | None = None) -> argparse.ArgumentParser:
    """The argument parser with one subparser per discovered command."""
    commands = discover_commands() if commands is None else commands
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Force-space statistical theory of shear thickening in dense suspensions.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    seen: set[str] = set()
    for command in commands:
        if command.name in seen:
            continue
        seen.add(command.name)
        if command.module is None:
            child = sub.add_parser(
                command.name,
                help=f"(unavailable: {command.error})",
                description=f"unavailable: {command.error}",
            )
            child.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
            child.set_defaults(_run=_unavailable(command))
            continue
        module = command.module
        child = sub.add_parser(command.name, help=module.HELP, description=module.HELP)
        module.add_arguments(child)
        child.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None, *, package: str = "forcespace.commands") -> int:
    """Entry point of the ``forcespace`` console script; returns the exit status.

    ``package`` is where subcommands are discovered (tests point it elsewhere).
    """
    for name in BLAS_THREAD_VARIABLES:  # before the commands import numpy (module docstring)
        os.environ.setdefault(name, "1")
    parser = build_parser(discover_commands(package))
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
