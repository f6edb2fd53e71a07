"""The track model: frozen dataclasses for a spline of cubic Bézier segments.

Conventions (see ``docs/track-format.md``):

* right-handed coordinates, Y up, metres, ground (surface level) at ``y = 0``;
* a segment is the cubic Bézier ``(start, aux_start, aux_end, end)``;
* ``roll_deg`` is the roll (degrees) *added* over the segment; roll accumulates along the track
  (absolute roll, thesis 4.1.2) and positive roll turns the up vector clockwise as seen from
  behind the train (right-hand rule about the tangent);
* behaviour parameters are SI: friction coefficient (dimensionless), speeds in m/s, force in N.

Tracks never change: the editor returns new ones (``dataclasses.replace`` or :meth:`Track.replace`).
"""
from __future__ import annotations

import dataclasses
import math
import unicodedata
from dataclasses import dataclass, field
from functools import cached_property
from typing import Iterable, Sequence

import numpy as np

from ..errors import TrackError

Vec3 = tuple[float, float, float]

#: Behaviour names in id order; the id is what kernels and ``TrackTable.behavior`` carry.
BEHAVIORS: tuple[str, ...] = ("track", "lift", "brake", "boost", "station", "shuttle_station")
BEHAVIOR_IDS: dict[str, int] = {name: i for i, name in enumerate(BEHAVIORS)}
#: Parameter names, in file order (thesis 5.3: friction, max speed, min speed, force).
PARAM_ORDER: tuple[str, ...] = ("friction", "max_speed", "min_speed", "force")
#: Which parameters each behaviour takes, in file order.
BEHAVIOR_PARAMS: dict[str, tuple[str, ...]] = {
    "track": (),
    "lift": ("min_speed",),
    "brake": ("friction", "max_speed"),
    "boost": ("force",),
    "station": ("friction", "max_speed", "min_speed"),
    "shuttle_station": ("friction", "max_speed", "min_speed", "force"),
}
PARAM_UNITS: dict[str, str] = {"friction": "", "max_speed": "m/s", "min_speed": "m/s",
                               "force": "N"}

#: Key points of consecutive segments must agree to this distance (m).
CHAIN_TOLERANCE_M = 1e-6
#: Default angle (degrees) between the tangents at a key point above which G1 is reported broken.
G1_TOLERANCE_DEG = 0.1
#: Values of ``Track.roll_interpolation`` (the file's ``rollInterpolation`` header line).
ROLL_INTERPOLATIONS: tuple[str, ...] = ("linear", "smooth")

# -- physical ranges (docs/track-format.md, "Ranges"): outside them a value is an error ---------
#: Largest |coordinate| of a control point or the up vector (m): 100 km around the origin.
MAX_COORDINATE_M = 1e5
#: Shortest segment: the control polygon (an upper bound of the arc length) is at least 1 mm.
MIN_SEGMENT_M = 1e-3
#: An auxiliary point is on its key point or at least this far from it (m).
MIN_HANDLE_M = 1e-9
#: Largest |roll| one segment may add (degrees): ten full turns.
MAX_ROLL_DEG = 3600.0
#: Largest initial train position (m).
MAX_TRAIN_POSITION_M = 1e7
#: Largest value of each behaviour parameter, in its unit.
PARAM_MAX: dict[str, float] = {"friction": 100.0, "max_speed": 1000.0, "min_speed": 1000.0,
                               "force": 1e8}


def _printable(text: str) -> bool:
    """No control characters and no byte-order mark: what a one-line text file can hold."""
    return not any(unicodedata.category(c) == "Cc" or c == "\ufeff" for c in text)


def _number(value, name: str) -> float:
    if isinstance(value, (bool, str, bytes)):
        raise TrackError(f"{name} must be a number", field=name, expected="a number",
                         found=repr(value))
    return float(value)


