"""``tcoaster autobank`` and ``tcoaster optimize`` (``docs/optimize.md``, ``docs/cli.md``).

Both read their inputs, call :mod:`tcoaster.optimize` and print; the output track is written
once, atomically, so nothing is written when an input is bad.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Callable

from ..errors import OptionError
from .common import EXIT_FINDINGS, EXIT_OK, print_json

EXIT_INTERRUPTED = 130
from .physics import add_cluster_options, add_simulate_options, build_inputs, cluster_from_args


def _segment_range(text: str) -> tuple[int, int]:
    """``A:B`` (inclusive, 0-based) for ``--segments``."""
    head, sep, tail = text.partition(":")
    try:
        if not sep:
            raise ValueError
        return int(head), int(tail)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected A:B (two segment indices), found {text!r}") \
            from None


def refuse_overwriting_input(source: str, output: str, option: str = "-o") -> None:
    """An output that is the input file itself is refused (the input would be lost)."""
    try:
        same = os.path.exists(source) and os.path.exists(output) and \
            os.path.samefile(source, output)
    except OSError:
        same = False
    if same:
        raise OptionError(f"{option}: {output!r} is the input track; write to another file")


def cmd_autobank(args) -> int:
    """``tcoaster autobank TRACK -o OUT``: bank the key points, write the track."""
    from .. import runtime
    from ..optimize.autobank import autobank
    from ..track.coaster import write_track

    track, train, params = build_inputs(args)
    refuse_overwriting_input(args.track, args.output)
    if args.max_iterations < 1:
        raise OptionError(f"--max-iterations: expected >= 1, found {args.max_iterations}")
    runtime.init(args.arch)
    result = autobank(track, train, params, segments=args.segments,
                      include_inversions=args.include_inversions,
                      max_iterations=args.max_iterations)
    write_track(result.track, args.output)
    if args.json:
        print_json({"output": str(args.output), **result.as_dict()})
        return EXIT_OK
    state = "converged" if result.converged else "not converged"
    print(f"{track.name}: autobank over {len(result.keys)} key points, {result.iterations} "
          f"iteration{'s' if result.iterations != 1 else ''} ({state})")
    print(f"  max |lateral g| at the heartline over the range: {result.before_max_lat:.3f} -> "
          f"{result.after_max_lat:.3f}")
    print(f"  ride: {result.before['end_state']} -> {result.after['end_state']}, whole-ride "
          f"max |lateral g| {result.before['max_abs_g_lat']:.3f} -> "
          f"{result.after['max_abs_g_lat']:.3f}")
    print(f"wrote {args.output}")
    return EXIT_OK


def cmd_optimize(args) -> int:
    """``tcoaster optimize SPEC.toml -o OUT``: CMA-ES over the spec's free variables."""
    from .. import runtime
    from ..optimize import plots
    from ..optimize.search import optimize
    from ..optimize.spec import load_spec
    from ..track.coaster import write_track

    spec = load_spec(args.spec)
    for option in ("log", "plot", "report"):
        value = getattr(args, option)
        if value is not None:
            refuse_overwriting_input(spec.path, value, f"--{option}")
    refuse_overwriting_input(spec.path, args.output)
    if args.plot or args.report:
        plots._pyplot()  # fail before the search if matplotlib is missing
    cluster = cluster_from_args(args)  # --ray: checked (and Ray's presence) before the search
    runtime.init(args.arch)
    result = optimize(spec, progress=not args.json and not args.quiet, cluster=cluster)
    if result.track is None:
        print(f"tcoaster: no feasible candidate found in {result.evaluations} evaluations "
              "(every one failed the design checks or ended differently); nothing written",
              file=sys.stderr)
        return EXIT_FINDINGS
    write_track(result.track, args.output)
    if args.log:
        plots.write_log(args.log, result.log)
    if args.plot:
        plots.plot_convergence(args.plot, result.log)
    if args.report:
        plots.plot_before_after(args.report, spec.track, result.track, spec.train, spec.params)
    if args.json:
        print_json({"output": str(args.output), **result.as_dict()})
    elif not args.quiet:
        _print_result(spec, result, args.output)
    return EXIT_INTERRUPTED if result.interrupted else EXIT_OK


def _print_result(spec, result, output) -> None:
    stop = " (interrupted: best so far)" if result.interrupted else ""
    print(f"{spec.track.name}: {result.generations} generations x {spec.population} = "
          f"{result.evaluations} evaluations in {result.seconds:.1f} s "
          f"({result.candidates_per_second:.0f} candidates/s){stop}")
    print(f"  objective {result.start_objective:.6g} -> {result.objective:.6g}")
    for goal in result.goals:
        want = (f"target {goal['target']:g}" if goal["target"] is not None else
                " ".join(f"{k} {goal[k]:g}" for k in ("min", "max") if goal[k] is not None))
        start = "n/a" if goal["start"] is None else f"{goal['start']:.4g}"
        final = "n/a" if goal["final"] is None else f"{goal['final']:.4g}"
        print(f"  {goal['name']:<28} {start} -> {final}  ({want})")
    print(f"wrote {output}")


def register(sub, add_arch: Callable[[argparse.ArgumentParser], None]) -> None:
    """Add ``autobank`` and ``optimize`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "autobank", help="roll the track so riders feel no lateral force (heartline)",
        description="Set the roll at the key points of the track segments (or of --segments "
                    "A:B) so that the lateral g at the heartline is as close to 0 as the "
                    "geometry allows, for the ride the simulate options give: simulate -> "
                    "roll -> simulate until the rolls and speeds settle. Inverted key points "
                    "keep their roll unless --include-inversions. Writes the track with "
                    "rollInterpolation smooth.")
    add_simulate_options(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="the banked .coaster file to write")
    p.add_argument("--segments", type=_segment_range, default=None, metavar="A:B",
                   help="inclusive segment range whose inner key points are rolled (default: "
                        "every key point of a 'track' segment)")
    p.add_argument("--include-inversions", action="store_true",
                   help="also roll key points where the track is inverted (|roll| > 90 deg)")
    p.add_argument("--max-iterations", type=int, default=20, metavar="N",
                   help="most simulate -> roll rounds (default 20)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_arch(p)
    p.set_defaults(func=cmd_autobank)

    p = sub.add_parser(
        "optimize", help="shape a track with CMA-ES (SPEC.toml: free variables and goals)",
        description="CMA-ES (pycma) over the free variables of SPEC.toml (key points, aux "
                    "points, rolls), each generation evaluated as one batch: one build_table "
                    "of all candidates, one simulate. Infeasible candidates (failing the "
                    "validate checks, or ending differently) are penalised; the written track "
                    "passes tcoaster validate. Exit 1 when no feasible candidate was found, "
                    "130 after Ctrl-C (the best so far is still written). See docs/optimize.md.")
    p.add_argument("spec", metavar="SPEC.toml")
    p.add_argument("-o", "--output", required=True, metavar="OUT.coaster",
                   help="the best track (written atomically)")
    p.add_argument("--log", default=None, metavar="gens.csv",
                   help="per generation: generation, best, median, sigma, evaluations, seconds, "
                        "feasible")
    p.add_argument("--plot", default=None, metavar="conv.png", help="objective per generation")
    p.add_argument("--report", default=None, metavar="before_after.png",
                   help="vertical and lateral g against arc length, start vs result")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    add_cluster_options(p, None)
    add_arch(p)
    p.set_defaults(func=cmd_optimize)
