"""``tcoaster build SPEC.toml -o TRACK``: a track from a list of elements (``docs/elements.md``).

:func:`register` adds the subcommand to the main parser's subparsers. The track is built in
memory (:func:`tcoaster.elements.build`) and written once, atomically, so an existing TRACK is
untouched when the spec has an error; errors are :class:`~tcoaster.errors.TcoasterError` for
the CLI's one-line report (exit 2).
"""
from __future__ import annotations

import argparse
import json
from typing import Callable

EXIT_OK = 0


def cmd_build(args) -> int:
    """Build the spec, write the track, print a one-line (or ``--json``) summary."""
    from . import runtime
    from .editor import track_length
    from .elements import build, load_spec
    from .io import write_track

    spec = load_spec(args.spec)
    runtime.init(getattr(args, "arch", "cpu") or "cpu")
    track = build(spec)
    write_track(track, args.output)
    info = {"output": str(args.output), "name": track.name, "elements": len(spec["element"]),
            "segments": track.n_segments, "length_m": track_length(track),
            "closed": track.closed,
            "max_height_m": float(track.control_points[:, :, 1].max()),
            "g1_warnings": len(track.continuity_warnings())}
    if args.json:
        print(json.dumps(info))
    elif not args.quiet:
        print(f"wrote {args.output}: {info['elements']} elements, {info['segments']} segments, "
              f"{info['length_m']:.1f} m{' (closed)' if track.closed else ''}")
    return EXIT_OK


def register(subparsers, add_arch: Callable[[argparse.ArgumentParser], None] | None = None
             ) -> argparse.ArgumentParser:
    """Add ``build`` to ``subparsers``; ``add_arch`` adds the shared ``--arch`` option."""
    p = subparsers.add_parser(
        "build", help="build a track from a SPEC.toml list of elements",
        description="Join the elements listed in SPEC.toml (loops, rolls, hills, turns, lift, "
                    "launch, brakes, station; see docs/elements.md) into one track and write "
                    "it atomically.")
    p.add_argument("spec", metavar="SPEC.toml", help="the element list (TOML)")
    p.add_argument("-o", "--output", required=True, metavar="TRACK",
                   help="the .coaster file to write")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    if add_arch is not None:
        add_arch(p)
    p.set_defaults(func=cmd_build)
    return p


__all__ = ["cmd_build", "register"]
