"""``tcoaster lod`` and ``tcoaster mesh`` (``docs/styles.md``).

:func:`register` adds both subcommands to the main parser's subparsers; the handlers return
exit code 0 and raise :class:`~tcoaster.errors.TcoasterError` for the CLI's one-line report.
"""
from __future__ import annotations

import argparse
import json
from typing import Callable

from .errors import OptionError

EXIT_OK = 0


def _load(path: str):
    from .io import read_track
    from .resources import resolve_track

    return read_track(resolve_track(path))


def _init(args) -> None:
    from . import runtime

    runtime.init(getattr(args, "arch", "cpu") or "cpu")


def _style_for(args, track):
    from .styles import style_for_track

    return style_for_track(track, args.style)


def _build(args, with_table: bool = False):
    from .geometry import build_table
    from .mesh import build_track_mesh

    track = _load(args.track)
    style = _style_for(args, track)
    _init(args)
    table = build_table(track, ds=0.05)
    mesh = build_track_mesh(table, style)
    return (track, style, mesh, table) if with_table else (track, style, mesh)


def ride_triangle_counts(table, style, mesh, fps: float = 30.0) -> dict:
    """Drawn triangles per frame along the on-ride camera path (LOD auto).

    The ride is timed by the simulator with the default train (5 cars of the style's car
    length); each frame's camera eye is the on-ride rider's (:func:`tcoaster.render.ride.
    rider_pose`), and :func:`tcoaster.lod.select_lod` picks the levels. Returns ``frames``,
    ``fps`` and the ``min``, ``median`` and ``max`` of the drawn triangles per frame.
    """
    import numpy as np

    from .lod import select_lod
    from .physics import SimParams, Train
    from .render.ride import rider_pose, ride_timing, simulate_ride
    from .render.scene import CAR_GAP, TrackPath

    if not (fps > 0):
        raise OptionError(f"--fps: expected a number > 0, found {fps}")
    path = TrackPath(table)
    rows, summary = simulate_ride(table, Train.uniform(5, 600.0, style.car.length, CAR_GAP),
                                  SimParams())
    n = int(np.floor(float(summary["ride_time_s"]) * fps)) + 1
    timing = ride_timing(rows, summary, np.arange(n) / fps, path.length, path.closed)
    back, eye_offset = rider_pose(style)
    eyes = np.array([path.point(s - back) + eye_offset * path.up(s - back)
                     for s in np.asarray(timing.s, dtype=np.float64)])
    counts = np.array([sel.triangles["total_triangles"] for sel in select_lod(mesh, eyes)])
    return {"frames": int(n), "fps": float(fps), "min": int(counts.min()),
            "median": float(np.median(counts)), "max": int(counts.max())}


def format_lod_table(style_name: str, rows: list[dict]) -> str:
    """The human-readable LOD table (thesis Table 5.1 layout, one column per level)."""
    head = f"{'':<20}" + "".join(f"{'LOD ' + str(r['lod']):>10}" for r in rows)
    lines = [f"style {style_name}", head]
    for key, label in (("seglines", "seglines/segment"), ("rail_triangles", "rail triangles"),
                       ("sleeper_triangles", "sleeper triangles"),
                       ("support_triangles", "support triangles"),
                       ("total_triangles", "total triangles")):
        lines.append(f"{label:<20}" + "".join(f"{r[key]:>10d}" for r in rows))
    lines.append(f"{'ratio':<20}" + "".join(f"{r['ratio']:>10.4g}" for r in rows))
    return "\n".join(lines)


def skipped_lines(skipped) -> list[str]:
    """One line per reason: how many supports were skipped and on which segments."""
    by_reason: dict[str, list[int]] = {}
    for s in skipped:
        by_reason.setdefault(s.reason, []).append(s.segment)
    lines = []
    for reason, segs in by_reason.items():
        shown = ", ".join(str(g) for g in segs[:8]) + (", ..." if len(segs) > 8 else "")
        lines.append(f"{len(segs)} support(s) skipped ({reason}): segment(s) {shown}")
    return lines


