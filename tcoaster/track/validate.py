"""Track validation (``tcoaster validate``): findings a designer should look at before riding.

:func:`validate` checks a track's sampled centreline (``docs/interchange.md`` lists every check
and why its threshold is what it is):

``self_intersection``
    Two parts of the centreline closer than ``clearance`` (default 1.5 m) that are more than
    ``neighbour_arc`` (default ``clearance * pi / 2``) apart along the track. Found with a
    uniform grid of cell size ``clearance`` (spatial hashing), so the cost grows with the number
    of samples, not its square. One finding per stretch where the track comes close to itself.
``curvature``
    Curvature above ``max_curvature`` (default 1/3 1/m, radius 3 m); one finding per stretch,
    at its sharpest sample.
``g1_break``
    A key point where the tangents differ by more than ``g1_tolerance_deg``
    (:meth:`Track.continuity_warnings <tcoaster.track.Track.continuity_warnings>`).
``below_ground``
    A segment whose curve dips below ``y = 0`` (the exact minimum of its cubic ``y(t)``).
``closing_mismatch``
    A closed track whose up vector at the end misses the start up vector by more than
    ``max_closing_mismatch_deg`` (default 0.5 degrees).
``short_segment``
    A segment shorter than ``min_segment_length`` (default 0.1 m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from .model import G1_TOLERANCE_DEG, Track

DEFAULT_CLEARANCE_M = 1.5
DEFAULT_MAX_CURVATURE = 1.0 / 3.0
DEFAULT_MIN_SEGMENT_M = 0.1
DEFAULT_MAX_CLOSING_MISMATCH_DEG = 0.5
#: Sample spacing (m) of the table the checks read.
DEFAULT_DS = 0.05
#: At most this many samples: a longer track (20 km at the default spacing) is sampled more
#: coarsely, ``ds = length / MAX_SAMPLES``, so the checks' time stays bounded.
MAX_SAMPLES = 400_000
#: A curve counts as underground below ``y = -GROUND_TOLERANCE_M``.
GROUND_TOLERANCE_M = 1e-9
#: Stretches of high curvature less than this far apart (m) make one finding.
RUN_MERGE_M = 1.0
#: Sample pairs measured at once in :func:`close_pairs` (bounds its memory).
_PAIR_BLOCK = 1 << 20
#: Kinds of finding, in report order within one position.
KINDS = ("self_intersection", "curvature", "g1_break", "below_ground", "closing_mismatch",
         "short_segment")


@dataclass(frozen=True)
class Finding:
    """One problem found on a track.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    segment : int
        0-based index of the segment where it is (for ``g1_break`` the segment starting at the
        key point).
    s_m : float
        Distance along the track from its start (m).
    position : tuple of 3 float
        Where it is (m).
    message : str
        One line for a person.
    value : float
        The measured number: distance (m) for ``self_intersection``, curvature (1/m), angle
        (degrees) for ``g1_break`` and ``closing_mismatch``, lowest ``y`` (m) for
        ``below_ground``, length (m) for ``short_segment``.
    """

    kind: str
    segment: int
    s_m: float
    position: tuple[float, float, float]
    message: str
    value: float

    def as_dict(self) -> dict:
        """The finding as plain JSON-ready values."""
        return {"kind": self.kind, "segment": self.segment, "s_m": self.s_m,
                "position": list(self.position), "message": self.message, "value": self.value}


def _pos(p) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def _positive(value, name: str, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise OptionError(f"validate: {name} must be a {kind} number, found {value!r}")
    return float(value)


def _runs(mask: np.ndarray, merge: int = 0) -> list[tuple[int, int]]:
    """``(start, stop)`` index ranges where ``mask`` is True; ranges separated by at most
    ``merge`` False samples are joined."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    runs: list[tuple[int, int]] = []
    for a, b in zip(edges[0::2].tolist(), edges[1::2].tolist()):
        if runs and a - runs[-1][1] <= merge:
            runs[-1] = (runs[-1][0], b)
        else:
            runs.append((a, b))
    return runs


