"""The track commands: ``info``, ``validate``, ``build``, ``export`` and ``import``
(``docs/cli.md``, ``docs/interchange.md``, ``docs/elements.md``).

Each handler reads its inputs, calls the API and prints; it returns an exit code (0 success,
``validate``: 1 with findings) and raises :class:`~tcoaster.errors.TcoasterError` for the CLI's
one-line report (exit 2). Writes are atomic, so an existing output is untouched on an error.
"""
from __future__ import annotations

import argparse
import math
from typing import Callable

from ..errors import OptionError
from .common import (EXIT_FINDINGS, EXIT_OK, init_runtime, load_track, non_negative, positive,
                     print_json)

EXPORT_FORMATS = ("nl2csv",)


def cmd_info(args) -> int:
    """``tcoaster info TRACK``: statistics of a track."""
    from ..geometry.table import build_table
    from ..track.info import format_info, track_info

    track = load_track(args.track)
    init_runtime(args)
    info = track_info(track, build_table(track, ds=args.ds))
    if args.json:
        print_json(info)
    else:
        print(format_info(info))
    return EXIT_OK


def cmd_build(args) -> int:
    """Build the spec, write the track, print a one-line (or ``--json``) summary."""
    from ..track.editor import track_length
    from ..track.elements.spec import build, load_spec
    from ..track.coaster import write_track

    spec = load_spec(args.spec)
    init_runtime(args)
    track = build(spec)
    write_track(track, args.output)
    info = {"output": str(args.output), "name": track.name, "elements": len(spec["element"]),
            "segments": track.n_segments, "length_m": track_length(track),
            "closed": track.closed,
            "max_height_m": float(track.control_points[:, :, 1].max()),
            "g1_warnings": len(track.continuity_warnings())}
    if args.json:
        print_json(info)
    elif not args.quiet:
        print(f"wrote {args.output}: {info['elements']} elements, {info['segments']} segments, "
              f"{info['length_m']:.1f} m{' (closed)' if track.closed else ''}")
    return EXIT_OK


def cmd_export(args) -> int:
    """``tcoaster export TRACK -o OUT --format nl2csv [--spacing M]``."""
    from ..track.nl2csv import export_nl2csv

    if args.format not in EXPORT_FORMATS:
        raise OptionError(f"--format: expected one of {', '.join(EXPORT_FORMATS)}, "
                          f"found {args.format!r}")
    track = load_track(args.track)
    init_runtime(args)
    rows = export_nl2csv(track, args.output, spacing=args.spacing)
    if not args.quiet:
        print(f"wrote {args.output}: {rows} rows every <= {args.spacing:g} m (nl2csv)")
    return EXIT_OK


def cmd_import(args) -> int:
    """``tcoaster import CSV -o TRACK [--tolerance M] [--name NAME] [--style S]``."""
    from ..track.coaster import write_track
    from ..track.nl2csv import default_name, fit_samples, read_nl2csv

    samples = read_nl2csv(args.csv)
    init_runtime(args)
    closed = {"auto": None, "closed": True, "open": False}[args.circuit]
    result = fit_samples(samples, tolerance=args.tolerance,
                         angle_tolerance_deg=args.angle_tolerance,
                         name=args.name if args.name is not None else default_name(args.csv),
                         style=args.style, closed=closed, mode=args.fit,
                         knot_spacing=args.knot_spacing)
    write_track(result.track, args.output)
    summary = {"output": str(args.output), "rows": samples.n_rows,
               "segments": result.track.n_segments, "closed": result.track.closed,
               "fit": result.mode, "roll_interpolation": result.track.roll_interpolation,
               "noise_position_m": result.noise[0],
               "noise_front_deg": math.degrees(result.noise[1]),
               "noise_up_deg": math.degrees(result.noise[2]),
               "max_position_error_m": result.max_position_error_m,
               "max_front_error_deg": result.max_front_error_deg,
               "max_up_error_deg": result.max_up_error_deg}
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(f"wrote {args.output}: {samples.n_rows} rows -> {result.track.n_segments} "
              f"segments, {'closed' if result.track.closed else 'open'}, {result.mode} fit, "
              f"{result.track.roll_interpolation} roll "
              f"(scatter {result.noise[0] * 1000:.2f} mm, Front "
              f"{math.degrees(result.noise[1]):.3f} deg); max error "
              f"{result.max_position_error_m * 100:.2f} cm, Front "
              f"{result.max_front_error_deg:.3f} deg, Up {result.max_up_error_deg:.3f} deg")
    return EXIT_OK


def cmd_validate(args) -> int:
    """``tcoaster validate TRACK [--json] [thresholds]``: exit 0 when clean, 1 with findings."""
    from ..track.validate import format_findings, validate

    track = load_track(args.track)
    init_runtime(args)
    findings = validate(track, clearance=args.clearance, max_curvature=args.max_curvature,
                        min_segment_length=args.min_segment_length,
                        max_closing_mismatch_deg=args.max_closing_mismatch,
                        g1_tolerance_deg=args.g1_tolerance, neighbour_arc=args.neighbour_arc,
                        ds=args.ds)
    if args.json:
        print_json({"findings": [f.as_dict() for f in findings], "clean": not findings})
    else:
        print(format_findings(findings, track.name))
    return EXIT_FINDINGS if findings else EXIT_OK


