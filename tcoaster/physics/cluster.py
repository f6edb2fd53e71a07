"""Chunks of work on Ray actors that keep Taichi warm (``docs/cluster.md``).

A :class:`Cluster` connects to Ray (or starts a local instance), starts ``workers`` actors that
each initialize Taichi once with ``threads`` CPU threads (or one GPU) and keep their compiled
kernels for every later chunk, and :meth:`Cluster.map` runs a module-level function over
chunks of work on them, yielding the results **in chunk order** whatever order they finish in.
At most ``inflight`` chunks per worker are submitted and not yet yielded, so the driver holds a
bounded number of chunk results.

Fault tolerance is Ray's own: each actor is created with ``max_restarts`` and
``max_task_retries``, so a worker process that dies mid-chunk is restarted (a new process,
Taichi initialized again) and its unfinished chunks are run again; a chunk's function that
raises is not retried and becomes a one-line :class:`ClusterError` naming the worker, the chunk
and the error's own line.

Ray is an optional dependency (``pip install "tcoaster[ray]"``); this module imports it only
when a cluster is started.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Sequence

from ..errors import OptionError, TcoasterError

#: How to install Ray, for the one-line message when it is missing.
INSTALL_HINT = 'pip install "tcoaster[ray]"'
#: Object store of a Ray instance the cluster starts itself (bytes).
LOCAL_OBJECT_STORE_BYTES = 200 * 2**20
#: Seconds to wait for the workers to start (Taichi initialized) before giving up.
START_TIMEOUT_S = 300.0
#: Seconds the workers get to write their compiled kernels to Taichi's offline cache on stop.
CLOSE_TIMEOUT_S = 20.0


class ClusterError(TcoasterError):
    """A cluster that cannot be reached or a worker that failed (one line)."""


def require_ray():
    """Import Ray, or ``OptionError`` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise OptionError(f"--ray: Ray is not installed ({INSTALL_HINT})") from None
    return ray


def _error_line(err: BaseException) -> str:
    """The error's own line: ``Type: message`` of the original exception, first line."""
    cause = getattr(err, "cause", None)
    if isinstance(cause, BaseException) and cause is not err:
        return _error_line(cause)
    text = str(err).strip()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    # a Ray error's text ends with the original "Type: message" line after its traceback
    for ln in reversed(lines):
        if "Error:" in ln or "Exception:" in ln:
            return ln
    msg = lines[0] if lines else ""
    return f"{type(err).__name__}: {msg}" if msg else type(err).__name__


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """A ``HOST:PORT`` or ``ray://HOST:PORT`` address must accept a TCP connection (Ray itself
    retries an unreachable head for minutes, logging on stderr); ``ClusterError`` if not."""
    import socket

    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto" and other forms: Ray finds the cluster and reports itself
    try:
        socket.create_connection((host.strip("[]") or "127.0.0.1", int(port)),
                                 timeout=timeout).close()
    except OSError as err:
        raise ClusterError(f"--ray {address}: cannot connect "
                           f"({err.strerror or type(err).__name__})") from None


class TaichiWorker:
    """A Ray actor's state: Taichi initialized once on ``arch`` with ``threads`` threads."""

    def __init__(self, arch: str, threads: int) -> None:
        os.environ["TI_CPU_MAX_NUM_THREADS"] = str(int(threads))
        # several workers share a node's cores: pinning would stack them on the first CPUs
        os.environ["TCOASTER_PIN_THREADS"] = "0"
        from .. import runtime

        self.arch = runtime.init(arch, quiet=True)

    def ready(self) -> tuple[int, str]:
        """(process id, the arch Taichi runs on)."""
        return os.getpid(), self.arch

    def close(self) -> None:
        """Finish Taichi, which writes the kernels compiled here to the offline cache (a
        killed process never would, and the next worker would compile them again)."""
        import taichi as ti

        ti.reset()

    def run(self, fn: Callable, *args) -> tuple[Any, float]:
        """``fn(*args)`` and the seconds it took in this worker."""
        t0 = time.perf_counter()
        out = fn(*args)
        return out, time.perf_counter() - t0


@dataclass
class ClusterStats:
    """Totals of the chunks :meth:`Cluster.map` ran: ``busy_s`` is the time spent inside the
    chunk functions on the workers, ``wall_s`` the driver's time from the first submission to
    the last result."""

    chunks: int = 0
    busy_s: float = 0.0
    wall_s: float = 0.0
    workers: int = 0

    def overhead_per_chunk_s(self) -> float:
        """Worker time not spent computing, per chunk: ``(wall * workers - busy) / chunks``
        (serialization, transfer, scheduling, idle tails)."""
        if self.chunks == 0:
            return 0.0
        return max(0.0, self.wall_s * self.workers - self.busy_s) / self.chunks