def _closest_per_block(i: np.ndarray, j: np.ndarray, d: np.ndarray, block: int | None):
    """Keep, of each ``(i // block, j // block)`` block pair, only the closest sample pair."""
    if block is None or not len(i):
        return i, j, d
    key = (i // block) * (int(j.max()) // block + 1) + j // block
    order = np.lexsort((d, key))
    first = np.ones(len(order), dtype=bool)
    first[1:] = key[order][1:] != key[order][:-1]
    keep = order[first]
    return i[keep], j[keep], d[keep]


def close_pairs(points: np.ndarray, s: np.ndarray, clearance: float, neighbour_arc: float,
                loop_length: float | None = None, block: int | None = None,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs of samples closer than ``clearance`` and more than ``neighbour_arc`` apart along
    the track (the shorter way round a loop of ``loop_length``), by uniform-grid hashing.

    With ``block``, only the closest pair of each pair of ``block``-sample stretches is kept
    (as it goes, so a track that runs along itself for kilometres needs bounded memory).

    Returns ``(i, j, distance)`` with ``i < j``.
    """
    cells = np.floor(points / clearance).astype(np.int64)
    order = np.lexsort((cells[:, 2], cells[:, 1], cells[:, 0]))
    sorted_cells = cells[order]
    change = np.flatnonzero(np.any(np.diff(sorted_cells, axis=0) != 0, axis=1)) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [len(order)]])
    members = {tuple(int(c) for c in sorted_cells[a]): order[a:b] for a, b in zip(starts, stops)}
    offsets = [(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
               if (dx, dy, dz) >= (0, 0, 0)]  # each unordered pair of cells once
    out_i, out_j, out_d = [], [], []
    for key, idx_a in members.items():
        for off in offsets:
            idx_b = members.get((key[0] + off[0], key[1] + off[1], key[2] + off[2]))
            if idx_b is None:
                continue
            step = max(1, _PAIR_BLOCK // len(idx_b))  # bounded memory in crowded cells
            for c0 in range(0, len(idx_a), step):
                chunk = idx_a[c0:c0 + step]
                d = np.linalg.norm(points[chunk][:, None] - points[idx_b][None], axis=2)
                gap = np.abs(s[chunk][:, None] - s[idx_b][None])
                if loop_length is not None:
                    gap = np.minimum(gap, loop_length - gap)
                hit = (d < clearance) & (gap > neighbour_arc)
                if off == (0, 0, 0):
                    hit &= chunk[:, None] < idx_b[None]
                ia, ib = np.nonzero(hit)
                if len(ia):
                    a, b = chunk[ia], idx_b[ib]
                    found = _closest_per_block(np.minimum(a, b), np.maximum(a, b), d[ia, ib],
                                               block)
                    out_i.append(found[0])
                    out_j.append(found[1])
                    out_d.append(found[2])
    if not out_i:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    return _closest_per_block(np.concatenate(out_i), np.concatenate(out_j),
                              np.concatenate(out_d), block)


def _group_pairs(i: np.ndarray, j: np.ndarray, block: int) -> np.ndarray:
    """Label the pairs by connected stretches: pairs whose ``(i, j)`` blocks of ``block``
    samples touch (8-neighbourhood) get the same label."""
    keys = np.stack([i // block, j // block], axis=1)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    parent = list(range(len(uniq)))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    index = {tuple(k): n for n, k in enumerate(uniq.tolist())}
    for n, (a, b) in enumerate(uniq.tolist()):
        for da in (-1, 0, 1):
            for db in (-1, 0, 1):
                m = index.get((a + da, b + db))
                if m is not None:
                    ra, rb = find(n), find(m)
                    if ra != rb:
                        parent[ra] = rb
    roots = np.array([find(n) for n in range(len(uniq))])
    return roots[np.asarray(inverse).ravel()]


def _arc_at(table, g: int, t: float) -> float:
    arc = table.arc[0, g]
    n_int = len(arc) - 1
    return float(table.seg_start[0, g] + np.interp(t, np.linspace(0.0, 1.0, n_int + 1), arc))


def validate(track: Track, *, clearance: float = DEFAULT_CLEARANCE_M,
             max_curvature: float = DEFAULT_MAX_CURVATURE,
             min_segment_length: float = DEFAULT_MIN_SEGMENT_M,
             max_closing_mismatch_deg: float = DEFAULT_MAX_CLOSING_MISMATCH_DEG,
             g1_tolerance_deg: float = G1_TOLERANCE_DEG,
             neighbour_arc: float | None = None, ds: float = DEFAULT_DS,
             table=None) -> list[Finding]:
    """Check a track and return its findings, ordered by position along the track.

    Parameters
    ----------
    track : Track
    clearance : float
        Smallest allowed distance (m) between two parts of the centreline; 0 turns the check off.
    max_curvature : float
        Largest allowed curvature (1/m).
    min_segment_length : float
        Shortest allowed segment (m).
    max_closing_mismatch_deg : float
        Largest allowed closing frame mismatch of a closed track (degrees).
    g1_tolerance_deg : float
        Largest allowed angle between the tangents at a key point (degrees).
    neighbour_arc : float, optional
        Samples closer than this along the track are neighbours, never a self-intersection;
        default ``clearance * pi / 2`` (see ``docs/interchange.md``).
    ds : float
        Sample spacing (m) of the table the checks read; raised to ``length / MAX_SAMPLES``
        on a track longer than ``MAX_SAMPLES * ds`` (20 km at the default).
    table : TrackTable, optional
        A table of ``track`` alone (entry 0) to reuse instead of building one.

    Returns
    -------
    list of Finding
        Empty when the track is clean.
    """
    from ..geometry.table import build_table

    clearance = _positive(clearance, "clearance", allow_zero=True)
    max_curvature = _positive(max_curvature, "max curvature")
    min_segment_length = _positive(min_segment_length, "min segment length", allow_zero=True)
    max_closing_mismatch_deg = _positive(max_closing_mismatch_deg, "max closing mismatch",
                                         allow_zero=True)
    g1_tolerance_deg = _positive(g1_tolerance_deg, "G1 tolerance", allow_zero=True)
    if neighbour_arc is None:
        neighbour_arc = clearance * math.pi / 2.0
    neighbour_arc = _positive(neighbour_arc, "neighbour arc", allow_zero=True)
    if table is None:
        polygon = sum(float(np.linalg.norm(np.diff(seg.points(), axis=0), axis=1).sum())
                      for seg in track.segments)  # >= the length
        table = build_table(track, ds=max(ds, polygon / MAX_SAMPLES))
    findings = (_self_intersections(track, table, clearance, neighbour_arc)
                + _curvature(table, max_curvature)
                + _g1_breaks(track, table, g1_tolerance_deg)
                + _below_ground(track, table)
                + _closing_mismatch(track, table, max_closing_mismatch_deg)
                + _short_segments(track, table, min_segment_length))
    findings.sort(key=lambda f: (f.s_m, KINDS.index(f.kind), f.segment))
    return findings


def _samples(table):
    """Positions, arc lengths and segments of track 0's samples."""
    n = int(table.n_samples[0])
    return table.position[0, :n], table.distance(0), table.segment[0, :n]


def _self_intersections(track: Track, table, clearance: float,
                        neighbour_arc: float) -> list[Finding]:
    """One finding per group of close sample pairs, at the closest pair (``clearance`` 0: off)."""
    if clearance <= 0.0:
        return []
    pos, s, seg_of = _samples(table)
    length = float(table.length[0])
    m = len(s) - 1 if track.closed else len(s)  # a closed track's last sample repeats the first
    block = max(1, int(math.ceil(clearance / float(table.ds[0]))))
    i, j, d = close_pairs(pos[:m], s[:m], clearance, neighbour_arc,
                          length if track.closed else None, block)
    if not len(i):
        return []
    labels = _group_pairs(i, j, block)
    out = []
    for label in np.unique(labels):
        sel = np.flatnonzero(labels == label)
        k = sel[np.argmin(d[sel])]
        a, b = int(i[k]), int(j[k])
        out.append(Finding(
            "self_intersection", int(seg_of[a]), float(s[a]), _pos(pos[a]),
            f"the track passes within {d[k]:.3f} m of itself (clearance "
            f"{clearance:g} m): s = {s[a]:.2f} m (segment {int(seg_of[a])}) and "
            f"s = {s[b]:.2f} m (segment {int(seg_of[b])})", float(d[k])))
    return out


def _curvature(table, max_curvature: float) -> list[Finding]:
    """One finding per run of samples above ``max_curvature``, at its sharpest sample."""
    pos, s, seg_of = _samples(table)
    kappa = np.linalg.norm(table.curvature[0, :len(s)], axis=1)
    merge = int(RUN_MERGE_M / float(table.ds[0]))
    out = []
    for a, b in _runs(kappa > max_curvature, merge):
        k = a + int(np.argmax(kappa[a:b]))
        out.append(Finding(
            "curvature", int(seg_of[k]), float(s[k]), _pos(pos[k]),
            f"curvature {kappa[k]:.4g} 1/m (radius {1.0 / kappa[k]:.3g} m) above the limit "
            f"{max_curvature:.4g} 1/m over s = {s[a]:.2f} .. {s[b - 1]:.2f} m",
            float(kappa[k])))
    return out


def _g1_breaks(track: Track, table, g1_tolerance_deg: float) -> list[Finding]:
    """Key points whose tangents differ by more than ``g1_tolerance_deg``."""
    out = []
    for w in track.continuity_warnings(g1_tolerance_deg):
        g = w.key_index
        out.append(Finding(
            "g1_break", g, float(table.seg_start[0, g]), _pos(track.segments[g].start),
            f"G1 continuity broken at key point {g}: tangents differ by {w.angle_deg:.3f} deg",
            float(w.angle_deg)))
    return out


def _below_ground(track: Track, table) -> list[Finding]:
    """Segments whose lowest point lies below ``y = 0`` (by more than the tolerance)."""
    from .editor import min_height

    out = []
    for g, seg in enumerate(track.segments):
        low, t = min_height(seg)
        if low < -GROUND_TOLERANCE_M:
            p = seg.points()
            u = 1.0 - t
            where = u ** 3 * p[0] + 3 * u * u * t * p[1] + 3 * u * t * t * p[2] + t ** 3 * p[3]
            out.append(Finding(
                "below_ground", g, _arc_at(table, g, t), _pos(where),
                f"segment {g} goes below ground: y = {low:.3f} m at t = {t:.3f}", float(low)))
    return out


def _closing_mismatch(track: Track, table, max_closing_mismatch_deg: float) -> list[Finding]:
    """A closed track whose end frame misses its start frame by more than the limit."""
    if not track.closed:
        return []
    mismatch = float(table.closing_mismatch_deg()[0])
    if abs(mismatch) <= max_closing_mismatch_deg:
        return []
    pos, _, _ = _samples(table)
    return [Finding(
        "closing_mismatch", track.n_segments - 1, float(table.length[0]), _pos(pos[-1]),
        f"closing frame mismatch {mismatch:.3f} deg (limit "
        f"{max_closing_mismatch_deg:g} deg); add it to the last segment's roll", mismatch)]


def _short_segments(track: Track, table, min_segment_length: float) -> list[Finding]:
    """Segments shorter than ``min_segment_length``."""
    seg_len = np.diff(table.seg_start[0, :track.n_segments + 1])
    out = []
    for g in np.flatnonzero(seg_len < min_segment_length):
        g = int(g)
        out.append(Finding(
            "short_segment", g, float(table.seg_start[0, g]), _pos(track.segments[g].start),
            f"segment {g} is {seg_len[g]:.4f} m long (shortest allowed "
            f"{min_segment_length:g} m)", float(seg_len[g])))
    return out


def format_findings(findings: list[Finding], name: str = "track") -> str:
    """Lines for a person: ``clean`` or one line per finding."""
    if not findings:
        return f"{name}: clean"
    lines = [f"{name}: {len(findings)} finding{'s' if len(findings) != 1 else ''}"]
    for f in findings:
        x, y, z = f.position
        lines.append(f"  {f.kind} segment {f.segment} s = {f.s_m:.2f} m "
                     f"({x:.2f}, {y:.2f}, {z:.2f}): {f.message}")
    return "\n".join(lines)
