"""Fit cubic Bézier segments and their roll to sampled frames (the NL2 CSV import).

The algorithm (``docs/interchange.md`` has the reasoning):

1. **Positions.** Schneider's recursive least-squares fit ("An algorithm for automatically
   fitting digitized curves", Graphics Gems, 1990) with the end tangents taken from the samples'
   Front vectors: chord-length parameters, least-squares handle lengths along the two end
   tangents, up to :data:`REPARAMETERIZE` Newton reparameterizations, and a split at the worst
   sample when a sample, or a midpoint between two (:func:`densify`), is farther than
   ``tolerance`` from the curve or the curve's tangent is more than ``angle_tolerance_deg`` off
   the sample's Front. Every key point is a sample and
   both segments meeting there use its Front, so the track is G1 at every joint.
2. **Roll.** The track is built with zero roll (rotation-minimizing frame, up vector = the first
   row's Up); at every sample the signed angle from that frame's up to the row's Up about the
   tangent is measured and unwrapped along the track. A segment's roll is the angle at its end
   minus the angle at its start. The roll is first taken as ``rollInterpolation smooth``
   (PCHIP through the key points' angles, :func:`_pchip_residual`): a segment whose interior
   samples stray more than ``angle_tolerance_deg`` from it is split at the worst sample and
   the whole step repeats with the new frame (at most :data:`MAX_SMOOTH_ROUNDS` rounds). The
   smooth roll is kept unless samples still stray or the roll rate jumps at a sample
   (:func:`rate_jumps_at_rows`) or between two (:func:`roll_kinks`), which PCHIP cannot
   follow; then the roll is linear in arc length within each segment and the same splitting
   runs against the straight line (rows with scatter forced to this fit go there at once).
3. **Roll-rate jumps between samples** (:func:`roll_kinks`, linear roll): where the sampled
   roll shows a jump of the roll rate inside an interval, a sample is inserted there and steps
   1 and 2 run once more, so the jump becomes a key point instead of being smeared over the
   interval.

That is the ``exact`` fit, for rows without scatter (tcoaster's own exports). Rows that
scatter (real NL2 exports) get the ``noisy`` fit of :mod:`tcoaster.track.nl2noise` instead;
:func:`fit_samples` picks by the scatter it estimates from the rows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..errors import OptionError
from .model import Segment, Track
from .nl2noise import KNOT_SPACING_M, estimate_noise, fit_noisy, is_noisy

#: Newton reparameterizations tried before a segment is split.
REPARAMETERIZE = 6
#: Sample spacing (m, at most) of the tables the roll is measured on ...
ROLL_DS = 0.02
#: ... unless that would take more samples than this (very long tracks).
MAX_ROLL_SAMPLES = 200_000
#: Rounds of roll-driven splitting before giving up (each splits every offending segment).
MAX_ROUNDS = 60
#: The same for the smooth (PCHIP) roll, tried first; a roll it cannot follow within the
#: angle tolerance in these rounds (roll-rate jumps) gets the linear roll instead.
MAX_SMOOTH_ROUNDS = 12
#: Ends closer than this many median sample spacings, with the gap along both end Fronts,
#: make a circuit whose closing segment is fitted across the gap.
CLOSING_GAP_SPACINGS = 2.0
#: Largest angle (degrees) between the end Fronts and the closing gap for a circuit.
CLOSING_ANGLE_DEG = 5.0
#: How rows are fitted: detect from their scatter, as exact data, or as measurements.
FIT_MODES: tuple[str, ...] = ("auto", "exact", "noisy")
#: Shortest key-point spacing of a noisy fit (m).
MIN_KNOT_SPACING_M = 0.5


@dataclass(frozen=True, eq=False)
class FitResult:
    """What :func:`fit_samples` returns.

    Attributes
    ----------
    track : Track
        The fitted track.
    max_position_error_m : float
        Largest distance from a sample to the fitted curve (m).
    max_up_error_deg : float
        Largest angle between a sample's Up and the rebuilt up vector there (degrees).
    max_front_error_deg : float
        Largest angle between a sample's Front and the fitted tangent (degrees).
    rounds : int
        Roll-fitting rounds used (of the last pass).
    inserted : int
        Samples inserted where the roll rate jumps between two rows (:func:`roll_kinks`).
    mode : str
        ``"exact"`` or ``"noisy"``: how the rows were fitted (:func:`fit_samples`).
    noise : tuple of 3 float
        Scatter estimated from the rows (:func:`~tcoaster.track.nl2noise.estimate_noise`):
        positions (m), Front and Up (rad).
    """

    track: Track
    max_position_error_m: float
    max_up_error_deg: float
    max_front_error_deg: float
    rounds: int
    inserted: int = 0
    mode: str = "exact"
    noise: tuple = (0.0, 0.0, 0.0)


def _bezier(ctrl: np.ndarray, u: np.ndarray, order: int = 0) -> np.ndarray:
    p0, p1, p2, p3 = ctrl
    u = u[:, None]
    v = 1.0 - u
    if order == 0:
        return v ** 3 * p0 + 3 * v * v * u * p1 + 3 * v * u * u * p2 + u ** 3 * p3
    if order == 1:
        return 3 * (v * v * (p1 - p0) + 2 * v * u * (p2 - p1) + u * u * (p3 - p2))
    return 6 * (v * (p2 - 2 * p1 + p0) + u * (p3 - 2 * p2 + p1))


def _unit_rows(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def densify(points: np.ndarray, tangents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Samples with a midpoint inserted between each pair: ``[2N - 1, 3]`` points and unit
    tangents. A midpoint lies on the cubic Hermite curve through the two samples with their
    Fronts scaled to the chord (the cubic Bézier with handles of a third of the chord)."""
    p0, p1, t0, t1 = points[:-1], points[1:], tangents[:-1], tangents[1:]
    h = np.linalg.norm(p1 - p0, axis=1)[:, None]
    mid = 0.5 * (p0 + p1) + h / 8.0 * (t0 - t1)
    mid_t = _unit_rows(1.5 * (p1 - p0) - h / 4.0 * (t0 + t1))
    n = len(points)
    out_p = np.empty((2 * n - 1, 3))
    out_t = np.empty((2 * n - 1, 3))
    out_p[0::2], out_p[1::2] = points, mid
    out_t[0::2], out_t[1::2] = tangents, mid_t
    return out_p, out_t