@dataclass
class Cluster:
    """Where chunks run: a Ray cluster and the Taichi worker actors on it.

    Parameters
    ----------
    address : str or None
        None starts a local Ray instance on this machine; ``"auto"`` joins a running cluster
        (``ray.init("auto")``); ``"ray://HOST:PORT"`` joins a remote one (Ray Client); any
        other value is passed to ``ray.init`` as is. When Ray is already initialized in this
        process, that instance is used and left running.
    workers : int or None
        Actors to start (default: the cluster's CPUs divided by ``threads``, or its GPUs with
        ``arch="gpu"``).
    threads : int
        Taichi CPU threads per worker (the CPUs each actor reserves).
    arch : str
        Taichi arch of the workers (``"gpu"`` reserves one GPU per worker).
    num_cpus : int or None
        CPUs of a local instance the cluster starts (default: this machine's, at least
        ``workers * threads``).
    object_store_memory : int
        Object store of a local instance the cluster starts (bytes).
    inflight : int
        Chunks per worker submitted ahead (bounds the driver's memory, see :meth:`map`).
    max_retries : int
        Restarts of a dead worker, and re-runs of each of its unfinished chunks.

    Use it as a context manager (``with Cluster() as c: ...``); the API functions that take a
    ``cluster`` enter a cluster that is not started yet themselves and stop it afterwards.
    """

    address: str | None = None
    workers: int | None = None
    threads: int = 1
    arch: str = "cpu"
    num_cpus: int | None = None
    object_store_memory: int = LOCAL_OBJECT_STORE_BYTES
    inflight: int = 2
    max_retries: int = 3
    actors: list = field(default_factory=list, init=False, repr=False)
    pids: list = field(default_factory=list, init=False, repr=False)
    stats: ClusterStats = field(default_factory=ClusterStats, init=False, repr=False)
    _owns_ray: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise OptionError(f"--workers: expected >= 1, found {self.workers}")
        if self.threads < 1:
            raise OptionError(f"--threads: expected >= 1, found {self.threads}")
        if self.inflight < 1:
            raise OptionError(f"inflight: expected >= 1, found {self.inflight}")

    @property
    def started(self) -> bool:
        return bool(self.actors)

    # -- life cycle ------------------------------------------------------------------------
    def __enter__(self) -> "Cluster":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop(graceful=exc[0] is None)

    def start(self) -> None:
        """Connect to (or start) Ray and start the workers; ``ClusterError`` on failure."""
        if self.started:
            return
        ray = require_ray()
        try:
            self._connect(ray)
            self._start_workers(ray)
        except BaseException:
            self.stop(graceful=False)
            raise

    def _connect(self, ray) -> None:
        if self.address is not None:
            _check_reachable(self.address)
        if ray.is_initialized():
            return
        kw = dict(include_dashboard=False, log_to_driver=False, logging_level="ERROR",
                  configure_logging=True)
        where = "a local Ray instance" if self.address is None else f"--ray {self.address}"
        try:
            if self.address is None:
                need = (self.workers or 1) * self.threads if self.arch == "cpu" else 1
                cpus = self.num_cpus or max(len(os.sched_getaffinity(0)), need)
                ray.init(num_cpus=cpus, object_store_memory=self.object_store_memory, **kw)
            else:
                kw.pop("include_dashboard")
                ray.init(address=self.address, **kw)
        except Exception as err:  # noqa: BLE001  (Ray raises many kinds here)
            raise ClusterError(f"{where}: cannot connect ({_error_line(err)})") from None
        self._owns_ray = True

    def _start_workers(self, ray) -> None:
        res = ray.cluster_resources()
        gpu = self.arch != "cpu"
        have = int(res.get("GPU", 0)) if gpu else int(res.get("CPU", 0)) // self.threads
        n = self.workers if self.workers is not None else max(1, have)
        if n > have:
            what = f"{int(res.get('GPU', 0))} GPUs" if gpu else f"{int(res.get('CPU', 0))} CPUs"
            raise OptionError(f"--workers: {n} workers x {1 if gpu else self.threads} "
                              f"{'GPU' if gpu else 'threads'} need more than the cluster's "
                              f"{what}")
        actor = ray.remote(TaichiWorker).options(
            num_cpus=self.threads, num_gpus=1 if gpu else 0, max_restarts=self.max_retries,
            max_task_retries=self.max_retries, max_concurrency=1)
        self.actors = [actor.remote(self.arch, self.threads) for _ in range(n)]
        refs = [a.ready.remote() for a in self.actors]
        self.pids = [None] * n
        for w, ref in enumerate(refs):
            try:
                self.pids[w] = ray.get(ref, timeout=START_TIMEOUT_S)[0]
            except ray.exceptions.GetTimeoutError:
                raise ClusterError(f"worker {w}: did not start in {START_TIMEOUT_S:.0f} s "
                                   "(not enough free CPUs/GPUs on the cluster?)") from None
            except Exception as err:  # noqa: BLE001
                raise ClusterError(f"worker {w}: failed to start ({_error_line(err)}; is "
                                   "tcoaster installed on every node?)") from None

    def stop(self, graceful: bool = True) -> None:
        """Kill the workers, and shut Ray down when this cluster started it.

        ``graceful`` first lets idle workers write their compiled kernels to Taichi's offline
        cache (up to :data:`CLOSE_TIMEOUT_S`); after an error or Ctrl-C they are killed at
        once.
        """
        try:
            import ray
        except ImportError:
            return
        closing = []
        for a in self.actors if graceful else ():
            try:
                closing.append(a.close.remote())
            except Exception:  # noqa: BLE001  (already gone)
                pass
        if closing:
            try:
                ray.wait(closing, num_returns=len(closing), timeout=CLOSE_TIMEOUT_S)
            except Exception:  # noqa: BLE001
                pass
        for a in self.actors:
            try:
                ray.kill(a, no_restart=True)
            except Exception:  # noqa: BLE001  (already gone)
                pass
        self.actors = []
        if self._owns_ray and ray.is_initialized():
            ray.shutdown()
        self._owns_ray = False

    # -- running chunks --------------------------------------------------------------------
    def map(self, fn: Callable, chunks: Iterable[tuple], shared: Sequence = (),
            labels: Callable[[int], str] | None = None) -> Iterator[Any]:
        """Run ``fn(*shared, *chunk)`` on the workers for every chunk; yield in chunk order.

        ``fn`` must be importable by name on the workers (a module-level function of an
        installed package). ``shared`` values are put in the object store once and passed to
        every chunk. At most ``inflight * workers`` chunks are submitted and not yet yielded,
        so the driver holds at most that many chunk results (and reads ``chunks`` lazily).
        Each chunk goes to the worker with the fewest chunks outstanding. ``labels(i)``
        describes chunk ``i`` in error messages (e.g. ``"variants 0-999"``).
        """
        ray = require_ray()
        if not self.started:
            raise ClusterError("the cluster is not started (use it as a context manager)")
        refs = [ray.put(s) for s in shared]
        window = self.inflight * len(self.actors)
        pending: dict[int, tuple[Any, int]] = {}  # chunk -> (ref, worker)
        load = [0] * len(self.actors)
        source = iter(chunks)
        submitted, done_source, next_out = 0, False, 0
        t0 = time.perf_counter()
        self.stats.workers = len(self.actors)
        try:
            while True:
                while not done_source and submitted - next_out < window:
                    try:
                        chunk = next(source)
                    except StopIteration:
                        done_source = True
                        break
                    w = min(range(len(load)), key=load.__getitem__)
                    pending[submitted] = (self.actors[w].run.remote(fn, *refs, *chunk), w)
                    load[w] += 1
                    submitted += 1
                if next_out == submitted:
                    break
                ref, w = pending.pop(next_out)
                out, busy = self._get(ray, ref, w, next_out, labels)
                load[w] -= 1
                self.stats.chunks += 1
                self.stats.busy_s += busy
                next_out += 1
                yield out
        finally:
            for ref, _ in pending.values():
                try:
                    ray.cancel(ref, force=False)
                except Exception:  # noqa: BLE001
                    pass
            self.stats.wall_s += time.perf_counter() - t0

    def _get(self, ray, ref, w: int, i: int, labels) -> tuple[Any, float]:
        what = f"chunk {i}" + (f" ({labels(i)})" if labels is not None else "")
        try:
            return ray.get(ref)
        except ray.exceptions.RayTaskError as err:
            raise ClusterError(f"worker {w}, {what}: {_error_line(err)}") from None
        except ray.exceptions.RayActorError as err:
            raise ClusterError(f"worker {w}, {what}: the worker died more than "
                               f"{self.max_retries} times ({_error_line(err)})") from None


def as_cluster(cluster) -> Cluster | None:
    """``cluster`` as a :class:`Cluster`: None stays None, ``True`` is a local instance, a
    string is an address."""
    if cluster is None or cluster is False:
        return None
    if isinstance(cluster, Cluster):
        return cluster
    if cluster is True:
        return Cluster()
    if isinstance(cluster, str):
        return Cluster(address=cluster)
    raise OptionError(f"cluster: expected a Cluster, an address or True, found {cluster!r}")


class using:
    """``with using(cluster) as c``: enter ``cluster`` unless it is already started (then it
    is left running for its owner)."""

    def __init__(self, cluster: Cluster) -> None:
        self.cluster = cluster
        self.owner = not cluster.started

    def __enter__(self) -> Cluster:
        if self.owner:
            self.cluster.start()
        return self.cluster

    def __exit__(self, *exc) -> None:
        if self.owner:
            self.cluster.stop(graceful=exc[0] is None)


__all__ = ["Cluster", "ClusterError", "ClusterStats", "INSTALL_HINT", "TaichiWorker",
           "as_cluster", "require_ray", "using"]