def _vec3(value: Iterable[float], name: str) -> Vec3:
    items = tuple(_number(v, name) for v in value)
    if len(items) != 3:
        raise TrackError(f"{name} must have 3 coordinates, got {len(items)}", field=name,
                         expected="3 coordinates", found=str(len(items)))
    if not all(math.isfinite(v) for v in items):
        raise TrackError(f"{name} must be finite", field=name, expected="finite numbers",
                         found=str(items))
    if any(abs(v) > MAX_COORDINATE_M for v in items):
        raise TrackError(f"{name} lies outside +-{MAX_COORDINATE_M:g} m", field=name,
                         expected=f"coordinates within +-{MAX_COORDINATE_M:g} m",
                         found=_fmt(items))
    return items  # type: ignore[return-value]


@dataclass(frozen=True)
class Behavior:
    """What a segment does to the train (thesis 4.1.3, 5.6.3).

    Parameters
    ----------
    kind : str
        One of :data:`BEHAVIORS`.
    friction : float or None
        Brake friction coefficient (dimensionless, >= 0); brake, station, shuttle_station.
    max_speed : float or None
        Speed (m/s, >= 0) above which the brake acts; brake, station, shuttle_station.
    min_speed : float or None
        Speed (m/s, >= 0) the lift keeps; lift, station, shuttle_station.
    force : float or None
        Forward force (N, >= 0) per car; boost, shuttle_station.

    Parameters the kind does not use must be ``None``; those it uses must be given.
    """

    kind: str = "track"
    friction: float | None = None
    max_speed: float | None = None
    min_speed: float | None = None
    force: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in BEHAVIOR_IDS:
            raise TrackError(f"unknown behaviour {self.kind!r}", field="behavior",
                             expected="one of " + ", ".join(BEHAVIORS), found=repr(self.kind))
        used = BEHAVIOR_PARAMS[self.kind]
        for name in PARAM_ORDER:
            value = getattr(self, name)
            if name not in used:
                if value is not None:
                    raise TrackError(f"behaviour {self.kind} takes no {name}", field=name,
                                     expected="no value", found=repr(value))
                continue
            if value is None:
                raise TrackError(f"behaviour {self.kind} needs {name}", field=name,
                                 expected="a number", found="nothing")
            value = _number(value, name)
            top = PARAM_MAX[name]
            if not math.isfinite(value) or value < 0.0 or value > top:
                unit = f" {PARAM_UNITS[name]}" if PARAM_UNITS[name] else ""
                raise TrackError(f"{name} must lie in [0, {top:g}]{unit}", field=name,
                                 expected=f"a number in [0, {top:g}]{unit}", found=repr(value))
            object.__setattr__(self, name, value)

    @property
    def id(self) -> int:
        """Integer id of the kind (index into :data:`BEHAVIORS`)."""
        return BEHAVIOR_IDS[self.kind]

    @property
    def params(self) -> tuple[float, ...]:
        """The used parameters in file order."""
        return tuple(getattr(self, name) for name in BEHAVIOR_PARAMS[self.kind])

    @classmethod
    def from_params(cls, kind: str, values: Sequence[float]) -> "Behavior":
        """Build a behaviour from its parameters given in file order."""
        if kind not in BEHAVIOR_PARAMS:
            return cls(kind)  # raises with the list of kinds
        names = BEHAVIOR_PARAMS[kind]
        if len(values) != len(names):
            raise TrackError(f"behaviour {kind} takes {len(names)} parameters",
                             field="behavior parameters",
                             expected=f"{len(names)} ({' '.join(names) or 'none'})",
                             found=str(len(values)))
        return cls(kind, **dict(zip(names, (float(v) for v in values))))

    def as_row(self) -> np.ndarray:
        """``[friction, max_speed, min_speed, force]`` with 0 for unused parameters."""
        return np.array([getattr(self, n) or 0.0 for n in PARAM_ORDER], dtype=np.float64)


