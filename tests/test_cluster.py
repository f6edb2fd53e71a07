"""Sweeps and optimize populations on Ray (``docs/cluster.md``), on one local Ray instance.

The module starts Ray once (``ray_cluster``) and stops it at the end; no Ray process is left.
The workers run as many Taichi threads as this process, so they share its offline-cache
entries: the reference sweep runs first in a subprocess, which writes the kernels it
compiled to the cache when it exits, and the workers load them instead of compiling.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import cli

import ray  # noqa: E402  (the [test] extra installs Ray)
from ray import cloudpickle  # noqa: E402

from tcoaster.physics.cluster import Cluster, ClusterError  # noqa: E402

THREADS = os.cpu_count() or 1
SWEEP = ["default", "--vary", "car-mass=300:900:6", "--vary", "rolling=0.01:0.03:4",
         "--duration", "20"]


def _inputs():
    from tcoaster.physics.simulation import SimParams, Train
    from tcoaster.physics.sweep import LazyGrid, Range
    from tcoaster.resources import resolve_track
    from tcoaster.track.coaster import read_track

    grid = LazyGrid([Range("car-mass", 300.0, 900.0, 6), Range("rolling", 0.01, 0.03, 4)])
    return read_track(resolve_track("default")), Train(), SimParams(duration=20.0), grid


@pytest.fixture(scope="module")
def local_csv(tmp_path_factory):
    """The sweep run locally by the CLI in a subprocess (bytes of its CSV)."""
    out = tmp_path_factory.mktemp("local") / "local.csv"
    subprocess.run([sys.executable, "-m", "tcoaster.cli.main", "sweep", *SWEEP, "-o", str(out)],
                   check=True, capture_output=True, timeout=600)
    return out.read_bytes()


@pytest.fixture(scope="module")
def ray_cluster(local_csv):
    """Two workers on a local Ray instance (room for two more), stopped after the module."""
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    with Cluster(workers=2, threads=THREADS, num_cpus=4 * THREADS) as c:
        yield c
    assert not ray.is_initialized()
    time.sleep(1.0)
    left = subprocess.run(["pgrep", "-f", "raylet|gcs_server|ray::"], capture_output=True,
                          text=True).stdout.split()
    assert left == [], left


# -- without Ray, bad addresses (no cluster needed) ------------------------------------------
def test_without_ray_the_option_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)   # `import ray` raises ImportError
    out = tmp_path / "s.csv"
    assert cli(["sweep", *SWEEP, "-o", out, "--ray"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "tcoaster[ray]"' in err, err
    from test_optimize import _spec

    assert cli(["optimize", _spec(tmp_path), "-o", tmp_path / "o.coaster", "--ray"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "tcoaster[ray]"' in err, err
    assert not out.exists()


def test_unreachable_address_is_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "s.csv"
    t0 = time.perf_counter()
    assert cli(["sweep", *SWEEP, "-o", out, "--ray", "127.0.0.1:1"]) == 2
    assert cli(["sweep", *SWEEP, "-o", out, "--ray", "ray://127.0.0.1:1"]) == 2
    assert time.perf_counter() - t0 < 30.0
    err = capsys.readouterr().err.splitlines()
    assert err == ["tcoaster: error: --ray 127.0.0.1:1: cannot connect (Connection refused)",
                   "tcoaster: error: --ray ray://127.0.0.1:1: cannot connect "
                   "(Connection refused)"], err
    assert not out.exists() and os.listdir(tmp_path) == []
    assert cli(["sweep", *SWEEP, "-o", out, "--workers", "2"]) == 2   # needs --ray
    assert capsys.readouterr().err.strip() == "tcoaster: error: --workers: needs --ray"


# -- on the cluster -----------------------------------------------------------------------
def test_ray_sweep_is_byte_identical_to_the_local_run(ray_cluster, local_csv, tmp_path):
    from tcoaster.physics.sweep import write_sweep

    track, train, params, grid = _inputs()
    for chunk in (5, 24):   # five chunks over two workers; one chunk
        out = tmp_path / f"ray{chunk}.csv"
        counts, _ = write_sweep(str(out), track, train, params, grid, chunk, ray_cluster)
        assert out.read_bytes() == local_csv
        assert sum(counts.values()) == 24
    # Parquet: row groups do not depend on the chunks either
    write_sweep(str(tmp_path / "ray.parquet"), track, train, params, grid, 5, ray_cluster)
    write_sweep(str(tmp_path / "local.parquet"), track, train, params, grid, 7)
    assert (tmp_path / "ray.parquet").read_bytes() == (tmp_path / "local.parquet").read_bytes()


def test_cli_sweep_with_ray_writes_the_same_file(ray_cluster, local_csv, tmp_path, capsys):
    out = tmp_path / "cli.csv"
    assert cli(["sweep", *SWEEP, "-o", out, "--ray", "--workers", "1", "--threads",
                str(THREADS), "--chunk-size", "10"]) == 0
    assert out.read_bytes() == local_csv
    assert capsys.readouterr().out.strip() == f"24 variants -> {out}: timeout 24"
    assert ray.is_initialized() and len(ray_cluster.actors) == 2   # the fixture's untouched


def _slow_square(i: int) -> tuple[int, int]:
    time.sleep(4.0 if i == 1 else 0.2)
    return i * i, os.getpid()


def test_a_killed_worker_has_its_chunk_run_again(ray_cluster, local_csv, tmp_path):
    pids = list(ray_cluster.pids)
    results, killed = [], None
    for value, pid in ray_cluster.map(_slow_square, [(i,) for i in range(8)]):
        if killed is None:
            # chunk 0 is back; chunk 1 (4 s) is running on the other worker: kill that process
            killed = next(p for p in pids if p != pid)
            os.kill(killed, 9)
        results.append((value, pid))
    assert [v for v, _ in results] == [i * i for i in range(8)]   # each once, in order
    assert results[1][1] not in pids   # chunk 1 ran again in a new (restarted) worker
    # the restarted worker computes the same rows
    from tcoaster.physics.sweep import write_sweep

    track, train, params, grid = _inputs()
    write_sweep(str(tmp_path / "after.csv"), track, train, params, grid, 3, ray_cluster)
    assert (tmp_path / "after.csv").read_bytes() == local_csv


def test_in_flight_chunks_are_bounded(ray_cluster, tmp_path):
    """Streaming: the driver reads chunk values and holds results for at most
    ``inflight * workers`` chunks at a time, however many chunks the sweep has."""
    from tcoaster.physics.sweep import LazyGrid, write_sweep

    track, train, params, grid = _inputs()
    seen = {"made": 0, "ahead": 0}

    class CountingGrid(LazyGrid):
        def chunk(self, a, b):
            seen["made"] += 1
            return super().chunk(a, b)

    done = {"n": 0}

    def progress(frac):
        done["n"] += 1
        seen["ahead"] = max(seen["ahead"], seen["made"] - done["n"] + 1)

    counting = CountingGrid(grid.ranges)
    write_sweep(str(tmp_path / "s.csv"), track, train, params, counting, 2, ray_cluster,
                progress)
    assert seen["made"] == 12 and done["n"] == 12
    assert seen["ahead"] == ray_cluster.inflight * len(ray_cluster.actors)


def test_local_streaming_memory_is_bounded(tmp_path):
    """A streamed sweep's peak Python/NumPy memory follows the chunk, not the variant count."""
    import tracemalloc

    from tcoaster.physics.simulation import SimParams, Train
    from tcoaster.physics.sweep import TABLE_BYTES_PER_VARIANT, LazyGrid, Range, write_sweep
    from tcoaster.resources import resolve_track
    from tcoaster.track.coaster import read_track

    track = read_track(resolve_track("straight"))
    params = SimParams(duration=0.2, dt=0.01)
    grid = LazyGrid([Range("car-mass", 300.0, 900.0, 250), Range("rolling", 0.0, 0.03, 400)])
    whole = len(grid) * (TABLE_BYTES_PER_VARIANT + 16)    # 16 MB: what run_sweep holds
    write_sweep(str(tmp_path / "warm.csv"), track, Train(), params, grid.chunk(0, 10), 10)
    peaks = []
    for chunk in (500, 5000):
        tracemalloc.start()
        write_sweep(str(tmp_path / f"m{chunk}.csv"), track, Train(), params, grid, chunk)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert (tmp_path / "m500.csv").read_bytes() == (tmp_path / "m5000.csv").read_bytes()
    # a fixed part (the track's prepared tables, ~1.4 MB here) and a part per chunk variant
    assert peaks[0] < whole / 6, peaks
    assert peaks[1] - peaks[0] > 4500 * TABLE_BYTES_PER_VARIANT, peaks


