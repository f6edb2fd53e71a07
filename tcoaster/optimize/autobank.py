"""Autobank: roll the key points so the riders feel as little lateral force as the track allows.

NoLimits 2's "autobank", as simulate -> roll -> simulate (``docs/optimize.md``):

1. **Ride.** Build the table of the current track and ride it with the given train and
   parameters; the speed ``v(s)`` and tangential acceleration ``a_t(s)`` at which the train's
   middle passes each point are read from the trace (the speeds depend on the banking through
   the normal force, so they are measured again every round).
2. **Roll, with those speeds frozen.** The heartline lateral at a sample is the simulator's
   own analytic term (:func:`tcoaster.physics.prep.heartline_terms`):
   ``f.b / g = (a_t h u'.b + v^2 (kappa.b + h u''.b) + g b_y) / g``. It depends on the key
   points' absolute rolls through the frame and, at the heartline, through the roll rate and
   its change, so neighbouring keys interact. The rolls minimise the sum of the 4th powers
   (:data:`LATERAL_POWER`) of that lateral over the samples of the segments around the free
   keys (a damped Gauss-Newton solve, reweighted each step; the Jacobian is a finite
   difference, all perturbed tracks built as one batch). The 4th power weighs the peaks,
   which the acceptance is about: with plain least squares the smooth-roll interpolant's
   roll acceleration, which jumps at unevenly spaced key points, left a 0.32 g peak on
   ``default``; 0.23 g with the 4th power. Samples near a curvature step
   (:func:`near_curvature_steps`), where no roll can zero the lateral, keep least-squares
   weights.
3. Keep the round's rolls if they lower the max |lateral| over the range, else go back to
   the best rolls so far and halve the trust radius (the largest key-roll change the next
   round may make: the 4th-power objective and the max it serves disagree on flat stretches,
   where the rolls could otherwise wander from round to round). Repeat until a round moves
   no key roll by more than ``tolerance_deg`` and the key points' speeds by no more than
   ``speed_tolerance``, or ``max_iterations`` rounds.

The result is written with ``rollInterpolation smooth`` (continuous roll rate). Where the
curvature itself jumps (the ends of a circular arc) no roll can zero the lateral; the least
squares splits the difference there.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from ..geometry.table import build_table
from ..physics.simulation import SimParams, Train, simulate
from ..track.model import Track
from .rider import car_midpoints, frame_terms, rider_g

#: Key points whose absolute roll exceeds this (deg), or whose up vector points down, count as
#: inverted and keep their roll unless ``include_inversions``.
INVERTED_ROLL_DEG = 90.0
#: Autobank minimises the sum of ``|lateral g| ** LATERAL_POWER`` (2 would be least squares).
LATERAL_POWER = 4.0
#: Samples within ``STEP_WINDOW_M`` (m) of a step of the curvature vector larger than
#: ``CURVATURE_STEP`` (1/m) between neighbouring samples keep least-squares weights (power 2):
#: no roll zeroes the lateral at such a step, and the error a smooth roll leaves there spreads
#: over many metres. With the peak weights everywhere, the unavoidable peaks at a flat 90 deg
#: turn's arc ends (R 30 m, 15 m/s) pulled its apex bank 6.2 deg past the closed form;
#: 2.6 / 2.0 / 0.6 / 0.2 deg with windows of 5 / 10 / 15 / 20 m (least squares: 0.1 deg).
STEP_WINDOW_M = 20.0
CURVATURE_STEP = 2e-3


@dataclass(frozen=True)
class Ride:
    """One ride of the train over a track: where every car's heartline was, and its g."""

    summary: dict
    segment: np.ndarray     # [n_rows, n_cars] segment under each car's mass point
    position: np.ndarray    # [n_rows, n_cars] arc position (m, folded) of each car's mass point
    f_up: np.ndarray        # [n_rows, n_cars] f . u / g at the heartline
    f_left: np.ndarray      # [n_rows, n_cars] f . b / g at the heartline (lateral, + = left)
    speed: np.ndarray       # [n_rows] train speed (m/s)
    table: object           # the TrackTable ridden
    rows: np.ndarray        # [n_rows, 14] the trace (columns TRACE_COLUMNS)