@dataclass(frozen=True)
class Segment:
    """One cubic Bézier segment of the spline.

    Parameters
    ----------
    start, aux_start, aux_end, end : tuple of 3 float
        Control points in metres, in Bézier order ``(start, aux_start, aux_end, end)``.
        ``aux_start`` is the auxiliary point attached to ``start`` and ``aux_end`` the one attached
        to ``end`` (the thesis's file order is start, aux_start, end, aux_end).
    roll_deg : float
        Roll in degrees added over this segment (positive: clockwise seen from behind).
    draw : str
        Name of the style geometry drawn for the segment (``track`` always exists; ``none``
        draws nothing).
    behavior : Behavior
        What the segment does to the train.
    support : float or None
        Curve parameter ``t`` in [0, 1] of the segment's support pillar, or ``None``.
    """

    start: Vec3
    aux_start: Vec3
    aux_end: Vec3
    end: Vec3
    roll_deg: float = 0.0
    draw: str = "track"
    behavior: Behavior = field(default_factory=Behavior)
    support: float | None = None

    def __post_init__(self) -> None:
        for name in ("start", "aux_start", "aux_end", "end"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))
        roll = _number(self.roll_deg, "roll")
        if not math.isfinite(roll) or abs(roll) > MAX_ROLL_DEG:
            raise TrackError(f"roll must lie within +-{MAX_ROLL_DEG:g} degrees", field="roll",
                             expected=f"degrees within +-{MAX_ROLL_DEG:g}", found=repr(roll))
        object.__setattr__(self, "roll_deg", roll)
        if not isinstance(self.draw, str) or not self.draw or not _printable(self.draw) or \
                any(c.isspace() or c == "#" for c in self.draw):
            raise TrackError("draw must be one word", field="draw", expected="a name",
                             found=repr(self.draw))
        if self.support is not None:
            t = _number(self.support, "support")
            if not (math.isfinite(t) and 0.0 <= t <= 1.0):
                raise TrackError("support t must lie in [0, 1]", field="support",
                                 expected="none or t in [0, 1]", found=repr(t))
            object.__setattr__(self, "support", t)
        if self.start == self.aux_start == self.aux_end == self.end:
            raise TrackError("degenerate segment: all four points are equal", field="points",
                             expected="a curve of non-zero length",
                             found=f"all points at {self.start}")
        polygon = (_dist(self.start, self.aux_start) + _dist(self.aux_start, self.aux_end)
                   + _dist(self.aux_end, self.end))
        if polygon < MIN_SEGMENT_M:
            raise TrackError("segment shorter than 1 mm", field="points",
                             expected=f"a segment at least {MIN_SEGMENT_M * 1e3:g} mm long",
                             found=f"a control polygon of {polygon:.3g} m")
        for key, aux, side in ((self.start, self.aux_start, "aux_start"),
                               (self.end, self.aux_end, "aux_end")):
            handle = _dist(key, aux)
            if 0.0 < handle < MIN_HANDLE_M:
                raise TrackError(f"{side} is {handle:.3g} m from its key point", field=side,
                                 expected=f"on its key point or at least {MIN_HANDLE_M:g} m "
                                          "from it", found=f"{handle:.3g} m")

    def points(self) -> np.ndarray:
        """Control points as a ``(4, 3)`` float64 array in Bézier order."""
        return np.array([self.start, self.aux_start, self.aux_end, self.end], dtype=np.float64)

    def replace(self, **changes) -> "Segment":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def _end_direction(p: np.ndarray, at_start: bool) -> np.ndarray | None:
    """Unit tangent direction of a Bézier at an end, robust to aux points on the key point."""
    q = p if at_start else p[::-1]
    for j in (1, 2, 3):
        d = q[j] - q[0]
        n = float(np.linalg.norm(d))
        if n > 1e-12:
            return d / n if at_start else -d / n
    return None


@dataclass(frozen=True)
class ContinuityWarning:
    """A key point where the two tangents are not collinear (G1 broken, thesis 4.1.1).

    ``key_index`` counts key points from 0 (the start of segment 0); ``angle_deg`` is the angle
    between the incoming and the outgoing tangent.
    """

    key_index: int
    angle_deg: float

    def __str__(self) -> str:
        return f"G1 continuity broken at key point {self.key_index}: tangents differ by " \
               f"{self.angle_deg:.3f} deg"


