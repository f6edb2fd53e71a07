"""Candidates evaluated per second by the optimizer: build + full ride + objective.

Populations of the bundled ``default`` track (5-car train, dt 1 ms, the whole circuit from the
station) whose camelback crest (key point 31 up or down by up to 0.5 m, its out-aux point along
x by up to 0.3 m) and key point 35 (up or down by up to 0.5 m) are perturbed as
``tcoaster optimize`` would (``move-key`` / ``move-aux`` free variables, random offsets),
evaluated three ways in the same run. The ranges keep every candidate feasible, so every one is
ridden: the optimizer does not ride a candidate that fails the screening (a segment ``roll`` on
this circuit breaks the closing frame beyond 0.5 deg, a 1 m move of these short segments their
curvature limit), and a population of those would measure the screening instead. The
``rides`` column says how many were ridden.

* **batched** -- :func:`tcoaster.optimize.search.evaluate`: one ``build_table`` of the whole
  population and one ``simulate`` (chunked to the 2 GiB bound), screening and objective in
  NumPy, as each CMA-ES generation does;
* **one call per candidate** -- the same candidates, one ``build_table`` + ``simulate`` each;
* **NumPy twins** -- ``build_table_numpy`` + ``simulate_numpy`` for the batch.

The slow baselines run on the first ``--baseline`` candidates only; every rate is per candidate,
so they compare. Kernel compilation is excluded (one warm-up evaluation first). Prints where the
batched time goes (candidates, geometry, screening, physics, objective).

    python benchmarks/optimize.py [--populations 16 256 4096] [--baseline 16] [--generations 1]
"""
from __future__ import annotations

import argparse
import dataclasses
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from tcoaster import build_table, runtime, simulate
from tcoaster.geometry.reference import build_table_numpy
from tcoaster.optimize.search import Timing, candidate, chunk_size, evaluate, offsets_of
from tcoaster.optimize.spec import load_spec
from tcoaster.physics.reference.numpy_twin import simulate_numpy

SPEC = """
track = "default"
population = 16
generations = 1
[simulate]
dt = 0.001
[[free]]
op = "move-key"
index = 31
axis = "y"
range = [-0.5, 0.5]
[[free]]
op = "move-aux"
index = 31
side = "out"
axis = "x"
range = [-0.3, 0.3]
[[free]]
op = "move-key"
index = 35
axis = "y"
range = [-0.5, 0.5]
[[goal]]
quantity = "min_g_vert"
target = 0.0
[[goal]]
quantity = "max_abs_g_lat"
max = 1.0
"""


def make_spec():
    folder = Path(tempfile.mkdtemp(prefix="tcoaster-bench-"))
    path = folder / "bench.toml"
    path.write_text(SPEC)
    return load_spec(path)


def population(spec, n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [offsets_of(spec, rng.uniform(0.0, 1.0, len(spec.free))) for _ in range(n)]


def batched(spec, offsets) -> tuple[float, Timing, int]:
    """Seconds, where they went, and how many candidates were ridden."""
    timing = Timing()
    t0 = time.perf_counter()
    evals = evaluate(spec, offsets, None, timing)
    return time.perf_counter() - t0, timing, sum(e.end_state is not None for e in evals)


def one_by_one(spec, offsets) -> float:
    t0 = time.perf_counter()
    for off in offsets:
        track = candidate(spec, off)
        table = build_table(track, ds=spec.params.ds)
        res = simulate(table, spec.train, spec.params)
        float(res.min_g_vert[0])
    return time.perf_counter() - t0


def numpy_twins(spec, offsets) -> float:
    t0 = time.perf_counter()
    tracks = [candidate(spec, off) for off in offsets]
    table = build_table_numpy(tracks, ds=spec.params.ds)
    res = simulate_numpy(table, spec.train, spec.params)
    float(res.min_g_vert[0])
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--populations", type=int, nargs="+", default=[16, 256, 4096])
    ap.add_argument("--baseline", type=int, default=16,
                    help="candidates the slow baselines run (rates are per candidate)")
    ap.add_argument("--generations", type=int, default=1,
                    help="evaluate each population this many times with fresh candidates, as "
                         "successive CMA-ES generations (the first pays the process's first "
                         "touch of its large arrays; later ones are the steady state)")
    ap.add_argument("--arch", default="cpu")
    args = ap.parse_args()
    arch = runtime.init(args.arch)
    spec = make_spec()
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}, "
          f"python {platform.python_version()}, taichi arch {arch}")
    batched(spec, population(spec, 2, seed=99))  # compile (or load the offline cache) once
    n_base = args.baseline
    base = population(spec, n_base, seed=1)
    t_one = one_by_one(spec, base)
    t_np = numpy_twins(spec, base)
    print(f"baselines on {n_base} candidates: one call each {n_base / t_one:.2f} cand/s, "
          f"NumPy twins {n_base / t_np:.2f} cand/s")
    print(f"{'population':>10} {'chunk':>6} {'rides':>6} {'seconds':>8} {'cand/s':>8} "
          f"{'x one-by-one':>12} {'x numpy':>8}   where the time goes (s): candidates geometry "
          "screening physics objective")
    for n in args.populations:
        for generation in range(args.generations):
            offs = population(spec, n, seed=2 + generation)
            # a generation of n candidates is one batch (chunked only by the memory bound)
            seconds, timing, rides = batched(dataclasses.replace(spec, population=n), offs)
            rate = n / seconds
            label = f"{n}" if args.generations == 1 else f"{n} g{generation + 1}"
            print(f"{label:>10} {chunk_size(dataclasses.replace(spec, population=n)):>6} "
                  f"{rides:>6} {seconds:>8.2f} {rate:>8.1f} "
                  f"{rate / (n_base / t_one):>12.1f} {rate / (n_base / t_np):>8.1f}   "
                  f"{timing.candidates:.2f} {timing.geometry:.2f} {timing.screening:.2f} "
                  f"{timing.physics:.2f} {timing.objective:.2f}", flush=True)


if __name__ == "__main__":
    main()