def cmd_lod(args) -> int:
    """``tcoaster lod TRACK [--style S] [--json]``: triangles per LOD level, whole track."""
    _, style, mesh, table = _build(args, with_table=True)
    rows = mesh.lod_table()
    skipped = [{"segment": s.segment, "t": s.t, "reason": s.reason}
               for s in mesh.skipped_supports]
    ride = ride_triangle_counts(table, style, mesh, args.fps) if args.ride else None
    if args.json:
        out = {"style": style.name, "levels": rows, "skipped_supports": skipped}
        if ride is not None:
            out["ride"] = ride
        print(json.dumps(out))
    else:
        print(format_lod_table(style.name, rows))
        for line in skipped_lines(mesh.skipped_supports):
            print(line)
        if ride is not None:
            print(f"on-ride camera, LOD auto, {ride['frames']} frames at {ride['fps']:g} fps: "
                  f"drawn triangles min {ride['min']}, median {ride['median']:.0f}, max "
                  f"{ride['max']}")
    return EXIT_OK


def cmd_mesh(args) -> int:
    """``tcoaster mesh TRACK -o OUT.obj|.ply|.glb [--style S] [--lod N] [--no-world]``."""
    from .io.mesh_export import export_mesh, mesh_format
    from .mesh import ground_part

    mesh_format(args.output)
    _, style, mesh = _build(args)
    if not 0 <= args.lod < mesh.n_levels:
        raise OptionError(f"--lod: expected a level in 0..{mesh.n_levels - 1} for style "
                          f"{style.name}, found {args.lod}")
    parts = mesh.parts(args.lod)
    if not args.no_world:
        parts.append(ground_part(mesh))
    info = export_mesh(args.output, parts, ascii=args.ascii,
                       double_sided=not style.backface_culling)
    if not args.quiet:
        detail = ", ".join(f"{k} {v}" for k, v in info["parts"].items())
        print(f"wrote {args.output}: {info['triangles']} triangles, {info['vertices']} vertices "
              f"({detail}; style {style.name}, LOD {args.lod})")
        for line in skipped_lines(mesh.skipped_supports):
            print(line)
    return EXIT_OK


def _level(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a level number, found {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a level >= 0, found {text!r}")
    return value


def register(sub, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
    """Add ``lod`` and ``mesh`` to the subparsers ``sub``."""
    style_help = "style name (bundled: default, triangular, inverted, bluefire) or .toml " \
                 "file (default: the track's own style)"
    p = sub.add_parser("lod", help="triangles per level of detail (thesis Table 5.1)",
                       description="Rail, sleeper, support and total triangles of the whole "
                                   "track at every LOD level of the style, and each level's "
                                   "ratio to level 0.")
    p.add_argument("track", metavar="TRACK")
    p.add_argument("--style", default=None, help=style_help)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--ride", action="store_true",
                   help="also count the triangles drawn per frame along the on-ride camera "
                        "path (LOD auto): min / median / max")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second of --ride")
    add_arch(p)
    p.set_defaults(func=cmd_lod)

    p = sub.add_parser("mesh", help="export the track geometry (.obj, .ply, .glb)",
                       description="Rails, sleepers and supports of one LOD level, plus a "
                                   "ground quad at y = 0 unless --no-world, with normals and "
                                   "per-vertex colours.")
    p.add_argument("track", metavar="TRACK")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output file: .obj, .ply (binary unless --ascii) or .glb")
    p.add_argument("--style", default=None, help=style_help)
    p.add_argument("--lod", type=_level, default=0, help="level of detail (default 0)")
    p.add_argument("--no-world", action="store_true", help="leave out the ground quad")
    p.add_argument("--ascii", action="store_true", help="ASCII PLY instead of binary")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    add_arch(p)
    p.set_defaults(func=cmd_mesh)