@dataclass(frozen=True)
class Track:
    """A roller-coaster track: a chain of Bézier segments plus ride settings.

    Parameters
    ----------
    name : str
        Track name (one line, no ``#``).
    segments : tuple of Segment
        At least one segment; the end of each equals the start of the next within
        :data:`CHAIN_TOLERANCE_M`, and for a closed track the last end equals the first start.
    closed : bool
        Closed circuit (True) or open track, e.g. a shuttle (False).
    up_vector : tuple of 3 float
        Up vector at the start of the track; need not be unit or exactly perpendicular to the
        first tangent (it is projected), but must be non-zero and not parallel to it.
    initial_train_position : float
        Metres along the track from its start to the front of the first car (>= 0).
    style : str
        Name of the coaster style used to draw the track.
    roll_interpolation : {"linear", "smooth"}
        How the absolute roll runs between key points: ``linear`` in arc length within each
        segment (the thesis; the roll rate jumps at key points), or ``smooth``: a monotone
        piecewise cubic (three-point slopes, Hyman-limited) through the absolute roll at the
        key points, so the roll rate is continuous and the roll never overshoots its
        neighbouring key values (``docs/track-format.md``).
    """

    name: str
    segments: tuple[Segment, ...]
    closed: bool = False
    up_vector: Vec3 = (0.0, 1.0, 0.0)
    initial_train_position: float = 0.0
    style: str = "default"
    roll_interpolation: str = "linear"

    def __post_init__(self) -> None:
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "closed", bool(self.closed))
        if not isinstance(self.name, str) or "\n" in self.name or "\r" in self.name \
                or "#" in self.name or not _printable(self.name) or not self.name.strip() \
                or self.name != self.name.strip():
            raise TrackError("name must be one non-empty line without '#' or outer spaces",
                             field="name", expected="a one-line name", found=repr(self.name))
        if not isinstance(self.style, str) or not self.style or not _printable(self.style) or \
                any(c.isspace() or c == "#" for c in self.style):
            raise TrackError("style must be one word", field="rollerCoasterStyle",
                             expected="a style name", found=repr(self.style))
        if self.roll_interpolation not in ROLL_INTERPOLATIONS:
            raise TrackError("unknown roll interpolation", field="rollInterpolation",
                             expected="'linear' or 'smooth'", found=repr(self.roll_interpolation))
        pos = _number(self.initial_train_position, "initialTrainPosition")
        if not math.isfinite(pos) or pos < 0.0 or pos > MAX_TRAIN_POSITION_M:
            raise TrackError("initial train position must lie in [0, 1e7] m",
                             field="initialTrainPosition",
                             expected=f"a number >= 0 and <= {MAX_TRAIN_POSITION_M:g} (metres)",
                             found=repr(pos))
        object.__setattr__(self, "initial_train_position", pos)
        up = _vec3(self.up_vector, "upVector")
        object.__setattr__(self, "up_vector", up)
        if not self.segments:
            raise TrackError("a track needs at least one segment", field="segments",
                             expected="at least one 'seg bezier'", found="none")
        for i, seg in enumerate(self.segments):
            if not isinstance(seg, Segment):
                raise TrackError(f"segment {i} is not a Segment", segment=i, field="segment",
                                 expected="Segment", found=type(seg).__name__)
        for i in range(1, len(self.segments)):
            gap = _dist(self.segments[i - 1].end, self.segments[i].start)
            if gap > CHAIN_TOLERANCE_M:
                raise TrackError(
                    f"segment {i} does not start where segment {i - 1} ends", segment=i,
                    field="start", expected=f"the previous end {_fmt(self.segments[i - 1].end)}",
                    found=f"{_fmt(self.segments[i].start)} ({gap:.6g} m away)")
        if self.closed:
            gap = _dist(self.segments[-1].end, self.segments[0].start)
            if gap > CHAIN_TOLERANCE_M:
                raise TrackError(
                    "closed track: the last end is not the first start",
                    segment=len(self.segments) - 1, field="end",
                    expected=f"the first start {_fmt(self.segments[0].start)}",
                    found=f"{_fmt(self.segments[-1].end)} ({gap:.6g} m away)")
        norm = math.hypot(*up)
        if norm < 1e-12:
            raise TrackError("the up vector is zero", field="upVector",
                             expected="a non-zero vector", found=_fmt(up))
        tangent = _end_direction(self.segments[0].points(), at_start=True)
        if tangent is not None:
            sin = float(np.linalg.norm(np.cross(np.asarray(up) / norm, tangent)))
            if sin < 1e-6:
                raise TrackError("the up vector is parallel to the first tangent",
                                 field="upVector",
                                 expected="a vector not parallel to the first tangent "
                                          f"{_fmt(tuple(tangent))}", found=_fmt(up))

    # -- derived arrays -------------------------------------------------------------------
    @property
    def n_segments(self) -> int:
        """Number of segments."""
        return len(self.segments)

    @cached_property
    def control_points(self) -> np.ndarray:
        """``(n_segments, 4, 3)`` float64 control points in Bézier order (m)."""
        return np.stack([s.points() for s in self.segments])

    @cached_property
    def roll_deg(self) -> np.ndarray:
        """``(n_segments,)`` float64 roll added over each segment (degrees)."""
        return np.array([s.roll_deg for s in self.segments], dtype=np.float64)

    @cached_property
    def behavior_ids(self) -> np.ndarray:
        """``(n_segments,)`` int32 behaviour ids (index into :data:`BEHAVIORS`)."""
        return np.array([s.behavior.id for s in self.segments], dtype=np.int32)

    @cached_property
    def behavior_params(self) -> np.ndarray:
        """``(n_segments, 4)`` float64 ``[friction, max_speed, min_speed, force]``, 0 if unused."""
        return np.stack([s.behavior.as_row() for s in self.segments])

    @property
    def key_points(self) -> np.ndarray:
        """``(n_key, 3)`` key points: every segment start plus the last end (open tracks)."""
        cp = self.control_points
        pts = [cp[:, 0]]
        if not self.closed:
            pts.append(cp[-1:, 3])
        return np.concatenate(pts)

    def continuity_warnings(self, tolerance_deg: float = G1_TOLERANCE_DEG
                            ) -> list[ContinuityWarning]:
        """Key points where G1 continuity is broken (tangent angle above ``tolerance_deg``).

        Key point ``k`` is the start of segment ``k``; for a closed track key point 0 joins the
        last segment to the first.
        """
        cp = self.control_points
        out = []
        joints = [(i - 1, i) for i in range(1, len(cp))]
        if self.closed:
            joints.append((len(cp) - 1, 0))
        for a, b in joints:
            ta = _end_direction(cp[a], at_start=False)
            tb = _end_direction(cp[b], at_start=True)
            if ta is None or tb is None:
                continue
            angle = math.degrees(math.acos(max(-1.0, min(1.0, float(ta @ tb)))))
            if angle > tolerance_deg:
                out.append(ContinuityWarning(b, angle))
        return out

    def behaviors_used(self) -> list[str]:
        """Names of the behaviours present, in :data:`BEHAVIORS` order."""
        used = {s.behavior.kind for s in self.segments}
        return [b for b in BEHAVIORS if b in used]

    def replace(self, **changes) -> "Track":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Track):
            return NotImplemented
        return (self.name, self.segments, self.closed, self.up_vector,
                self.initial_train_position, self.style) == \
               (other.name, other.segments, other.closed, other.up_vector,
                other.initial_train_position, other.style)

    def __hash__(self) -> int:
        return hash((self.name, self.segments, self.closed, self.up_vector,
                     self.initial_train_position, self.style))


def _dist(a: Vec3, b: Vec3) -> float:
    return math.dist(a, b)  # C, and exact to an ulp: tracks are checked per candidate


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"