@dataclass(frozen=True)
class AutobankResult:
    """What :func:`autobank` did.

    ``track`` is the banked track (``rollInterpolation smooth``); ``keys`` the key points whose
    roll was set; ``iterations`` the simulate -> roll rounds run; ``converged`` whether the
    rolls and speeds settled within the tolerances; ``before_max_lat`` / ``after_max_lat`` the
    largest heartline |lateral g| of any car over the segments around those keys (before and
    after); ``before`` / ``after`` the whole ride's ``simulate`` summaries; ``rolls_before_deg`` /
    ``rolls_after_deg`` the absolute roll at each of ``keys``.
    """

    track: Track
    keys: tuple[int, ...]
    iterations: int
    converged: bool
    before_max_lat: float
    after_max_lat: float
    before: dict
    after: dict
    rolls_before_deg: tuple[float, ...]
    rolls_after_deg: tuple[float, ...]

    def as_dict(self) -> dict:
        """The ``--json`` summary."""
        return {"keys": list(self.keys), "iterations": self.iterations,
                "converged": self.converged, "before_max_abs_g_lat": self.before_max_lat,
                "after_max_abs_g_lat": self.after_max_lat,
                "rolls_before_deg": list(self.rolls_before_deg),
                "rolls_after_deg": list(self.rolls_after_deg),
                "before": self.before, "after": self.after}


def free_keys(track: Track, segments: tuple[int, int] | None = None) -> list[int]:
    """The key points autobank may roll.

    With ``segments = (A, B)`` (inclusive, 0-based): the key points inside the range, between
    segments ``A`` and ``B`` (key ``j`` joins segments ``j - 1`` and ``j``), so no segment
    outside the range changes. By default: every key point of a segment whose behaviour is
    ``track`` (either end), so a turn that runs into a brake or a station can also unroll at
    its last key point. Key point 0 (the ``upVector``) and an open track's last key point never
    move.
    """
    g = track.n_segments
    if segments is None:
        return [j for j in range(1, g) if track.segments[j - 1].behavior.kind == "track"
                or track.segments[j].behavior.kind == "track"]
    a, b = segments
    if not (0 <= a <= b < g):
        raise OptionError(f"--segments: expected A:B with 0 <= A <= B <= {g - 1}, found {a}:{b}")
    keys = list(range(a + 1, b + 1))
    if not keys:
        raise OptionError(f"--segments: {a}:{b} holds no key point between two segments; "
                          "give at least two segments")
    return keys


def key_rolls(track: Track) -> np.ndarray:
    """Absolute roll (deg) at every key point ``0 .. n_segments``."""
    return np.concatenate([[0.0], np.cumsum([s.roll_deg for s in track.segments])])


def with_key_rolls(track: Track, rolls_deg: np.ndarray) -> Track:
    """The track whose key points have the absolute rolls ``rolls_deg`` (smooth roll)."""
    added = np.diff(rolls_deg)
    segs = tuple(s.replace(roll_deg=round(float(r), 9) + 0.0)
                 for s, r in zip(track.segments, added))
    return dataclasses.replace(track, segments=segs, roll_interpolation="smooth")


def ride(track: Track, train: Train, params: SimParams) -> Ride:
    """Ride ``track`` once and evaluate every car's heartline force along the trace."""
    table = build_table(track, ds=params.ds)
    res = simulate(table, train, params, trace=True)
    rows = res.trace_rows(0)
    if rows.shape[0] == 0:
        raise OptionError("autobank: the ride ended before its first trace row")
    g = rider_g(table, 0, rows, train, params)
    return Ride(res.summary(0), g.segment, g.position, g.vert, g.lat, g.speed, table, rows)


def max_lateral(ride_: Ride, segments: set[int]) -> float:
    """Largest heartline |lateral g| of any car while on one of ``segments`` (moving)."""
    sel = np.isin(ride_.segment, list(segments)) & (ride_.speed[:, None] > 0.5) & \
        np.isfinite(ride_.f_left)
    return float(np.abs(ride_.f_left[sel]).max()) if sel.any() else 0.0


def _inverted(track: Track, ride_: Ride, key: int, roll_deg: float) -> bool:
    table = ride_.table
    s_key = float(table.seg_start[0, key]) if key < track.n_segments else float(table.length[0])
    i = min(int(round(s_key / float(table.ds[0]))), int(table.n_samples[0]) - 1)
    wrapped = (roll_deg + 180.0) % 360.0 - 180.0
    return abs(wrapped) > INVERTED_ROLL_DEG or float(table.up[0, i, 1]) < 0.0


def speed_profile(ride_: Ride, train: Train) -> tuple[np.ndarray, np.ndarray]:
    """``v`` (m/s) and ``a_t`` (m/s^2) at which the train's middle first passes each sample of
    the ridden table, moving forwards (0 where it never does)."""
    table = ride_.table
    n, length = int(table.n_samples[0]), float(table.length[0])
    rows = ride_.rows
    mid = float(car_midpoints(train)[-1] + train.cars[-1].length / 2.0) / 2.0
    x = rows[:, 1] - mid
    if bool(table.closed[0]):
        jumps = np.concatenate([[0.0], np.diff(rows[:, 1])])
        x = x + length * np.cumsum(jumps < -length / 2.0)
    ahead = (x >= np.maximum.accumulate(x)) & (rows[:, 2] > 0.5)
    x, v, a = x[ahead], rows[ahead, 2], rows[ahead, 3]
    s = table.distance(0)
    if x.size < 2:
        return np.zeros(n), np.zeros(n)
    if bool(table.closed[0]):
        s = np.where(s < x[0], s + length, s)
    inside = (s >= x[0]) & (s <= x[-1])
    return np.where(inside, np.interp(s, x, v), 0.0), np.where(inside, np.interp(s, x, a), 0.0)


