"""The ``tcoaster simulate`` and ``tcoaster sweep`` subcommands.

:func:`register` adds both to the main parser (:mod:`tcoaster.cli.main` calls it). Handlers raise
:class:`~tcoaster.errors.OptionError` for bad options; the CLI prints it as one line, exit 2.
"""
from __future__ import annotations

import argparse
import csv
import math
from typing import Callable

import numpy as np

from ..errors import OptionError
from .common import print_json
from ..physics.sweep import (VARY_NAMES, require_pyarrow, require_pyplot, grid, latin_hypercube, parse_vary,
                             plot_heatmap, run_sweep, write_table)

#: CLI defaults of the train (5 cars of 2 m, 600 kg loaded each, 0.3 m gaps).
DEFAULT_CARS, DEFAULT_CAR_MASS, DEFAULT_CAR_LENGTH, DEFAULT_GAP = 5, 600.0, 2.0, 0.3


def add_simulate_options(p: argparse.ArgumentParser) -> None:
    """Train, physics and run options shared by ``simulate`` and ``sweep``."""
    p.add_argument("track", metavar="TRACK", help=".coaster file or bundled track name")
    p.add_argument("--cars", type=int, default=DEFAULT_CARS, help="cars in the train (1-16, "
                   "default 5)")
    p.add_argument("--car-mass", type=float, default=DEFAULT_CAR_MASS,
                   help="loaded mass of each car in kg (default 600)")
    p.add_argument("--car-length", type=float, default=DEFAULT_CAR_LENGTH,
                   help="car length in m (default 2)")
    p.add_argument("--gap", type=float, default=DEFAULT_GAP,
                   help="gap between cars in m (default 0.3)")
    p.add_argument("--wheel-sets", type=float, default=1.0,
                   help="wheel sets per car, thesis friction model only (default 1)")
    p.add_argument("--rolling", type=float, default=0.015,
                   help="rolling resistance coefficient mu (default 0.015)")
    p.add_argument("--drag", type=float, default=0.5,
                   help="drag area CdA of the train in m^2 (default 0.5; 0 = no drag)")
    p.add_argument("--gravity", type=float, default=9.81, help="m/s^2 (default 9.81)")
    p.add_argument("--initial-speed", type=float, default=0.0, help="m/s (default 0)")
    p.add_argument("--initial-position", type=float, default=None,
                   help="m from the track start to the first car's front (default: the "
                        "track's initialTrainPosition)")
    p.add_argument("--boost-scale", type=float, default=1.0, help="factor on boost forces")
    p.add_argument("--brake-scale", type=float, default=1.0,
                   help="factor on brake and station friction")
    p.add_argument("--lift-scale", type=float, default=1.0,
                   help="factor on lift and station speeds")
    p.add_argument("--dt", type=float, default=0.001, help="time step in s (default 0.001)")
    p.add_argument("--duration", type=float, default=600.0,
                   help="longest simulated time in s (default 600)")
    p.add_argument("--friction-model", choices=["dynamic", "thesis"], default="dynamic")
    p.add_argument("--integrator", choices=["semi-implicit", "rk4", "euler"],
                   default="semi-implicit")
    p.add_argument("--g-method", choices=["analytic", "difference"], default="analytic",
                   help="g-forces analytically or from velocity differences (thesis 4.2.5)")
    p.add_argument("--heartline", type=float, default=1.1,
                   help="height above the track in m where g-forces are reported (default 1.1)")
    p.add_argument("--station-wait", type=float, default=5.0,
                   help="time a train waits in a station, s (default 5)")


