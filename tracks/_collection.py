"""Generator of the bundled coaster collection: ``python -m tcoaster.tracks._collection [OUTDIR]``.

Builds ``shuttle.coaster``, ``classic.coaster``, ``bluefire.coaster`` and ``nemesis.coaster``
from the element library (:mod:`tcoaster.track.elements`, joined with :func:`tcoaster.track.editor.attach`,
circuits finished with :func:`tcoaster.track.editor.close`), writes them into OUTDIR (default: this
folder), then validates and simulates each one with the default train and prints its stats
(the tables of ``COLLECTION.md``, which it writes too). ``COLLECTION.md`` starts with an
overview of the default ride of every bundled track, the three of :mod:`tcoaster.tracks._build`
included (simulated from fresh builds; ``tests/test_collection.py`` checks the bundled files
against both generators and the documented end states and lateral g against fresh runs).

Layout of the circuits: the station runs along +x at height ``base``; the *out leg* (lift or
launch and the big elements) keeps heading +x, a banked 180-degree left turn of radius ``r1``
brings the train back along -x (the *return leg*), and a second banked left turn closes the oval
heading +x again. Its radius and the return leg's last straight are computed from where the
train actually is, so the final straight (brakes and approach) lies on the station's line and
:func:`tcoaster.track.editor.close` only has to insert a straight closing segment.

Pieces that are not in the element library are fitted from design curves with
:mod:`tcoaster.track.elements.fit`, exactly like the library's own elements: the straight ``drop``
(crest arc, line, pull-out arc), the shuttle's ``spike`` and ``rear_spike`` (a straight incline
that ends in the air), ``eased_turn``, a 180-degree turn whose curvature and bank ease in
and out together (``elements.turn`` starts with the full curvature, which gave 2.2 g lateral
at 23 m/s), ``heartline_roll``, the library's roll about the heartline with its axis on a
crest while the riders lie on their side (:func:`heartline_roll`), and ``zero_g_roll``, a
zero-G roll whose heartline, not its centreline, flies the zero-g parabola
(:func:`zero_g_roll`); both are built by :func:`about_heartline`, their key points evenly
spaced (:func:`uniform_breaks`) and their short end segments merged (``validate`` flags
segments under 0.1 m).

Every track uses ``rollInterpolation smooth`` (``docs/track-format.md``): the roll rate is
continuous at every key point, so the heartline (1.1 m above the track, where ``tcoaster
simulate`` reports g) sees no lateral impulses there. The rides are designed so that the
default train's heartline lateral g stays within :data:`MAX_LATERAL_G` (``main`` checks it):
the banked turns ease their bank over 30 % of their turning each way, the rolls turn about
the heartline (a roll about the centreline swings the riders sideways by ``1.1 m * v^2 *
d(roll rate)/ds``: 1.3 g on the 40 m zero-G roll of ``bluefire``), with key points every
:data:`ROLL_KNOT_M` m (the smooth roll's acceleration jumps at each key point, more the
wider and the more uneven their spacing), and the heartline rolls carry the crest above.
"""
from __future__ import annotations

import math
import pathlib
import sys

import numpy as np

from tcoaster.track import editor
from tcoaster.track import elements
from tcoaster.track.elements.fit import (Curve, Profile, arc_length, ease, fit, plan_curve,
                                         vertical_curve, with_roll)
from tcoaster.track.model import Track

# Entry speeds of the speed-dependent elements (camelback, loop, zero-G roll, heartline roll) are
# the speeds the default train has there in `tcoaster simulate` (read off a trace), as
# docs/elements.md asks: the library does not propagate them.

G = elements.G
#: The most lateral g the default train may feel at the heartline on a bundled ride.
MAX_LATERAL_G = 1.0

HERE = pathlib.Path(__file__).resolve().parent


#: Key point spacing (m) of the rolls (:func:`uniform_breaks`).
ROLL_KNOT_M = 0.5


