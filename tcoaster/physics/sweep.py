"""Parameter sweeps: grids or Latin hypercubes of per-variant parameters, result tables, plots.

A sweep varies the simulate options that are per-variant parameters (``VARY_NAMES``) and runs
every combination through :func:`tcoaster.physics.simulate` in chunks of ``chunk_size``
variants, one row per variant with the varied values and every summary key. Chunks run in this
process or on Ray workers (``cluster``, :mod:`tcoaster.physics.cluster`); either way they come
back in variant order and each variant's row is the same to the bit, so the files written are
byte-identical.

Memory: a grid (:class:`LazyGrid`) makes each chunk's values from its variant indices, and
:func:`write_sweep` writes each chunk as it arrives (CSV rows appended, Parquet row groups of
:data:`ROW_GROUP_ROWS`), so a streamed sweep holds only a few chunks at a time. What a sweep
must hold for all its variants (Latin-hypercube values, :func:`run_sweep`'s whole table, the
``--plot`` columns) is checked against :data:`MAX_DRIVER_BYTES` before anything is allocated.
"""
from __future__ import annotations

import csv
import hashlib
import math
import pickle
from dataclasses import dataclass
from typing import Callable, Iterator, Sequence

import numpy as np

from ..errors import OptionError

#: --vary names (simulate option names) and the Variants field each sets.
VARY_NAMES: dict[str, str] = {
    "car-mass": "car_mass", "cars": "n_cars", "rolling": "rolling", "drag": "drag",
    "gravity": "gravity", "initial-speed": "initial_speed",
    "initial-position": "initial_position", "boost-scale": "boost_scale",
    "brake-scale": "brake_scale", "lift-scale": "lift_scale", "heartline": "heartline"}
#: Largest sweep accepted (variants); a streamed grid holds none of them at once.
MAX_VARIANTS = 1_000_000_000
#: Cap on what a sweep holds for all of its variants at once (bytes): Latin-hypercube values,
#: a whole result table (:func:`run_sweep`), the ``--plot`` columns.
MAX_DRIVER_BYTES = 2 * 2**30
#: Bytes per variant of a whole result table beyond the varied values: 13 float64 summary
#: columns and the end state as a NumPy string of 11 characters (44 bytes).
TABLE_BYTES_PER_VARIANT = 13 * 8 + 44
#: Rows per Parquet row group (independent of the chunk size, so files do not depend on it).
ROW_GROUP_ROWS = 65_536
#: Default variants per chunk sent to a Ray worker (benchmarks/cluster.py, BENCHMARKS.md).
DEFAULT_CHUNK = 5_000


def default_chunk(threads: int = 1) -> int:
    """Default chunk of a worker with ``threads`` Taichi threads: :data:`DEFAULT_CHUNK`, and
    at least 1024 per thread (Taichi's CPU backend gives each thread >= 512 iterations of a
    parallel loop, so a smaller chunk leaves threads idle)."""
    return max(DEFAULT_CHUNK, 1024 * int(threads))


def check_size(n: int, bytes_per_variant: int, what: str = "--vary") -> None:
    """Refuse a sweep of ``n`` variants that holds ``bytes_per_variant`` each for all of them
    at once, when ``n > MAX_VARIANTS`` or the total exceeds :data:`MAX_DRIVER_BYTES`
    (``OptionError``; called before anything of that size is allocated)."""
    if n > MAX_VARIANTS:
        raise OptionError(f"{what}: {n} variants, more than {MAX_VARIANTS}")
    total = n * bytes_per_variant
    if total > MAX_DRIVER_BYTES:
        raise OptionError(f"{what}: {n} variants x {bytes_per_variant} bytes held = "
                          f"{total / 2**30:.3g} GiB, more than the {MAX_DRIVER_BYTES / 2**30:g} "
                          "GiB cap (sweep fewer variants, or stream a grid to a file)")


@dataclass(frozen=True)
class Range:
    """One ``--vary NAME=START:STOP[:COUNT]`` (COUNT is required for a grid)."""

    name: str
    start: float
    stop: float
    count: int | None