def add_rider_options(p: argparse.ArgumentParser) -> None:
    """``--seat`` and ``--g-filter``, shared by ``simulate`` and ``sweep`` (the commands whose
    output reports them)."""
    p.add_argument("--seat", action="append", default=None, metavar="LEFT,UP",
                   help="also report g at this seat of every car: LEFT m from the track "
                        "centre to the rider's left (negative: right), UP m along the track's "
                        "up (repeatable, up to 16; --seat=-0.5,1.1 for a negative LEFT; "
                        "docs/physics.md, 'Seats')")
    p.add_argument("--g-filter", type=float, default=None, metavar="HZ",
                   help="low-pass every reported g (summary, seats, trace) with a zero-phase "
                        "4th-order Butterworth of cutoff HZ, as accelerometer data are "
                        "filtered (docs/physics.md, 'Filtered g'; default: unfiltered)")


def _positive(name: str, value: float, allow_zero: bool = False) -> None:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise OptionError(f"--{name}: expected a number {'>=' if allow_zero else '>'} 0, "
                          f"found {value:g}")


def parse_seats(texts) -> tuple:
    """``--seat LEFT,UP`` values as ``(left, up)`` pairs (m); ``OptionError`` naming the
    option for anything but two comma-separated numbers (ranges: :class:`SimParams`)."""
    seats = []
    for text in texts or ():
        parts = str(text).split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            seats.append((float(parts[0]), float(parts[1])))
        except ValueError:
            raise OptionError(f"--seat: expected LEFT,UP (two numbers in m, e.g. 0.5,1.1), "
                              f"found {text!r}") from None
    return tuple(seats)


def build_inputs(args) -> tuple:
    """(track, Train, SimParams) from parsed options (validated, ``OptionError``)."""
    from ..track.coaster import read_track
    from ..physics.simulation import MAX_CARS, SimParams, Train
    from ..resources import resolve_track

    from ..physics.simulation import check_range

    if not 1 <= args.cars <= MAX_CARS:
        raise OptionError(f"--cars: expected 1..{MAX_CARS}, found {args.cars}")
    # every number against its documented range (docs/physics.md, "Ranges"), before any work
    for name in ("car_mass", "car_length", "gap", "wheel_sets", "dt", "duration", "rolling",
                 "drag", "heartline", "boost_scale", "brake_scale", "lift_scale",
                 "station_wait", "gravity", "initial_speed"):
        check_range(name, getattr(args, name))
    if args.initial_position is not None:
        check_range("initial_position", args.initial_position)
    if args.dt > args.duration:
        raise OptionError(f"--dt: expected at most --duration ({args.duration:g} s), "
                          f"found {args.dt:g}")
    SimParams(seats=parse_seats(getattr(args, "seat", None)), g_method=args.g_method,
              trace_g=getattr(args, "trace_g", "track"), dt=args.dt,
              g_filter_hz=getattr(args, "g_filter", None))  # seats, filter: before any work
    track = read_track(resolve_track(args.track))
    train = Train.uniform(args.cars, args.car_mass, args.car_length, args.gap, args.wheel_sets)
    params = SimParams(rolling=args.rolling, drag=args.drag, gravity=args.gravity,
                       initial_speed=args.initial_speed, initial_position=args.initial_position,
                       boost_scale=args.boost_scale, brake_scale=args.brake_scale,
                       lift_scale=args.lift_scale, heartline=args.heartline, dt=args.dt,
                       duration=args.duration, integrator=args.integrator,
                       friction_model=args.friction_model, g_method=args.g_method,
                       station_wait=args.station_wait,
                       trace_every=getattr(args, "trace_every", 0.01),
                       trace_g=getattr(args, "trace_g", "track"),
                       seats=parse_seats(getattr(args, "seat", None)),
                       g_filter_hz=getattr(args, "g_filter", None))
    return track, train, params


def write_trace_csv(path: str, rows) -> None:
    """Write trace rows ``[n, 14]`` atomically as CSV (:data:`tcoaster.physics.TRACE_COLUMNS`;
    behaviour as its name, state as a word)."""
    from ..atomic import atomic_open
    from ..physics.simulation import TRACE_COLUMNS
    from ..track.model import BEHAVIORS

    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TRACE_COLUMNS)
        for r in rows:
            w.writerow([f"{x:.9g}" for x in r[:11]]
                       + [int(r[11]), BEHAVIORS[int(r[12])], _trace_state_word(int(r[13]))])


