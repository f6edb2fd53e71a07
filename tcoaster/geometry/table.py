"""Arc-length sample tables with frames, for one track or a batch of track variants.

:func:`build_table` runs the Taichi kernels of :mod:`tcoaster.kernels` and returns a
:class:`TrackTable`, the one geometry object that physics, rendering and optimization read.

Sampling: track ``k`` of length ``L_k`` gets ``n_k = ceil(L_k / ds) + 1`` samples at
``s = i * ds_k`` with ``ds_k = L_k / (n_k - 1) <= ds``: the spacing is uniform, the first sample
is the start and the last is exactly the end (for a closed track it coincides with the start).
"""
from __future__ import annotations

import contextlib
import functools
import math
from dataclasses import dataclass, fields
from typing import Iterator, Sequence

import numpy as np

from ..errors import OptionError
from ..track.model import Track

FRAME_METHODS = ("rmf", "thesis")
#: Gauss–Legendre intervals per segment in the arc-length table.
ARC_INTERVALS = 32
#: Smallest sample spacing accepted (m).
MIN_DS = 1e-3
#: Bytes the sample kernel writes per sample (14 float64 + 1 int32); ``binormal`` and
#: ``behavior`` are derived on first use (another 3 float64 + 1 int32 each time they are).
BYTES_PER_SAMPLE = 14 * 8 + 4


@dataclass(frozen=True, eq=False)
class TrackTable:
    """Samples of ``n_tracks`` tracks at uniform arc-length spacing (batch-first arrays).

    Shapes use ``K = n_tracks``, ``S = n_samples_max`` (samples past ``n_samples[k]`` are zero
    padding) and ``G = n_segments_max``. All floats are float64.

    Attributes
    ----------
    tracks : tuple of Track
        The tracks, in batch order.
    frame_method : str
        ``"rmf"`` (double reflection) or ``"thesis"`` (projection of the previous up vector).
    ds : ndarray[K]
        Actual sample spacing (m), ``<=`` the requested spacing.
    n_samples : ndarray[K] int32
        Samples of each track (``>= 2``).
    length : ndarray[K]
        Total arc length (m).
    closed : ndarray[K] bool
        Closed circuit.
    n_segments : ndarray[K] int32
        Segments of each track.
    seg_start : ndarray[K, G + 1]
        Distance (m) from the track start to each segment's start; entry ``n_segments[k]`` and
        the padding hold ``length[k]``.
    seg_roll_deg : ndarray[K, G]
        Roll added over each segment (degrees).
    seg_behavior : ndarray[K, G] int32
        Behaviour id per segment (index into :data:`tcoaster.track.BEHAVIORS`).
    seg_params : ndarray[K, G, 4]
        ``[friction, max_speed (m/s), min_speed (m/s), force (N)]`` per segment, 0 if unused.
    seg_support : ndarray[K, G]
        Support pillar parameter t per segment, NaN where there is none.
    arc : ndarray[K, G, ARC_INTERVALS + 1]
        Arc length (m) from the segment start at ``t = j / ARC_INTERVALS``.
    position : ndarray[K, S, 3]
        Centreline point (m).
    tangent, up : ndarray[K, S, 3]
        Unit tangent and up vector.
    binormal : ndarray[K, S, 3]
        ``up x tangent``, completing the orthonormal frame; points to the rider's left.
        Derived from ``up`` and ``tangent`` on first use and kept (the sample kernel does not
        write it: most consumers never read it, and the stores and fresh pages were a tenth
        of ``build_table``'s time).
    curvature : ndarray[K, S, 3]
        Curvature vector ``dT/ds`` (1/m); its norm is the curvature.
    roll : ndarray[K, S]
        Absolute roll (rad) applied about the tangent to the roll-free frame.
    segment : ndarray[K, S] int32
        Segment index within the track.
    t : ndarray[K, S]
        Bézier parameter within that segment.
    behavior : ndarray[K, S] int32
        Behaviour id of the sample's segment (0 in the padding); derived from ``segment``
        and ``seg_behavior`` on first use.
    up_start : ndarray[K, 3]
        The tracks' start up vectors as given in the files.
    """

    tracks: tuple[Track, ...]
    frame_method: str
    ds: np.ndarray
    n_samples: np.ndarray
    length: np.ndarray
    closed: np.ndarray
    n_segments: np.ndarray
    seg_start: np.ndarray
    seg_roll_deg: np.ndarray
    seg_behavior: np.ndarray
    seg_params: np.ndarray
    seg_support: np.ndarray
    arc: np.ndarray
    position: np.ndarray
    tangent: np.ndarray
    up: np.ndarray
    curvature: np.ndarray
    roll: np.ndarray
    segment: np.ndarray
    t: np.ndarray
    up_start: np.ndarray

    @functools.cached_property
    def binormal(self) -> np.ndarray:
        """``up x tangent`` per sample, ``[K, S, 3]`` (zero in the padding)."""
        return np.cross(self.up, self.tangent)

    @functools.cached_property
    def behavior(self) -> np.ndarray:
        """Behaviour id of each sample's segment, ``[K, S]`` int32 (zero in the padding)."""
        rows = np.arange(self.n_tracks)[:, None]
        out = self.seg_behavior[rows, np.minimum(self.segment, self.seg_behavior.shape[1] - 1)]
        out[np.arange(self.segment.shape[1])[None, :] >= self.n_samples[:, None]] = 0
        return out.astype(np.int32)

    @property
    def n_tracks(self) -> int:
        """Number of tracks ``K``."""
        return int(self.n_samples.shape[0])

    def distance(self, k: int = 0) -> np.ndarray:
        """Arc length (m) of the samples of track ``k``, shape ``[n_samples[k]]``."""
        n = int(self.n_samples[k])
        s = np.arange(n, dtype=np.float64) * self.ds[k]
        s[-1] = self.length[k]
        return s

    def closing_mismatch_deg(self) -> np.ndarray:
        """Signed angle (degrees) from the up vector at a closed track's end to the one at its
        start, about the start tangent (positive = right-hand rule); NaN for open tracks.

        Adding this angle as roll to the last segment closes the frame exactly.
        """
        out = np.full(self.n_tracks, np.nan)
        for k in range(self.n_tracks):
            if not self.closed[k]:
                continue
            n = int(self.n_samples[k])
            u_end, u0, t0 = self.up[k, n - 1], self.up[k, 0], self.tangent[k, 0]
            out[k] = math.degrees(math.atan2(float(np.cross(u_end, u0) @ t0), float(u_end @ u0)))
        return out

    def curvature_norm(self) -> np.ndarray:
        """Curvature magnitude (1/m), ``[K, S]``."""
        return np.linalg.norm(self.curvature, axis=-1)

    def select(self, indices) -> "TrackTable":
        """The table of the tracks ``indices`` (in that order): every array taken along its
        batch axis (copies; the same values bit for bit as a table built of those tracks,
        padded to this table's sample and segment counts).

        Parameters
        ----------
        indices : sequence of int
            Tracks of this table, ``0 <= i < n_tracks``.
        """
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_tracks):
            raise IndexError(f"select: track indices must lie in 0..{self.n_tracks - 1}")
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = value[idx] if isinstance(value, np.ndarray) else value
        out["tracks"] = tuple(self.tracks[i] for i in idx)
        return TrackTable(**out)

    def nbytes(self) -> int:
        """Memory held by the per-sample arrays (bytes)."""
        held = [self.position, self.tangent, self.up, self.curvature, self.roll,
                self.segment, self.t]
        held += [self.__dict__[name] for name in ("binormal", "behavior") if name in self.__dict__]
        return sum(a.nbytes for a in held)


def _as_tracks(tracks: Track | Sequence[Track]) -> tuple[Track, ...]:
    if isinstance(tracks, Track):
        return (tracks,)
    out = tuple(tracks)
    if not out:
        raise OptionError("build_table: expected at least one track, found none")
    for tr in out:
        if not isinstance(tr, Track):
            raise OptionError(f"build_table: expected Track objects, found {type(tr).__name__}")
    return out


def segment_arrays(tracks: Sequence[Track]) -> dict[str, np.ndarray]:
    """Flatten the segments of ``tracks`` into the arrays the kernels take.

    Returns ``ctrl[Gt, 4, 3]``, ``seg_offset[K + 1]`` (int32), ``roll_rad[Gt]``,
    ``behavior[Gt]`` (int32), ``params[Gt, 4]``, ``support[Gt]`` (NaN = none) and
    ``up_start[K, 3]``, where ``Gt`` is the total number of segments.
    """
    counts = np.array([tr.n_segments for tr in tracks], dtype=np.int64)
    offset = np.zeros(len(tracks) + 1, dtype=np.int32)
    np.cumsum(counts, out=offset[1:])
    return {
        "ctrl": np.ascontiguousarray(np.concatenate([tr.control_points for tr in tracks])),
        "seg_offset": offset,
        "roll_rad": np.radians(np.concatenate([tr.roll_deg for tr in tracks])),
        "behavior": np.concatenate([tr.behavior_ids for tr in tracks]).astype(np.int32),
        "params": np.concatenate([tr.behavior_params for tr in tracks]),
        "support": np.array([np.nan if s.support is None else s.support
                             for tr in tracks for s in tr.segments], dtype=np.float64),
        "up_start": np.array([tr.up_vector for tr in tracks], dtype=np.float64),
    }


def segment_layout(offset: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each global segment sits in the padded ``[K, G]`` per-track arrays.

    Returns ``counts[K]`` (segments per track), ``track_of[Gt]`` and ``index_of[Gt]`` (its
    track and its index within that track).
    """
    counts = np.diff(offset).astype(np.int64)
    track_of = np.repeat(np.arange(len(counts)), counts)
    index_of = np.arange(int(offset[-1])) - np.asarray(offset, dtype=np.int64)[track_of]
    return counts, track_of, index_of


def _padded(values: np.ndarray, layout, fill: float = 0.0) -> np.ndarray:
    """``values[Gt, ...]`` as ``[K, G, ...]`` (``fill`` past each track's last segment)."""
    counts, track_of, index_of = layout
    out = np.full((len(counts), int(counts.max())) + values.shape[1:], fill, dtype=values.dtype)
    out[track_of, index_of] = values
    return out


def _exclusive_prefix(values: np.ndarray, layout) -> tuple[np.ndarray, np.ndarray]:
    """Per track, the running sum of ``values[Gt]`` before each segment (``[Gt]``) and the
    track total (``[K]``), added in segment order like ``np.cumsum`` of each track alone (so a
    track's sums have the same bits in any batch)."""
    counts, track_of, index_of = layout
    running = np.cumsum(_padded(values, layout), axis=1)
    total = running[np.arange(len(counts)), counts - 1]
    before = np.zeros(len(values), dtype=np.float64)
    inner = index_of > 0
    before[inner] = running[track_of[inner], index_of[inner] - 1]
    return before, total


def _key_slope(h_l, m_l, h_r, m_r):
    """Slope at a knot between intervals of widths ``h_l``, ``h_r`` and secants ``m_l``,
    ``m_r``: the three-point (parabolic) estimate ``(h_r m_l + h_l m_r) / (h_l + h_r)``,
    limited to ``3 min(|m_l|, |m_r|)`` and 0 at a local extremum or a flat side (Hyman's
    monotonicity filter: every interval then meets the Fritsch–Carlson condition, so the cubic
    is monotone between key values and never overshoots them). Second-order accurate where
    the limiter does not act (exact on a parabola), where the Fritsch–Butland harmonic mean
    is first-order only."""
    with np.errstate(invalid="ignore"):
        d = (h_r * m_l + h_l * m_r) / (h_l + h_r)
        limit = 3.0 * np.minimum(np.abs(m_l), np.abs(m_r))
        flat = (np.sign(m_l) != np.sign(m_r)) | (m_l == 0.0) | (m_r == 0.0)
        return np.where(flat, 0.0, np.clip(d, -limit, limit))


def _pchip_end(h0, h1, m0, m1):
    """PCHIP slope at an open end: the three-point estimate, kept shape-preserving."""
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    d = np.where(np.sign(d) != np.sign(m0), 0.0, d)
    return np.where((np.sign(m0) != np.sign(m1)) & (np.abs(d) > 3.0 * np.abs(m0)), 3.0 * m0, d)


def roll_profile(tracks: Sequence[Track], offset: np.ndarray, seg_len: np.ndarray,
                 roll_rad: np.ndarray) -> dict[str, np.ndarray]:
    """How the absolute roll runs along each segment (``docs/track-format.md``).

    The absolute roll at key point ``j`` of a track is the sum of the rolls of its first ``j``
    segments. ``linear`` tracks interpolate it linearly in arc length within each segment;
    ``smooth`` tracks by a monotone piecewise cubic Hermite interpolant (three-point slopes
    limited by Hyman's filter inside, :func:`_key_slope`; the shape-preserving three-point
    formula of :class:`scipy.interpolate.PchipInterpolator` at open ends) through those key
    values over arc length, whose slope is continuous at every key point; a closed track's
    knots are extended periodically (the roll repeats with the lap's total roll added), so the
    roll rate is also continuous where the circuit closes. A smooth track with one segment, or
    with a segment of (nearly) zero length, is interpolated linearly. Vectorized over all
    tracks at once.

    Returns ``roll_before[Gt]`` (rad, the absolute roll at each segment's start),
    ``roll_slope[Gt, 2]`` (rad/m, the roll rate at the segment's start and end; zero for
    linear segments) and ``roll_smooth[Gt]`` (int32, 1 where the cubic applies).
    """
    n_total = len(roll_rad)
    layout = segment_layout(offset)
    counts, track_of, index_of = layout
    roll_before, _ = _exclusive_prefix(np.asarray(roll_rad, dtype=np.float64), layout)
    slope = np.zeros((n_total, 2), dtype=np.float64)
    smooth = np.zeros(n_total, dtype=np.int32)
    short = (seg_len <= 1e-9).astype(np.float64)
    degenerate = np.bincount(track_of, weights=short, minlength=len(counts)) > 0
    wanted = np.array([tr.roll_interpolation == "smooth" for tr in tracks]) & (counts >= 2) \
        & ~degenerate
    if not wanted.any():
        return {"roll_before": roll_before, "roll_slope": slope, "roll_smooth": smooth}
    sel = np.flatnonzero(wanted)
    n = counts[sel]
    rows = np.arange(len(sel))
    width = int(n.max()) + 1
    knots = np.zeros((len(sel), width))
    values = np.zeros((len(sel), width))
    knots[:, 1:] = np.cumsum(_padded(seg_len, layout)[sel, :width - 1], axis=1)
    values[:, 1:] = np.cumsum(_padded(np.asarray(roll_rad, dtype=np.float64), layout)
                              [sel, :width - 1], axis=1)
    h = np.diff(knots, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.diff(values, axis=1) / h  # NaN past a track's end, never read
    h_l = np.full((len(sel), width), np.nan)
    m_l = np.full((len(sel), width), np.nan)
    h_r = np.full((len(sel), width), np.nan)
    m_r = np.full((len(sel), width), np.nan)
    h_l[:, 1:], m_l[:, 1:], h_r[:, :-1], m_r[:, :-1] = h, m, h, m
    closed = np.array([tracks[k].closed for k in sel], dtype=bool)
    c, nc = rows[closed], n[closed]
    if len(c):  # periodic: knot 0's left neighbour is the last key point one lap earlier
        lap, total = knots[c, nc], values[c, nc]
        h_l[c, 0] = knots[c, 0] - (knots[c, nc - 1] - lap)
        m_l[c, 0] = (values[c, 0] - (values[c, nc - 1] - total)) / h_l[c, 0]
        h_r[c, nc] = (knots[c, 1] + lap) - knots[c, nc]
        m_r[c, nc] = ((values[c, 1] + total) - values[c, nc]) / h_r[c, nc]
    rate = _key_slope(h_l, m_l, h_r, m_r)
    o, no = rows[~closed], n[~closed]
    if len(o):
        rate[o, 0] = _pchip_end(h[o, 0], h[o, 1], m[o, 0], m[o, 1])
        rate[o, no] = _pchip_end(h[o, no - 1], h[o, no - 2], m[o, no - 1], m[o, no - 2])
    row_of = np.full(len(counts), -1)
    row_of[sel] = rows
    g = np.flatnonzero(wanted[track_of])
    r, i = row_of[track_of[g]], index_of[g]
    slope[g, 0] = rate[r, i]
    slope[g, 1] = rate[r, i + 1]
    smooth[g] = 1
    return {"roll_before": roll_before, "roll_slope": slope, "roll_smooth": smooth}


def roll_at(profile: dict[str, np.ndarray], roll_rad: np.ndarray, seg_len: np.ndarray,
            g: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """Absolute roll (rad) at the fraction ``frac`` of the arc length of global segment ``g``
    (NumPy; ``kernels.frames.func_roll`` is the same formula)."""
    base = profile["roll_before"][g]
    linear = base + roll_rad[g] * frac
    x2 = frac * frac
    x3 = x2 * frac
    h = seg_len[g]
    m0, m1 = profile["roll_slope"][g, 0], profile["roll_slope"][g, 1]
    cubic = base + roll_rad[g] * (3.0 * x2 - 2.0 * x3) + h * (m0 * (x3 - 2.0 * x2 + frac)
                                                             + m1 * (x3 - x2))
    return np.where(profile["roll_smooth"][g] != 0, cubic, linear)


def sample_counts(length: np.ndarray, ds: float) -> np.ndarray:
    """Samples per track for the requested spacing: ``ceil(L / ds) + 1`` (at least 2)."""
    n = np.ceil(length / ds - 1e-9).astype(np.int64) + 1
    return np.maximum(n, 2)


def _check_options(ds: float, frame_method: str) -> None:
    if isinstance(ds, bool) or not isinstance(ds, (int, float, np.integer, np.floating)) or \
            not (math.isfinite(ds) and ds >= MIN_DS):
        raise OptionError(f"ds: expected a sample spacing >= {MIN_DS} m, found {ds!r}")
    if frame_method not in FRAME_METHODS:
        raise OptionError(f"frame_method: expected one of {', '.join(FRAME_METHODS)}, "
                          f"found {frame_method!r}")


def build_table(tracks: Track | Sequence[Track], ds: float = 0.05, *,
                frame_method: str = "rmf", max_bytes: int | None = None) -> TrackTable:
    """Sample one track or a batch of tracks at uniform arc-length spacing, with frames.

    Parameters
    ----------
    tracks : Track or sequence of Track
        One track, or ``K`` track variants (any lengths and segment counts).
    ds : float
        Requested sample spacing in metres (>= 1 mm); each track uses the largest uniform
        spacing ``<= ds`` that ends exactly on its end.
    frame_method : {"rmf", "thesis"}
        ``rmf``: double-reflection rotation-minimizing frame (Wang, Jüttler, Zheng, Liu 2008).
        ``thesis``: the thesis's projection of the previous up vector (4.1.2, Fig 4.7).
    max_bytes : int, optional
        Refuse (``OptionError``) a table larger than this; default: 3/4 of physical memory.

    Returns
    -------
    TrackTable
        Batch-first arrays, see :class:`TrackTable`.
    """
    from .. import runtime

    batch = _as_tracks(tracks)
    _check_options(ds, frame_method)
    runtime.ensure_init()
    from ..kernels import arclength, frames

    seg = segment_arrays(batch)
    ctrl = seg["ctrl"]
    offset = seg["seg_offset"]
    n_total = ctrl.shape[0]
    arc_flat = np.zeros((n_total, ARC_INTERVALS + 1), dtype=np.float64)
    arclength.kernel_arc_table(ctrl, n_total, ARC_INTERVALS, arc_flat)
    seg_len = arc_flat[:, -1].copy()
    layout = segment_layout(offset)
    starts_flat, length = _exclusive_prefix(seg_len, layout)
    k_count = len(batch)
    n_samples = sample_counts(length, float(ds))
    ds_k = length / (n_samples - 1)
    s_max = int(n_samples.max())
    need = k_count * s_max * BYTES_PER_SAMPLE
    limit = max_bytes if max_bytes is not None else _default_memory_limit()
    if need > limit:
        raise OptionError(f"build_table: {k_count} tracks x {s_max} samples need "
                          f"{need / 2**30:.1f} GiB (limit {limit / 2**30:.1f} GiB); use a larger "
                          "ds or build the batch in chunks")
    n_samples = n_samples.astype(np.int32)
    method = frames.METHOD_DOUBLE_REFLECTION if frame_method == "rmf" else \
        frames.METHOD_PROJECTION
    roll_rad = seg["roll_rad"]
    profile = roll_profile(batch, offset, seg_len, roll_rad)
    # padding past n_samples[k] stays zero: the kernel writes only live samples
    vec_shape, row_shape = (k_count, s_max, 3), (k_count, s_max)
    position, tangent, curvature, up = (np.zeros(vec_shape) for _ in range(4))
    param_t, roll = np.zeros(row_shape), np.zeros(row_shape)
    segment = np.zeros(row_shape, dtype=np.int32)
    with per_track_cpu_tasks():
        frames.kernel_table(ctrl, arc_flat, ARC_INTERVALS, offset, starts_flat,
                            profile["roll_before"], roll_rad, profile["roll_slope"],
                            profile["roll_smooth"], n_samples, ds_k, length,
                            seg["up_start"], method, s_max,
                            *(a.reshape(-1) for a in (segment, param_t, position, tangent,
                                                      curvature, up, roll)))
    fields = segment_fields(batch, frame_method, ds_k, n_samples, length, offset, starts_flat,
                            seg, arc_flat)
    return TrackTable(**fields, position=position, tangent=tangent, up=up,
                      curvature=curvature, roll=roll, segment=segment, t=param_t)


def segment_fields(batch, frame_method, ds_k, n_samples, length, offset, starts, seg,
                   arc_flat) -> dict:
    """The per-track and per-segment fields of a :class:`TrackTable`, padded to ``[K, G]``."""
    layout = segment_layout(offset)
    counts, track_of, index_of = layout
    seg_start = np.repeat(np.asarray(length, dtype=np.float64)[:, None],
                          int(counts.max()) + 1, axis=1)
    seg_start[track_of, index_of] = starts
    return dict(tracks=tuple(batch), frame_method=frame_method, ds=ds_k, n_samples=n_samples,
                length=length, closed=np.array([tr.closed for tr in batch]),
                n_segments=counts.astype(np.int32), seg_start=seg_start,
                seg_roll_deg=_padded(np.degrees(seg["roll_rad"]), layout),
                seg_behavior=_padded(np.asarray(seg["behavior"], dtype=np.int32), layout),
                seg_params=_padded(np.asarray(seg["params"], dtype=np.float64), layout),
                seg_support=_padded(np.asarray(seg["support"], dtype=np.float64), layout,
                                    np.nan),
                arc=_padded(arc_flat, layout), up_start=seg["up_start"])


@contextlib.contextmanager
def per_track_cpu_tasks() -> Iterator[None]:
    """Compile the kernels first called inside this block so that, on the CPU, every iteration
    of their outermost loop is its own task for Taichi's worker threads; elsewhere (GPUs)
    nothing changes.

    Taichi 1.7 otherwise hands each CPU worker a contiguous chunk of at least 512 iterations
    (``make_cpu_multithreading_loop``; without it, ``cpu_block_dim_adaptive`` makes tasks of
    at least 512), so a loop over up to 512 tracks ran on one thread: :func:`build_table` of 16
    or 256 tracks used one of this machine's two cores. One task per track suits loops whose
    iterations are long (a whole track's serial walk). The settings are read when a kernel
    instance is compiled, and Taichi's offline cache key does not record the first two, so a
    kernel must always be first called inside this block (:func:`build_table` calls
    ``kernel_table`` only here, ``benchmarks/geometry.py`` its bare kernel likewise).
    """
    from .. import runtime

    if runtime.ensure_init() != "cpu":
        yield
        return
    from taichi.lang import impl

    cfg = impl.current_cfg()
    names = ("make_cpu_multithreading_loop", "cpu_block_dim_adaptive", "default_cpu_block_dim")
    before = tuple(getattr(cfg, name) for name in names)
    cfg.make_cpu_multithreading_loop = False
    cfg.cpu_block_dim_adaptive = False
    cfg.default_cpu_block_dim = 1
    try:
        yield
    finally:
        for name, value in zip(names, before):
            setattr(cfg, name, value)


def _default_memory_limit() -> int:
    try:
        import os

        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") * 0.75)
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 * 2**30