def register_info(sub, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
    """Add ``info`` to the subparsers ``sub``."""
    p = sub.add_parser("info", help="print track statistics",
                       description="Name, open/closed, segments, length (m), bounding box, "
                                   "heights, max curvature (1/m) and where, max slope (deg), "
                                   "closing frame mismatch (deg), continuity warnings, "
                                   "behaviours.")
    p.add_argument("track", metavar="TRACK")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--ds", type=float, default=0.05, help="sample spacing in m (default 0.05)")
    add_arch(p)
    p.set_defaults(func=cmd_info)


def register(subparsers, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
    """Add ``export``, ``import`` and ``validate`` to ``subparsers``.

    Parameters
    ----------
    subparsers
        What ``ArgumentParser.add_subparsers`` returned.
    add_arch : callable
        Adds the common ``--arch`` option to a subparser.
    """
    from ..track.nl2csv import DEFAULT_SPACING_M
    from ..track import validate as v

    p = subparsers.add_parser(
        "export", help="write a track as a NoLimits 2 track spline CSV",
        description="Sample TRACK along its centreline every --spacing m and write NoLimits 2's "
                    "'Export Track Spline' layout (tab separated: No., PosX..Z, FrontX..Z, "
                    "LeftX..Z, UpX..Z).")
    p.add_argument("track", metavar="TRACK")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="CSV file to write")
    p.add_argument("--format", default="nl2csv", choices=EXPORT_FORMATS,
                   help="output format (default nl2csv)")
    p.add_argument("--spacing", type=positive, default=DEFAULT_SPACING_M, metavar="M",
                   help=f"sample spacing in m (default {DEFAULT_SPACING_M:g})")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    add_arch(p)
    p.set_defaults(func=cmd_export)

    p = subparsers.add_parser(
        "import", help="fit a track to a NoLimits 2 track spline CSV",
        description="Fit cubic Bézier segments to the CSV's points within --tolerance, recover "
                    "each segment's roll from the Up vectors and write a .coaster track.")
    p.add_argument("csv", metavar="CSV")
    p.add_argument("-o", "--output", required=True, metavar="TRACK",
                   help=".coaster file to write")
    p.add_argument("--tolerance", type=positive, default=0.01, metavar="M",
                   help="largest distance from a CSV point to the fitted curve (default 0.01)")
    p.add_argument("--angle-tolerance", type=positive, default=0.1, metavar="DEG",
                   help="largest Front and roll error at a CSV point (default 0.1)")
    p.add_argument("--fit", choices=("auto", "exact", "noisy"), default="auto",
                   help="fit the rows as exact data or as noisy measurements (default auto: "
                        "noisy when their estimated scatter is above 0.02 mm / 0.001 deg)")
    p.add_argument("--knot-spacing", type=positive, default=None, metavar="M",
                   help="key-point spacing of a noisy fit in m (default 1)")
    p.add_argument("--name", default=None, help="track name (default: the CSV file's stem)")
    p.add_argument("--style", default="default", metavar="S", help="coaster style")
    p.add_argument("--circuit", choices=("auto", "closed", "open"), default="auto",
                   help="closed circuit or open track (default auto: closed when the last "
                        "point meets the first)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    add_arch(p)
    p.set_defaults(func=cmd_import)

    p = subparsers.add_parser(
        "validate", help="check a track for design problems (exit 1 with findings)",
        description="Findings: centreline self-intersection closer than --clearance, "
                    "curvature above --max-curvature, G1 breaks, parts below ground, closing "
                    "frame mismatch, very short segments. Exit 0 when clean, 1 with findings.")
    p.add_argument("track", metavar="TRACK")
    p.add_argument("--json", action="store_true",
                   help='print {"findings": [...], "clean": bool}')
    p.add_argument("--clearance", type=non_negative, default=v.DEFAULT_CLEARANCE_M,
                   metavar="M", help="smallest distance between two parts of the track "
                   f"(default {v.DEFAULT_CLEARANCE_M:g}; 0 = off)")
    p.add_argument("--neighbour-arc", type=non_negative, default=None, metavar="M",
                   help="ignore pairs closer than this along the track (default "
                        "clearance * pi / 2)")
    p.add_argument("--max-curvature", type=positive, default=v.DEFAULT_MAX_CURVATURE,
                   metavar="K", help="largest curvature in 1/m (default 1/3)")
    p.add_argument("--min-segment-length", type=non_negative, default=v.DEFAULT_MIN_SEGMENT_M,
                   metavar="M", help=f"shortest segment (default {v.DEFAULT_MIN_SEGMENT_M:g})")
    p.add_argument("--max-closing-mismatch", type=non_negative,
                   default=v.DEFAULT_MAX_CLOSING_MISMATCH_DEG, metavar="DEG",
                   help="largest closing frame mismatch (default "
                        f"{v.DEFAULT_MAX_CLOSING_MISMATCH_DEG:g})")
    p.add_argument("--g1-tolerance", type=non_negative, default=v.G1_TOLERANCE_DEG,
                   metavar="DEG", help="largest tangent angle at a key point (default "
                                       f"{v.G1_TOLERANCE_DEG:g})")
    p.add_argument("--ds", type=positive, default=v.DEFAULT_DS, metavar="M",
                   help=f"sample spacing of the checks (default {v.DEFAULT_DS:g})")
    add_arch(p)
    p.set_defaults(func=cmd_validate)


def register_build(subparsers, add_arch: Callable[[argparse.ArgumentParser], None] | None = None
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