def _trace_state_word(code: int) -> str:
    from ..physics.simulation import END_STATES

    return ("moving", "stopped", "waiting")[code] if code < 3 else END_STATES[code - 3]


def cmd_simulate(args) -> int:
    """``tcoaster simulate TRACK ...``: one train, summary (and trace)."""
    from .. import runtime
    from ..physics.simulation import simulate

    from ..physics.simulation import check_range

    check_range("trace_every", args.trace_every)
    track, train, params = build_inputs(args)
    runtime.init(args.arch)
    res = simulate(track, train, params, trace=bool(args.trace))
    summary = res.summary(0)
    if summary["end_state"] == "unstable":
        import sys

        print(f"tcoaster: warning: the {params.integrator} integrator became unstable at "
              f"t = {summary['ride_time_s']:.6g} s (speed beyond the physical range); the "
              f"summary covers the ride up to there; try a smaller --dt (now {params.dt:g} s)",
              file=sys.stderr)
    if args.trace:
        write_trace_csv(args.trace, res.trace_rows(0))
    if args.json:
        print_json(summary)
    else:
        print_summary_text(track.name, summary)
    return 0


def print_summary_text(name: str, summary: dict) -> None:
    """The text form of ``simulate``'s summary: one ``key value unit`` line per scalar, then
    with seats one line per seat and the worst over the seats."""
    units = {"ride_time_s": "s", "distance_m": "m", "max_speed_mps": "m/s",
             "min_speed_mps": "m/s", "airtime_s": "s", "energy_lost_j": "J"}

    def num(value) -> str:
        return "n/a" if value is None else f"{value:.4g}"

    print(f"{name}: {summary['end_state']}")
    for key, value in summary.items():
        if key in ("end_state", "seats", "seats_worst", "g_filter_hz"):
            continue
        print(f"  {key:<16} {num(value)} {units.get(key, 'g')}")
    if "seats" in summary:
        print("  seats (left,up m): vertical max/min, lateral max/min, longitudinal max/min g "
              "over all cars; airtime s")
        for seat in summary["seats"]:
            print(f"    {seat['left']:g},{seat['up']:g}  {num(seat['max_g_vert'])}/"
                  f"{num(seat['min_g_vert'])}  {num(seat['max_g_lat'])}/"
                  f"{num(seat['min_g_lat'])}  {num(seat['max_g_long'])}/"
                  f"{num(seat['min_g_long'])}  {num(seat['airtime_s'])} s")
        worst = summary["seats_worst"]
        print("  seats_worst      " + ", ".join(f"{k} {num(v)} g" for k, v in worst.items()))
    if "g_filter_hz" in summary:
        print(f"  g filtered: zero-phase 4th-order Butterworth low-pass, cutoff "
              f"{summary['g_filter_hz']:g} Hz")