def parse_vary(spec: str) -> Range:
    """Parse ``NAME=START:STOP:COUNT`` (``OptionError`` naming the problem)."""
    if "=" not in spec:
        raise OptionError(f"--vary: expected NAME=START:STOP:COUNT, found {spec!r}")
    name, _, rng = spec.partition("=")
    name = name.strip()
    if name not in VARY_NAMES:
        raise OptionError(f"--vary: unknown name {name!r} (expected one of "
                          f"{', '.join(VARY_NAMES)})")
    parts = rng.split(":")
    if len(parts) not in (2, 3):
        raise OptionError(f"--vary {name}: expected START:STOP:COUNT, found {rng!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
        count = _count(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise OptionError(f"--vary {name}: expected numbers in START:STOP:COUNT (COUNT a "
                          f"whole number), found {rng!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise OptionError(f"--vary {name}: expected finite START and STOP, found {rng!r}")
    if count is not None and count < 1:
        raise OptionError(f"--vary {name}: empty range (COUNT must be >= 1, found {count})")
    if count is not None and count > 1 and start == stop:
        raise OptionError(f"--vary {name}: empty range (START equals STOP with COUNT {count})")
    return Range(name, start, stop, count)


def _count(text: str) -> int:
    """COUNT of a range: a whole number, also written like ``1e6`` (``ValueError``)."""
    try:
        return int(text)
    except ValueError:
        value = float(text)
        if not (math.isfinite(value) and value.is_integer()):
            raise
        return int(value)


class LazyGrid:
    """A full grid that makes the values of variants ``[a, b)`` on demand (first range
    varying slowest, as :func:`grid`), so a streamed sweep never holds every variant.

    ``len(grid)`` is the variant count; ``grid.chunk(a, b)`` is ``{name: [b - a]}``.
    """

    def __init__(self, ranges: Sequence[Range]) -> None:
        for r in ranges:
            if r.count is None:
                raise OptionError(f"--vary {r.name}: a grid needs START:STOP:COUNT")
        n = math.prod(r.count for r in ranges)
        check_size(n, 0)
        self.names = [r.name for r in ranges]
        self.shape = tuple(r.count for r in ranges)
        self.ranges = list(ranges)
        self.n = n

    def __len__(self) -> int:
        return self.n

    def chunk(self, a: int, b: int) -> dict[str, np.ndarray]:
        """Values of variants ``a .. b-1`` (bit-identical to the same rows of :func:`grid`)."""
        idx = np.unravel_index(np.arange(a, b, dtype=np.int64), self.shape)
        out = {}
        for r, i in zip(self.ranges, idx):
            # the same numbers np.linspace gives for the whole axis
            out[r.name] = np.linspace(r.start, r.stop, r.count)[i] if r.count <= 1 << 20 \
                else _linspace_at(r, i)
        return out


def _linspace_at(r: Range, i: np.ndarray) -> np.ndarray:
    """``np.linspace(r.start, r.stop, r.count)[i]`` without the whole axis (its formula)."""
    step = (r.stop - r.start) / (r.count - 1)
    out = r.start + i.astype(np.float64) * step
    return np.where(i == r.count - 1, r.stop, out)


def grid(ranges: Sequence[Range]) -> dict[str, np.ndarray]:
    """Full grid: every combination, the first range varying slowest; ``{name: [n]}``.

    The size is checked (:func:`check_size`, the values held) before anything is allocated.
    """
    lazy = LazyGrid(ranges)
    check_size(len(lazy), 8 * len(ranges))
    return lazy.chunk(0, len(lazy))


def latin_hypercube(ranges: Sequence[Range], n: int, seed: int) -> dict[str, np.ndarray]:
    """``n`` Latin-hypercube samples over the ranges (one point per stratum of each axis)."""
    if n < 1 or n > MAX_VARIANTS:
        raise OptionError(f"--random: expected 1..{MAX_VARIANTS} variants, found {n}")
    if not 0 <= seed < 2**63:
        raise OptionError(f"--seed: expected an integer 0..2**63-1, found {seed}")
    # the values of every range, plus the permutation being drawn
    check_size(n, 8 * (len(ranges) + 2), "--random")
    rng = np.random.default_rng(seed)
    out = {}
    for r in ranges:
        u = (rng.permutation(n) + rng.uniform(size=n)) / n
        out[r.name] = r.start + (r.stop - r.start) * u
    return out


def _values_to_variants(values: dict[str, np.ndarray]):
    from .simulation import Variants

    kw = {}
    for name, arr in values.items():
        arr = np.asarray(arr, dtype=np.float64)
        if name == "cars":
            arr = np.round(arr)
        kw[VARY_NAMES[name]] = arr
    return Variants(**kw)


def sweep_size(values) -> int:
    """Variant count of ``values`` (a dict of equal-length arrays or a :class:`LazyGrid`)."""
    if isinstance(values, LazyGrid):
        return len(values)
    return len(next(iter(values.values())))


def _slice(values, a: int, b: int) -> dict[str, np.ndarray]:
    if isinstance(values, LazyGrid):
        return values.chunk(a, b)
    return {k: v[a:b] for k, v in values.items()}


_TABLES: dict[str, object] = {}


def _table_key(track, ds: float) -> str:
    return hashlib.sha256(pickle.dumps((track, float(ds)))).hexdigest()


def sweep_chunk(track, train, params, key: str, part: dict[str, np.ndarray],
                progress: Callable[[float], None] | None = None) -> dict[str, np.ndarray]:
    """One chunk of a sweep: the table ``{column: [m]}`` of the variants ``part``.

    The track's table is built once per process and track (``key``) and kept, so a Ray worker
    builds it for its first chunk only.
    """
    from ..geometry.table import build_table
    from .simulation import simulate

    table = _TABLES.get(key)
    if table is None:
        _TABLES.clear()
        table = _TABLES[key] = build_table(track, ds=params.ds)
    res = simulate(table, train, params, _values_to_variants(part), progress=progress)
    out = {name: (np.round(v) if name == "cars" else np.asarray(v, dtype=np.float64))
           for name, v in part.items()}
    out.update(res.columns())
    return out


def iter_sweep(track, train, params, values, chunk_size: int = 100_000, cluster=None,
               progress: Callable[[float], None] | None = None
               ) -> Iterator[dict[str, np.ndarray]]:
    """Yield the sweep's table chunk by chunk, in variant order (``chunk_size`` variants each).

    Parameters
    ----------
    track, train, params
        As for :func:`tcoaster.physics.simulate`.
    values : dict or LazyGrid
        The varied values (:func:`grid`, :func:`latin_hypercube`, :class:`LazyGrid`).
    chunk_size : int
        Variants per simulate call (in this process) or per chunk sent to a worker.
    cluster : Cluster, str or True, optional
        Run the chunks on Ray (:class:`tcoaster.physics.cluster.Cluster`; an address string
        or True for a local instance). A cluster not started yet is started here and stopped
        when the iteration ends (or is closed, or fails).
    progress : callable, optional
        Called with the fraction of variants done.
    """
    from .cluster import as_cluster, using

    if chunk_size < 1:
        raise OptionError(f"--chunk-size: expected >= 1, found {chunk_size}")
    n = sweep_size(values)
    key = _table_key(track, params.ds)
    bounds = ((a, min(n, a + chunk_size)) for a in range(0, n, chunk_size))
    cl = as_cluster(cluster)
    if cl is None:
        for a, b in bounds:
            def step(frac, a=a, b=b):
                if progress is not None:
                    progress((a + frac * (b - a)) / n)

            yield sweep_chunk(track, train, params, key, _slice(values, a, b), step)
        return
    with using(cl) as c:
        chunks = ((key, _slice(values, a, b)) for a, b in bounds)

        def label(i: int) -> str:
            return f"variants {i * chunk_size}-{min(n, (i + 1) * chunk_size) - 1}"

        done = 0
        for out in c.map(sweep_chunk, chunks, shared=(track, train, params), labels=label):
            done += len(out["end_state"])
            if progress is not None:
                progress(done / n)
            yield out


def run_sweep(track, train, params, values, batch_size: int = 100_000,
              progress: Callable[[float], None] | None = None, cluster=None,
              chunk_size: int | None = None) -> dict[str, np.ndarray]:
    """Simulate every variant of ``values`` and return the table ``{column: [n]}``.

    Columns: the varied names (``cars`` rounded to whole cars), then every summary key of
    :data:`tcoaster.physics.SUMMARY_KEYS` (with ``params.seats``, then ``seat<j>_<key>`` for
    each seat ``j`` and :data:`~tcoaster.physics.simulation.SEAT_KEYS`; with
    ``params.g_filter_hz`` every g column is of the filtered g). With ``cluster`` (see :func:`iter_sweep`) the
    chunks (``chunk_size`` variants, default :func:`default_chunk`) run on Ray workers; the
    table is the same to the bit. The whole table is held (:func:`check_size`); use
    :func:`write_sweep` to stream a large sweep to a file.
    """
    from .cluster import as_cluster

    from .simulation import SEAT_KEYS

    n = sweep_size(values)
    seat_bytes = 8 * len(SEAT_KEYS) * len(getattr(params, "seats", ()))  # seat<j>_* columns
    check_size(n, TABLE_BYTES_PER_VARIANT + seat_bytes + 8 * len(_slice(values, 0, 1)))
    cl = as_cluster(cluster)
    size = chunk_size or (batch_size if cl is None else default_chunk(cl.threads))
    parts = list(iter_sweep(track, train, params, values, size, cl, progress))
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def write_sweep(path: str, track, train, params, values, chunk_size: int = 100_000,
                cluster=None, progress: Callable[[float], None] | None = None,
                keep: Sequence[str] = ()) -> tuple[dict[str, int], dict[str, np.ndarray]]:
    """Run the sweep and stream its table to ``path`` (CSV or Parquet) as chunks arrive.

    The file appears only when every chunk is written (atomic write): an error or Ctrl-C
    leaves no partial file. Memory: the chunks in flight (:meth:`Cluster.map`) plus one
    Parquet row group, whatever the variant count. Returns the count of each end state and
    the columns named in ``keep`` for all variants (e.g. for a plot; checked by
    :func:`check_size`). Same arguments as :func:`iter_sweep`.
    """
    n = sweep_size(values)
    check_size(n, 8 * len(keep) + (44 if "end_state" in keep else 0), "--plot")
    counts: dict[str, int] = {}
    kept: dict[str, list] = {k: [] for k in keep}
    chunks = iter_sweep(track, train, params, values, chunk_size, cluster, progress)
    try:
        with TableWriter(path) as out:
            for part in chunks:
                out.write(part)
                for state, c in zip(*np.unique(part["end_state"], return_counts=True)):
                    counts[str(state)] = counts.get(str(state), 0) + int(c)
                for k in keep:
                    kept[k].append(part[k])
    finally:
        chunks.close()
    return counts, {k: np.concatenate(v) for k, v in kept.items()}


class TableWriter:
    """Write a table chunk by chunk, atomically: CSV (rows appended, ``%.9g``, NaN empty) or
    Parquet (``.parquet``: row groups of :data:`ROW_GROUP_ROWS` rows whatever the chunks).

    The bytes written depend only on the rows, not on how they were split into chunks.
    """

    def __init__(self, path: str, row_group_rows: int = ROW_GROUP_ROWS) -> None:
        self.path = str(path)
        self.parquet = self.path.endswith(".parquet")
        self.row_group_rows = row_group_rows
        self._buf: list = []
        self._buffered = 0
        self._writer = None
        self._csv = None
        self._keys: list[str] | None = None

    def __enter__(self) -> "TableWriter":
        from ..atomic import atomic_open

        if self.parquet:
            self._pa, self._pq = require_pyarrow()
        self._cm = atomic_open(self.path, "wb" if self.parquet else "w",
                               newline=None if self.parquet else "")
        self._fh = self._cm.__enter__()
        if not self.parquet:
            self._csv = csv.writer(self._fh)
        return self

    def write(self, part: dict[str, np.ndarray]) -> None:
        """Append the rows of ``part`` (the same columns, in the same order, every time)."""
        if self._keys is None:
            self._keys = list(part)
            if self._csv is not None:
                self._csv.writerow(self._keys)
        if self._csv is not None:
            cols = [_column_text(part[k]) for k in self._keys]
            if any(c is None for c in cols):   # a word csv must quote: the csv module's way
                cols = [part[k] for k in self._keys]
                for i in range(len(cols[0])):
                    self._csv.writerow([_cell(c[i]) for c in cols])
                return
            # what csv.writer writes for unquoted cells (its "\r\n" rows), a column at a time
            self._fh.write("".join([",".join(row) + "\r\n" for row in zip(*cols)]))
            return
        self._buf.append(self._pa.table({k: np.asarray(part[k]) for k in self._keys}))
        self._buffered += len(part[self._keys[0]])
        if self._buffered >= self.row_group_rows:
            self._flush(final=False)

    def _flush(self, final: bool) -> None:
        pa = self._pa
        if not self._buf:
            return
        table = pa.concat_tables(self._buf).combine_chunks()
        full = len(table) if final else len(table) // self.row_group_rows * self.row_group_rows
        if self._writer is None:
            self._writer = self._pq.ParquetWriter(self._fh, table.schema)
        if full:
            self._writer.write_table(table.slice(0, full), row_group_size=self.row_group_rows)
        rest = table.slice(full)
        self._buf, self._buffered = ([rest], len(rest)) if len(rest) else ([], 0)

    def __exit__(self, *exc) -> None:
        if exc[0] is not None and self._writer is not None:
            try:  # the temporary file is dropped below; close the writer before its file
                self._writer.close()
            except Exception:  # noqa: BLE001
                pass
        try:
            if exc[0] is None and self.parquet:
                if self._keys is None:
                    raise OptionError("-o: the sweep has no rows to write")
                self._flush(final=True)
                self._writer.close()
        except BaseException as err:
            self._cm.__exit__(type(err), err, err.__traceback__)
            raise
        self._cm.__exit__(*exc)


def write_table(path: str, table: dict[str, np.ndarray]) -> None:
    """Write the table as CSV (atomically) or Parquet (``.parquet``, needs pyarrow), the same
    bytes :func:`write_sweep` streams."""
    with TableWriter(path) as out:
        out.write(table)


def _column_text(col) -> list[str] | None:
    """A column's CSV cells (``%.9g``, NaN empty, words as they are), or None when a word
    holds a character csv would quote."""
    col = np.asarray(col)
    if col.dtype.kind in "US":
        words = col.tolist()
        if any(c in w for w in set(words) for c in ',"\r\n'):
            return None
        return words
    return ["" if x != x else f"{x:.9g}" for x in col.astype(np.float64).tolist()]


def _cell(x) -> str:
    if isinstance(x, (str, np.str_)):
        return str(x)
    x = float(x)
    return "" if math.isnan(x) else f"{x:.9g}"


def require_pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise OptionError("-o: writing .parquet needs pyarrow (pip install pyarrow); "
                          "use a .csv output instead") from None
    return pa, pq


def require_pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise OptionError("--plot: needs matplotlib (pip install matplotlib)") from None
    return plt


#: End states drawn as a neutral hatched cell (no ride to colour), with their hatch patterns.
NO_RIDE_HATCHES = {"stalled": "///", "timeout": "xxx"}
#: Face and hatch colours of those cells.
NO_RIDE_FACE, NO_RIDE_EDGE = "0.85", "0.35"


def _cell_edges(centres: np.ndarray) -> np.ndarray:
    """Edges of the cells centred on ``centres`` (midpoints; half a step beyond each end)."""
    c = np.asarray(centres, dtype=np.float64)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2.0 * c[0] - mid[0]], mid, [2.0 * c[-1] - mid[-1]]])


