"""The ``robocage`` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable taking the
parsed arguments and returning an exit code. Errors derived from
`robocage.errors.RobocageError` become one line on stderr and exit code 2; set
``ROBOCAGE_DEBUG=1`` to see tracebacks.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

from ..errors import RobocageError

__all__ = ["main", "build_parser"]

#: subcommand modules, in the order they are listed in ``robocage --help``
_COMMANDS = ("demo", "check", "plan", "simulate", "replay", "sweep", "experiment", "report",
             "world", "task")


def one_line(text: object, limit: int = 500) -> str:
    r"""``text`` on one printable line of at most about ``limit`` characters.

    Line breaks and control characters are escaped; a longer text is cut in the middle.

    >>> one_line("a\nb\x1ec")
    'a\\nb\\x1ec'
    >>> len(one_line("x" * 10_000)) < 520
    True
    """
    line = "".join(ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii")
                   for ch in str(text))
    if len(line) > limit:
        half = limit // 2
        line = f"{line[:half]} ... {line[-half:]}"
    return line


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(2, f"robocage: error: {one_line(message)}\n")


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = _Parser(prog="robocage", description="Least-robot cooperative manipulation by "
                     "certified robust caging.")
    parser.add_argument("--version", action="version", version=f"robocage {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in _COMMANDS:
        try:
            mod = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.endswith(f"cli.{name}"):
                continue  # subcommand not built yet
            raise
        mod.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``robocage`` console script; returns the exit code."""
    debug = os.environ.get("ROBOCAGE_DEBUG", "") not in ("", "0")
    with warnings.catch_warnings():
        if not debug:  # numeric warnings of numpy/shapely are not messages for users
            warnings.simplefilter("ignore", RuntimeWarning)
        return _main(argv, debug)


def _main(argv: Sequence[str] | None, debug: bool) -> int:
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # usage errors (exit 2), --help and --version (exit 0)
            return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except RobocageError as exc:
        if debug:
            raise
        print(f"robocage: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:  # an optional dependency: name the extra
        from .._optional import missing_dependency

        hint = missing_dependency(exc)
        if hint is None or debug:
            raise
        print(f"robocage: error: {hint}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("robocage: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # noqa: BLE001 - last line of defence: no traceback for users
        if debug:
            raise
        print(f"robocage: internal error: {type(exc).__name__}: {one_line(exc)} "
              "(set ROBOCAGE_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
