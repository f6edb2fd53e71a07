"""The ``tcoaster`` command line: argparse subcommands over the Python API.

Every :class:`~tcoaster.errors.TcoasterError` (and a missing or unreadable file) becomes one line
on stderr and exit code 2; ``--json`` prints exactly one JSON object on stdout.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Callable, Sequence

from . import __version__
from .errors import TcoasterError

EXIT_OK, EXIT_FINDINGS, EXIT_ERROR = 0, 1, 2


def _add_arch(p: argparse.ArgumentParser) -> None:
    p.add_argument("--arch", choices=["cpu", "gpu"], default="cpu",
                   help="where Taichi kernels run (default cpu; gpu falls back to cpu with a "
                        "warning when no GPU is present)")


def _load(path_or_name: str):
    from .io import read_track
    from .resources import resolve_track

    return read_track(resolve_track(path_or_name))


def _init(args) -> None:
    from . import runtime

    runtime.init(args.arch)


def cmd_info(args) -> int:
    """``tcoaster info TRACK``: statistics of a track."""
    from .geometry import build_table
    from .info import format_info, track_info

    track = _load(args.track)
    _init(args)
    info = track_info(track, build_table(track, ds=args.ds))
    if args.json:
        print(json.dumps(info))
    else:
        print(format_info(info))
    return EXIT_OK


def cmd_demo(args) -> int:
    """``tcoaster demo``: the main job on the bundled default track.

    Prints the track's info and the default train's ride, then sweeps 1,000 train variants
    (car mass x rolling resistance) and writes their table and heatmap into ``--out``.
    """
    from pathlib import Path

    import numpy as np

    from .geometry import build_table
    from .info import format_info, track_info
    from .physics import SimParams, Train, simulate
    from .resources import DEFAULT_TRACK
    from .sweep import demo_sweep

    track = _load(args.track or DEFAULT_TRACK)
    _init(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = build_table(track, ds=0.05)
    info = track_info(track, table)
    print(f"== tcoaster {__version__} demo: {info['name']}")
    print(format_info(info))
    ride = simulate(table, Train(), SimParams()).summary(0)
    print("\n== ride with the default train (5 cars x 600 kg, rolling 0.015, CdA 0.5)")
    print(f"end state {ride['end_state']}, ride time {ride['ride_time_s']:.1f} s, "
          f"max speed {ride['max_speed_mps'] * 3.6:.1f} km/h, vertical g "
          f"{ride['min_g_vert']:.2f} .. {ride['max_g_vert']:.2f}, |lateral g| <= "
          f"{ride['max_abs_g_lat']:.2f}, airtime {ride['airtime_s']:.2f} s")
    csv_path, plot_path = out / "sweep.csv", out / "sweep_ride_time.png"
    print("\n== sweep: 1,000 variants, car mass 300..900 kg x rolling 0.005..0.04")
    result = demo_sweep(track, str(csv_path), plot=str(plot_path))
    states = result["end_state"]
    done = states == "completed"
    print(f"completed {int(done.sum())}/{len(states)}; "
          + ", ".join(f"{s} {int((states == s).sum())}" for s in sorted(set(states.tolist()))
                      if s != "completed"))
    if done.any():
        rt = np.asarray(result["ride_time_s"])[done]
        print(f"ride time of completed rides {rt.min():.1f} .. {rt.max():.1f} s")
    print(f"wrote {csv_path} and {plot_path}")
    if args.video_seconds > 0:
        from .render.ride import render_ride

        video = out / "ride.mp4"
        print(f"\n== on-ride video: {args.video_seconds:g} s at 1280x720, 30 fps")
        made = render_ride(track, str(video), camera="onride", duration=args.video_seconds,
                           progress=True, quiet=True)
        print(f"wrote {video} ({made['frames']} frames, {made['encoder']}, "
              f"{made['render_fps']:.1f} frames/s)")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="tcoaster",
        description="Taichi-parallel batch roller-coaster simulator and renderer. TRACK is a "
                    ".coaster file or the name of a bundled track (default, loop, straight).")
    parser.add_argument("--version", action="version", version=f"tcoaster {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("info", help="print track statistics",
                       description="Name, open/closed, segments, length (m), bounding box, "
                                   "heights, max curvature (1/m) and where, max slope (deg), "
                                   "closing frame mismatch (deg), continuity warnings, "
                                   "behaviours.")
    p.add_argument("track", metavar="TRACK")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--ds", type=float, default=0.05, help="sample spacing in m (default 0.05)")
    _add_arch(p)
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("demo", help="run the main job on the bundled default track",
                       description="Prints the default track's info and its ride with the "
                                   "default train, sweeps 1,000 variants of car mass x rolling "
                                   "resistance into OUT/sweep.csv and a heatmap, and renders a "
                                   "20 s on-ride video OUT/ride.mp4.")
    p.add_argument("--track", default=None, help="another TRACK instead of the default")
    p.add_argument("--out", default="tcoaster-demo",
                   help="folder for the sweep table, heatmap and video (default ./tcoaster-demo)")
    p.add_argument("--video-seconds", type=float, default=20.0,
                   help="length of the on-ride video in s (default 20; 0 = no video)")
    _add_arch(p)
    p.set_defaults(func=cmd_demo)

    from .edit_cli import register as register_edit
    from .interchange_cli import register as register_interchange
    from .build_cli import register as register_build
    from .mesh_cli import register as register_mesh
    from .physics_cli import register as register_physics
    from .render_cli import register as register_render

    register_physics(sub, _add_arch)
    register_edit(sub)
    register_interchange(sub, _add_arch)
    register_mesh(sub, _add_arch)
    register_build(sub, _add_arch)
    register_render(sub, _add_arch)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tcoaster`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_ERROR
    func: Callable = args.func
    try:
        return int(func(args) or 0)
    except TcoasterError as err:
        print(f"tcoaster: error: {err}", file=sys.stderr)
    except (FileNotFoundError, IsADirectoryError, PermissionError) as err:
        name = err.filename if err.filename is not None else ""
        print(f"tcoaster: error: {name}: {err.strerror or err}", file=sys.stderr)
    except KeyboardInterrupt:
        print("tcoaster: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `tcoaster info x | head -1`: the reader left, not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