def heatmap_figure(table: dict[str, np.ndarray], x_name: str, y_name: str, metric: str,
                   grid_shape: tuple[int, int] | None):
    """The figure of :func:`plot_heatmap` (the caller closes it).

    Completed (and ran_off_end) variants are coloured by ``metric``; stalled and timed-out
    variants have no ride to colour, so they are drawn in a neutral grey, hatched
    (:data:`NO_RIDE_HATCHES`), with a legend entry each, and are left out of the colour
    scale; ran_off_end variants are also marked ``v``. ``grid_shape`` ``(nx, ny)``: the table
    is a grid, ``x_name`` varying slowest (cells); None: a scatter of points."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Patch, Rectangle

    plt = require_pyplot()
    x, y = np.asarray(table[x_name], dtype=np.float64), np.asarray(table[y_name], np.float64)
    z = np.asarray(table[metric], dtype=np.float64)
    ends = np.asarray(table["end_state"]).astype(str)
    no_ride = np.isin(ends, list(NO_RIDE_HATCHES))
    zm = np.ma.masked_where(no_ride | ~np.isfinite(z), z)
    fig, ax = plt.subplots(figsize=(7, 5.8), dpi=110, layout="constrained")
    handles = []
    if grid_shape is not None:
        nx, ny = grid_shape
        xe, ye = _cell_edges(x.reshape(nx, ny)[:, 0]), _cell_edges(y.reshape(nx, ny)[0, :])
        im = ax.pcolormesh(*np.meshgrid(xe, ye, indexing="ij"), zm.reshape(nx, ny),
                           shading="flat", cmap="viridis")
        for state, hatch in NO_RIDE_HATCHES.items():
            i, j = np.nonzero((ends == state).reshape(nx, ny))
            if len(i):
                rects = [Rectangle((min(xe[a], xe[a + 1]), min(ye[b], ye[b + 1])),
                                   abs(xe[a + 1] - xe[a]), abs(ye[b + 1] - ye[b]))
                         for a, b in zip(i, j)]
                ax.add_collection(PatchCollection(
                    rects, facecolor=NO_RIDE_FACE, edgecolor=NO_RIDE_EDGE, hatch=hatch,
                    linewidth=0.0, gid=f"no_ride_{state}"))
    else:
        ok = ~zm.mask if np.ndim(zm.mask) else np.ones(len(z), dtype=bool)
        im = ax.scatter(x[ok], y[ok], c=z[ok], s=12, cmap="viridis")
        for state, hatch in NO_RIDE_HATCHES.items():
            sel = ends == state
            if sel.any():
                ax.scatter(x[sel], y[sel], marker="s", s=30, facecolor=NO_RIDE_FACE,
                           edgecolor=NO_RIDE_EDGE, hatch=hatch, linewidths=0.5,
                           gid=f"no_ride_{state}")
    for state, hatch in NO_RIDE_HATCHES.items():
        n = int((ends == state).sum())
        if n:
            handles.append(Patch(facecolor=NO_RIDE_FACE, edgecolor=NO_RIDE_EDGE, hatch=hatch,
                                 label=f"{state} ({n}): no ride, not coloured"))
    sel = ends == "ran_off_end"
    if sel.any():
        handles.append(ax.scatter(x[sel], y[sel], marker="v", s=18, c="red", linewidths=0.8,
                                  label=f"ran_off_end ({int(sel.sum())})"))
    fig.colorbar(im, ax=ax, label=metric)
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    ax.set_xlabel(x_name)
    ax.set_ylabel(y_name)
    ax.set_title(f"{metric} over {x_name} x {y_name}")
    return fig


def plot_heatmap(path: str, table: dict[str, np.ndarray], x_name: str, y_name: str,
                 metric: str, grid_shape: tuple[int, int] | None) -> None:
    """Write the heatmap of ``metric`` over two varied parameters as a PNG (atomically):
    :func:`heatmap_figure` (stalled and timed-out variants grey and hatched, not coloured by
    their metric). ``grid_shape`` None draws a scatter."""
    from ..atomic import atomic_open

    plt = require_pyplot()
    fig = heatmap_figure(table, x_name, y_name, metric, grid_shape)
    try:
        with atomic_open(path, "wb") as fh:
            fig.savefig(fh, format="png")
    finally:
        plt.close(fig)


def demo_sweep(track, out_csv: str, plot: str | None = None, n_mass: int = 40,
               n_rolling: int = 25) -> dict[str, np.ndarray]:
    """The demo's 1,000-variant sweep of car mass x rolling (for ``tcoaster demo``)."""
    from .simulation import SimParams, Train

    values = grid([Range("car-mass", 300.0, 900.0, n_mass),
                   Range("rolling", 0.005, 0.04, n_rolling)])
    table = run_sweep(track, Train(), SimParams(), values)
    write_table(out_csv, table)
    if plot:
        plot_heatmap(plot, table, "car-mass", "rolling", "ride_time_s", (n_mass, n_rolling))
    return table
