"""The ``tcoaster`` command line: argparse subcommands over the Python API.

Every :class:`~tcoaster.errors.TcoasterError` (and a missing or unreadable file) becomes one line
on stderr and exit code 2; ``--json`` prints exactly one JSON object on stdout.
"""
from __future__ import annotations

import argparse
import sys
from typing import Callable, Sequence

from ..errors import TcoasterError
from .common import EXIT_ERROR, EXIT_OK, add_arch, check_outputs, os_error_text

#: Exit code of an unexpected exception (a bug); 1 is `validate`'s findings, 2 bad input.
EXIT_INTERNAL = 3
#: Exit code after Ctrl-C (128 + SIGINT, as a shell reports a process ended by Ctrl-C).
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """A bad command line: argparse's message, for one line on stderr (exit 2)."""


class Parser(argparse.ArgumentParser):
    """argparse, but a bad option is one line (``tcoaster CMD: error: ...``), not a usage dump;
    ``--help`` and ``--version`` still print and exit 0. Subparsers inherit the class."""

    def error(self, message: str):  # noqa: D102  (argparse's hook)
        raise UsageError(f"{self.prog}: error: {message} (see '{self.prog} --help')")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = Parser(
        prog="tcoaster",
        description="Taichi-parallel batch roller-coaster simulator and renderer. TRACK is a "
                    ".coaster file or the name of a bundled track (default, loop, straight).")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"tcoaster {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error, print the Python traceback too")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    from . import demo, edit, optimize, physics, render, report, track

    # registration order is the order of `tcoaster --help`
    track.register_info(sub, add_arch)
    demo.register(sub, add_arch)
    physics.register(sub, add_arch)
    edit.register(sub)
    track.register(sub, add_arch)
    render.register_mesh(sub, add_arch)
    track.register_build(sub, add_arch)
    render.register(sub, add_arch)
    optimize.register(sub, add_arch)
    report.register(sub, add_arch)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tcoaster`` console script; returns the exit code."""
    if argv is None:  # the console script (not a test calling main): Ctrl-C within a second
        from . import interrupt

        interrupt.install()
    try:
        return _run(argv)
    except KeyboardInterrupt:  # while parsing or importing a command's modules
        return _interrupted()


def _interrupted() -> int:
    """Close open progress bars (so the message starts a line), print one line, 130."""
    tqdm = sys.modules.get("tqdm")
    for bar in list(getattr(getattr(tqdm, "tqdm", None), "_instances", None) or ()):
        try:
            bar.close()
        except Exception:  # noqa: BLE001  (a bar that cannot close must not hide the message)
            pass
    print("tcoaster: interrupted", file=sys.stderr)
    return EXIT_INTERRUPTED


def _run(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as err:
        print(str(err).replace("\n", " "), file=sys.stderr)
        return EXIT_ERROR
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_ERROR
    func: Callable = args.func
    try:
        check_outputs(args)
        return int(func(args) or 0)
    except TcoasterError as err:
        print(f"tcoaster: error: {err}", file=sys.stderr)
    except KeyboardInterrupt:
        return _interrupted()
    except BrokenPipeError:  # e.g. `tcoaster info x | head -1`: the reader left, not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as err:  # a missing file, a full disk, a name too long: the user's path
        print(f"tcoaster: error: {os_error_text(err)}", file=sys.stderr)
    except Exception as err:  # noqa: BLE001  (the last resort: a bug, never a traceback)
        if getattr(args, "debug", False):
            import traceback

            traceback.print_exc()
        text = " ".join(str(err).split()) or type(err).__name__
        print(f"tcoaster: internal error: {type(err).__name__}: {text} (run with --debug for "
              "the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
    return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
