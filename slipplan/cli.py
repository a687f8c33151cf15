"""The ``slipplan`` command line.

Every sub-command lives in its own module under :mod:`slipplan.commands` and defines
``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``. Command modules import
only the standard library at module level; heavy imports (numpy, casadi, placo) happen inside
``run``, so ``slipplan --help`` stays fast.

Exit codes: 0 success, 1 a verification found a slip (``verify``, ``run``), 2 bad input,
an infeasible problem or a solver failure, 130 Ctrl-C (SIGINT), 143 SIGTERM. Errors of the
:class:`~slipplan.errors.SlipplanError` family, and any operating-system error on a file,
print one line on stderr and no traceback.
SIGTERM ends a command like Ctrl-C does (exit 143 instead of 130): the batch stops its workers
and records what finished.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys
import threading
import warnings
from collections.abc import Sequence
from typing import Any

from slipplan._version import __version__

EXIT_OK = 0
EXIT_SLIP = 1
EXIT_BAD_INPUT = 2
#: 128 + the signal number, as a shell reports a process ended by SIGINT / SIGTERM.
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
#: 128 + SIGPIPE: the reader of stdout went away (a pipe into ``head``, say).
EXIT_BROKEN_PIPE = 141

#: Order in which commands are listed in ``--help``; discovered modules not listed come last.
COMMAND_ORDER = ("run", "chart", "max_step", "plan", "ik", "verify", "simulate", "batch", "atlas")


def _command_modules() -> list[object]:
    import slipplan.commands as package

    names = sorted(
        (
            info.name
            for info in pkgutil.iter_modules(package.__path__)
            if not info.name.startswith("_")
        ),
        key=lambda n: (COMMAND_ORDER.index(n) if n in COMMAND_ORDER else len(COMMAND_ORDER), n),
    )
    return [importlib.import_module(f"slipplan.commands.{name}") for name in names]


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every sub-command (``only``: the arguments of that command
    alone, the others listed by name and help; some commands' arguments import what their
    defaults come from, which a plan does not need)."""
    parser = argparse.ArgumentParser(
        prog="slipplan",
        description="Friction-aware gait planning for the NAO humanoid robot.",
    )
    parser.add_argument("--version", action="version", version=f"slipplan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _command_modules():
        command = sub.add_parser(
            module.NAME,  # type: ignore[attr-defined]
            help=module.HELP,  # type: ignore[attr-defined]
            description=module.HELP,  # type: ignore[attr-defined]
        )
        if only is None or only == module.NAME:  # type: ignore[attr-defined]
            module.add_arguments(command)  # type: ignore[attr-defined]
        command.set_defaults(_run=module.run)  # type: ignore[attr-defined]
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (also usable from tests)."""
    from slipplan.errors import SlipplanError, Terminated

    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(next((w for w in words if not w.startswith("-")), None))
    args = parser.parse_args(words)
    if not getattr(args, "_run", None):
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    previous = _catch_sigterm()
    shown = warnings.showwarning
    warnings.showwarning = _warning_line(args.command)
    try:
        return int(args._run(args))
    except Terminated:
        print(f"slipplan {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_TERMINATED
    except SlipplanError as exc:
        print(f"slipplan {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # the reader closed the pipe (``| head``): nothing left to tell it; stdout goes to
        # devnull so that the interpreter's final flush does not fail once more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        # the last line of defence: a file operation no slipplan module wrapped (every one
        # should raise OutputError or DataFileError); still one line, exit 2, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(
            f"slipplan {args.command}: error: {where}{exc.strerror or exc}",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"slipplan {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        warnings.showwarning = shown
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _warning_line(command: str) -> Any:
    """A :func:`warnings.showwarning` that prints ``slipplan CMD: warning: ...`` on one line
    (Python's own shows the file, the line number and the source line on a second line)."""

    def show(message: Any, category: Any, filename: str, lineno: int, *rest: Any) -> None:
        print(f"slipplan {command}: warning: {_one_line(message)}", file=sys.stderr)

    return show


def _catch_sigterm() -> Any:
    """Make SIGTERM raise :class:`~slipplan.errors.Terminated` in the main thread (so a
    command cleans up as on Ctrl-C); returns the previous handler (None: not the main thread,
    where handlers cannot be set)."""
    from slipplan.errors import Terminated

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum: int, frame: object) -> None:
        raise Terminated(signum)

    return signal.signal(signal.SIGTERM, handler)


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (a multi-line message would look like two errors)."""
    return " ".join(str(exc).split())


def entry_point() -> None:
    """Console-script entry point."""
    sys.exit(main())