def heartline_lateral(table, v: np.ndarray, a_t: np.ndarray, heartline: float,
                      gravity: float) -> np.ndarray:
    """Heartline lateral g ``[K, S]`` of every track of ``table`` at the speeds ``v[S]`` and
    accelerations ``a_t[S]`` (the kernel's analytic formula, ``docs/physics.md``, with the
    simulator's own roll-rate smoothing of each track)."""
    out = np.zeros(table.position.shape[:2])
    for k in range(table.position.shape[0]):
        c = frame_terms(table, k)
        m = min(int(table.n_samples[k]), v.shape[0])
        out[k, :m] = (a_t[:m] * heartline * c["dub"][:m]
                      + v[:m] ** 2 * (c["kb"][:m] + heartline * c["ddub"][:m])
                      + gravity * c["by"][:m]) / gravity
    return out


def near_curvature_steps(table, k: int = 0) -> np.ndarray:
    """``[n_samples]`` bool: samples of track ``k`` within :data:`STEP_WINDOW_M` of a step of
    the curvature vector larger than :data:`CURVATURE_STEP` (1/m) between neighbouring samples
    (the ends of a circular arc joined to a straight)."""
    n = int(table.n_samples[k])
    kap = table.curvature[k, :n]
    jump = np.linalg.norm(np.diff(kap, axis=0), axis=1) > CURVATURE_STEP
    s = table.distance(k)
    at = s[1:][jump]  # sorted, as the samples are
    if at.size == 0:
        return np.zeros(n, dtype=bool)
    if bool(table.closed[k]):  # a step near the end also counts near the start, and back
        length = float(table.length[k])
        at = np.concatenate([[at[-1] - length], at, [at[0] + length]])
    i = np.searchsorted(at, s)
    gap = np.minimum(np.abs(s - at[np.clip(i - 1, 0, at.size - 1)]),
                     np.abs(s - at[np.clip(i, 0, at.size - 1)]))
    return gap <= STEP_WINDOW_M


def _solve_rolls(track: Track, keys: list[int], v: np.ndarray, a_t: np.ndarray,
                 weight: np.ndarray, params: SimParams, steps: int = 6,
                 probe_deg: float = 0.5, power: float = 2.0,
                 emphasis: np.ndarray | None = None) -> Track:
    """Damped Gauss-Newton on the key rolls with the speeds frozen (step 2 of the module doc),
    minimising the sum of ``|lateral| ** power`` over the weighted samples: each step is the
    least-squares step with the sample weights times ``|r / max |r|| ** (power - 2)``, divided
    by ``power - 1`` (the Gauss-Newton Hessian of ``sum |r|^p`` is ``p (p - 1) J^T W J``;
    without the factor the step overshoots and the rounds oscillate)."""
    current = track
    for _ in range(steps):
        rolls = key_rolls(current)
        variants = [current]
        for j in keys:
            probe = rolls.copy()
            probe[j] += probe_deg
            variants.append(with_key_rolls(current, probe))
        batch = build_table(variants, ds=params.ds)
        lat = heartline_lateral(batch, v, a_t, params.heartline, params.gravity)
        m = weight.shape[0]
        sel = weight > 0
        w = weight[sel]
        if power != 2.0:
            mag = np.abs(lat[0, :m][sel])
            peak = np.ones_like(mag, dtype=bool) if emphasis is None else emphasis[:m][sel]
            if peak.any():
                scale = max(float(mag[peak].max()), 1e-12)
                w = np.where(peak, w * (mag / scale) ** (power - 2.0), w)
        r = lat[0, :m][sel] * np.sqrt(w)
        jac = ((lat[1:, :m][:, sel] * np.sqrt(w)) - r) / probe_deg
        jac = jac.T  # [samples, keys], g per degree
        normal = jac.T @ jac
        damping = 1e-3 * max(float(np.trace(normal)) / len(keys), 1e-12)
        delta = np.linalg.solve(normal + damping * np.eye(len(keys)), -jac.T @ r)
        delta /= power - 1.0  # Gauss-Newton on sum |r|^p: Hessian p (p-1) J^T W J
        delta = np.clip(delta, -30.0, 30.0)
        rolls[keys] += delta
        current = with_key_rolls(current, rolls)
        if float(np.abs(delta).max()) <= 1e-4:
            break
    return current