class _Fitter:
    """Position fitting of a dense chain ``P[M, 3]`` with unit tangents ``T[M, 3]`` (samples at
    even indices, midpoints between them at odd ones; key points only at samples)."""

    def __init__(self, points: np.ndarray, tangents: np.ndarray, tolerance: float,
                 angle_tolerance_deg: float) -> None:
        self.p, self.t = densify(points, tangents)
        self.tol = tolerance
        self.cos_tol = math.cos(math.radians(angle_tolerance_deg))

    def _least_squares(self, pts: np.ndarray, u: np.ndarray, t0: np.ndarray,
                       t1: np.ndarray) -> np.ndarray:
        p0, p3 = pts[0], pts[-1]
        v = 1.0 - u
        b0, b1, b2, b3 = v ** 3, 3 * v * v * u, 3 * v * u * u, u ** 3
        a1 = b1[:, None] * t0
        a2 = b2[:, None] * t1
        c = np.array([[np.sum(a1 * a1), np.sum(a1 * a2)], [np.sum(a1 * a2), np.sum(a2 * a2)]])
        rest = pts - np.outer(b0 + b1, p0) - np.outer(b2 + b3, p3)
        x = np.array([np.sum(rest * a1), np.sum(rest * a2)])
        chord = float(np.linalg.norm(p3 - p0))
        arc = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
        det = c[0, 0] * c[1, 1] - c[0, 1] ** 2
        alpha = None
        if abs(det) > 1e-12 * max(1.0, c[0, 0] * c[1, 1]):
            alpha = np.linalg.solve(c, x)
            if not (np.all(alpha > 1e-3 * arc) and np.all(alpha < arc)):
                alpha = None
        if alpha is None:
            alpha = np.array([chord, chord]) / 3.0
        return np.array([p0, p0 + alpha[0] * t0, p3 + alpha[1] * t1, p3])

    @staticmethod
    def _newton(ctrl: np.ndarray, pts: np.ndarray, u: np.ndarray) -> np.ndarray:
        d = _bezier(ctrl, u) - pts
        d1 = _bezier(ctrl, u, 1)
        d2 = _bezier(ctrl, u, 2)
        num = np.sum(d * d1, axis=1)
        den = np.sum(d1 * d1, axis=1) + np.sum(d * d2, axis=1)
        step = np.divide(num, den, out=np.zeros_like(num), where=np.abs(den) > 1e-300)
        out = np.clip(u - step, 0.0, 1.0)
        out[0], out[-1] = 0.0, 1.0
        if np.any(np.diff(out) <= 0.0):  # keep the order of the samples
            return u
        return out

    def _errors(self, ctrl, pts, tans, u):
        dist = np.linalg.norm(_bezier(ctrl, u) - pts, axis=1)
        d1 = _bezier(ctrl, u, 1)
        speed = np.linalg.norm(d1, axis=1)
        cos = np.sum(d1 * tans, axis=1) / np.maximum(speed, 1e-300)
        bad = np.maximum(dist / self.tol, np.where(cos >= self.cos_tol, 0.0, 2.0 - cos))
        return dist, cos, bad

    def fit_piece(self, i0: int, i1: int) -> tuple[np.ndarray, np.ndarray, int | None]:
        """Best single cubic for samples ``i0..i1``: ``(ctrl, u, worst)``, ``worst`` is None
        when the cubic is within tolerance, else the sample to split at."""
        pts = self.p[i0:i1 + 1]
        tans = self.t[i0:i1 + 1]
        t0, t1 = self.t[i0], -self.t[i1]
        if i1 - i0 <= 2:  # neighbouring samples: the Hermite cubic, exact at the midpoint
            chord = float(np.linalg.norm(pts[-1] - pts[0]))
            ctrl = np.array([pts[0], pts[0] + t0 * chord / 3, pts[-1] + t1 * chord / 3,
                             pts[-1]])
            return ctrl, np.linspace(0.0, 1.0, i1 - i0 + 1), None
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        u = cum / cum[-1]
        best = None
        for _ in range(REPARAMETERIZE + 1):
            ctrl = self._least_squares(pts, u, t0, t1)
            for _ in range(2):
                u = self._newton(ctrl, pts, u)
            _, _, bad = self._errors(ctrl, pts, tans, u)
            score = float(bad[1:-1].max())
            if best is None or score < best[0]:
                best = (score, ctrl, u.copy(), bad)
            if score <= 1.0:
                return ctrl, u, None
        _, ctrl, u, bad = best
        worst = i0 + 1 + int(np.argmax(bad[1:-1]))
        worst = min(max(2 * ((worst + 1) // 2), i0 + 2), i1 - 2)  # a sample, inside
        return ctrl, u, worst

    def fit(self, i0: int, i1: int) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
        """Pieces ``(i0, i1, ctrl, u)`` covering samples ``i0..i1`` within tolerance (sample
        indices; ``u`` holds the curve parameter of each sample)."""
        return [(a // 2, b // 2, ctrl, u[0::2]) for a, b, ctrl, u in self._fit(2 * i0, 2 * i1)]

    def _fit(self, i0: int, i1: int) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
        out = []
        stack = [(i0, i1)]
        while stack:
            a, b = stack.pop()
            ctrl, u, worst = self.fit_piece(a, b)
            if worst is None:
                out.append((a, b, ctrl, u))
            else:
                stack.append((worst, b))
                stack.append((a, worst))
        return out


def detect_closed(points: np.ndarray, fronts: np.ndarray, tolerance: float) -> str:
    """``"repeat"`` when the last sample repeats the first (within ``tolerance``) with the same
    Front (within :data:`CLOSING_ANGLE_DEG`), ``"gap"`` when the ends are at most
    :data:`CLOSING_GAP_SPACINGS` median spacings apart with both end Fronts along the gap, else
    ``"open"``."""
    gap = points[0] - points[-1]
    dist = float(np.linalg.norm(gap))
    cos_tol = math.cos(math.radians(CLOSING_ANGLE_DEG))
    if dist <= tolerance:
        return "repeat" if float(fronts[0] @ fronts[-1]) >= cos_tol else "open"
    spacing = float(np.median(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    if dist <= CLOSING_GAP_SPACINGS * spacing:
        g = gap / dist
        if float(g @ fronts[0]) >= cos_tol and float(g @ fronts[-1]) >= cos_tol:
            return "gap"
    return "open"


def _signed_angles(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sum(np.cross(a, b) * axis, axis=1), np.sum(a * b, axis=1))


def _frames_at_samples(track: Track, pieces, n_points: int):
    """Tangent and roll-free reference up of ``track`` at every sample, and its arc length."""
    from ..geometry.table import build_table
    from ..geometry.reference import gl_length

    length = float(build_table(track, ds=1e12).length[0])
    table = build_table(track, ds=max(ROLL_DS, length / MAX_ROLL_SAMPLES))
    n = int(table.n_samples[0])
    ds = float(table.ds[0])
    s = np.zeros(n_points)
    tangent = np.zeros((n_points, 3))
    n_int = table.arc.shape[2] - 1
    for g, (a, b, ctrl, u) in enumerate(pieces):
        j = np.minimum((u * n_int).astype(int), n_int - 1)
        local = table.arc[0, g, j] + gl_length(ctrl[None], j / n_int, u)
        s[a:b + 1] = table.seg_start[0, g] + local
        tangent[a:b + 1] = _unit_rows(_bezier(ctrl, u, 1))
    idx = np.clip(np.rint(s / ds).astype(int), 0, n - 1)
    t_a = table.tangent[0, idx]
    r_a = table.up[0, idx]  # zero roll: the reference (rmf) up
    # carry r_a by the smallest rotation taking t_a onto the exact tangent
    denom = np.maximum(1.0 + np.sum(t_a * tangent, axis=1), 1e-12)
    r = r_a - (np.sum(r_a * tangent, axis=1) / denom)[:, None] * (t_a + tangent)
    r -= np.sum(r * tangent, axis=1)[:, None] * tangent
    return s, tangent, _unit_rows(r)


def _make_track(pieces, rolls, name, style, closed, up0, smooth: bool = False) -> Track:
    segs = []
    for (a, b, ctrl, u), roll in zip(pieces, rolls):
        c = np.round(ctrl, 9)
        segs.append(Segment(tuple(c[0]), tuple(c[1]), tuple(c[2]), tuple(c[3]),
                            roll_deg=round(float(roll), 9) + 0.0))
    return Track(name, tuple(segs), closed=closed, up_vector=tuple(float(x) for x in up0),
                 style=style, roll_interpolation="smooth" if smooth else "linear")


def fit_samples(samples, *, tolerance: float = 0.01, angle_tolerance_deg: float = 0.1,
                name: str = "imported", style: str = "default",
                closed: bool | None = None, mode: str = "auto",
                knot_spacing: float | None = None) -> FitResult:
    """Fit a track to NL2 samples (:class:`~tcoaster.track.nl2csv.Nl2Samples`).

    Parameters
    ----------
    samples : Nl2Samples
        Checked rows (positions, Front, Left, Up).
    tolerance : float
        Largest distance (m) from a sample to the fitted centreline.
    angle_tolerance_deg : float
        Largest angle (degrees) between a sample's Front and the fitted tangent, and the
        largest roll residual (degrees) between a sample's Up and the rebuilt up vector.
    name, style : str
        Of the new track.
    closed : bool, optional
        ``None`` detects a circuit (:func:`detect_closed`); True forces one (the closing
        segment is fitted across the gap, or the last sample is snapped onto the first when
        they coincide); False makes an open track.
    mode : {"auto", "exact", "noisy"}
        ``exact`` fits the rows as exact data (the algorithm above: ``rollInterpolation
        smooth`` unless the roll rate jumps, then ``linear``); ``noisy`` fits them as
        measurements (:mod:`tcoaster.track.nl2noise`: least-squares splines, key points every
        ``knot_spacing`` m, ``rollInterpolation smooth``); ``auto`` (default) picks ``noisy``
        when the scatter estimated from the rows is above
        :data:`~tcoaster.track.nl2noise.NOISE_FLOOR_M` / ``NOISE_FLOOR_RAD``.
    knot_spacing : float, optional
        Arc length (m) between key points of a noisy fit (default
        :data:`~tcoaster.track.nl2noise.KNOT_SPACING_M`).

    Returns
    -------
    FitResult
    """
    for label, value in (("tolerance", tolerance), ("angle tolerance", angle_tolerance_deg)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not (math.isfinite(value) and value > 0):
            raise OptionError(f"import: {label} must be a positive number, found {value!r}")
    fit_mode = mode
    if fit_mode not in FIT_MODES:
        raise OptionError(f"--fit: expected one of {', '.join(FIT_MODES)}, found {mode!r}")
    spacing = KNOT_SPACING_M if knot_spacing is None else knot_spacing
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)) or \
            not (math.isfinite(spacing) and spacing >= MIN_KNOT_SPACING_M):
        raise OptionError(f"--knot-spacing: expected a length >= {MIN_KNOT_SPACING_M:g} m, "
                          f"found {knot_spacing!r}")
    points = samples.position.copy()
    fronts = _unit_rows(samples.front)
    ups = samples.up
    mode = detect_closed(points, fronts, tolerance)
    if closed is False:
        mode = "open"
    elif closed is True and mode == "open":
        mode = "repeat" if float(np.linalg.norm(points[0] - points[-1])) <= tolerance \
            else "gap"
    if mode == "repeat":
        points[-1], fronts[-1] = points[0], fronts[0]
    elif mode == "gap":
        points = np.vstack([points, points[:1]])
        fronts = np.vstack([fronts, fronts[:1]])
        ups = np.vstack([ups, ups[:1]])
    is_closed = mode != "open"
    noise = estimate_noise(points, fronts, ups)
    if fit_mode == "noisy" or (fit_mode == "auto" and is_noisy(noise)):
        return _noisy_result(points, fronts, ups, mode, noise, spacing, name, style)
    fit, kinks, (points, fronts, ups) = _exact_fit(
        points, fronts, ups, tolerance, angle_tolerance_deg, name, style, is_closed,
        smooth_first=not is_noisy(noise))
    pieces, theta, residual = fit["pieces"], fit["theta"], fit["residual"]
    tangent, ref = fit["tangent"], fit["ref"]
    rolls = np.degrees(np.diff(fit["knots"]))
    track = _make_track(pieces, rolls, name, style, is_closed, ups[0], fit["smooth"])
    pos_err = max(float(np.max(np.linalg.norm(_bezier(c, u) - points[a:b + 1], axis=1)))
                  for a, b, c, u in pieces)
    front_cos = np.sum(tangent * fronts, axis=1)
    phi = (theta - residual)[:, None]
    rebuilt = np.cos(phi) * ref + np.sin(phi) * np.cross(tangent, ref)
    up_cos = np.sum(rebuilt * _unit_rows(ups), axis=1)
    return FitResult(track=track, max_position_error_m=pos_err,
                     max_up_error_deg=float(np.degrees(np.arccos(np.clip(up_cos.min(), -1, 1)))),
                     max_front_error_deg=float(np.degrees(np.arccos(np.clip(front_cos.min(),
                                                                            -1, 1)))),
                     rounds=fit["rounds"], inserted=len(kinks), mode="exact", noise=noise)


def _exact_fit(points, fronts, ups, tolerance, angle_tolerance_deg, name, style, is_closed,
               smooth_first: bool):
    """The exact fit's chain (module docstring): with ``smooth_first`` the smooth (PCHIP)
    roll, kept unless a row strays from it or the rows show roll-rate jumps; else (and on
    rows with scatter, forced to the exact fit, where every row would be a key point) the
    linear roll with rows inserted at roll-rate jumps between rows. Returns the fit, the
    inserted kinks and the (possibly extended) rows."""
    tol_rad = math.radians(angle_tolerance_deg)
    if smooth_first:
        fit = _fit_chain(points, fronts, ups, tolerance, angle_tolerance_deg, name, style,
                         is_closed, smooth=True)
        if not (roll_kinks(fit["s"], fit["theta"], tol_rad) or fit["worst"] > tol_rad
                or rate_jumps_at_rows(fit["s"], fit["theta"], tol_rad)):
            return fit, [], (points, fronts, ups)
    fit = _fit_chain(points, fronts, ups, tolerance, angle_tolerance_deg, name, style,
                     is_closed)
    kinks = roll_kinks(fit["s"], fit["theta"], tol_rad)
    if kinks:  # put a sample where the roll rate jumps between two samples, and fit again
        points, fronts, ups = _insert_kinks(points, fronts, ups, fit["s"], fit["theta"], kinks)
        fit = _fit_chain(points, fronts, ups, tolerance, angle_tolerance_deg, name, style,
                         is_closed)
    return fit, kinks, (points, fronts, ups)


def _noisy_result(points, fronts, ups, closing, noise, knot_spacing, name, style) -> FitResult:
    closing = "open" if closing == "open" else "repeat"  # a gap has been closed by a row
    fit = fit_noisy(points, fronts, ups, closing, noise, float(knot_spacing), name, style)
    return FitResult(track=fit["track"], max_position_error_m=float(fit["distance"].max()),
                     max_up_error_deg=float(np.degrees(np.abs(fit["roll"]).max())),
                     max_front_error_deg=float(np.degrees(fit["front"].max())), rounds=1,
                     inserted=0, mode="noisy", noise=noise)


def _pchip_residual(theta: np.ndarray, s: np.ndarray, pieces, knots: np.ndarray,
                    closed: bool) -> np.ndarray:
    """``theta`` minus the roll that ``rollInterpolation smooth`` (PCHIP through ``knots`` at
    the key rows) gives at every row."""
    from ..geometry.table import roll_at, roll_profile

    starts = np.array([a for a, _, _, _ in pieces] + [pieces[-1][1]])
    seg_len = np.diff(s[starts])
    roll = np.diff(knots)
    probe = SimpleNamespace(roll_interpolation="smooth", closed=closed)  # what it reads
    profile = roll_profile([probe], np.array([0, len(pieces)]), seg_len, roll)
    out = np.zeros_like(theta)
    for g, (a, b, _, _) in enumerate(pieces):
        frac = np.clip((s[a:b + 1] - s[a]) / max(seg_len[g], 1e-300), 0.0, 1.0)
        at = roll_at(profile, roll, seg_len, np.full(b - a + 1, g), frac)
        out[a:b + 1] = theta[a:b + 1] - (knots[0] + at)
    return out


def _fit_chain(points, fronts, ups, tolerance, angle_tolerance_deg, name, style,
               is_closed, smooth: bool = False) -> dict:
    """Steps 1 and 2 of the module docstring on one chain of samples; with ``smooth`` the roll
    residuals are taken against the PCHIP roll of ``rollInterpolation smooth`` (at most
    :data:`MAX_SMOOTH_ROUNDS` rounds), else against the linear roll."""
    n = len(points)
    fitter = _Fitter(points, fronts, float(tolerance), float(angle_tolerance_deg))
    pieces = fitter.fit(0, n - 1)
    up0 = ups[0]
    tol_rad = math.radians(angle_tolerance_deg)
    rounds = 0
    while True:
        rounds += 1
        track = _make_track(pieces, [0.0] * len(pieces), name, style, is_closed, up0)
        s, tangent, ref = _frames_at_samples(track, pieces, n)
        want = ups - np.sum(ups * tangent, axis=1)[:, None] * tangent
        theta = np.unwrap(_signed_angles(ref, _unit_rows(want), tangent))
        theta -= theta[0]
        knots = np.array([theta[a] for a, _, _, _ in pieces] + [theta[-1]])
        splits = []
        residual = np.zeros(n)
        if smooth:
            residual = _pchip_residual(theta, s, pieces, knots, is_closed)
        for g, (a, b, _, _) in enumerate(pieces):
            if not smooth:
                frac = (s[a:b + 1] - s[a]) / (s[b] - s[a])
                residual[a:b + 1] = theta[a:b + 1] - (knots[g] + (knots[g + 1] - knots[g])
                                                      * frac)
            if b - a > 1:
                worst = int(np.argmax(np.abs(residual[a + 1:b]))) + a + 1
                if abs(residual[worst]) > tol_rad:
                    splits.append((g, worst))
        if not splits or rounds >= (MAX_SMOOTH_ROUNDS if smooth else MAX_ROUNDS):
            break
        new = []
        at = dict(splits)
        for g, piece in enumerate(pieces):
            if g in at:
                a, b = piece[0], piece[1]
                new += fitter.fit(a, at[g]) + fitter.fit(at[g], b)
            else:
                new.append(piece)
        pieces = new
    return {"pieces": pieces, "knots": knots, "theta": theta, "residual": residual, "s": s,
            "tangent": tangent, "ref": ref, "rounds": rounds, "smooth": smooth,
            "worst": float(np.abs(residual).max())}


def roll_kinks(s: np.ndarray, theta: np.ndarray, tol_rad: float) -> list[tuple[int, float, float]]:
    """Where the roll rate jumps between two samples: ``(i, a, angle)`` for a jump inside the
    interval from sample ``i`` to ``i + 1`` at the fraction ``a`` of it, with the roll
    ``angle`` (rad) there.

    A jump ``D`` of the roll rate at the fraction ``a`` of an interval changes the slope of the
    sampled roll by ``D (1 - a)`` at sample ``i`` and by ``D a`` at sample ``i + 1``; joining
    the samples by a straight line misses the roll there by ``|D| h a (1 - a)``. Only jumps
    missed by more than a quarter of ``tol_rad``, with quiet neighbours, are reported.
    """
    h = np.diff(s)
    slope = np.diff(theta) / h
    change = np.diff(slope)  # change[k]: at sample k + 1
    out = []
    for i in range(1, len(s) - 2):
        ci, cj = change[i - 1], change[i]
        total = ci + cj
        if ci * cj <= 0.0:
            continue
        a = cj / total
        if not 0.02 < a < 0.98 or abs(total) * h[i] * a * (1 - a) < 0.25 * tol_rad:
            continue
        quiet = (i < 2 or abs(change[i - 2]) < 0.1 * abs(total)) and \
            (i + 1 >= len(change) or abs(change[i + 1]) < 0.1 * abs(total))
        if quiet:
            out.append((i, float(a), float(theta[i] + slope[i - 1] * a * h[i])))
    return out


def rate_jumps_at_rows(s: np.ndarray, theta: np.ndarray, tol_rad: float) -> int:
    """How many rows the roll rate jumps at: the slope of the sampled roll changes there by
    ``D`` with ``|D| h >= tol_rad`` (``h`` the row spacing) while it changes by less than a
    tenth of that at both neighbours. A smooth roll (PCHIP, continuous roll rate) changes its
    slope gradually from row to row; a linear roll's key point on a row does not, and PCHIP
    through rows there would miss the roll between them by up to about ``|D| h / 4``."""
    h = np.diff(s)
    change = np.diff(np.diff(theta) / h)
    if len(change) < 3:
        return 0
    mid = np.abs(change[1:-1])
    quiet = (np.abs(change[:-2]) < 0.1 * mid) & (np.abs(change[2:]) < 0.1 * mid)
    return int(np.sum(quiet & (mid * h[2:-1] >= tol_rad)))


def _insert_kinks(points, fronts, ups, s, theta, kinks):
    """Samples with one more at each kink: on the Hermite cubic of its interval, its Up carried
    from sample ``i`` by the smallest rotation and rolled by the roll gained up to the kink."""
    new_p, new_f, new_u, at = [], [], [], []
    for i, a, angle in kinks:
        p0, p1, t0, t1 = points[i], points[i + 1], fronts[i], fronts[i + 1]
        h = float(np.linalg.norm(p1 - p0))
        ctrl = np.array([p0, p0 + t0 * h / 3, p1 - t1 * h / 3, p1])
        u = np.array([a])
        p = _bezier(ctrl, u)[0]
        f = _unit_rows(_bezier(ctrl, u, 1))[0]
        up = ups[i] - ups[i] @ t0 * t0
        up = up - (up @ f) / max(1.0 + t0 @ f, 1e-12) * (t0 + f)
        up = up - (up @ f) * f
        up /= np.linalg.norm(up)
        phi = angle - theta[i]
        up = math.cos(phi) * up + math.sin(phi) * np.cross(f, up)
        new_p.append(p)
        new_f.append(f)
        new_u.append(up)
        at.append(i + 1)
    return (np.insert(points, at, new_p, axis=0), np.insert(fronts, at, new_f, axis=0),
            np.insert(ups, at, new_u, axis=0))
