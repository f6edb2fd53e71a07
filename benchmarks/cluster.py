"""Sweep throughput in this process and on local Ray workers (docs/cluster.md, BENCHMARKS.md).

    python benchmarks/cluster.py                      # 1e5 variants of `default`, 20 s rides
    python benchmarks/cluster.py --variants 20000 --rounds 2 --scan 250,1000,5000

Three ways run the same grid (car mass x rolling) of the bundled ``default`` track:

* ``in-process``: :func:`tcoaster.physics.sweep.iter_sweep` with Taichi's default threads, one
  chunk of ``--batch`` variants per simulate call (the CLI's local path);
* ``ray 1x2``: one Ray worker with 2 Taichi threads;
* ``ray 2x1``: two Ray workers with 1 thread each.

``--rounds R`` repeats the three, interleaved (in-process, 1x2, 2x1, in-process, ...), so that
a machine whose speed drifts affects each layout alike; each Ray row's ``vs_in_process`` is
against the in-process run of its own round.

Each Ray layout first runs one warm-up chunk per worker (Taichi initialized, kernels loaded
from the offline cache or compiled; not timed). The timed figures are variants/s over the
whole sweep and the per-chunk overhead ``(wall * workers - busy) / chunks`` (serialization,
transfer, scheduling and idle tails; ``busy`` is the time inside the chunk function on the
workers). ``--scan`` repeats the Ray runs on ``--scan-variants`` variants for several chunk
sizes, and the script prints the chunk size where the overhead falls under 5 % of a chunk's
compute time, ``overhead / (0.05 * seconds per variant)``. The rows are compared with the
in-process ones (bit-identical, or the script fails). Results go to stdout as one JSON object
per line.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def _inputs(n: int, duration: float):
    from tcoaster.physics.simulation import SimParams, Train
    from tcoaster.physics.sweep import LazyGrid, Range
    from tcoaster.resources import resolve_track
    from tcoaster.track.coaster import read_track

    a = max(1, int(round(math.sqrt(n / 2.5))))
    b = max(1, n // a)
    grid = LazyGrid([Range("car-mass", 300.0, 900.0, a), Range("rolling", 0.005, 0.04, b)])
    return read_track(resolve_track("default")), Train(), SimParams(duration=duration), grid


def _digest(parts) -> str:
    import hashlib

    h = hashlib.sha256()
    for key in sorted(parts[0]):
        h.update(np.ascontiguousarray(np.concatenate([p[key] for p in parts])).tobytes())
    return h.hexdigest()[:16]


def run_local(inputs, batch: int) -> dict:
    from tcoaster import runtime
    from tcoaster.physics.sweep import iter_sweep

    runtime.init("cpu")
    track, train, params, grid = inputs
    list(iter_sweep(track, train, params, grid.chunk(0, min(len(grid), 64)), batch))  # warm
    t0 = time.perf_counter()
    parts = list(iter_sweep(track, train, params, grid, batch))
    wall = time.perf_counter() - t0
    return {"layout": "in-process", "variants": len(grid), "chunk": batch, "wall_s": wall,
            "variants_per_s": len(grid) / wall, "digest": _digest(parts)}


def run_ray(inputs, workers: int, threads: int, chunk: int) -> dict:
    from tcoaster.physics.cluster import Cluster
    from tcoaster.physics.sweep import iter_sweep

    track, train, params, grid = inputs
    with Cluster(workers=workers, threads=threads) as c:
        warm = grid.chunk(0, min(len(grid), 64 * workers))
        list(iter_sweep(track, train, params, warm, max(1, len(warm["car-mass"]) // workers),
                        c))
        c.stats.__init__()
        t0 = time.perf_counter()
        parts = list(iter_sweep(track, train, params, grid, chunk, c))
        wall = time.perf_counter() - t0
        st = c.stats
    per_variant = st.busy_s / len(grid)
    overhead = st.overhead_per_chunk_s()
    return {"layout": f"ray {workers}x{threads}", "variants": len(grid), "chunk": chunk,
            "chunks": st.chunks, "wall_s": wall, "variants_per_s": len(grid) / wall,
            "busy_s": st.busy_s, "overhead_per_chunk_s": overhead,
            "overhead_fraction": overhead / (per_variant * chunk) if per_variant else 0.0,
            "chunk_for_5pct": math.ceil(overhead / (0.05 * per_variant)) if per_variant else 0,
            "digest": _digest(parts)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=100_000)
    ap.add_argument("--duration", type=float, default=20.0, help="ride seconds (default 20)")
    ap.add_argument("--chunk", type=int, default=5000, help="Ray chunk of the full runs")
    ap.add_argument("--batch", type=int, default=100_000, help="in-process simulate batch")
    ap.add_argument("--scan", default="", help="comma-separated chunk sizes to scan")
    ap.add_argument("--scan-variants", type=int, default=20_000)
    ap.add_argument("--layouts", default="1x2,2x1")
    ap.add_argument("--rounds", type=int, default=1, help="interleaved rounds of the full runs")
    args = ap.parse_args(argv)
    import ray

    ray.init(num_cpus=len(os.sched_getaffinity(0)), object_store_memory=200 * 2**20,
             include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    layouts = [tuple(int(x) for x in s.split("x")) for s in args.layouts.split(",")]
    bad = 0
    try:
        inputs = _inputs(args.variants, args.duration)
        for rnd in range(args.rounds):   # interleaved: in-process, each layout, again ...
            ref = run_local(inputs, args.batch)
            ref["round"] = rnd
            print(json.dumps(ref), flush=True)
            for w, t in layouts:
                row = run_ray(inputs, w, t, args.chunk)
                row["vs_in_process"] = row["variants_per_s"] / ref["variants_per_s"]
                row["round"] = rnd
                bad += row["digest"] != ref["digest"]
                print(json.dumps(row), flush=True)
        if args.scan:
            small = _inputs(args.scan_variants, args.duration)
            sref = run_local(small, args.batch)
            print(json.dumps(sref), flush=True)
            for chunk in (int(c) for c in args.scan.split(",")):
                for w, t in layouts:
                    row = run_ray(small, w, t, chunk)
                    row["vs_in_process"] = row["variants_per_s"] / sref["variants_per_s"]
                    bad += row["digest"] != sref["digest"]
                    print(json.dumps(row), flush=True)
    finally:
        ray.shutdown()
    if bad:
        print(f"{bad} runs differ from the in-process rows", file=sys.stderr)
    return int(bad)


if __name__ == "__main__":
    sys.exit(main())
