"""Tables the physics kernels read, prepared once per run from a :class:`TrackTable` (NumPy).

Everything here is geometry that does not depend on the variants: per-sample scalar
projections of the frame, frame derivatives for the heartline (:func:`heartline_terms`), the
chord-method back offsets of each car length and the train's chain of them
(:func:`train_back_table`), station runs, and the packed per-track numbers. Both the Taichi
kernel and the NumPy reference (:mod:`tcoaster.physics.reference.numpy_twin`) read exactly these
arrays, gathered as one :class:`TrackArrays`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.table import TrackTable, per_track_cpu_tasks

STATION_IDS = (4, 5)
#: Most iterations of the chord solve (:func:`chord_back_offsets`; 3-5 are needed on a smooth
#: track, bisections of a car length reach 1e-12 of it in 40).
CHORD_NEWTON_STEPS = 100
#: Box-filter width (m) of the roll rate and its derivative in the heartline g-forces, on a
#: track with linear roll (roll-rate jumps at its key points).
FRAME_SMOOTHING_M = 1.0
#: The same on a track with ``rollInterpolation smooth`` (a continuous roll rate): three
#: samples at 5 cm, enough to remove the sampling noise of the differentiated up vectors, so
#: that the heartline g match the exact kinematics of ``p + h u`` (docs/physics.md).
SMOOTH_ROLL_SMOOTHING_M = 0.1


@dataclass(frozen=True)
class TrackArrays:
    """The prepared tables of a run's tracks with the run's train placed on them: the physics
    kernel's read-only track arguments (:class:`tcoaster.kernels.train.TrackTables`).

    ``K`` tracks, ``S`` samples per track (the longest track's count; shorter tracks are padded),
    ``G`` segments per track (padded likewise). float64 unless marked int32; lengths in m.

    Attributes
    ----------
    geo : ndarray, shape [K, S, 12]
        Per sample: centreline position (m), unit tangent, unit up, d up / ds (1/m).
    sc : ndarray, shape [K, S, 11]
        Per-sample scalars, columns ``SC_*`` of :mod:`tcoaster.kernels.train` (the NumPy
        reference reads these).
    sc_rows : ndarray, shape [K * S, 16]
        The kernel's per-sample rows: ``sc``, the sample's segment lookup and the coefficients
        of dy/ds (:func:`kernel_rows`).
    samp_seg : ndarray of int32, shape [K, S]
        Segment holding each sample.
    chain : ndarray, shape [K, S, n_cars]
        Arc distance (m) from the train's front at each sample to each car's back point
        (:func:`train_back_table`).
    tk : ndarray, shape [K, 6]
        Per track: ``ds`` (m), ``length`` (m), ``closed`` (0/1), ``n_samples``, ``1 / ds``,
        ``1 / length``.
    seg_start : ndarray, shape [K, G + 1]
        Arc length (m) where each segment starts.
    seg_beh : ndarray of int32, shape [K, G]
        Behaviour code of each segment (``B_*``).
    seg_par : ndarray, shape [K, G, 4]
        Behaviour parameters of each segment (``TrackTable.seg_params``).
    run_end : ndarray, shape [K, G]
        Distance (m) from the track start to the end of the station run holding the segment
        (:func:`station_run_end`).
    n_seg : ndarray of int32, shape [K]
        Segments of each track.
    """

    geo: np.ndarray
    sc: np.ndarray
    sc_rows: np.ndarray
    samp_seg: np.ndarray
    chain: np.ndarray
    tk: np.ndarray
    seg_start: np.ndarray
    seg_beh: np.ndarray
    seg_par: np.ndarray
    run_end: np.ndarray
    n_seg: np.ndarray

    @classmethod
    def from_prepared(cls, prep: dict[str, np.ndarray], chain: np.ndarray) -> "TrackArrays":
        """The tables of :func:`prepare` (``prep``) with the train's ``chain``
        (:func:`train_back_table`)."""
        return cls(geo=prep["geo"], sc=prep["sc"], sc_rows=prep["sc_rows"],
                   samp_seg=prep["samp_seg"], chain=chain, tk=prep["tk"],
                   seg_start=prep["seg_start"], seg_beh=prep["seg_beh"],
                   seg_par=prep["seg_par"], run_end=prep["run_end"], n_seg=prep["n_seg"])

    def args(self) -> tuple[np.ndarray, ...]:
        """The kernel's track arguments ``geo .. n_seg`` in the order of
        :func:`tcoaster.kernels.physics.kernel_simulate`."""
        return (self.geo, self.sc_rows, self.samp_seg, self.chain, self.tk, self.seg_start,
                self.seg_beh, self.seg_par, self.run_end, self.n_seg)


def _periodic_gradient(a: np.ndarray, ds: float, closed: bool) -> np.ndarray:
    """d a / d s along axis 0 (central differences; periodic for a closed track)."""
    n = a.shape[0]
    if closed and n > 3:
        core = a[:-1]  # the last sample repeats the first
        g = (np.roll(core, -1, axis=0) - np.roll(core, 1, axis=0)) / (2.0 * ds)
        return np.concatenate([g, g[:1]], axis=0)
    return np.gradient(a, ds, axis=0, edge_order=2) if n > 2 else \
        np.repeat((a[1:] - a[:1]) / ds, n, axis=0)


def hermite_position(geo: np.ndarray, ds: float, length: float, closed: bool,
                     s: np.ndarray) -> np.ndarray:
    """Cubic Hermite centreline point (m) at arc lengths ``s`` of one track, ``[..., 3]``.

    ``geo`` is ``[S, 12]`` of that track (position, tangent, ...). Outside ``[0, length]`` an
    open track continues straight along its end tangents.
    """
    n = geo.shape[0]
    s = np.asarray(s, dtype=np.float64)
    sw = s - length * np.floor(s / length) if closed else np.clip(s, 0.0, length)
    i = np.clip(np.floor(sw / ds).astype(np.int64), 0, n - 2)
    w = ((sw - i * ds) / ds)[..., None]
    p0, m0, p1, m1 = geo[i, 0:3], geo[i, 3:6], geo[i + 1, 0:3], geo[i + 1, 3:6]
    w2, w3 = w * w, w * w * w
    p = ((2 * w3 - 3 * w2 + 1) * p0 + (w3 - 2 * w2 + w) * ds * m0 + (-2 * w3 + 3 * w2) * p1
         + (w3 - w2) * ds * m1)
    if not closed:
        before = (s < 0.0)[..., None]
        after = (s > length)[..., None]
        p = np.where(before, geo[0, 0:3] + geo[0, 3:6] * s[..., None], p)
        p = np.where(after, geo[n - 1, 0:3] + geo[n - 1, 3:6] * (s - length)[..., None], p)
    return p


def hermite_derivative(geo: np.ndarray, ds: float, length: float, closed: bool,
                       s: np.ndarray) -> np.ndarray:
    """d/ds of :func:`hermite_position` at arc lengths ``s`` of one track, ``[..., 3]`` (the
    end tangents outside ``[0, length]`` of an open track)."""
    n = geo.shape[0]
    s = np.asarray(s, dtype=np.float64)
    sw = s - length * np.floor(s / length) if closed else np.clip(s, 0.0, length)
    i = np.clip(np.floor(sw / ds).astype(np.int64), 0, n - 2)
    w = ((sw - i * ds) / ds)[..., None]
    w2 = w * w
    d = ((6.0 * w2 - 6.0 * w) / ds * geo[i, 0:3] + (3.0 * w2 - 4.0 * w + 1.0) * geo[i, 3:6]
         + (-6.0 * w2 + 6.0 * w) / ds * geo[i + 1, 0:3] + (3.0 * w2 - 2.0 * w) * geo[i + 1, 3:6])
    if not closed:
        d = np.where((s < 0.0)[..., None], geo[0, 3:6], d)
        d = np.where((s > length)[..., None], geo[n - 1, 3:6], d)
    return d


def chord_back_offsets(geo: np.ndarray, ds: float, length: float, closed: bool, n: int,
                       car_length: float, max_iterations: int | None = None) -> np.ndarray:
    """Chord method (thesis 5.6.2): arc distance ``delta_i`` behind a front point at sample
    ``i`` to the first point at Euclidean distance ``car_length`` (m), ``[n]``.

    Safeguarded Newton on ``f(x) = |P(s - x) - P(s)| - car_length`` from ``x = car_length``
    (a chord is never longer than its arc, so ``f <= 0`` there): while the chord grows
    concavely with ``x`` -- any curve, until it turns back on itself within a car length --
    the Newton steps approach the first root from below and never pass it. A step that
    would leave the bracket known so far, or meets ``f' <= 0.001``, is replaced by a
    bisection of the bracket, or by a quarter-car step back while no point at
    ``>= car_length`` is known. An element stops when its step is below
    ``1e-12 car_length`` (3-5 evaluations on bundled tracks); where the chord at
    ``x = car_length`` is within 1e-12 m of it (a straight car length), the answer is
    ``car_length`` exactly. The kernel
    :func:`tcoaster.kernels.chord.kernel_chord_back` runs the same iteration per element.
    """
    if max_iterations is None:
        max_iterations = CHORD_NEWTON_STEPS
    s_f = np.arange(n, dtype=np.float64) * ds
    s_f[-1] = length
    p_f = hermite_position(geo, ds, length, closed, s_f)
    x = np.full(n, float(car_length))
    lo = np.zeros(n)
    hi = np.full(n, -1.0)  # no point at chord >= car_length known yet
    live = np.ones(n, dtype=bool)
    for it in range(int(max_iterations)):
        idx = np.nonzero(live)[0]
        if idx.size == 0:
            break
        xi = x[idx]
        d = hermite_position(geo, ds, length, closed, s_f[idx] - xi) - p_f[idx]
        dq = hermite_derivative(geo, ds, length, closed, s_f[idx] - xi)
        r = np.sqrt((d * d).sum(-1))
        f = r - car_length
        li, hii = lo[idx], hi[idx]
        up = f >= 0.0
        hii = np.where(up & ((hii < 0.0) | (xi < hii)), xi, hii)
        li = np.where(~up & (xi > li), xi, li)
        with np.errstate(divide="ignore", invalid="ignore"):
            fp = np.where(r > 0.0, -(d * dq).sum(-1) / np.where(r > 0.0, r, 1.0), 0.0)
            xn = np.where(fp > 1e-3, xi - f / np.where(fp > 1e-3, fp, 1.0), xi)
        newton = (fp > 1e-3) & (xn > li) & ((hii < 0.0) | (xn < hii))
        xn = np.where(newton, xn, np.where(hii >= 0.0, 0.5 * (li + hii), xi + 0.25 * car_length))
        done = np.abs(xn - xi) <= 1e-12 * car_length
        if it == 0:  # a straight car length: the chord is the arc (exactly, up to rounding)
            straight = f >= -1e-12
            xn = np.where(straight, xi, xn)
            done |= straight
        x[idx], lo[idx], hi[idx] = xn, li, hii
        live[idx[done]] = False
    return x


def chord_back_kernel(geo: np.ndarray, tk: np.ndarray, car_lengths: np.ndarray,
                      back: np.ndarray) -> None:
    """:func:`chord_back_offsets` of every track and car length of a run in one kernel
    launch, written into ``back[K, n_lengths, S]`` (``geo[K, S, 12]`` and ``tk[K, 6]`` as
    :func:`prepare` makes them)."""
    from .. import runtime

    runtime.ensure_init()
    from ..kernels.chord import kernel_chord_back

    if back.size == 0:
        return
    kernel_chord_back(np.ascontiguousarray(geo), np.ascontiguousarray(tk),
                      np.ascontiguousarray(car_lengths, dtype=np.float64), CHORD_NEWTON_STEPS,
                      back)


def train_back_table_kernel(prep: dict, car: np.ndarray, n_cars: int) -> np.ndarray:
    """:func:`train_back_table` in one kernel launch over every track and sample
    (:func:`tcoaster.kernels.chord.kernel_train_chain`; the same arithmetic, so the two
    agree to rounding)."""
    from .. import runtime

    runtime.ensure_init()
    from ..kernels.chord import kernel_train_chain

    k_count, s_max = prep["sc"].shape[:2]
    out = np.zeros((k_count, s_max, max(int(n_cars), 1)))
    if int(n_cars) > 0:
        kernel_train_chain(np.ascontiguousarray(prep["back"]), np.ascontiguousarray(prep["tk"]),
                           np.ascontiguousarray(car, dtype=np.float64), int(n_cars), out)
    return out


def train_back_table(prep: dict, car: np.ndarray, n_cars: int) -> np.ndarray:
    """The chord chain of one train: ``chain[K, S, n_cars]``, the arc distance (m) from the
    train's front point at sample ``i`` (``s = i ds``) back to car ``c``'s back point.

    Car 0's front is the train's front; car ``c``'s back is its front minus the chord back
    offset (``prep["back"]`` of its length, interpolated linearly at the front, as on a
    sample), and car ``c + 1``'s front is that back minus the gap ``car[c, 1]``. The kernels
    interpolate this table linearly at the train's front, so the cars' lookups are
    independent of each other (and ``db/ds`` is the table's slope, exactly consistent with
    the interpolated positions, which keeps the energy balance exact).
    """
    tk, back = prep["tk"], prep["back"]
    k_count, s_max = prep["sc"].shape[:2]
    out = np.zeros((k_count, s_max, max(int(n_cars), 1)))
    for k in range(k_count):
        ds, length, closed, n = float(tk[k, 0]), float(tk[k, 1]), tk[k, 2] > 0.5, int(tk[k, 3])
        s = np.arange(n) * ds
        f = s.copy()
        for c in range(int(n_cars)):
            li = int(car[c, 0])
            fw = f - length * np.floor(f / length) if closed else f
            i = np.clip(np.floor(fw / ds), 0, n - 2).astype(np.int64)
            w = (fw - i * ds) / ds
            d0, d1 = back[k, li, i], back[k, li, i + 1]
            b = f - (d0 + w * (d1 - d0))
            out[k, :n, c] = s - b
            f = b - car[c, 1]
    return out


def station_run_end(seg_beh: np.ndarray, seg_start: np.ndarray, n_seg: int, length: float,
                    closed: bool) -> np.ndarray:
    """Distance (m) from the start to the end of the station run holding each segment.

    A run is a maximal chain of station / shuttle-station segments; on a closed track a run
    through the start continues past ``length`` (the value then exceeds ``length``).
    """
    out = np.zeros(seg_beh.shape[0])
    is_st = np.isin(seg_beh[:n_seg], STATION_IDS)
    g = n_seg - 1
    end = seg_start[n_seg]
    if closed and is_st.all():
        out[:n_seg] = length
        return out
    head_end = 0.0
    if closed and is_st[0]:
        j = 0
        while j < n_seg and is_st[j]:
            j += 1
        head_end = seg_start[j]
    running_end = None
    for g in range(n_seg - 1, -1, -1):
        if not is_st[g]:
            running_end = None
            continue
        if running_end is None:
            running_end = seg_start[g + 1]
            if closed and g == n_seg - 1 and is_st[0]:
                running_end = length + head_end
        out[g] = running_end
    del end
    return out


def _smooth(a: np.ndarray, ds: float, closed: bool, width: float) -> np.ndarray:
    """Centred box average of ``a`` (axis 0) over ``width`` metres (periodic when closed)."""
    half = int(round(0.5 * width / ds))
    if half < 1 or a.shape[0] < 3:
        return a
    n = a.shape[0]
    if closed:
        core = a[:-1]
        idx = (np.arange(n - 1)[:, None] + np.arange(-half, half + 1)[None, :]) % (n - 1)
        out = core[idx].mean(axis=1)
        return np.concatenate([out, out[:1]], axis=0)
    idx = np.clip(np.arange(n)[:, None] + np.arange(-half, half + 1)[None, :], 0, n - 1)
    return a[idx].mean(axis=1)


def curvature_rate_width(width: float, car_lengths) -> float:
    """The box width (m) of the curvature rates ``ku'``, ``kb'`` in the heartline and seat
    g-forces: the track's roll-rate width ``width`` or the train's shortest car length,
    whichever is longer.

    A rigid car body's pitch and yaw follow the chord between its wheel assemblies, so its
    angular acceleration is the curvature's change across the car, ``(k(s + L/2) -
    k(s - L/2)) / L``: the box average of ``k'`` over the car length ``L``. Where curvature
    steps -- at every key point of a G1 track drawn with the thesis's editor, whose segments
    meet with equal tangents but not equal curvature -- the point-frame model would put an
    impulse ``h v^2 dk`` into the longitudinal (and, off centre, lateral) g of a rider ``h``
    above the track; averaged over the car it is ``h v^2 dk / L`` spread over ``L``
    (``docs/physics.md``, "G-forces").
    """
    lengths = [float(x) for x in np.atleast_1d(car_lengths)]
    return max(float(width), min(lengths)) if lengths else float(width)


def frame_smoothing(track, smoothing: float = FRAME_SMOOTHING_M) -> float:
    """The roll-rate smoothing width (m) of ``track`` in the heartline terms: ``smoothing``
    with linear roll, at most :data:`SMOOTH_ROLL_SMOOTHING_M` with ``rollInterpolation
    smooth`` (:func:`prepare`; ``docs/physics.md``, "G-forces")."""
    if getattr(track, "roll_interpolation", "linear") == "smooth":
        return min(smoothing, SMOOTH_ROLL_SMOOTHING_M)
    return smoothing


def heartline_terms(ku: np.ndarray, kb: np.ndarray, tau: np.ndarray, ds: float, closed: bool,
                    width: float = FRAME_SMOOTHING_M, rate_width: float | None = None
                    ) -> list[np.ndarray]:
    """Frame projections of ``u' = du/ds`` and ``u'' = d2u/ds2`` for the heartline, ``[5][S]``.

    With the frame equations ``t' = ku u + kb b``, ``u' = -ku t + tau b``,
    ``b' = -kb t - tau u`` (``tau = u'.b``, the frame's rate of roll about ``t``)::

        u'.t = -ku,   u'.b = tau,
        u''.t = -ku' - tau kb,   u''.u = -(ku^2 + tau^2),   u''.b = tau' - ku kb.

    Returns ``[u'.t, u'.b, u''.t, u''.u, u''.b]`` (columns ``SC_DUT .. SC_DDUB``). Only the
    roll rate is smoothed: ``tau`` is box-averaged over ``width`` m, and the rates of change
    ``tau'``, ``ku'`` are central differences of the averaged ``tau``, ``ku``, averaged again
    (a roll-rate jump ``d tau`` at a key point -- the true lateral impulse ``h v d tau`` at the
    heartline -- becomes a lateral acceleration ``~h v^2 d tau / width`` spread over ~2 width).
    Working with frame scalars, not with world-space vectors, matters: averaging the vector
    ``u''`` over a window in which ``u`` turns by ``tau width`` rad shrinks its ``-tau^2 u``
    part, which on a roll about the heartline must cancel the centreline's curvature.
    """
    tau_s = _smooth(tau, ds, closed, width)
    ku_s = _smooth(ku, ds, closed, width)
    dtau = _smooth(_periodic_gradient(tau_s, ds, closed), ds, closed, width)
    dku = _smooth(_periodic_gradient(ku_s, ds, closed), ds, closed,
                  width if rate_width is None else rate_width)
    return [-ku, tau_s, -dku - tau_s * kb, -(ku * ku + tau_s * tau_s), dtau - ku * kb]


def prepare(table: TrackTable, car_lengths: np.ndarray,
            smoothing: float = FRAME_SMOOTHING_M, backend: str = "kernel"
            ) -> dict[str, np.ndarray]:
    """Kernel-ready geometry of every track of ``table`` for the given distinct car lengths.

    ``smoothing`` (m) is the averaging window of the roll rate in the heartline terms
    (:func:`heartline_terms`) of tracks with linear roll; tracks with
    ``rollInterpolation smooth`` use at most :data:`SMOOTH_ROLL_SMOOTHING_M`; 0 turns it off.
    ``backend`` ``"kernel"`` finds the chord back offsets of every track at once in
    :func:`tcoaster.kernels.chord.kernel_chord_back` (Taichi initialized on first use);
    ``"numpy"`` runs :func:`chord_back_offsets` per track (the NumPy twins' pure-NumPy path).
    The two agree to rounding.

    Returns a dict with ``geo[K,S,12]``, ``sc[K,S,11]``, ``samp_seg[K,S]`` (int32),
    ``back[K,n_lengths,S]``, ``tk[K,6]``, ``seg_start[K,G+1]``, ``seg_beh[K,G]`` (int32),
    ``seg_par[K,G,4]``, ``run_end[K,G]``, ``n_seg[K]`` (int32); layouts in
    :mod:`tcoaster.kernels.physics`.
    """
    if backend != "numpy":
        return _prepare_kernel(table, car_lengths, smoothing)
    k_count, s_max = table.position.shape[:2]
    geo = np.zeros((k_count, s_max, 12))
    sc = np.zeros((k_count, s_max, 11))
    back = np.zeros((k_count, len(car_lengths), s_max))
    run_end = np.zeros(table.seg_behavior.shape)
    for k in range(k_count):
        n = int(table.n_samples[k])
        ds = float(table.ds[k])
        closed = bool(table.closed[k])
        t = table.tangent[k, :n]
        u = table.up[k, :n]
        b = table.binormal[k, :n]
        du_raw = _periodic_gradient(u, ds, closed)
        geo[k, :n, 0:3] = table.position[k, :n]
        geo[k, :n, 3:6] = t
        geo[k, :n, 6:9] = u
        geo[k, :n, 9:12] = du_raw
        kap = table.curvature[k, :n]
        ku = (kap * u).sum(-1)
        kb = (kap * b).sum(-1)
        width = frame_smoothing(table.tracks[k], smoothing)
        cols = [table.position[k, :n, 1], t[:, 1], ku, kb, u[:, 1], b[:, 1],
                *heartline_terms(ku, kb, (du_raw * b).sum(-1), ds, closed, width,
                                 curvature_rate_width(width, car_lengths))]
        sc[k, :n] = np.stack(cols, axis=-1)
        for j, cl in enumerate(car_lengths):
            back[k, j, :n] = chord_back_offsets(geo[k, :n], ds, float(table.length[k]), closed,
                                                n, float(cl))
        ng = int(table.n_segments[k])
        run_end[k] = station_run_end(table.seg_behavior[k], table.seg_start[k], ng,
                                     float(table.length[k]), closed)
    tk = np.stack([table.ds, table.length, table.closed.astype(np.float64),
                   table.n_samples.astype(np.float64), 1.0 / table.ds, 1.0 / table.length],
                  axis=-1)
    return {
        "geo": geo, "sc": sc, "sc_rows": kernel_rows(sc, table), "samp_seg": np.ascontiguousarray(table.segment, dtype=np.int32),
        "back": back, "tk": np.ascontiguousarray(tk),
        "seg_start": np.ascontiguousarray(table.seg_start),
        "seg_beh": np.ascontiguousarray(table.seg_behavior, dtype=np.int32),
        "seg_par": np.ascontiguousarray(table.seg_params), "run_end": run_end,
        "n_seg": np.ascontiguousarray(table.n_segments, dtype=np.int32),
    }


def _track_numbers(table: TrackTable) -> np.ndarray:
    """``tk[K, 6]``: ds, length, closed, n_samples, 1 / ds, 1 / length of every track."""
    return np.ascontiguousarray(np.stack(
        [table.ds, table.length, table.closed.astype(np.float64),
         table.n_samples.astype(np.float64), 1.0 / table.ds, 1.0 / table.length], axis=-1))


def _prepare_kernel(table: TrackTable, car_lengths: np.ndarray, smoothing: float) -> dict:
    """:func:`prepare` in two kernel launches (:func:`tcoaster.kernels.prep.kernel_prep_rows`,
    :func:`tcoaster.kernels.chord.kernel_chord_back`) instead of NumPy per track."""
    from .. import runtime

    runtime.ensure_init()
    from ..kernels import train as kt
    from ..kernels.prep import kernel_prep_rows

    k_count, s_max = table.position.shape[:2]
    tk = _track_numbers(table)
    half = np.array([int(round(0.5 * frame_smoothing(table.tracks[k], smoothing)
                               / float(table.ds[k]))) for k in range(k_count)], dtype=np.int32)
    half_rate = np.array([int(round(0.5 * curvature_rate_width(
        frame_smoothing(table.tracks[k], smoothing), car_lengths) / float(table.ds[k])))
        for k in range(k_count)], dtype=np.int32)
    geo = np.zeros((k_count, s_max, 12))
    rows = np.zeros((k_count, s_max, kt.NSC_ROW))
    c = np.ascontiguousarray
    with per_track_cpu_tasks():  # one CPU task per track (the kernel's docstring)
        kernel_prep_rows(c(table.position), c(table.tangent), c(table.up), c(table.curvature),
                         tk, half, half_rate, c(table.segment, dtype=np.int32),
                         c(table.seg_start), c(table.seg_behavior, dtype=np.int32),
                         c(table.n_segments, dtype=np.int32), geo, rows,
                         np.zeros((k_count, s_max, 4)))
    back = np.zeros((k_count, len(car_lengths), s_max))
    chord_back_kernel(geo, tk, car_lengths, back)
    run_end = np.zeros(table.seg_behavior.shape)
    for k in range(k_count):
        run_end[k] = station_run_end(table.seg_behavior[k], table.seg_start[k],
                                     int(table.n_segments[k]), float(table.length[k]),
                                     bool(table.closed[k]))
    return {
        "geo": geo, "sc": rows[..., :kt.NSC], "sc_rows": rows.reshape(k_count * s_max, kt.NSC_ROW),
        "samp_seg": c(table.segment, dtype=np.int32), "back": back, "tk": tk,
        "seg_start": c(table.seg_start), "seg_beh": c(table.seg_behavior, dtype=np.int32),
        "seg_par": c(table.seg_params), "run_end": run_end,
        "n_seg": c(table.n_segments, dtype=np.int32),
    }


def kernel_rows(sc: np.ndarray, table: TrackTable) -> np.ndarray:
    """The physics kernel's per-sample rows, ``[K * S, NSC_ROW]`` (track-major).

    The ``NSC`` scalars of ``sc``, then the sample's segment lookup: ``SC_SEG`` (its
    segment), ``SC_NEXT`` (where the next segment starts, m; ``inf`` after the last),
    ``SC_BEH`` (the segment's behaviour code), all float64, so a car finds its behaviour in
    the row it already reads (``func_eval`` searches only past ``SC_NEXT``); and ``SC_DYB``,
    ``SC_DYC``: dy/ds of the cubic Hermite through ``(Y, TY)`` at samples ``i`` and ``i + 1``
    is ``TY_i + w (DYB_i + w DYC_i)`` for the weight ``w`` in the interval, with
    ``DYB = 6 d - 4 TY_i - 2 TY_{i+1}``, ``DYC = 3 (TY_i + TY_{i+1}) - 6 d``,
    ``d = (Y_{i+1} - Y_i) / ds`` (the derivative of ``kernels.train.func_hermite``, in powers
    of w; the NumPy reference keeps the Hermite form).
    """
    from ..kernels import train as kt

    k_count, s_max = sc.shape[:2]
    rows = np.zeros((k_count, s_max, kt.NSC_ROW))
    rows[..., :kt.NSC] = sc
    g = np.asarray(table.segment, dtype=np.int64)[:, :s_max]
    ng = np.asarray(table.n_segments, dtype=np.int64)[:, None]
    kk = np.arange(k_count)[:, None]
    nxt = np.minimum(g + 1, table.seg_start.shape[1] - 1)
    rows[..., kt.SC_SEG] = g
    rows[..., kt.SC_NEXT] = np.where(g + 1 < ng, table.seg_start[kk, nxt], np.inf)
    rows[..., kt.SC_BEH] = np.asarray(table.seg_behavior)[kk, np.minimum(g, ng - 1)]
    y, m = sc[..., kt.SC_Y], sc[..., kt.SC_TY]
    d = (y[:, 1:] - y[:, :-1]) / np.asarray(table.ds, dtype=np.float64)[:, None]
    rows[:, :-1, kt.SC_DYB] = 6.0 * d - 4.0 * m[:, :-1] - 2.0 * m[:, 1:]
    rows[:, :-1, kt.SC_DYC] = 3.0 * (m[:, :-1] + m[:, 1:]) - 6.0 * d
    return rows.reshape(k_count * s_max, kt.NSC_ROW)


def segment_at(prep: dict, k: int, s: float) -> int:
    """Segment index holding arc length ``s`` (folded on a closed track) of track ``k``."""
    length = prep["tk"][k, 1]
    if prep["tk"][k, 2] > 0.5:
        s = s - length * np.floor(s / length)
    ng = int(prep["n_seg"][k])
    g = int(np.searchsorted(prep["seg_start"][k, 1:ng], s, side="right"))
    return min(max(g, 0), ng - 1)
