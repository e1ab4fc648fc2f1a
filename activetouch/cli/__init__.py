"""The ``activetouch`` command: one module per subcommand.

Each command module has ``add_parser(sub, shared)``, which adds its
subparser, and ``run(args) -> int``, its handler; the shared options and
their checks are in :mod:`activetouch.cli.arguments`; what a command does
is in :mod:`activetouch.experiments`.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
import warnings
from collections.abc import Iterator, Sequence

from activetouch import __version__
from activetouch.cli import benchmark, collect, demo, learn, sim_abb, surface
from activetouch.cli.arguments import (
    FIXED_BY_RESUME,
    LEARN_DEFAULTS,
    CommandError,
    SharedOptions,
)
from activetouch.errors import ActiveTouchError
from activetouch.threads import limited_threads

__all__ = ["CommandError", "build_parser", "main"]

COMMANDS = (demo, collect, learn, surface, sim_abb, benchmark)
"""The command modules, in the order ``--help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The parser of the ``activetouch`` command and all its subcommands."""
    parser = argparse.ArgumentParser(
        prog="activetouch",
        description=(
            "Goal-based learning of active tactile perception policies "
            "(Bayesian filters + parameterised policies + direct policy search)."
        ),
    )
    parser.add_argument("--version", action="version", version=f"activetouch {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the full traceback of an error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    shared = SharedOptions.build()
    for command in COMMANDS:
        command.add_parser(sub, shared)
    return parser


@limited_threads(1)  # results do not depend on OPENBLAS_NUM_THREADS; fastest here
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``activetouch`` command; returns the exit status.

    The project's own errors (:class:`~activetouch.errors.ActiveTouchError`)
    and operating-system errors are printed as one line (exit status 2);
    anything else is a bug and keeps its traceback. ``--debug`` shows the
    traceback of every error.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    _note_given_options(args)
    start = time.perf_counter()
    try:
        with _one_line_warnings(args.command):
            status = args.handler(args)
    except (ActiveTouchError, OSError) as exc:
        if args.debug:
            raise
        print(f"activetouch {args.command}: error: {_message(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"activetouch {args.command}: interrupted", file=sys.stderr)
        return 130
    if args.command in ("demo", "learn", "surface", "collect"):
        print(f"finished in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return status


def _note_given_options(args: argparse.Namespace) -> None:
    """Record which learning options were given (``args.given``), then fill their defaults."""
    args.given = {n for n in FIXED_BY_RESUME if getattr(args, n, None) not in (None, False)}
    for name, value in LEARN_DEFAULTS.items():
        if hasattr(args, name) and getattr(args, name) is None:
            setattr(args, name, value)


def _message(exc: BaseException) -> str:
    """One line: an OS error by its file and reason, not its ``[Errno N]`` form."""
    if isinstance(exc, OSError) and exc.strerror and not isinstance(exc, ActiveTouchError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{where}{exc.strerror}"
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


@contextlib.contextmanager
def _one_line_warnings(command: str) -> Iterator[None]:
    """Library warnings as ``activetouch CMD: warning: ...``, without a source line."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        print(f"activetouch {command}: warning: {message}", file=file or sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield
