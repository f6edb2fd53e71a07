"""``tcoaster edit TRACK OP [ARGS] [, OP [ARGS] ...] (-o OUT | --in-place)``.

The operations are the editor tools of :mod:`tcoaster.track.editor`; ``docs/edit.md`` describes each.
All operations are applied in memory, in order; the result is written once, atomically, so the
input (and an existing OUT) is untouched when any operation fails. Operations are separated by
a ``,`` token, or a comma at the end of a token (``roll 2 30, snap 2 up``). The operation
tokens are parsed by hand, so negative numbers (``roll -1 -90``) are values, not options.
"""
from __future__ import annotations

import argparse
import re
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ..track import editor
from ..errors import OptionError, TcoasterError
from .common import load_track

_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_INTEGER = re.compile(r"[+-]?[0-9]+")

USAGE = "tcoaster edit TRACK OP [ARGS] [, OP [ARGS] ...] (-o OUT | --in-place)"

#: OP name -> argument synopsis (the help text and error messages use it).
OPS: dict[str, str] = {
    "add-segment": "",
    "remove-last": "",
    "close": "",
    "open": "",
    "attach": "FILE",
    "roll": "SEG DEG",
    "roll-add": "SEG DEG",
    "roll-zero": "SEG",
    "local-roll": "SEG DEG",
    "snap": "SEG up|down",
    "move-key": "K X Y Z",
    "move-aux": "K in|out X Y Z [--c1]",
    "equal-length": "K",
    "support": "SEG T|none",
    "behavior": "SEG NAME [PARAMS]",
    "train-position": "D",
    "style": "NAME",
    "roll-mode": "linear|smooth",
    "name": "TEXT",
}


@dataclass(frozen=True)
class Op:
    """One parsed operation: its name, its argument tokens and the function that applies it."""

    name: str
    args: tuple[str, ...]
    apply: Callable

    def __str__(self) -> str:
        return " ".join((self.name, *self.args))


def split_ops(tokens: Sequence[str]) -> list[list[str]]:
    """Split operation tokens at ``,`` (a lone token, or one ending or starting a token)."""
    groups: list[list[str]] = [[]]
    for token in tokens:
        lead = token.startswith(",") and token != ","
        if lead:
            groups.append([])
            token = token[1:]
        if token == ",":
            groups.append([])
            continue
        trail = token.endswith(",")
        if trail:
            token = token[:-1]
        if token:
            groups[-1].append(token)
        if trail:
            groups.append([])
    if groups and not groups[-1] and len(groups) > 1:
        groups.pop()  # a trailing separator
    for i, group in enumerate(groups):
        if not group:
            raise OptionError(f"edit: empty operation #{i + 1} (two commas in a row, or a "
                              "comma first)")
    return groups


def _number(op: str, text: str, what: str) -> float:
    if not _NUMBER.fullmatch(text):
        raise OptionError(f"edit: {op}: {what} must be a decimal number, found {text!r}")
    value = float(text)
    if value != value or value in (float("inf"), float("-inf")):
        raise OptionError(f"edit: {op}: {what} is too large, found {text!r}")
    return value


def _integer(op: str, text: str, what: str) -> int:
    if not _INTEGER.fullmatch(text):
        raise OptionError(f"edit: {op}: {what} must be an integer index (negative counts from "
                          f"the end), found {text!r}")
    return int(text)


def _count(op: str, args: list[str], n: int) -> None:
    if len(args) != n:
        synopsis = OPS[op]
        raise OptionError(f"edit: {op}: expected {n} argument{'s' if n != 1 else ''} "
                          f"({synopsis or 'none'}), found {len(args)}"
                          + (f": {' '.join(args)}" if args else ""))


# Each op parser checks one operation's argument tokens and returns the editor tool and the
# values it takes after the track: ``tool(track, *values, **options)``.
Parsed = tuple[Callable, tuple, dict]


def _no_args(name: str, args: list[str]) -> Parsed:
    _count(name, args, 0)
    return {"add-segment": editor.add_segment, "remove-last": editor.remove_last,
            "close": editor.close, "open": editor.open_circuit}[name], (), {}


def _attach(name: str, args: list[str]) -> Parsed:
    _count(name, args, 1)
    return editor.attach, (load_track(args[0]),), {}


def _roll(name: str, args: list[str]) -> Parsed:
    _count(name, args, 2)
    seg, deg = _integer(name, args[0], "SEG"), _number(name, args[1], "DEG")
    tool = {"roll": editor.set_roll, "roll-add": editor.add_roll,
            "local-roll": editor.local_roll}[name]
    return tool, (seg, deg), {}


def _roll_zero(name: str, args: list[str]) -> Parsed:
    _count(name, args, 1)
    return editor.zero_roll, (_integer(name, args[0], "SEG"),), {}


def _snap(name: str, args: list[str]) -> Parsed:
    _count(name, args, 2)
    seg = _integer(name, args[0], "SEG")
    if args[1] not in ("up", "down"):
        raise OptionError(f"edit: snap: expected 'up' or 'down', found {args[1]!r}")
    return editor.snap, (seg, args[1]), {}


def _move_key(name: str, args: list[str]) -> Parsed:
    _count(name, args, 4)
    k = _integer(name, args[0], "K")
    xyz = tuple(_number(name, a, c) for a, c in zip(args[1:], "XYZ"))
    return editor.move_key, (k, xyz), {}


def _move_aux(name: str, args: list[str]) -> Parsed:
    c1 = "--c1" in args
    args = [a for a in args if a != "--c1"]
    _count(name, args, 5)
    k = _integer(name, args[0], "K")
    if args[1] not in ("in", "out"):
        raise OptionError(f"edit: move-aux: expected 'in' or 'out', found {args[1]!r}")
    xyz = tuple(_number(name, a, c) for a, c in zip(args[2:], "XYZ"))
    return editor.move_aux, (k, args[1], xyz), {"c1": c1}


def _equal_length(name: str, args: list[str]) -> Parsed:
    _count(name, args, 1)
    return editor.equal_length, (_integer(name, args[0], "K"),), {}


def _support(name: str, args: list[str]) -> Parsed:
    _count(name, args, 2)
    seg = _integer(name, args[0], "SEG")
    t = None if args[1] == "none" else _number(name, args[1], "T (or none)")
    return editor.set_support, (seg, t), {}


def _behavior(name: str, args: list[str]) -> Parsed:
    if len(args) < 2:
        raise OptionError(f"edit: behavior: expected SEG NAME [PARAMS], found "
                          f"{len(args)} argument{'s' if len(args) != 1 else ''}")
    seg = _integer(name, args[0], "SEG")
    params = tuple(_number(name, a, "a behaviour parameter") for a in args[2:])
    return editor.set_behavior, (seg, args[1], params), {}


def _train_position(name: str, args: list[str]) -> Parsed:
    _count(name, args, 1)
    return editor.set_train_position, (_number(name, args[0], "D"),), {}


def _style(name: str, args: list[str]) -> Parsed:
    _count(name, args, 1)
    return editor.set_style, (args[0],), {}


def _roll_mode(name: str, args: list[str]) -> Parsed:
    _count(name, args, 1)
    if args[0] not in ("linear", "smooth"):
        raise OptionError(f"edit: roll-mode: expected 'linear' or 'smooth', found {args[0]!r}")
    return editor.set_roll_mode, (args[0],), {}


def _name(name: str, args: list[str]) -> Parsed:
    if not args:
        raise OptionError("edit: name: expected TEXT, found nothing")
    return editor.set_name, (" ".join(args),), {}


#: OP name -> its parser (the same keys as :data:`OPS`).
PARSERS: dict[str, Callable[[str, list[str]], Parsed]] = {
    "add-segment": _no_args, "remove-last": _no_args, "close": _no_args, "open": _no_args,
    "attach": _attach, "roll": _roll, "roll-add": _roll, "roll-zero": _roll_zero,
    "local-roll": _roll, "snap": _snap, "move-key": _move_key, "move-aux": _move_aux,
    "equal-length": _equal_length, "support": _support, "behavior": _behavior,
    "train-position": _train_position, "style": _style, "roll-mode": _roll_mode,
    "name": _name,
}


def parse_op(tokens: Sequence[str]) -> Op:
    """Parse one operation's tokens (name first) into an :class:`Op`."""
    name, args = tokens[0], list(tokens[1:])
    if name not in OPS:
        raise OptionError(f"edit: unknown operation {name!r}; expected one of "
                          + ", ".join(OPS))
    tool, values, options = PARSERS[name](name, args)

    def apply(track):
        return tool(track, *values, **options)

    return Op(name, tuple(tokens[1:]), apply)


def parse_ops(tokens: Sequence[str]) -> list[Op]:
    """Split and parse the operation tokens; files named by ``attach`` are read here."""
    if not tokens:
        raise OptionError(f"edit: no operation given; usage: {USAGE}")
    return [parse_op(group) for group in split_ops(tokens)]


def apply_ops(track, ops: Sequence[Op]):
    """Apply the operations in order; an error names the operation that failed."""
    for i, op in enumerate(ops):
        try:
            track = op.apply(track)
        except TcoasterError as err:
            raise _prefixed(err, f"edit: operation #{i + 1} ({op})")
    return track


def _prefixed(err: TcoasterError, prefix: str) -> TcoasterError:
    err.args = (f"{prefix}: {err}",) + err.args[1:]
    return err


