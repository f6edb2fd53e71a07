"""The ``tcoaster report`` subcommand (``docs/report.md``): parse, call
:func:`tcoaster.render.report.build_report` and :func:`~tcoaster.render.report.write_report`,
print one line. Train and simulation options are ``simulate``'s
(:func:`tcoaster.cli.physics.add_simulate_options`)."""
from __future__ import annotations

import argparse
from typing import Callable

from ..errors import OptionError
from .common import init_runtime
from .physics import add_rider_options, add_simulate_options, build_inputs


def _still_size(text: str) -> tuple[int, int]:
    from ..render.ride import parse_size

    try:
        return parse_size(text)
    except OptionError as err:
        raise OptionError(str(err).replace("--size", "--still-size", 1)) from None


def cmd_report(args) -> int:
    """``tcoaster report TRACK -o report.html|report.png [simulate options]``."""
    from ..render.report import build_report, output_kind, write_report

    kind = output_kind(args.output)
    size = _still_size(args.still_size)
    track, train, params = build_inputs(args)
    init_runtime(args)
    report = build_report(track, train, params, stills=not args.no_stills, still_size=size,
                          style=args.style)
    write_report(report, args.output)
    if not args.quiet:
        n = len(report.findings)
        print(f"wrote {args.output} ({kind}): {track.name}, {report.summary['end_state']}, "
              f"{n} finding{'s' if n != 1 else ''}, {len(report.stills)} stills")
    return 0


def register(subparsers, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
    """Add ``report`` to ``subparsers`` (``add_arch`` adds ``--arch``)."""
    p = subparsers.add_parser(
        "report", help="write a one-page ride report (HTML or PNG)",
        description="Track statistics (as info), the ride summary (as simulate), the validate "
                    "findings, g-forces against time (heartline and track, airtime shaded), "
                    "speed and height against arc length with behaviour bands, top and side "
                    "views coloured by speed, and on-ride stills at the moments of maximum "
                    "speed, maximum and minimum vertical g. -o report.html writes one "
                    "self-contained page (images embedded); -o report.png one 1600x2400 "
                    "figure. --seat adds each seat's g to the summary; --g-filter filters "
                    "every g of the page.")
    add_simulate_options(p)
    add_rider_options(p)
    p.add_argument("-o", "--output", required=True, metavar="report.html|report.png",
                   help="the file to write (.html or .png)")
    p.add_argument("--still-size", default="640x360", metavar="WxH",
                   help="pixel size of each on-ride still (default 640x360)")
    p.add_argument("--no-stills", action="store_true", help="do not render the stills")
    p.add_argument("--style", default=None, metavar="S",
                   help="style of the stills (default: the track's)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    add_arch(p)
    p.set_defaults(func=cmd_report)
