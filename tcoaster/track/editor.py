"""The thesis's editor tools (5.7.2, appendix A) as pure functions ``Track -> Track``.

Every function takes a :class:`~tcoaster.track.Track`, returns a new one and never mutates its
input. Bad arguments (indices, words, numbers) raise :class:`~tcoaster.errors.OptionError`; an
edit the track cannot take (adding to a closed circuit, a key point below ground, ...) raises
:class:`~tcoaster.errors.TrackError` naming the segment where one is to blame.

Conventions (``docs/edit.md`` is the user reference):

* segment indices and key-point indices are 0-based, negative from the end (Python style);
* key point ``k`` is the start of segment ``k``; an open track of ``n`` segments has ``n + 1``
  key points (the last is the end of segment ``n - 1``), a closed one ``n`` (key point 0 is both
  the first start and the last end);
* at key point ``k`` the ``"in"`` auxiliary point is ``aux_end`` of segment ``k - 1`` (the curve
  arrives from it) and the ``"out"`` one is ``aux_start`` of segment ``k``;
* roll is in degrees, added per segment and accumulating (positive: right-hand rule about the
  tangent, i.e. clockwise seen from behind the train);
* surface level: no key point may lie below ``y = 0``, and after every shape edit the whole
  curve of each changed segment is checked exactly (the minimum of the cubic's ``y``), not only
  its key points as in the thesis; after every shape edit the initial train position is
  clamped into ``[0, length]`` (thesis 5.7.2).

Frames (tangent, up, binormal) come from :func:`tcoaster.geometry.build_table` with the
``rmf`` method at spacing :data:`FRAME_DS`, as ``tcoaster info`` computes them.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..errors import OptionError, TrackError
from .model import ROLL_INTERPOLATIONS, Behavior, Segment, Track

#: Sample spacing (m) of the tables the roll tools, ``close`` and ``attach`` read frames from.
FRAME_DS = 0.05
#: How far below ``y = 0`` (m) a curve may dip from rounding before it counts as underground.
GROUND_TOLERANCE_M = 1e-6
#: Factor of the new key point of :func:`add_segment` (thesis Fig 5.34: ``A + 2.5 d``).
ADD_SEGMENT_FACTOR = 2.5

_TINY = 1e-12


# -- helpers ------------------------------------------------------------------------------
def _index(value, count: int, what: str) -> int:
    """A Python-style index (negative from the end) checked against ``count`` items."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            value = int(value)
        else:
            raise OptionError(f"{what} index must be an integer, found {value!r}")
    value = int(value)
    if not -count <= value < count:
        raise OptionError(f"{what} index {value} out of range: the track has {count} "
                          f"{what}{'s' if count != 1 else ''} (0..{count - 1}, or "
                          f"-{count}..-1)")
    return value % count


def _segment_index(track: Track, seg) -> int:
    return _index(seg, track.n_segments, "segment")


def _n_keys(track: Track) -> int:
    return track.n_segments if track.closed else track.n_segments + 1


