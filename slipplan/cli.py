"""The ``slipplan`` command line.

Every sub-command lives in its own module under :mod:`slipplan.commands` and defines
``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``. Command modules import
only the standard library at module level; heavy imports (numpy, casadi, placo) happen inside
``run``, so ``slipplan --help`` stays fast.

Exit codes: 0 success, 1 a verification found a slip (``verify``, ``run``), 2 bad input,
an infeasible problem or a solver failure. Errors of the :class:`~slipplan.errors.SlipplanError`
family print one line on stderr and no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from slipplan._version import __version__

EXIT_OK = 0
EXIT_SLIP = 1
EXIT_BAD_INPUT = 2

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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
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
        module.add_arguments(command)  # type: ignore[attr-defined]
        command.set_defaults(_run=module.run)  # type: ignore[attr-defined]
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (also usable from tests)."""
    from slipplan.errors import SlipplanError

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return int(args._run(args))
    except SlipplanError as exc:
        print(f"slipplan {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"slipplan {args.command}: interrupted", file=sys.stderr)
        return 130


def entry_point() -> None:
    """Console-script entry point."""
    sys.exit(main())