def autobank(track: Track, train: Train | None = None, params: SimParams | None = None, *,
             segments: tuple[int, int] | None = None, include_inversions: bool = False,
             max_iterations: int = 20, tolerance_deg: float = 0.05,
             speed_tolerance: float = 0.01, power: float = LATERAL_POWER) -> AutobankResult:
    """Bank ``track`` so its heartline lateral g is as close to 0 as the geometry allows.

    Parameters
    ----------
    track : Track
    train, params : Train, SimParams, optional
        The train and run settings of the ride whose speeds the banking is for (defaults as
        :func:`tcoaster.simulate`); ``params.heartline`` (m) is where the lateral is zeroed.
    segments : (int, int), optional
        Inclusive segment range whose inner key points are rolled (:func:`free_keys`).
    include_inversions : bool
        Also roll key points where the track is inverted (|absolute roll| > 90 deg, or the up
        vector pointing down); by default they keep their roll.
    max_iterations : int
        Most simulate -> roll rounds.
    tolerance_deg, speed_tolerance : float
        Converged when no key roll changes by more than ``tolerance_deg`` (deg) in a round and
        the train speed at the key points by more than ``speed_tolerance`` (m/s).
    power : float
        The rolls minimise the sum of ``|lateral g| ** power`` over the range (2 to 16; 2 is
        least squares, higher weighs the peaks more; default :data:`LATERAL_POWER`).

    Returns
    -------
    AutobankResult
    """
    train = train or Train()
    params = params or SimParams()
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise OptionError(f"max_iterations: expected an integer >= 1, found {max_iterations!r}")
    if not (isinstance(power, (int, float)) and 2.0 <= power <= 16.0):
        raise OptionError(f"power: expected a number from 2 to 16, found {power!r}")
    keys = free_keys(track, segments)
    first = ride(track, train, params)
    start_rolls = key_rolls(track)
    keys = [j for j in keys if include_inversions or
            not _inverted(track, first, j, start_rolls[j])]
    if not keys:
        raise OptionError("autobank: every key point in the range is inverted; "
                          "give --include-inversions to roll them too")
    around = {g for j in keys for g in (j - 1, j)}
    seg_of = first.table.segment[0, :int(first.table.n_samples[0])]
    away = ~near_curvature_steps(first.table)
    current, ride_, converged, iterations = track, first, False, 0
    best = (max_lateral(first, around), track, first)  # never return worse than the input
    prev_speed = None
    radius = np.inf  # the trust radius (deg): the largest key-roll change a round may make
    for iterations in range(1, max_iterations + 1):
        v, a_t = speed_profile(ride_, train)
        weight = (np.isin(seg_of, list(around)) & (v > 0.5)).astype(np.float64)
        if not weight.any():
            raise OptionError("autobank: the train never passes the range moving forwards")
        before_rolls = key_rolls(current)
        solved = _solve_rolls(current, keys, v, a_t, weight, params, power=float(power),
                              emphasis=away)
        delta = key_rolls(solved) - before_rolls
        moved = float(np.abs(delta).max())
        if moved > radius:  # the solve's step, shortened to the trust radius
            solved = with_key_rolls(current, before_rolls + delta * (radius / moved))
            moved = radius
        candidate = ride(solved, train, params)
        lateral = max_lateral(candidate, around)
        if lateral < best[0]:
            best = (lateral, solved, candidate)
            current, ride_ = solved, candidate
        else:  # no better: keep the best iterate, try half the step from it next round
            current, ride_ = best[1], best[2]
            radius = 0.5 * moved
        speed = v[np.clip(np.rint(ride_.table.seg_start[0, keys] / float(ride_.table.ds[0]))
                          .astype(int), 0, len(v) - 1)]
        settled = prev_speed is not None and float(np.abs(speed - prev_speed).max()) \
            <= speed_tolerance
        prev_speed = speed
        if moved <= tolerance_deg and (settled or iterations == 1):
            converged = True
            break
    _, current, ride_ = best  # the iterate with the least max |lateral| (the input at worst)
    final_rolls = key_rolls(current)
    return AutobankResult(
        track=current, keys=tuple(keys), iterations=iterations, converged=converged,
        before_max_lat=max_lateral(first, around), after_max_lat=max_lateral(ride_, around),
        before=first.summary, after=ride_.summary,
        rolls_before_deg=tuple(float(start_rolls[j]) for j in keys),
        rolls_after_deg=tuple(float(final_rolls[j]) for j in keys))


__all__ = ["AutobankResult", "CURVATURE_STEP", "INVERTED_ROLL_DEG", "LATERAL_POWER", "Ride",
           "STEP_WINDOW_M", "autobank", "free_keys",
           "heartline_lateral", "key_rolls", "max_lateral", "ride", "speed_profile",
           "with_key_rolls"]