def _finite(value, what: str) -> float:
    if isinstance(value, (bool, str, bytes)) or value is None:
        raise OptionError(f"{what} must be a number, found {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise OptionError(f"{what} must be a number, found {value!r}") from None
    if not math.isfinite(out):
        raise OptionError(f"{what} must be finite, found {value!r}")
    return out


def _point(value, what: str) -> np.ndarray:
    try:
        items = list(value)
    except TypeError:
        raise OptionError(f"{what} must be 3 coordinates x y z, found {value!r}") from None
    if len(items) != 3:
        raise OptionError(f"{what} must be 3 coordinates x y z, found {len(items)}")
    return np.array([_finite(v, what) for v in items], dtype=np.float64)


def _tuple(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _fmt(v) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if n > _TINY else None


def _end_handle(seg: Segment) -> np.ndarray:
    """``end - aux_end`` (the outgoing handle a C1 continuation would use); when the aux point
    sits on the end, the end tangent scaled to a third of the chord."""
    p = seg.points()
    d = p[3] - p[2]
    if np.linalg.norm(d) > _TINY:
        return d
    for j in (1, 0):
        u = _unit(p[3] - p[j])
        if u is not None:
            return u * float(np.linalg.norm(p[3] - p[0]) or np.linalg.norm(p[3] - p[j])) / 3.0
    raise TrackError("segment has no end direction", field="points")  # pragma: no cover


def _start_handle(seg: Segment) -> np.ndarray:
    """``aux_start - start``, or the start tangent scaled to a third of the chord."""
    p = seg.points()
    d = p[1] - p[0]
    if np.linalg.norm(d) > _TINY:
        return d
    for j in (2, 3):
        u = _unit(p[j] - p[0])
        if u is not None:
            return u * float(np.linalg.norm(p[3] - p[0]) or np.linalg.norm(p[j] - p[0])) / 3.0
    raise TrackError("segment has no start direction", field="points")  # pragma: no cover


def min_height(seg: Segment) -> tuple[float, float]:
    """Exact lowest ``y`` of a segment's curve and the parameter ``t`` where it is reached.

    ``y(t)`` is a cubic; its minimum over ``[0, 1]`` lies at an end or where ``y'(t) = 0``.
    """
    y = seg.points()[:, 1]
    # y'(t) / 3 = a t^2 + b t + c in power form
    d0, d1, d2 = y[1] - y[0], y[2] - y[1], y[3] - y[2]
    a, b, c = d0 - 2 * d1 + d2, 2 * (d1 - d0), d0
    candidates = [0.0, 1.0]
    if abs(a) > _TINY:
        disc = b * b - 4 * a * c
        if disc >= 0.0:
            r = math.sqrt(disc)
            candidates += [(-b - r) / (2 * a), (-b + r) / (2 * a)]
    elif abs(b) > _TINY:
        candidates.append(-c / b)
    best = (math.inf, 0.0)
    for t in candidates:
        if 0.0 <= t <= 1.0:
            u = 1.0 - t
            h = u ** 3 * y[0] + 3 * u * u * t * y[1] + 3 * u * t * t * y[2] + t ** 3 * y[3]
            best = min(best, (float(h), float(t)))
    return best


def _check_ground(track: Track, segments, what: str) -> None:
    """Raise if a key point or any point of the curve of ``segments`` lies below ``y = 0``."""
    for i in sorted(set(segments)):
        seg = track.segments[i]
        for name in ("start", "end"):
            if getattr(seg, name)[1] < -GROUND_TOLERANCE_M:
                raise TrackError(f"{what}: segment {i} {name} {_fmt(getattr(seg, name))} lies "
                                 "below ground (y < 0)", segment=i, field=name,
                                 expected="y >= 0 (surface level)",
                                 found=f"y = {getattr(seg, name)[1]:.6g}")
        low, t = min_height(seg)
        if low < -GROUND_TOLERANCE_M:
            raise TrackError(f"{what}: segment {i} goes below ground (y = {low:.6g} m at "
                             f"t = {t:.4g})", segment=i, field="points",
                             expected="the curve at y >= 0 (surface level)",
                             found=f"y = {low:.6g} at t = {t:.4g}")


def track_length(track: Track) -> float:
    """Total arc length (m), as :func:`~tcoaster.geometry.build_table` measures it."""
    from ..geometry.table import build_table

    return float(build_table(track, ds=1e12).length[0])


def _clamp_train(track: Track) -> Track:
    """Keep the initial train position inside ``[0, length]`` after a shape edit."""
    if track.initial_train_position <= 0.0:
        return track
    chords = sum(math.dist(seg.start, seg.end) for seg in track.segments)  # <= the length
    if track.initial_train_position <= chords:
        return track  # inside for sure: no table needed (optimize makes thousands of edits)
    length = track_length(track)
    if track.initial_train_position > length:
        return track.replace(initial_train_position=length)
    return track


def _shape_edit(track: Track, segments: tuple[Segment, ...], changed, what: str,
                **changes) -> Track:
    out = track.replace(segments=segments, **changes)
    _check_ground(out, changed, what)
    return _clamp_train(out)


def _key_slots(track: Track, k: int) -> tuple[int | None, int | None]:
    """``(segment ending at key k, segment starting at key k)``, ``None`` where there is none."""
    n = track.n_segments
    before = k - 1 if k > 0 else (n - 1 if track.closed else None)
    after = k if k < n else None
    return before, after


def _table(track: Track, ds: float):
    from ..geometry.table import build_table

    return build_table(track, ds=ds)


def end_frame(track: Track, seg: int = -1, ds: float = FRAME_DS) -> dict[str, np.ndarray]:
    """Position, tangent, up and binormal (``up x tangent``) at the end of segment ``seg``.

    The frame is carried from the track's start (rmf, spacing ``ds``) with every roll up to
    that end included; the track is cut after ``seg`` so the last sample lies exactly there.
    """
    i = _segment_index(track, seg)
    part = track if (i == track.n_segments - 1 and not track.closed) else Track(
        track.name, track.segments[:i + 1], closed=False, up_vector=track.up_vector,
        style=track.style)
    table = _table(part, ds)
    j = int(table.n_samples[0]) - 1
    return {"position": table.position[0, j].copy(), "tangent": table.tangent[0, j].copy(),
            "up": table.up[0, j].copy(), "binormal": table.binormal[0, j].copy()}


def _clean_deg(value: float) -> float:
    """A computed roll rounded to 1e-9 degrees, so that rounding noise reads as 0."""
    return round(float(value), 9) + 0.0


def _signed_angle_deg(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> float:
    """Angle (degrees) turning ``a`` onto ``b`` about ``axis`` (right-hand rule)."""
    return math.degrees(math.atan2(float(np.cross(a, b) @ axis), float(a @ b)))


# -- segments at the end ------------------------------------------------------------------
def add_segment(track: Track) -> Track:
    """Add a straight segment at the end (thesis 5.7.2, Fig 5.34; appendix A item 20).

    With ``A`` the last key point and ``d = A - aux_end`` (the vector from ``A`` to the
    auxiliary point prepared for the new segment, the mirror of the last ``aux_end``), the new
    segment is ``(A, A + d, A + 1.5 d, A + 2.5 d)``: straight, G1 (even C1) at ``A``, roll 0,
    plain ``track`` behaviour, no support. If ``A + 2.5 d`` lies below ground, the segment is
    bent to stay above it: the new key point is put on the ground (``y = 0``) with a level
    arrival, and the first auxiliary point is pulled back along ``d`` to ``y >= 0``.

    Raises
    ------
    TrackError
        On a closed track, or when the track ends on the ground heading down.
    """
    if track.closed:
        raise TrackError("cannot add a segment to a closed circuit; open it first",
                         field="closed", expected="an open track", found="closed")
    last = track.segments[-1]
    a = np.asarray(last.end, dtype=np.float64)
    if a[1] < 0.0:
        raise TrackError(f"cannot add a segment: the track ends below ground at {_fmt(a)}",
                         segment=track.n_segments - 1, field="end",
                         expected="y >= 0 (surface level)", found=f"y = {a[1]:.6g}")
    d = _end_handle(last)
    end = a + ADD_SEGMENT_FACTOR * d
    if end[1] >= 0.0:
        seg = Segment(_tuple(a), _tuple(a + d), _tuple(a + 1.5 * d), _tuple(end))
    else:
        lam = min(1.0, a[1] / -d[1])
        horizontal = np.array([d[0], 0.0, d[2]])
        h = _unit(horizontal)
        if lam * float(np.linalg.norm(d)) < 1e-6 or h is None:
            raise TrackError("cannot add a segment: the track ends at ground level heading "
                             "down (or straight down)", segment=track.n_segments - 1,
                             field="end", expected="room above the ground",
                             found=f"end {_fmt(a)} heading {_fmt(d)}")
        end = np.array([end[0], 0.0, end[2]])
        seg = Segment(_tuple(a), _tuple(a + lam * d),
                      _tuple(end - float(np.linalg.norm(d)) * h), _tuple(end))
    return _shape_edit(track, track.segments + (seg,), [track.n_segments], "add segment")


def remove_last(track: Track) -> Track:
    """Remove the last segment of an open track (appendix A item 21).

    Raises
    ------
    TrackError
        On a closed track (use :func:`open_circuit`) or a track of one segment.
    """
    if track.closed:
        raise TrackError("cannot remove the last segment of a closed circuit; open it first "
                         "(open removes the closing segment)", field="closed",
                         expected="an open track", found="closed")
    if track.n_segments < 2:
        raise TrackError("cannot remove the only segment", field="segments",
                         expected="at least 2 segments", found="1")
    return _shape_edit(track, track.segments[:-1], [], "remove last")


def close(track: Track, ds: float = FRAME_DS) -> Track:
    """Finish the circuit (thesis 5.7.2 "Finishing circuit"; appendix A item 22).

    Inserts the segment from the last end ``E`` to the first start ``S``: its auxiliary points
    continue the existing ones, ``E + (E - last aux_end)`` and ``S - (first aux_start - S)``
    (G1, in fact C1, at both joints). Its roll is set so that the up vector at the end of the
    circuit matches the start up vector: the closing frame mismatch of
    :meth:`~tcoaster.geometry.TrackTable.closing_mismatch_deg` (spacing ``ds``) is below
    ``1e-6`` degrees afterwards. When the ends already coincide (within 1e-6 m) no segment is
    inserted: the track is marked closed and the roll of its last segment is adjusted instead.

    Raises
    ------
    TrackError
        On a closed track, or when the closing segment would go below ground.
    """
    if track.closed:
        raise TrackError("the track is already a closed circuit", field="closed",
                         expected="an open track", found="closed")
    first, last = track.segments[0], track.segments[-1]
    e = np.asarray(last.end, dtype=np.float64)
    s = np.asarray(first.start, dtype=np.float64)
    if float(np.linalg.norm(e - s)) <= 1e-6:
        segments = track.segments[:-1] + (last.replace(end=first.start),)
        changed = []
    else:
        closing = Segment(_tuple(e), _tuple(e + _end_handle(last)),
                          _tuple(s - _start_handle(first)), _tuple(s))
        segments = track.segments + (closing,)
        changed = [len(segments) - 1]
    out = _shape_edit(track, segments, changed, "close", closed=True)
    for _ in range(4):
        mismatch = float(_table(out, ds).closing_mismatch_deg()[0])
        if abs(mismatch) < 1e-9:
            break
        seg = out.segments[-1]
        out = out.replace(segments=out.segments[:-1] +
                          (seg.replace(roll_deg=_clean_deg(seg.roll_deg + mismatch)),))
    return out


def open_circuit(track: Track) -> Track:
    """Open a closed circuit by removing its closing (last) segment (appendix A item 23).

    Raises
    ------
    TrackError
        On an open track, or a circuit of one segment.
    """
    if not track.closed:
        raise TrackError("the track is not a closed circuit", field="closed",
                         expected="a closed track", found="open")
    if track.n_segments < 2:
        raise TrackError("cannot open a circuit of one segment", field="segments",
                         expected="at least 2 segments", found="1")
    return _shape_edit(track, track.segments[:-1], [], "open", closed=False)


def attach(track: Track, prefab: Track, ds: float = FRAME_DS) -> Track:
    """Attach a prefabricated spline at the end (thesis 5.7.2, Figs 5.35-5.36; item 24).

    ``prefab`` is moved rigidly so that its start frame (tangent, up, binormal at ``s = 0``)
    lands on the frame at the end of ``track`` (at ``s = L``, its rolls included) and its first
    key point on the last key point: ``p' = E + R (p - S)`` with ``R = F_end F_start^T``, the
    frames as column matrices. The attached segments keep their rolls, behaviours, supports
    and draw names; the prefab's name, style, up vector and train position are dropped. The
    joint is G1 by construction. The prefab is not deformed to stay above ground.

    Raises
    ------
    TrackError
        When either track is closed, or any point of the attached part lies below ground.
    """
    if not isinstance(prefab, Track):
        raise OptionError(f"attach: expected a Track to attach, found {type(prefab).__name__}")
    if track.closed or prefab.closed:
        which = "the track" if track.closed else "the attached spline"
        raise TrackError(f"cannot attach: {which} is a closed circuit (neither may be closed)",
                         field="closed", expected="open tracks", found=f"{which} closed")
    end = end_frame(track, -1, ds)
    table = _table(prefab, ds)
    f_end = np.column_stack([end["tangent"], end["up"], end["binormal"]])
    f_start = np.column_stack([table.tangent[0, 0], table.up[0, 0], table.binormal[0, 0]])
    rot = f_end @ f_start.T
    origin = np.asarray(prefab.segments[0].start, dtype=np.float64)
    target = np.asarray(track.segments[-1].end, dtype=np.float64)
    new = []
    for seg in prefab.segments:
        p = (seg.points() - origin) @ rot.T + target
        new.append(seg.replace(start=_tuple(p[0]), aux_start=_tuple(p[1]),
                               aux_end=_tuple(p[2]), end=_tuple(p[3])))
    new[0] = new[0].replace(start=track.segments[-1].end)
    n = track.n_segments
    return _shape_edit(track, track.segments + tuple(new), range(n, n + len(new)),
                       f"attach {prefab.name!r}")


# -- roll -----------------------------------------------------------------------------------
def _with_roll(track: Track, i: int, roll: float, local: bool) -> Track:
    segs = list(track.segments)
    old = segs[i].roll_deg
    segs[i] = segs[i].replace(roll_deg=roll)
    if local and i + 1 < len(segs):
        segs[i + 1] = segs[i + 1].replace(roll_deg=segs[i + 1].roll_deg + old - roll)
    return track.replace(segments=tuple(segs))


def set_roll(track: Track, seg: int, deg: float, *, local: bool = False) -> Track:
    """Set the roll (degrees added over the segment) of segment ``seg`` (appendix A item 8).

    Roll accumulates, so every later segment turns with it; with ``local=True`` the next
    segment's roll is changed by the opposite amount, so that only segments ``seg`` and
    ``seg + 1`` change and the absolute roll from the end of ``seg + 1`` on stays as it was
    (item 10). The last segment has no next one: ``local`` changes nothing there.
    """
    i = _segment_index(track, seg)
    return _with_roll(track, i, _finite(deg, "roll"), local)


def add_roll(track: Track, seg: int, deg: float, *, local: bool = False) -> Track:
    """Add ``deg`` degrees to segment ``seg``'s roll (the +90 / -90 buttons, items 12-13)."""
    i = _segment_index(track, seg)
    return _with_roll(track, i, track.segments[i].roll_deg + _finite(deg, "roll"), local)


def zero_roll(track: Track, seg: int, *, local: bool = False) -> Track:
    """Set segment ``seg``'s roll to 0 (item 11)."""
    return set_roll(track, seg, 0.0, local=local)


def local_roll(track: Track, seg: int, deg: float) -> Track:
    """Set segment ``seg``'s roll to ``deg`` without changing the absolute roll of the
    following segments (item 10): ``set_roll(..., local=True)``."""
    return set_roll(track, seg, deg, local=True)


def snap_angle_deg(track: Track, seg: int, direction: str = "up",
                   ds: float = FRAME_DS) -> float:
    """Roll (degrees) to add to segment ``seg`` so that its end up vector points straight up
    (``"up"``) or down (``"down"``) as nearly as it can (thesis Fig 5.33).

    The target is the world up ``(0, 1, 0)`` (or down) projected onto the plane normal to the
    end tangent ``t``; the angle from the current end up vector ``a`` to it is
    ``atan2((a x target) . t, a . target)``, in ``(-180, 180]``.
    """
    if direction not in ("up", "down"):
        raise OptionError(f"snap direction must be 'up' or 'down', found {direction!r}")
    frame = end_frame(track, seg, ds)
    t = frame["tangent"]
    world = np.array([0.0, 1.0 if direction == "up" else -1.0, 0.0])
    target = _unit(world - (world @ t) * t)
    if target is None or float(np.linalg.norm(np.cross(world, t))) < 1e-9:
        i = _segment_index(track, seg)
        raise TrackError(f"cannot snap segment {i}: its end tangent is vertical, so straight "
                         f"{direction} is not a possible up vector", segment=i, field="roll",
                         expected="a non-vertical end tangent", found=_fmt(t))
    return _signed_angle_deg(frame["up"], target, t)


def snap(track: Track, seg: int, direction: str = "up", *, local: bool = False,
         ds: float = FRAME_DS) -> Track:
    """Snap segment ``seg``'s end up vector straight up or down (item 9) by changing its roll
    by :func:`snap_angle_deg` (the smallest change; ``local`` as in :func:`set_roll`)."""
    i = _segment_index(track, seg)
    angle = snap_angle_deg(track, i, direction, ds)
    return _with_roll(track, i, _clean_deg(track.segments[i].roll_deg + angle), local)


# -- key points and auxiliary points -------------------------------------------------------
def _set_points(segs: list[Segment], i: int, **points) -> None:
    segs[i] = segs[i].replace(**{k: _tuple(v) for k, v in points.items()})


def move_key(track: Track, k: int, xyz: Sequence[float]) -> Track:
    """Move key point ``k`` to ``xyz`` (m); its auxiliary points move by the same offset, so
    the shape around the key point and its continuity are kept. On a closed track key point 0
    is both the first start and the last end.

    Raises
    ------
    TrackError
        When the key point (or the curve of a changed segment) would lie below ground.
    """
    k = _index(k, _n_keys(track), "key point")
    p = _point(xyz, "key point position")
    if p[1] < 0.0:
        raise TrackError(f"move key: key point {k} at {_fmt(p)} would lie below ground (y < 0)",
                         field="key point", expected="y >= 0 (surface level)",
                         found=f"y = {p[1]:.6g}")
    before, after = _key_slots(track, k)
    segs = list(track.segments)
    if after is not None:
        s = segs[after]
        off = p - np.asarray(s.start)
        _set_points(segs, after, start=p, aux_start=np.asarray(s.aux_start) + off)
    if before is not None:
        s = segs[before]
        off = p - np.asarray(s.end)
        _set_points(segs, before, end=p, aux_end=np.asarray(s.aux_end) + off)
    changed = [i for i in (before, after) if i is not None]
    return _shape_edit(track, tuple(segs), changed, f"move key {k}")


def move_aux(track: Track, k: int, side: str, xyz: Sequence[float], c1: bool = False) -> Track:
    """Move the ``"in"`` or ``"out"`` auxiliary point of key point ``k`` to ``xyz`` (m),
    keeping continuity (thesis 5.7.2 "Preserving the continuity", Fig 5.37).

    The other auxiliary point of the key point ``K`` is put on the line through the moved one
    ``A'`` and ``K``, on the far side: ``B' = K + d (K - A') / |K - A'|`` with ``d`` its old
    distance ``|B - K|`` (G1) or, with ``c1=True``, ``d = |A' - K|`` (C1: equal handles). At the
    first and last key point of an open track there is no other point to move.

    Raises
    ------
    OptionError
        Bad ``side``, an aux point the key point does not have, or ``xyz`` on the key point.
    TrackError
        When the curve of a changed segment would go below ground.
    """
    if side not in ("in", "out"):
        raise OptionError(f"aux side must be 'in' or 'out', found {side!r}")
    k = _index(k, _n_keys(track), "key point")
    a_new = _point(xyz, "aux point position")
    before, after = _key_slots(track, k)
    own, other = (before, after) if side == "in" else (after, before)
    if own is None:
        raise OptionError(f"key point {k} has no '{side}' aux point (it is the "
                          f"{'first' if side == 'in' else 'last'} key point of an open track)")
    segs = list(track.segments)
    key = np.asarray(segs[after].start if after is not None else segs[before].end)
    direction = _unit(key - a_new)
    if direction is None:
        raise OptionError(f"the aux point cannot sit on its key point {_fmt(key)}: the "
                          "tangent direction would be undefined")
    if side == "in":
        _set_points(segs, own, aux_end=a_new)
    else:
        _set_points(segs, own, aux_start=a_new)
    if other is not None:
        field = "aux_start" if side == "in" else "aux_end"
        old = np.asarray(getattr(segs[other], field))
        dist = float(np.linalg.norm(a_new - key)) if c1 else float(np.linalg.norm(old - key))
        _set_points(segs, other, **{field: key + dist * direction})
    changed = [i for i in (own, other) if i is not None]
    return _shape_edit(track, tuple(segs), changed, f"move aux {k} {side}")


def equal_length(track: Track, k: int) -> Track:
    """Give both auxiliary points of key point ``k`` the same distance from it (item 25).

    Each keeps its direction from the key point; the common distance is the mean of the two
    old ones (so the sum of the handle lengths is kept). When one of them sits on the key point
    it is placed opposite the other (G1).

    Raises
    ------
    OptionError
        At the first or last key point of an open track (only one aux point there).
    """
    k = _index(k, _n_keys(track), "key point")
    before, after = _key_slots(track, k)
    if before is None or after is None:
        raise OptionError(f"key point {k} has only one aux point (an end of an open track); "
                          "equal length needs two")
    segs = list(track.segments)
    key = np.asarray(segs[after].start)
    v_in = np.asarray(segs[before].aux_end) - key
    v_out = np.asarray(segs[after].aux_start) - key
    d_in, d_out = float(np.linalg.norm(v_in)), float(np.linalg.norm(v_out))
    if d_in <= _TINY and d_out <= _TINY:
        return track
    mean = 0.5 * (d_in + d_out)
    u_in = v_in / d_in if d_in > _TINY else -v_out / d_out
    u_out = v_out / d_out if d_out > _TINY else -v_in / d_in
    _set_points(segs, before, aux_end=key + mean * u_in)
    _set_points(segs, after, aux_start=key + mean * u_out)
    return _shape_edit(track, tuple(segs), [before, after], f"equal length {k}")


# -- segment options and track settings ------------------------------------------------------
def set_support(track: Track, seg: int, t: float | None) -> Track:
    """Add, move (``t`` in [0, 1], the curve parameter) or remove (``None``) segment ``seg``'s
    support pillar (items 15-16)."""
    i = _segment_index(track, seg)
    if t is not None:
        t = _finite(t, "support t")
        if not 0.0 <= t <= 1.0:
            raise OptionError(f"support t must lie in [0, 1] (curve parameter), found {t:g}")
    segs = list(track.segments)
    segs[i] = segs[i].replace(support=t)
    return track.replace(segments=tuple(segs))


def set_behavior(track: Track, seg: int, name: str, params: Sequence[float] = ()) -> Track:
    """Set segment ``seg``'s behaviour ``name`` with its parameters in file order (friction,
    max speed m/s, min speed m/s, force N; only those the behaviour uses) (items 18-19)."""
    i = _segment_index(track, seg)
    values = [_finite(v, f"behaviour {name} parameter") for v in params]
    behavior = Behavior.from_params(name, values)
    segs = list(track.segments)
    segs[i] = segs[i].replace(behavior=behavior)
    return track.replace(segments=tuple(segs))


def set_draw(track: Track, seg: int, draw: str) -> Track:
    """Set the style geometry segment ``seg`` is drawn with (item 17; ``none``: invisible)."""
    i = _segment_index(track, seg)
    segs = list(track.segments)
    segs[i] = segs[i].replace(draw=draw)
    return track.replace(segments=tuple(segs))


def set_train_position(track: Track, d: float) -> Track:
    """Set the initial train position (m along the track), clamped into ``[0, length]``
    (thesis 5.7.2: a negative value becomes 0, one past the end the length)."""
    d = _finite(d, "train position")
    if d <= 0.0:
        return track.replace(initial_train_position=0.0)
    return track.replace(initial_train_position=min(d, track_length(track)))


def set_style(track: Track, name: str) -> Track:
    """Set the coaster style's name (one word)."""
    return track.replace(style=name)


def set_roll_mode(track: Track, mode: str) -> Track:
    """Set how the absolute roll runs between key points: ``"linear"`` (the thesis) or
    ``"smooth"`` (monotone cubic, continuous roll rate; ``docs/track-format.md``)."""
    if mode not in ROLL_INTERPOLATIONS:
        raise OptionError(f"roll mode: expected 'linear' or 'smooth', found {mode!r}")
    return track.replace(roll_interpolation=mode)


def set_name(track: Track, text: str) -> Track:
    """Set the track's name (one line without ``#``)."""
    return track.replace(name=text)


__all__ = ["ADD_SEGMENT_FACTOR", "FRAME_DS", "GROUND_TOLERANCE_M", "add_roll", "add_segment",
           "attach", "close", "end_frame", "equal_length", "local_roll", "min_height",
           "move_aux", "move_key", "open_circuit", "remove_last", "set_behavior", "set_draw",
           "set_name", "set_roll_mode", "set_roll", "set_style", "set_support", "set_train_position", "snap",
           "snap_angle_deg", "track_length", "zero_roll"]