def register(subparsers, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
    """Add ``simulate`` and ``sweep`` to ``subparsers`` (``add_arch`` adds ``--arch``)."""
    p = subparsers.add_parser(
        "simulate", help="simulate one train on a track",
        description="Simulate a train (chord-placed cars, gravity, rolling resistance with the "
                    "dynamic normal force, air drag, every segment behaviour) and print the "
                    "ride summary: extrema over all cars at the heartline.")
    add_simulate_options(p)
    add_rider_options(p)
    p.add_argument("--trace", metavar="FILE.csv", default=None,
                   help="write t,s,v,a,x,y,z,g_vert,g_lat,g_long,energy,segment,behavior,state")
    p.add_argument("--trace-every", type=float, default=0.01,
                   help="seconds between trace rows (default 0.01)")
    p.add_argument("--trace-g", choices=["track", "heartline", "seat"], default="heartline",
                   help="where the trace's g columns are taken on the first car: at the track, "
                        "the heartline (default, where the summary's main extremes are) or "
                        "its first --seat")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_arch(p)
    p.set_defaults(func=cmd_simulate)
    add_sweep_parser(subparsers, add_arch)


def add_sweep_parser(subparsers, add_arch) -> None:
    """The ``sweep`` subcommand (called by :func:`tcoaster.cli.physics.register`)."""
    from ..cli.physics import add_simulate_options

    p = subparsers.add_parser(
        "sweep", help="simulate a grid or Latin hypercube of train variants",
        description="Vary per-variant parameters (" + ", ".join(VARY_NAMES) + ") over a full "
                    "grid (--vary NAME=START:STOP:COUNT ...) or a Latin hypercube (--random N "
                    "--seed S, --vary NAME=START:STOP) and write one row per variant, "
                    "streamed to the file chunk by chunk (in this process, or on Ray "
                    "workers with --ray; the file is the same either way).")
    add_simulate_options(p)
    add_rider_options(p)
    p.add_argument("--vary", action="append", default=[], metavar="NAME=START:STOP:COUNT",
                   help="a varied parameter (repeatable)")
    p.add_argument("--random", type=int, default=None, metavar="N",
                   help="N Latin-hypercube samples instead of the grid")
    p.add_argument("--seed", type=int, default=0, help="seed of --random (default 0)")
    p.add_argument("-o", "--output", required=True, metavar="results.csv|results.parquet")
    p.add_argument("--plot", default=None, metavar="heatmap.png",
                   help="heatmap of --metric over the first two varied parameters")
    p.add_argument("--metric", default="max_g_vert",
                   help="summary key of the heatmap (default max_g_vert)")
    p.add_argument("--batch-size", type=int, default=100_000,
                   help="variants per simulate call in this process (default 100000)")
    add_cluster_options(p, "variants per chunk sent to a worker")
    add_arch(p)
    p.set_defaults(func=cmd_sweep)


def add_cluster_options(p: argparse.ArgumentParser, chunk_help: str | None) -> None:
    """``--ray [ADDRESS]``, ``--workers``, ``--threads`` (and ``--chunk-size``)."""
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="run on Ray: no ADDRESS starts a local instance, 'auto' joins a "
                        "running cluster, ray://HOST:PORT a remote one (pip install "
                        "\"tcoaster[ray]\"; docs/cluster.md)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="Ray workers (default: the cluster's CPUs / --threads, or its GPUs "
                        "with --arch gpu)")
    p.add_argument("--threads", type=int, default=1, metavar="T",
                   help="Taichi threads per Ray worker (default 1)")
    if chunk_help:
        p.add_argument("--chunk-size", type=int, default=None, metavar="N",
                       help=f"{chunk_help} (default 5000, at least 1024 per thread)")


def cluster_from_args(args):
    """The :class:`~tcoaster.physics.cluster.Cluster` of ``--ray`` (None without it); the
    options are checked and Ray's presence too, before any work starts."""
    from ..physics.cluster import Cluster, require_ray

    if args.ray is None:
        if args.workers is not None:
            raise OptionError("--workers: needs --ray")
        if args.threads != 1:
            raise OptionError("--threads: needs --ray")
        return None
    require_ray()
    return Cluster(address=None if args.ray == "local" else args.ray, workers=args.workers,
                   threads=args.threads, arch=getattr(args, "arch", "cpu") or "cpu")


def cmd_sweep(args) -> int:
    """``tcoaster sweep``: run the sweep, stream the table to the file (and plot)."""
    from .. import runtime
    from ..physics.simulation import SUMMARY_KEYS
    from ..physics.sweep import LazyGrid, check_size, default_chunk, write_sweep
    from ..cli.physics import build_inputs

    if not args.vary:
        raise OptionError("--vary: give at least one NAME=START:STOP:COUNT")
    if not 0 <= args.seed < 2**63:
        raise OptionError(f"--seed: expected an integer 0..2**63-1, found {args.seed}")
    ranges = [parse_vary(s) for s in args.vary]
    names = [r.name for r in ranges]
    if len(set(names)) != len(names):
        raise OptionError(f"--vary: a name is given twice ({', '.join(names)})")
    out = str(args.output)
    if not (out.endswith(".csv") or out.endswith(".parquet")):
        raise OptionError(f"-o: expected a .csv or .parquet file, found {out!r}")
    if out.endswith(".parquet"):
        require_pyarrow()
    if args.plot:
        if len(ranges) < 2:
            raise OptionError("--plot: needs at least two --vary parameters")
        if args.metric not in SUMMARY_KEYS[1:]:
            raise OptionError(f"--metric: expected one of {', '.join(SUMMARY_KEYS[1:])}, "
                              f"found {args.metric!r}")
        require_pyplot()
    if args.batch_size < 1:
        raise OptionError(f"--batch-size: expected >= 1, found {args.batch_size}")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise OptionError(f"--chunk-size: expected >= 1, found {args.chunk_size}")
    cluster = cluster_from_args(args)
    values = latin_hypercube(ranges, args.random, args.seed) if args.random is not None \
        else LazyGrid(ranges)
    n = len(values) if isinstance(values, LazyGrid) else len(values[names[0]])
    keep = [names[0], names[1], args.metric, "end_state"] if args.plot else []
    check_size(n, 8 * len(keep) + (44 if keep else 0), "--plot")  # before any work
    track, train, params = build_inputs(args)
    if "cars" in names:
        r = ranges[names.index("cars")]
        lo, hi = sorted((round(r.start), round(r.stop)))
        if lo < 1 or hi > len(train.cars):
            raise OptionError(f"--vary cars: expected 1..{len(train.cars)} (raise --cars)")
    if cluster is None:
        runtime.init(args.arch)
    chunk = args.chunk_size or (args.batch_size if cluster is None else
                                default_chunk(args.threads))
    import contextlib

    # the cluster starts (and fails) before the bar; it stops when the sweep ends or fails
    with cluster if cluster is not None else contextlib.nullcontext(), \
            _chunk_bar(n, chunk) as progress:
        counts, table = write_sweep(out, track, train, params, values, chunk, cluster,
                                    progress, keep)
    if args.plot:
        _sweep_plot(args, ranges, names, table, n)
    print(f"{n} variants -> {out}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0


class _chunk_bar:
    """A progress bar over chunks (tqdm, stderr) showing variants/s; ``progress(frac)``."""

    def __init__(self, n: int, chunk: int) -> None:
        self.n, self.chunk = n, chunk

    def __enter__(self):
        import time

        from tqdm import tqdm

        self.bar = tqdm(total=-(-self.n // self.chunk), unit="chunk", desc="sweep",
                        leave=False)
        t0 = time.perf_counter()

        def progress(frac: float) -> None:
            done = frac * self.n
            chunks = self.bar.total if frac >= 1.0 else int(done // self.chunk)
            if chunks > self.bar.n:
                self.bar.set_postfix_str(
                    f"{done / max(time.perf_counter() - t0, 1e-9):.0f} variants/s",
                    refresh=False)
                self.bar.update(chunks - self.bar.n)

        return progress

    def __exit__(self, *exc) -> None:
        self.bar.close()


def _sweep_plot(args, ranges, names, table, n) -> None:
    shape = None if args.random is not None else (ranges[0].count, ranges[1].count)
    if shape is not None and len(ranges) > 2:
        # more than two varied parameters: plot the slice where the others are at their
        # start, every (product of the other counts)-th row of the grid
        step = n // (ranges[0].count * ranges[1].count)
        table = {k: v[::step] for k, v in table.items()}
    plot_heatmap(args.plot, table, names[0], names[1], args.metric, shape)