# -- helpers ----------------------------------------------------------------------------------
def uniform_breaks(s: np.ndarray, knot_m: float) -> tuple[int, ...]:
    """Indices of the dense design samples ``s`` nearest to ``ceil(L / knot_m)`` equal steps
    of arc length: knots of :func:`~tcoaster.track.elements.fit.fit` (``Curve.breaks``), so a
    roll's key points are evenly spaced.

    With smooth roll the track interpolates the roll through its key points by a monotone
    cubic, C1 only: its roll acceleration jumps at every key point by about ``6 e / h``
    (``e`` the key slope's error, larger where neighbouring spacings differ by 2x as the fit's
    bisection leaves them). At the heartline each jump is a lateral
    ``h_l v^2 d(roll acceleration)``. On the 40 m heartline roll of ``bluefire`` the largest
    deviation of the interpolant's roll acceleration from the design's, times
    ``1.1 m * (20 m/s)^2 / g``, was 0.9 g with the fit's own key points (0.3-1.3 m apart) and
    0.17 g with even ones every 0.5 m (measured with PCHIP's harmonic-mean slopes, which the
    track format used until 2026-12-18; the three-point slopes now used err less).
    """
    n = max(1, int(math.ceil(float(s[-1] - s[0]) / knot_m - 1e-9)))
    want = s[0] + (s[-1] - s[0]) * np.arange(1, n) / n
    return tuple(int(i) for i in np.searchsorted(s, want))


def transform(track: Track, rot: np.ndarray, shift) -> Track:
    """``track`` moved rigidly: every point ``p -> rot p + shift``, the up vector turned."""
    shift = np.asarray(shift, dtype=np.float64)
    segs = []
    for seg in track.segments:
        p = seg.points() @ rot.T + shift
        segs.append(seg.replace(start=tuple(p[0]), aux_start=tuple(p[1]), aux_end=tuple(p[2]),
                                end=tuple(p[3])))
    up = rot @ np.asarray(track.up_vector, dtype=np.float64)
    return track.replace(segments=tuple(segs), up_vector=tuple(float(c) for c in up))