def test_worker_error_is_one_line_and_writes_nothing(ray_cluster, tmp_path):
    from tcoaster.physics.sweep import write_sweep

    track, train, params, grid = _inputs()
    values = grid.chunk(0, 24)
    values["rolling"] = values["rolling"].copy()
    values["rolling"][12] = 5.0          # outside the rolling range: chunk 2 fails
    out = tmp_path / "s.csv"
    with pytest.raises(ClusterError) as err:
        write_sweep(str(out), track, train, params, values, 5, ray_cluster)
    msg = str(err.value)
    assert "\n" not in msg and ", chunk 2 (variants 10-14): " in msg and "rolling" in msg, msg
    assert msg.startswith("worker ")
    assert os.listdir(tmp_path) == []   # no output, no temporary file


def test_ctrl_c_stops_what_it_started_and_writes_nothing(ray_cluster, tmp_path):
    from tcoaster.physics.sweep import write_sweep

    track, train, params, grid = _inputs()
    own = Cluster(workers=1, threads=THREADS)     # joins the running instance

    def progress(frac):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_sweep(str(tmp_path / "s.csv"), track, train, params, grid, 5, own, progress)
    assert os.listdir(tmp_path) == [] and not own.started
    (pid,) = own.pids
    for _ in range(100):   # its worker process is gone; the fixture's two still answer
        if not os.path.exists(f"/proc/{pid}"):
            break
        time.sleep(0.1)
    assert not os.path.exists(f"/proc/{pid}")
    assert len(ray.get([a.ready.remote() for a in ray_cluster.actors])) == 2


def test_optimize_on_ray_gives_the_local_result(ray_cluster, tmp_path):
    from test_optimize import _small_spec
    from tcoaster.optimize import search

    spec = _small_spec(tmp_path, population=6, generations=2)
    local = search.optimize(spec)
    remote = search.optimize(spec, cluster=ray_cluster)
    assert remote.objective == local.objective and remote.offsets == local.offsets
    assert [r["best"] for r in remote.log] == [r["best"] for r in local.log]
    assert remote.evaluations == local.evaluations == 13
