"""``tcoaster demo``: the main job on the bundled default track (info, ride, sweep, video)."""
from __future__ import annotations

import argparse
from typing import Callable

from .. import __version__
from .common import EXIT_OK, init_runtime, load_track

#: The demo video starts this many seconds (ride time) before the first drop's crest.
DROP_LEAD_S = 3.0


def cmd_demo(args) -> int:
    """``tcoaster demo``: the main job on the bundled default track.

    Prints the track's info and the default train's ride, then sweeps 1,000 train variants
    (car mass x rolling resistance) and writes their table and heatmap into ``--out``, and
    renders an on-ride video of the first drop (from :data:`DROP_LEAD_S` before its crest,
    :func:`tcoaster.render.ride.first_drop_time`).
    """
    from pathlib import Path

    import numpy as np

    from ..geometry.table import build_table
    from ..track.info import format_info, track_info
    from ..physics.simulation import SimParams, Train, simulate
    from ..resources import DEFAULT_TRACK
    from ..physics.sweep import demo_sweep

    track = load_track(args.track or DEFAULT_TRACK)
    init_runtime(args)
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
        from ..render.ride import first_drop_time, render_ride

        video = out / "ride.mp4"
        start = max(0.0, first_drop_time(track) - DROP_LEAD_S)
        print(f"\n== on-ride video of the first drop: {args.video_seconds:g} s from ride time "
              f"{start:.1f} s at 1280x720, 30 fps")
        made = render_ride(track, str(video), camera="onride", duration=args.video_seconds,
                           start=start, progress=True, quiet=True)
        print(f"wrote {video} ({made['frames']} frames, {made['encoder']}, "
              f"{made['render_fps']:.1f} frames/s)")
    return EXIT_OK


def register(sub, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
    """Add ``demo`` to the subparsers ``sub``."""
    p = sub.add_parser("demo", help="run the main job on the bundled default track",
                       description="Prints the default track's info and its ride with the "
                                   "default train, sweeps 1,000 variants of car mass x rolling "
                                   "resistance into OUT/sweep.csv and a heatmap, and renders a "
                                   "20 s on-ride video of the first drop, OUT/ride.mp4.")
    p.add_argument("--track", default=None, help="another TRACK instead of the default")
    p.add_argument("--out", default="tcoaster-demo",
                   help="folder for the sweep table, heatmap and video (default ./tcoaster-demo)")
    p.add_argument("--video-seconds", type=float, default=20.0,
                   help="length of the on-ride video in s (default 20; 0 = no video)")
    add_arch(p)
    p.set_defaults(func=cmd_demo)
