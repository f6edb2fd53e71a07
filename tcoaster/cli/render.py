"""``tcoaster render TRACK -o OUT`` (``docs/rendering.md``, "Rides").

:func:`register` adds the subcommand to the main parser's subparsers; the handler returns 0 and
raises :class:`~tcoaster.errors.TcoasterError` (OptionError for bad options) for the CLI's
one-line report. Option values are checked by :func:`tcoaster.render.ride.render_ride`, not by
argparse, so every bad value is one ``OptionError`` line.
"""
from __future__ import annotations

import argparse
from typing import Callable

from ..errors import OptionError
from .common import EXIT_OK, init_runtime, load_track, print_json


def _style_for(args, track):
    from ..styles import style_for_track

    return style_for_track(track, args.style)


def _build(args, with_table: bool = False):
    from ..geometry.table import build_table
    from ..render.mesh import build_track_mesh

    track = load_track(args.track)
    style = _style_for(args, track)
    init_runtime(args)
    table = build_table(track, ds=0.05)
    mesh = build_track_mesh(table, style)
    return (track, style, mesh, table) if with_table else (track, style, mesh)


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
    from ..render.ride import ride_triangle_counts

    _, style, mesh, table = _build(args, with_table=True)
    rows = mesh.lod_table()
    skipped = [{"segment": s.segment, "t": s.t, "reason": s.reason}
               for s in mesh.skipped_supports]
    ride = ride_triangle_counts(table, style, mesh, args.fps) if args.ride else None
    if args.json:
        out = {"style": style.name, "levels": rows, "skipped_supports": skipped}
        if ride is not None:
            out["ride"] = ride
        print_json(out)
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
    from ..render.mesh_export import export_mesh, mesh_format
    from ..render.mesh import ground_part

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


def cmd_render(args) -> int:
    """Render a ride of ``args.track`` to ``args.output``."""
    from .. import runtime
    from ..render.ride import parse_size, render_ride

    size = parse_size(args.size)
    runtime.init(getattr(args, "arch", "cpu") or "cpu")
    if args.schematic:
        return _schematic(args, size)
    if args.select is not None:
        raise OptionError("--select: only with --schematic")
    info = render_ride(
        args.track, args.output, camera=args.camera, eye=args.eye, yaw=args.yaw,
        pitch=args.pitch, zoom=args.zoom, camera_path=args.camera_path, size=size, fps=args.fps,
        duration=args.duration, frames=args.frames, style=args.style, lod=args.lod,
        ssaa=args.ssaa, hud=not args.no_hud, world=not args.no_world, train=not args.no_train,
        dump_cameras=args.dump_cameras, cars=args.cars, car_mass=args.car_mass,
        rolling=args.rolling, drag=args.drag, initial_speed=args.initial_speed,
        progress=not args.quiet, quiet=args.quiet, start=args.start, end=args.end)
    if not args.quiet:
        print(f"wrote {info['output']}: {info['frames']} frames {info['width']}x{info['height']} "
              f"at {info['fps']:g} fps ({info['encoder']}; camera {info['camera']}, style "
              f"{info['style']}, LOD {info['lod']}, median {info['triangles']} triangles) in "
              f"{info['seconds']:.1f} s = {info['render_fps']:.1f} frames/s")
    return EXIT_OK


def _schematic(args, size) -> int:
    from ..track.coaster import read_track
    from ..render.schematic import render_schematic
    from ..resources import resolve_track

    track = read_track(resolve_track(args.track))
    camera = "top" if args.camera == "onride" else args.camera
    info = render_schematic(track, args.output, camera=camera, size=size, select=args.select,
                            zoom=args.zoom)
    if not args.quiet:
        print(f"wrote {info['output']}: schematic {info['camera']} view "
              f"{info['width']}x{info['height']}"
              + (f", segment {info['selected']} selected" if info["selected"] is not None
                 else ""))
    return EXIT_OK


def register(sub, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
    """Add ``render`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "render", help="render a ride to .mp4, PNG frames or a .png still",
        description="Render a ride headlessly with the Taichi rasterizer. The ride's timing "
                    "comes from the simulator. OUT: .mp4 (H.264 via imageio-ffmpeg, else mp4v "
                    "via OpenCV), a pattern like frames/%%05d.png, or a .png still.")
    p.add_argument("track", metavar="TRACK")
    p.add_argument("-o", "--output", required=True, metavar="OUT")
    p.add_argument("--camera", default="onride", metavar="MODE",
                   help="onride (default), chase, free, top, front, side")
    p.add_argument("--eye", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None,
                   help="free camera position (m)")
    p.add_argument("--yaw", type=float, default=None,
                   help="free camera yaw (deg; 0 looks along -z, 90 along -x)")
    p.add_argument("--pitch", type=float, default=None,
                   help="free camera pitch (deg, limited to +-80)")
    p.add_argument("--zoom", type=float, default=1.0,
                   help="orthographic magnification (default 1: the whole track)")
    p.add_argument("--camera-path", default=None, metavar="FILE.json",
                   help="keyframes [{t, eye, target}, ...] interpolated linearly (overrides "
                        "--camera)")
    p.add_argument("--size", default="1280x720", metavar="WxH", help="default 1280x720")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    length = p.add_mutually_exclusive_group()
    length.add_argument("--duration", type=float, default=None, metavar="S",
                        help="seconds from --start (default: the rest of the ride)")
    length.add_argument("--frames", type=int, default=None, metavar="N", help="frame count")
    p.add_argument("--start", type=float, default=None, metavar="S",
                   help="ride time (s) of the first frame (default 0); the simulator still "
                        "runs from the station")
    p.add_argument("--end", type=float, default=None, metavar="S",
                   help="ride time (s) where the video ends (instead of --duration/--frames)")
    p.add_argument("--style", default=None, help="style name or .toml (default: the track's)")
    p.add_argument("--lod", default="auto", metavar="auto|N",
                   help="auto (by distance, default) or a fixed level")
    p.add_argument("--ssaa", type=int, default=1, help="1 or 2 (2x2 supersampling)")
    p.add_argument("--no-hud", action="store_true", help="no speed / g-force overlay")
    p.add_argument("--no-world", action="store_true", help="black background, no ground or sky")
    p.add_argument("--no-train", action="store_true", help="do not draw the cars")
    p.add_argument("--dump-cameras", default=None, metavar="FILE.json",
                   help="write each frame's view and proj matrices (row-major OpenGL 4x4)")
    p.add_argument("--cars", type=int, default=5, help="cars in the train (default 5)")
    p.add_argument("--car-mass", type=float, default=600.0, help="kg per loaded car")
    p.add_argument("--rolling", type=float, default=None, help="rolling coefficient")
    p.add_argument("--drag", type=float, default=None, help="drag area CdA (m^2)")
    p.add_argument("--initial-speed", type=float, default=None, help="m/s")
    p.add_argument("--schematic", action="store_true",
                   help="the editor's schematic view (thesis Fig 5.30) as a .png: spline lines, "
                        "key/aux point cubes, up vectors; --camera top (default), front, side "
                        "or free")
    p.add_argument("--select", type=int, default=None, metavar="N",
                   help="with --schematic: highlight segment N (negative from the end)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    add_arch(p)
    p.set_defaults(func=cmd_render)


def register_mesh(sub, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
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