def _extract_options(rest: list[str], args: argparse.Namespace) -> list[str]:
    """Take ``-o OUT``, ``--output OUT``, ``--in-place`` and ``--arch A`` out of the tokens
    argparse left after TRACK (they may follow the operations)."""
    out: list[str] = []
    i = 0
    while i < len(rest):
        tok = rest[i]
        if tok in ("-o", "--output", "--arch"):
            if i + 1 >= len(rest):
                raise OptionError(f"edit: {tok} needs a value")
            if tok == "--arch":
                args.arch = rest[i + 1]
            else:
                _set_output(args, rest[i + 1])
            i += 2
            continue
        if tok.startswith("--output=") or tok.startswith("--arch="):
            key, value = tok[2:].split("=", 1)
            if key == "arch":
                args.arch = value
            else:
                _set_output(args, value)
        elif tok == "--in-place":
            args.in_place = True
        else:
            out.append(tok)
        i += 1
    return out


def _set_output(args: argparse.Namespace, value: str) -> None:
    if args.output is not None and args.output != value:
        raise OptionError("edit: -o/--output given twice")
    args.output = value


def cmd_edit(args: argparse.Namespace) -> int:
    """Run ``tcoaster edit``; raises :class:`TcoasterError` on any problem (nothing written)."""
    from .. import runtime
    from ..track.coaster import read_track, write_track
    from .common import check_outputs
    from ..resources import resolve_track

    tokens = _extract_options(list(args.ops), args)
    if args.arch not in ("cpu", "gpu"):
        raise OptionError(f"--arch: expected one of cpu, gpu, found {args.arch!r}")
    if args.in_place and args.output is not None:
        raise OptionError("edit: give either -o OUT or --in-place, not both")
    if not args.in_place and args.output is None:
        raise OptionError("edit: give -o OUT (a new file) or --in-place (replace TRACK)")
    check_outputs(args)  # -o onto TRACK itself: that is what --in-place is for
    if args.in_place:
        if not Path(args.track).is_file():
            raise OptionError(f"edit: --in-place needs a track file, found {args.track!r} "
                              "(bundled tracks cannot be edited in place; use -o OUT)")
        source = Path(args.track)
    else:
        source = resolve_track(args.track)
    target = source if args.in_place else Path(args.output)
    if target.is_dir():
        raise OptionError(f"edit: output {str(target)!r} is a directory")
    ops = parse_ops(tokens)
    track = read_track(source)
    runtime.init(args.arch)
    result = apply_ops(track, ops)
    write_track(result, target)
    print(f"edit: {len(ops)} operation{'s' if len(ops) != 1 else ''} applied "
          f"({', '.join(map(str, ops))}): {result.n_segments} "
          f"segment{'s' if result.n_segments != 1 else ''}, "
          f"{'closed' if result.closed else 'open'} -> {target}")
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``edit`` subcommand to an argparse ``subparsers`` object; returns its parser."""
    ops = "\n".join(f"  {name} {synopsis}".rstrip() for name, synopsis in OPS.items())
    p = subparsers.add_parser(
        "edit", help="apply editor tools to a track and write the result",
        usage=USAGE, formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "Apply one or more editor operations, in order, separated by ',' tokens. Segment "
            "(SEG) and key point (K) indices are 0-based, negative from the end; DEG in degrees "
            "(positive: clockwise seen from behind), lengths in m. The result is written "
            "atomically; on any error nothing is written.", 79)
        + "\n\noperations:\n" + ops + "\n\nSee docs/edit.md.")
    p.add_argument("track", metavar="TRACK", help="a .coaster file or a bundled track name")
    p.add_argument("-o", "--output", metavar="OUT", default=None, help="write the result here")
    p.add_argument("--in-place", action="store_true", help="replace TRACK with the result")
    p.add_argument("--arch", default="cpu", help="cpu or gpu (default cpu)")
    p.add_argument("ops", nargs=argparse.REMAINDER, metavar="OP [ARGS]",
                   help="operations (see above)")
    p.set_defaults(func=cmd_edit)
    return p


def build_parser() -> argparse.ArgumentParser:
    """A stand-alone parser with only the ``edit`` subcommand (tests, ``python -m``)."""
    parser = argparse.ArgumentParser(prog="tcoaster")
    register(parser.add_subparsers(dest="command", metavar="COMMAND"))
    return parser


def main_edit(argv: Sequence[str]) -> int:
    """Run ``tcoaster edit ARGV...`` (``argv`` without the word ``edit``); returns the exit
    code: 0 on success, 2 with one line on stderr on any error."""
    parser = build_parser()
    args = parser.parse_args(["edit", *argv])
    try:
        return int(args.func(args) or 0)
    except TcoasterError as err:
        print(f"tcoaster: error: {err}", file=sys.stderr)
    except (FileNotFoundError, IsADirectoryError, PermissionError) as err:
        name = err.filename if err.filename is not None else ""
        print(f"tcoaster: error: {name}: {err.strerror or err}", file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main_edit(sys.argv[1:]))