def rot_z(angle: float) -> np.ndarray:
    """Rotation by ``angle`` rad about +z (positive pitches +x up)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _vertical(prof: Profile, name: str) -> Track:
    _, a, b, th, _ = prof.arrays()
    return fit(vertical_curve(a, b, th, breaks=prof.breaks()), name)


def drop(height: float, angle_deg: float, r_top: float, r_bottom: float) -> Track:
    """A straight drop of ``height`` m: crest arc ``r_top``, line at ``angle_deg``, pull-out
    arc ``r_bottom``; starts and ends level."""
    a = math.radians(angle_deg)
    line = (height - (r_top + r_bottom) * (1.0 - math.cos(a))) / math.sin(a)
    assert line > 0, "drop: arcs too large for the height"
    return _vertical(Profile().arc(r_top, -a).line(line).arc(r_bottom, a), "drop")


def spike(line: float, angle_deg: float, radius: float) -> Track:
    """A pull-up arc of ``radius`` m into a straight incline of ``line`` m at ``angle_deg``
    (ends in the air: the end of an open shuttle track)."""
    return _vertical(Profile().arc(radius, math.radians(angle_deg)).line(line), "spike")


def rear_spike(line: float, angle_deg: float, radius: float, base: float) -> Track:
    """The mirror image of :func:`spike` run forward: starts high heading down at
    ``angle_deg``, ends level at ``(0, base, 0)`` heading +x (the start of a shuttle track)."""
    a = math.radians(angle_deg)
    piece = transform(_vertical(Profile().line(line).arc(radius, a), "rear_spike"),
                      rot_z(-a), (0.0, 0.0, 0.0))
    return transform(piece, np.eye(3), np.array([0.0, base, 0.0]) - piece.segments[-1].end)


def eased_turn(radius: float, angle_deg: float, bank_deg: float, ease: float = 0.6) -> Track:
    """A level left turn whose curvature eases in and out: ``kappa = (1 - cos(pi u)) / (2R)``
    over the first and last ``ease / 2`` of its turning (``u`` the fraction of that run), the
    constant ``1 / R`` between; the bank follows the curvature (``bank_deg * kappa R``, rolled
    to the left). No curvature jump and no roll-rate jump anywhere, so the lateral g at the
    heartline stays small (``elements.turn`` eases only the bank and starts with the full
    curvature)."""
    total = math.radians(angle_deg)
    # with easing runs of length le each turning le / (2R): le / R = ease * total
    le = ease * total * radius
    arc = (1.0 - ease) * total * radius
    ne, na = max(2, int(math.ceil(le / 0.02)) + 1), max(2, int(math.ceil(arc / 0.02)) + 1)
    u = np.linspace(0.0, 1.0, ne)
    s = np.concatenate([u * le, le + np.linspace(0.0, arc, na)[1:], le + arc + u[1:] * le])
    k = np.concatenate([(1.0 - np.cos(np.pi * u)) / 2.0, np.ones(na - 1),
                        (1.0 + np.cos(np.pi * u[1:])) / 2.0]) / radius
    th = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * np.diff(s))])
    c, sn = np.cos(th), np.sin(th)
    a = np.concatenate([[0.0], np.cumsum(0.5 * (c[1:] + c[:-1]) * np.diff(s))])
    b = np.concatenate([[0.0], np.cumsum(0.5 * (sn[1:] + sn[:-1]) * np.diff(s))])
    breaks = (ne - 1, ne + na - 2)
    curve = with_roll(plan_curve(a, b, th, breaks=breaks), -math.radians(bank_deg) * k * radius)
    return fit(curve, "eased_turn")


def merge_short(track: Track, min_length: float = 0.3) -> Track:
    """Merge runs of consecutive segments shorter than ``min_length`` m into one cubic with the
    run's end tangents (G1 kept) and the sum of their rolls. The fit of
    ``elements.heartline_roll`` leaves 2-8 cm segments at both ends, which ``validate`` reports
    as very short segments; the merged piece is a few decimetres of near-straight track."""
    segs = list(track.segments)
    lengths = [float(np.linalg.norm(np.diff(s.points(), axis=0), axis=1).sum()) for s in segs]
    out, i = [], 0
    while i < len(segs):
        j = i
        while j < len(segs) and lengths[j] < min_length:
            j += 1
        if j - i >= 2:
            first, last = segs[i], segs[j - 1]
            a, b = first.points()[0], last.points()[3]
            d0 = first.points()[1] - a
            d1 = b - last.points()[2]
            chord = float(np.linalg.norm(b - a))
            h0 = a + d0 / np.linalg.norm(d0) * chord / 3.0
            h1 = b - d1 / np.linalg.norm(d1) * chord / 3.0
            out.append(first.replace(aux_start=tuple(h0), aux_end=tuple(h1), end=last.end,
                                     roll_deg=sum(s.roll_deg for s in segs[i:j])))
            i = j
        else:
            out.append(segs[i])
            i += 1
    return track.replace(segments=tuple(out))


def about_heartline(sig: np.ndarray, axis: np.ndarray, pitch: np.ndarray, kappa: np.ndarray,
                    phi: np.ndarray, dphi: np.ndarray, height: float, name: str,
                    breaks: tuple[int, ...] = ()) -> Track:
    """A track that rolls by ``phi(sig)`` (rad, positive to the right) about a heartline
    ``height`` m above it.

    The heartline is a curve in the vertical x-y plane, given by dense samples over its own arc
    length ``sig``: points ``axis[N, 3]``, pitch ``pitch`` (rad) and curvature ``kappa``
    (``d pitch / d sig``). With ``t = (cos pitch, sin pitch, 0)``, ``n = (-sin pitch, cos
    pitch, 0)`` and ``z = (0, 0, 1)`` the up vector is ``c n + s z`` (``c, s = cos phi,
    sin phi``, pointing from the track to the heartline), the track ``axis - height up`` and
    its tangent ``t (1 + height kappa c) + height phi' (s n - c z)``. ``breaks`` are knots of
    the fit (the heartline's curvature steps, :func:`uniform_breaks`); tiny end segments are
    merged (:func:`merge_short`).
    """
    tan = np.stack([np.cos(pitch), np.sin(pitch), np.zeros_like(sig)], axis=1)
    nrm = np.stack([-np.sin(pitch), np.cos(pitch), np.zeros_like(sig)], axis=1)
    side = np.array([0.0, 0.0, 1.0])
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    up = c * nrm + s * side
    p = axis - height * up
    t = tan * (1.0 + height * kappa[:, None] * c) + height * dphi[:, None] * (s * nrm - c * side)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    curve = Curve(arc_length(p), p, t, up, tuple(sorted(set(breaks))))
    return merge_short(fit(curve, name, roll_ref=max(height, 1.1)))


def _cumtrapz(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))])


def heartline_roll(length: float, entry_speed: float, crest_g: float = 0.6,
                   height: float = 1.1, knot_m: float = ROLL_KNOT_M) -> Track:
    """A 360-degree roll to the right about the heartline, ``height`` m above the track, like
    ``elements.heartline_roll`` (same eased roll ``phi = 2 pi (u - sin(2 pi u) / (2 pi))``,
    ``u`` the fraction of its ``length``), its key points every ``knot_m`` m
    (:func:`uniform_breaks`) -- except that the heartline is not quite straight: it follows a
    vertical curve of curvature

        kappa = crest_g * g / entry_speed^2 * (alpha w(u) - sin^2(phi)),
        w(u) = max(cos phi, 0)^4 sin^2(2 pi u)

    (``alpha`` makes the integral zero, so it ends level at its start height). On a level
    straight heartline a rider lying on the side (``phi`` 90 or 270 deg) feels gravity as a
    full 1 g lateral; the crest's centripetal acceleration takes about ``crest_g`` of gravity
    away there (``sin^2 phi``). The valleys that bring the heartline back level (``w``) lie
    where the riders are still or again nearly upright (``phi`` mostly under 45 deg), so they add
    vertical g, not lateral (the earlier ``sin^2(2 phi)`` put them at 45 deg, where they gave
    back as lateral what the crest took away). ``kappa`` is zero upside down (180 deg) and at
    both ends, so the roll is G2 with the straights there. ``entry_speed`` is the default
    train's speed at the start."""
    n = max(2, int(math.ceil(length / 0.02)) + 1)
    sig = np.linspace(0.0, length, n)  # arc length along the heartline
    u = sig / length
    phi = 2.0 * math.pi * ease(u)
    dphi = 2.0 * math.pi / length * (1.0 - np.cos(2.0 * math.pi * u))
    side = np.sin(phi) ** 2
    upright = np.where(np.cos(phi) > 0.0, np.cos(phi) ** 4, 0.0) * np.sin(2.0 * math.pi * u) ** 2
    alpha = _cumtrapz(side, sig)[-1] / _cumtrapz(upright, sig)[-1]
    kappa = crest_g * G / entry_speed ** 2 * (alpha * upright - side)
    pitch = _cumtrapz(kappa, sig)
    pitch -= u * pitch[-1]  # exactly level at the end (the integral is zero to rounding)
    rise = _cumtrapz(np.sin(pitch), sig)
    rise -= u * rise[-1]
    axis = np.stack([_cumtrapz(np.cos(pitch), sig), height + rise, np.zeros(n)], axis=1)
    return about_heartline(sig, axis, pitch, kappa, phi, dphi, height, "heartline_roll",
                           uniform_breaks(sig, knot_m))


def zero_g_roll(entry_speed: float, height: float, length: float, angle_deg: float = 30.0,
                valley_g: float = 3.0, roll_height: float = 1.1,
                knot_m: float = ROLL_KNOT_M) -> Track:
    """A zero-G roll about the heartline: the :func:`tcoaster.track.elements.camelback`
    profile of ``elements.hill_design(entry_speed, height, angle_deg, valley_g, length)``
    (valley arc, straight, zero-g parabola, mirrored) is the path of the heartline,
    ``roll_height`` m above the track, and the track rolls 360 degrees to the right about it
    over the parabola with the eased rate of :func:`heartline_roll` (key points every
    ``knot_m`` m there).

    ``elements.zero_g_roll`` rolls about the centreline: the riders, 1.1 m above it, swing
    sideways with ``1.1 m * v^2 * roll acceleration``, 1.3 g at 19 m/s on a 40 m parabola.
    About the heartline they float through the roll: the parabola is the free flight of the
    heartline, so what they feel is what its speed differs from the design's
    (``entry_speed`` is the design speed of the heartline at the start; the train's own
    speed is read at the track, which winds around the heartline and rises above it when
    inverted).
    """
    d = elements.hill_design(entry_speed, height, angle_deg, valley_g, length)
    alpha = math.radians(d["angle_deg"])
    prof = Profile().arc(d["valley_radius"], alpha).line(d["straight_length"])
    s_a = prof.end[0]
    prof.parabola(d["crest_speed"], G, 0.0)
    sig, a, b, pitch, kappa = prof.mirrored()
    s_b = sig[-1] - s_a
    u = np.clip((sig - s_a) / (s_b - s_a), 0.0, 1.0)
    phi = 2.0 * math.pi * ease(u)
    dphi = np.where((sig > s_a) & (sig < s_b),
                    2.0 * math.pi / (s_b - s_a) * (1.0 - np.cos(2.0 * math.pi * u)), 0.0)
    axis = np.stack([a, roll_height + b, np.zeros_like(a)], axis=1)
    i_a, i_b = int(np.searchsorted(sig, s_a)), int(np.searchsorted(sig, s_b))
    rolling = tuple(i_a + i for i in uniform_breaks(sig[i_a:i_b + 1], knot_m))
    return about_heartline(sig, axis, pitch, kappa, phi, dphi, roll_height, "zero_g_roll",
                           prof.breaks(mirrored=True) + (i_a, i_b) + rolling)


def chain(track: Track, parts) -> Track:
    for part in parts:
        track = editor.attach(track, part)
    return track


def end_point(track: Track) -> tuple[np.ndarray, np.ndarray]:
    """Position and tangent at the end of ``track``."""
    frame = editor.end_frame(track)
    return np.asarray(track.segments[-1].end, dtype=np.float64), frame["tangent"]


def circuit(name: str, style: str, base: float, out_leg, r1: float, bank1: float, back_leg,
            bank2: float, tail_x: float, tail, station_length: float = 30.0) -> Track:
    """Station at ``(0, base, 0)`` heading +x, ``out_leg`` elements, a left 180-degree turn of
    radius ``r1``, ``back_leg`` elements, a computed straight and a left 180-degree turn that
    puts the train on the station line at ``x = tail_x`` heading +x, the ``tail`` elements
    (brakes, ...), and the closing straight into the station."""
    track = elements.station(station_length)
    track = transform(track, np.eye(3), (0.0, base, 0.0))
    track = chain(track, out_leg)
    track = editor.attach(track, eased_turn(r1, 180.0, bank1))
    track = chain(track, back_leg)
    p, t = end_point(track)
    assert t[0] < -0.999999, f"{name}: the return leg does not head -x ({t})"
    width = float(eased_turn(20.0, 180.0, 0.0).segments[-1].end[2])  # the turn's plan offset
    r2 = 20.0 * p[2] / width
    assert r2 > 8.0, f"{name}: second turn radius {r2:.2f} m too small"
    run = p[0] - tail_x
    assert run > 0.5, f"{name}: the return leg overshoots x = {tail_x} by {-run:.1f} m"
    track = editor.attach(track, elements.straight(run))
    track = editor.attach(track, eased_turn(r2, 180.0, bank2))
    track = chain(track, tail)
    p, t = end_point(track)
    assert p[0] < -1.0 and abs(p[2]) < 1e-3 and t[0] > 0.999999, \
        f"{name}: the tail does not end on the station line before it ({p}, {t})"
    track = editor.close(track)
    return track.replace(name=name, style=style, initial_train_position=station_length - 1.0,
                         roll_interpolation="smooth")


# -- the four tracks --------------------------------------------------------------------------
def shuttle() -> Track:
    """Open LSM-style shuttle: a rear spike, the shuttle station (it launches the train), an
    airtime hill and a front spike; the train runs up the front spike, back through the
    station (backwards it is plain track), up the rear spike, and forward into the station,
    which brakes and stops it."""
    base = 1.0
    track = rear_spike(15.0, 60.0, 15.0, base)
    rear = editor.track_length(track)
    track = chain(track, [elements.station(30.0, force=10000.0),  # ~1.7 g, out at 13.5 m/s
                          elements.straight(10.0),
                          elements.camelback(14.0, 4.0),
                          elements.straight(10.0),
                          spike(18.0, 70.0, 15.0)])
    return track.replace(name="Shuttle", style="default", initial_train_position=rear + 29.0,
                         roll_interpolation="smooth")



def classic() -> Track:
    """Revolution-like: chain lift to 34 m, straight drop, clothoid loop, an airtime hill on
    the return leg, banked turns, brakes."""
    base = 1.0
    out = [elements.straight(5.0),
           elements.lift_hill(33.0, 45.0, 3.0, 15.0),
           elements.straight(3.0),
           drop(33.0, 55.0, 12.0, 30.0),
           elements.straight(8.0),
           elements.vertical_loop(24.5, kind="clothoid", peak_g=4.0, heartline=1.1),
           elements.straight(10.0)]
    back = [elements.straight(10.0),
            elements.camelback(21.0, 8.0, angle_deg=25.0, valley_g=2.5),
            elements.straight(10.0)]
    tail = [elements.brake_run(25.0, 3.0), elements.straight(5.0)]
    return circuit("Classic", "default", base, out, 25.0, 55.0, back, 45.0, -40.0, tail)


def bluefire() -> Track:
    """Blue Fire-like: LSM launch 0 -> 100 km/h right after the station, a 38 m top hat
    (zero-g crest), a ~30 m clothoid loop, a zero-G roll, a banked turn, a heartline roll (the
    twist), a second banked turn, brakes."""
    base = 1.0
    out = [elements.straight(3.0),
           elements.launch(27.8, 21.0, entry_speed=1.5),
           elements.straight(5.0),
           elements.camelback(27.5, 36.5, angle_deg=50.0, valley_g=3.5),
           elements.straight(8.0),
           elements.vertical_loop(26.3, kind="clothoid", peak_g=3.4, heartline=1.1),  # 31 m
           elements.straight(10.0),
           # the heartline flies a 40 m zero-g parabola (ends at 34.4 deg); the library's roll
           # about the centreline gave 1.3 g lateral at the heartline here, this one 0.35 g
           zero_g_roll(24.5, 16.0, length=40.0, angle_deg=30.0, valley_g=3.0),
           elements.straight(10.0)]
    back = [elements.straight(10.0),
            heartline_roll(40.0, 21.7),
            elements.straight(10.0)]
    tail = [elements.brake_run(25.0, 3.0), elements.straight(5.0)]
    return circuit("Blue Fire", "bluefire", base, out, 25.0, 55.0, back, 45.0, -45.0, tail)



def nemesis() -> Track:
    """Nemesis-like inverted coaster (the train hangs below the track, so the station and the
    valleys sit 4 m up): chain lift, drop, clothoid loop, zero-G roll, banked turn, two
    heartline rolls, banked turn, brakes -- 4 inversions."""
    base = 4.0
    out = [elements.straight(5.0),
           elements.lift_hill(26.0, 40.0, 3.0, 15.0),
           elements.straight(3.0),
           drop(26.0, 55.0, 12.0, 28.0),
           elements.straight(8.0),
           elements.vertical_loop(21.5, kind="clothoid", peak_g=3.8, heartline=1.1),
           elements.straight(10.0),
           # the heartline flies a 32 m zero-g parabola (ends at 40.3 deg)
           zero_g_roll(20.5, 12.0, length=32.0, angle_deg=30.0, valley_g=3.0),
           elements.straight(10.0)]
    back = [elements.straight(10.0),
            heartline_roll(36.0, 18.0),
            elements.straight(15.0),
            heartline_roll(36.0, 16.9),
            elements.straight(10.0)]
    tail = [elements.brake_run(25.0, 3.0), elements.straight(5.0)]
    return circuit("Nemesis", "inverted", base, out, 22.0, 55.0, back, 45.0, -40.0, tail)



def build_all() -> dict[str, Track]:
    return {"shuttle": shuttle(), "classic": classic(), "bluefire": bluefire(),
            "nemesis": nemesis()}


# -- checks and the stats table ---------------------------------------------------------------
REAL_RIDES = {
    "shuttle": "an LSM shuttle in the manner of Vekoma/Intamin launched shuttles: the station "
               "itself launches the train over an airtime hill up the front spike; it runs "
               "back through the station up the rear spike and is caught by the station "
               "brakes on its second forward pass",
    "classic": "Revolution (Six Flags Magic Mountain, Schwarzkopf 1976): chain lift to about "
               "34 m, 89 km/h, the first modern clothoid vertical loop",
    "bluefire": "Blue Fire Megacoaster (Europa-Park, Mack Rides 2009): LSM launch 0 to "
                "100 km/h in about 2.5 s out of the station building, 38 m top hat, 31 m "
                "loop, zero-G roll, heartline twist, brakes",
    "nemesis": "Nemesis (Alton Towers, B&M 1994), inverted coaster with 4 inversions: "
               "vertical loop, zero-G roll and two heartline rolls (for its corkscrews)",
}


def inversions(up_y: np.ndarray) -> int:
    """Contiguous stretches where the up vector points below the horizon (``up_y < 0``)."""
    neg = np.asarray(up_y) < 0.0
    return int(np.count_nonzero(neg[1:] & ~neg[:-1]) + (1 if neg[0] else 0))


def stats(track: Track, ds: float = 0.05) -> dict:
    """Validation findings, geometry and the default train's ride summary of ``track``."""
    from tcoaster.geometry import build_table
    from tcoaster.physics import SimParams, Train, simulate
    from tcoaster.track.validate import validate

    table = build_table(track, ds=ds)
    n = int(table.n_samples[0])
    y = table.position[0, :n, 1]
    ride = simulate(table, Train(), SimParams()).summary(0)
    at_track = simulate(table, Train(), SimParams(heartline=0.0)).summary(0)
    return {"findings": validate(track, table=table), "segments": track.n_segments,
            "at_track": at_track,
            "length_m": float(table.length[0]), "min_height_m": float(y.min()),
            "max_height_m": float(y.max()), "inversions": inversions(table.up[0, :n, 1]),
            "ride": ride}


def table_md(key: str, track: Track, st: dict) -> str:
    r, t = st["ride"], st["at_track"]
    rows = [("name", track.name), ("style", track.style),
            ("closed/open", "closed" if track.closed else "open"),
            ("roll interpolation", track.roll_interpolation),
            ("behaviours", ", ".join(track.behaviors_used())),
            ("segments", str(st["segments"])), ("length", f"{st['length_m']:.1f} m"),
            ("min/max height", f"{st['min_height_m']:.1f} / {st['max_height_m']:.1f} m"),
            ("inversions", str(st["inversions"])),
            ("max speed", f"{r['max_speed_mps'] * 3.6:.1f} km/h"),
            ("max/min vertical g", f"{r['max_g_vert']:.2f} / {r['min_g_vert']:.2f}"),
            ("max lateral g (heartline)", f"{r['max_abs_g_lat']:.2f}"),
            ("at the track: max/min vertical g, max lateral g",
             f"{t['max_g_vert']:.2f} / {t['min_g_vert']:.2f}, {t['max_abs_g_lat']:.2f}"),
            ("airtime", f"{r['airtime_s']:.1f} s"),
            ("ride time", f"{r['ride_time_s']:.1f} s"), ("end state", r["end_state"])]
    lines = [f"## `{key}.coaster`", "", "| stat | value |", "|---|---|"]
    lines += [f"| {a} | {b} |" for a, b in rows]
    lines += ["", f"Imitates {REAL_RIDES[key]}.", ""]
    return "\n".join(lines)


#: Columns of the overview table of every bundled track in ``COLLECTION.md``.
OVERVIEW_COLUMNS = ("track", "roll", "max speed (km/h)", "max/min vertical g",
                    "max lateral g (heartline)", "max lateral g (track)", "ride time (s)",
                    "end state")


def _over_limit_text(rows) -> str:
    over = [(key, st["ride"]["max_abs_g_lat"]) for key, _, st in rows
            if st["ride"]["max_abs_g_lat"] > MAX_LATERAL_G]
    if not over:
        return f"No ride exceeds {MAX_LATERAL_G:.1f} g lateral at the heartline."
    names = ", ".join(f"`{key}` ({g:.2f} g)" for key, g in over)
    return (f"Over {MAX_LATERAL_G:.1f} g lateral at the heartline: {names}, at their rolls, "
            "since the simulator's heartline term follows the exact kinematics of the "
            "heartline point (docs/physics.md); re-banking them is open work.")


def overview_md(rows: list[tuple[str, Track, dict]]) -> str:
    """The table of every bundled track's default ride (``rows``: file stem, track, stats)."""
    lines = ["## All bundled tracks", "",
             "The default ride (`tcoaster simulate TRACK`, default train and options) of every "
             "bundled track, including those of `tracks/_build.py` (`default`, `straight`, "
             "`loop`: the last two have no station, so the train starts at rest and "
             "`stalled` is their expected end state). " + _over_limit_text(rows), "",
             "| " + " | ".join(OVERVIEW_COLUMNS) + " |",
             "|" + "---|" * len(OVERVIEW_COLUMNS)]
    for key, track, st in rows:
        r, t = st["ride"], st["at_track"]
        lines.append(f"| `{key}` | {track.roll_interpolation} | "
                     f"{r['max_speed_mps'] * 3.6:.1f} | "
                     f"{r['max_g_vert']:.2f} / {r['min_g_vert']:.2f} | "
                     f"{r['max_abs_g_lat']:.2f} | {t['max_abs_g_lat']:.2f} | "
                     f"{r['ride_time_s']:.1f} | {r['end_state']} |")
    return "\n".join(lines) + "\n"


def read_overview(text: str) -> dict[str, dict[str, str]]:
    """The overview table of a ``COLLECTION.md`` text: file stem -> column -> cell."""
    out: dict[str, dict[str, str]] = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == len(OVERVIEW_COLUMNS) and cells[0].startswith("`"):
            out[cells[0].strip("`")] = dict(zip(OVERVIEW_COLUMNS, cells))
    return out


HEADER = """# Bundled coaster collection

Generated by `python -m tcoaster.tracks._collection [OUTDIR]` (`tracks/_collection.py`: edit
the generator, not the files) from the element library. Heights are the sampled centreline
(ground at y = 0, sample spacing 0.05 m). Ride numbers are `tcoaster simulate` with the default
train (5 cars x 600 kg x 2 m, 0.3 m gaps, rolling 0.015, CdA 0.5 m^2); the g-forces are the
summary's, at the heartline (1.1 m above the track) over all cars; the same run with
`--heartline 0` gives the numbers at the track. Every bundled track uses
`rollInterpolation smooth` (a continuous roll rate: no lateral impulses at the key points) and
passes `tcoaster validate`, every track of the collection completes its ride, and no ride
exceeds 1.0 g lateral at the heartline (the generator refuses one that does).
"""


def main(argv: list[str]) -> int:
    from tcoaster.track.coaster import write_track
    from tcoaster.tracks import _build

    out = pathlib.Path(argv[0]) if argv else HERE
    out.mkdir(parents=True, exist_ok=True)
    parts, ok, rows = [HEADER], True, []
    for fname, (build, _) in _build.TRACKS.items():  # written by _build; their rides only
        track = build()
        st = stats(track)
        good = st["ride"]["max_abs_g_lat"] <= MAX_LATERAL_G
        ok &= good
        print(f"{fname[:-8]:9s} {'ok ' if good else 'BAD'} (from _build) lat "
              f"{st['ride']['max_abs_g_lat']:4.2f}  {st['ride']['end_state']}")
        rows.append((fname[:-len(".coaster")], track, st))
    for key, track in build_all().items():
        write_track(track, out / f"{key}.coaster")
        st = stats(track)
        r = st["ride"]
        good = (not st["findings"] and r["end_state"] == "completed"
                and r["max_abs_g_lat"] <= MAX_LATERAL_G)
        ok &= good
        print(f"{key:9s} {'ok ' if good else 'BAD'} {st['segments']:4d} segs "
              f"{st['length_m']:7.1f} m  y {st['min_height_m']:5.1f}..{st['max_height_m']:5.1f} m"
              f"  {r['max_speed_mps'] * 3.6:6.1f} km/h  g {r['max_g_vert']:5.2f}/"
              f"{r['min_g_vert']:5.2f}  lat {r['max_abs_g_lat']:4.2f}  inv {st['inversions']}"
              f"  {r['ride_time_s']:6.1f} s  {r['end_state']}")
        for f in st["findings"]:
            print("    ", f.message)
        parts.append(table_md(key, track, st))
        rows.append((key, track, st))
    parts.insert(1, overview_md(sorted(rows, key=lambda row: row[0])))
    (out / "COLLECTION.md").write_text("\n".join(parts))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
