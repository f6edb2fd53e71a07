"""The ``tcoaster optimize`` SPEC.toml: the start track, free variables, goals (``docs/optimize.md``).

Schema::

    track = "start.coaster"      # path relative to the spec, or a bundled track name, or an
                                 # element recipe "start.toml" (`tcoaster build`'s SPEC)
    seed = 1                     # CMA-ES seed (integer >= 1)
    population = 64              # candidates per generation = one batch
    generations = 40
    sigma = 0.3                  # optional: first step, as a fraction of each range
    end_state = "completed"      # optional: the end state every candidate's ride must have
    [simulate]                   # `tcoaster simulate` options by long name, '-' as '_'
    initial_speed = 20.0         # (g_filter = HZ filters every g the goals read; seat =
                                 # [[left, up], ...] adds the seat_* quantities)
    [[free]]                     # one free variable each
    op = "move-key"              # "move-key", "move-aux", "roll" or "element"
    index = 2                    # key point (move-key, move-aux), segment (roll) or the
                                 # recipe's element (element), 0-based
    param = "radius"             # element only: the element parameter to vary
    side = "out"                 # move-aux only: "in" or "out"
    axis = "y"                   # x, y or z (not for roll)
    range = [-4.0, 4.0]          # offset from the start value: m, or degrees for roll
    [[goal]]
    quantity = "min_g_vert"      # a summary key of `simulate --json`, or seat_max_g_vert,
                                 # seat_min_g_vert, seat_max_abs_g_lat, seat_max_abs_g_long
    segments = [1, 3]            # optional, inclusive: only while a car is on these segments
    target = 0.0                 # or max = ... and/or min = ... (bounds); weight = 1.0

Every problem raises :class:`~tcoaster.errors.OptionError` naming the spec file, the table
(``[[free]] #2``: the second, counting from 1) and the key.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..errors import OptionError, TcoasterError
from ..physics.simulation import END_STATES, SUMMARY_KEYS, SimParams, Train
from ..track.model import MAX_COORDINATE_M, MAX_ROLL_DEG, Track

TOP_KEYS = ("track", "seed", "population", "generations", "sigma", "end_state", "simulate",
            "free", "goal")
FREE_OPS = ("move-key", "move-aux", "roll", "element")
AXES = ("x", "y", "z")
#: Goal quantities that can be measured over a segment range (from the riders' g per row).
SEGMENT_QUANTITIES = ("max_g_vert", "min_g_vert", "max_abs_g_lat", "max_abs_g_long",
                      "max_speed_mps", "min_speed_mps", "airtime_s")
#: [simulate] keys: the train's (Train.uniform) and SimParams' fields, with their types.
TRAIN_KEYS = {"cars": int, "car_mass": float, "car_length": float, "gap": float,
              "wheel_sets": float}
PARAM_KEYS = {"rolling": float, "drag": float, "gravity": float, "initial_speed": float,
              "initial_position": float, "boost_scale": float, "brake_scale": float,
              "lift_scale": float, "heartline": float, "dt": float, "duration": float,
              "integrator": str, "friction_model": str, "g_method": str,
              "station_wait": float, "trace_every": float, "ds": float, "g_filter": float,
              "seat": list}
#: [simulate] keys whose SimParams field is named otherwise (``--g-filter HZ``, ``--seat``).
PARAM_FIELDS = {"g_filter": "g_filter_hz", "seat": "seats"}
#: Whole-ride goal quantities over every seat of every car (``simulate --json``'s
#: ``seats_worst``, prefixed ``seat_``); they need ``seat`` in [simulate].
SEAT_QUANTITIES = ("seat_max_g_vert", "seat_min_g_vert", "seat_max_abs_g_lat",
                   "seat_max_abs_g_long")
TRAIN_DEFAULTS = {"cars": 5, "car_mass": 600.0, "car_length": 2.0, "gap": 0.3,
                  "wheel_sets": 1.0}
#: Largest population (one batch of tracks is chunked to bounded memory anyway).
MAX_POPULATION = 100_000
MAX_GENERATIONS = 100_000


@dataclass(frozen=True)
class FreeVar:
    """One free variable: ``op`` on ``index`` (``side``, ``axis``), offset in ``[low, high]``."""

    op: str
    index: int
    side: str | None
    axis: str | None
    low: float
    high: float
    param: str | None = None  # op "element": the element parameter
    start: float = 0.0        # op "element": the parameter's value in the recipe

    @property
    def name(self) -> str:
        parts = [self.op, str(self.index)] + [p for p in (self.side, self.axis, self.param)
                                              if p]
        return " ".join(parts)


@dataclass(frozen=True)
class Goal:
    """``quantity`` (over ``segments``, inclusive, or the whole ride) pulled to ``target`` or
    kept within ``[low, high]``, with ``weight``."""

    quantity: str
    segments: tuple[int, int] | None
    target: float | None
    low: float | None
    high: float | None
    weight: float = 1.0

    @property
    def name(self) -> str:
        where = f" [{self.segments[0]}..{self.segments[1]}]" if self.segments else ""
        return self.quantity + where

    def penalty(self, value: float) -> float:
        """Squared distance to the target or outside the bounds, times the weight."""
        if not math.isfinite(value):
            return math.inf
        if self.target is not None:
            miss = value - self.target
        else:
            miss = 0.0
            if self.high is not None and value > self.high:
                miss = value - self.high
            if self.low is not None and value < self.low:
                miss = self.low - value
        return self.weight * miss * miss


@dataclass(frozen=True)
class OptimizeSpec:
    """A parsed, checked SPEC (see the module docstring)."""

    path: str
    track: Track
    seed: int
    population: int
    generations: int
    sigma: float
    end_state: str | None
    train: Train
    params: SimParams
    free: tuple[FreeVar, ...]
    goals: tuple[Goal, ...]
    simulate_options: dict = field(default_factory=dict)
    #: The element recipe (``tcoaster build`` SPEC) the start track was built from, or None.
    recipe: dict | None = None


def _fail(path, where: str, key: str, message: str):
    raise OptionError(f"{path}: {where}: key {key!r}: {message}")


def _number(path, where, key, value, *, integer=False, low=None, low_open=False, high=None):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            (integer and not isinstance(value, int)):
        _fail(path, where, key, f"expected {'an integer' if integer else 'a number'}, "
                                f"found {value!r}")
    if not math.isfinite(value):
        _fail(path, where, key, f"expected a finite number, found {value!r}")
    if low is not None and (value <= low if low_open else value < low):
        _fail(path, where, key, f"expected {'>' if low_open else '>='} {low:g}, found {value!r}")
    if high is not None and value > high:
        _fail(path, where, key, f"expected <= {high:g}, found {value!r}")
    return value


def _unknown(path, where, table: Mapping, allowed) -> None:
    for key in table:
        if key not in allowed:
            _fail(path, where, key, f"unknown key; expected one of {', '.join(allowed)}")


def _load_track(path: Path, value) -> tuple[Track, dict | None]:
    from ..resources import resolve_track
    from ..track.coaster import read_track
    from ..track.elements import spec as recipes

    if not isinstance(value, str) or not value:
        _fail(path, "top level", "track", f"expected a track file or bundled name, "
                                         f"found {value!r}")
    candidate = path.parent / value
    try:
        if value.endswith(".toml"):
            recipe = recipes.load_spec(candidate)
            return recipes.build(recipe), recipe
        return read_track(candidate if candidate.is_file() else resolve_track(value)), None
    except TcoasterError as err:
        raise OptionError(f"{path}: top level: key 'track': {err}") from None
    except OSError as err:
        raise OptionError(f"{path}: top level: key 'track': {value}: "
                          f"{err.strerror or err}") from None


def _simulate(path, table: Any) -> tuple[Train, SimParams, dict]:
    where = "[simulate]"
    if not isinstance(table, Mapping):
        _fail(path, "top level", "simulate", "expected a [simulate] table")
    allowed = tuple(TRAIN_KEYS) + tuple(PARAM_KEYS)
    _unknown(path, where, table, allowed)
    train_opts, param_opts = dict(TRAIN_DEFAULTS), {}
    for key, value in table.items():
        kind = TRAIN_KEYS.get(key) or PARAM_KEYS[key]
        if kind is str:
            if not isinstance(value, str):
                _fail(path, where, key, f"expected a string, found {value!r}")
        elif kind is list:  # seat: [[left, up], ...] (m), as --seat LEFT,UP given repeatedly
            if not isinstance(value, list) or not value or not all(
                    isinstance(p, list) and len(p) == 2 for p in value):
                _fail(path, where, key, f"expected a list of [left, up] pairs (m), found "
                                        f"{value!r}")
            value = tuple((float(_number(path, where, key, a)),
                           float(_number(path, where, key, b))) for a, b in value)
        else:
            value = _number(path, where, key, value, integer=kind is int)
            value = kind(value)
        (train_opts if key in TRAIN_KEYS else param_opts)[PARAM_FIELDS.get(key, key)] = value
    try:
        if not 1 <= train_opts["cars"] <= 16:
            raise OptionError(f"expected 1..16 cars, found {train_opts['cars']}")
        train = Train.uniform(train_opts["cars"], train_opts["car_mass"],
                              train_opts["car_length"], train_opts["gap"],
                              train_opts["wheel_sets"])
        params = SimParams(**param_opts)
        if params.g_filter_hz is not None and params.g_filter_hz >= 0.5 / params.trace_every:
            # the per-segment goals filter the trace's rows (tcoaster.optimize.rider)
            raise OptionError(f"g_filter: expected a cutoff below the trace's Nyquist "
                              f"frequency {0.5 / params.trace_every:g} Hz (trace_every "
                              f"{params.trace_every:g} s), found {params.g_filter_hz:g}")
    except (OptionError, TypeError, ValueError) as err:
        raise OptionError(f"{path}: {where}: {err}") from None
    return train, params, {**train_opts, **param_opts}


def _range(path, where, entry, bound: float | None = None, unit: str = "") -> tuple[float, float]:
    """The ``range = [low, high]`` of a free variable, within ``+-bound`` when given."""
    rng = entry.get("range")
    if not isinstance(rng, list) or len(rng) != 2:
        _fail(path, where, "range", f"expected [low, high], found {rng!r}")
    low = _number(path, where, "range", rng[0])
    high = _number(path, where, "range", rng[1])
    if bound is not None and max(abs(low), abs(high)) > bound:
        _fail(path, where, "range", f"expected offsets within +-{bound:g}{unit}, found "
                                    f"[{low:g}, {high:g}]")
    if not low < high:
        _fail(path, where, "range", f"expected low < high, found [{low:g}, {high:g}]")
    if not low <= 0.0 <= high:
        _fail(path, where, "range", f"the start value (offset 0) must lie inside, found "
                                    f"[{low:g}, {high:g}]")
    return float(low), float(high)


def _element_free(path, where: str, entry: Mapping, index: int, recipe: dict | None) -> FreeVar:
    """``op = "element"``: a parameter of one element of the recipe the track was built from."""
    import inspect

    from ..track.elements.registry import ELEMENTS

    _unknown(path, where, entry, ("op", "index", "param", "range"))
    elements = (recipe or {}).get("element") or []
    if not elements:
        _fail(path, where, "op", "'element' needs a track built from an element recipe "
                                 "(track = \"start.toml\", tcoaster build's SPEC)")
    if not 0 <= index < len(elements):
        _fail(path, where, "index", f"{index} is out of range: the recipe has {len(elements)} "
                                    f"elements (0..{len(elements) - 1})")
    kind = elements[index].get("type")
    param = entry.get("param")
    params = inspect.signature(ELEMENTS[kind]).parameters
    if not isinstance(param, str) or param not in params:
        _fail(path, where, "param", f"expected a parameter of {kind} "
                                    f"({', '.join(params)}), found {param!r}")
    value = elements[index].get(param, params[param].default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        _fail(path, where, "param", f"{param!r} of element {index} ({kind}) must be a number "
                                    f"in the recipe, found {value!r}")
    low, high = _range(path, where, entry)
    return FreeVar("element", index, None, None, low, high, param, float(value))


def _free(path, i: int, entry: Any, track: Track, recipe: dict | None = None) -> FreeVar:
    where = f"[[free]] #{i + 1}"
    if not isinstance(entry, Mapping):
        _fail(path, where, "free", "expected a table")
    op = entry.get("op")
    if op not in FREE_OPS:
        _fail(path, where, "op", f"expected one of {', '.join(FREE_OPS)}, found {op!r}")
    if "index" not in entry:
        _fail(path, where, "index", "missing")
    index = _number(path, where, "index", entry["index"], integer=True)
    if op == "element":
        return _element_free(path, where, entry, int(index), recipe)
    _unknown(path, where, entry, ("op", "index", "side", "axis", "range"))
    n_keys = track.n_segments + (0 if track.closed else 1)
    count = track.n_segments if op == "roll" else n_keys
    what = "segments" if op == "roll" else "key points"
    if not 0 <= index < count:
        _fail(path, where, "index", f"{index} is out of range: the track has {count} {what} "
                                    f"(0..{count - 1})")
    side = entry.get("side")
    if op == "move-aux":
        if side not in ("in", "out"):
            _fail(path, where, "side", f"expected 'in' or 'out', found {side!r}")
        if not track.closed and ((side == "in" and index == 0) or
                                 (side == "out" and index == n_keys - 1)):
            _fail(path, where, "side", f"key point {index} has no '{side}' aux point")
    elif side is not None:
        _fail(path, where, "side", f"only for move-aux, found {side!r}")
    axis = entry.get("axis")
    if op == "roll":
        if axis is not None:
            _fail(path, where, "axis", "not for roll")
    elif axis not in AXES:
        _fail(path, where, "axis", f"expected one of x, y, z, found {axis!r}")
    # offsets a track can hold: a coordinate range (m), or the roll a segment may add (deg)
    bound, unit = (MAX_ROLL_DEG, " degrees") if op == "roll" else (MAX_COORDINATE_M, " m")
    low, high = _range(path, where, entry, bound, unit)
    return FreeVar(op, int(index), side, axis, low, high)


def _goal(path, i: int, entry: Any, track: Track, params: SimParams) -> Goal:
    where = f"[[goal]] #{i + 1}"
    if not isinstance(entry, Mapping):
        _fail(path, where, "goal", "expected a table")
    _unknown(path, where, entry, ("quantity", "segments", "target", "min", "max", "weight"))
    quantity = entry.get("quantity")
    names = SUMMARY_KEYS[1:] + SEAT_QUANTITIES
    if quantity not in names:
        _fail(path, where, "quantity", f"expected a summary key ({', '.join(names)}), "
                                       f"found {quantity!r}")
    if quantity in SEAT_QUANTITIES and not params.seats:
        _fail(path, where, "quantity", f"{quantity!r} needs seats: give [simulate] seat = "
                                       f"[[left, up], ...]")
    segments = entry.get("segments")
    if segments is not None:
        if not isinstance(segments, list) or len(segments) != 2:
            _fail(path, where, "segments", f"expected [first, last], found {segments!r}")
        a = _number(path, where, "segments", segments[0], integer=True)
        b = _number(path, where, "segments", segments[1], integer=True)
        if not 0 <= a <= b < track.n_segments:
            _fail(path, where, "segments", f"expected 0 <= first <= last <= "
                                           f"{track.n_segments - 1}, found [{a}, {b}]")
        if quantity not in SEGMENT_QUANTITIES:
            _fail(path, where, "quantity", f"{quantity!r} cannot be measured over segments; "
                                           f"expected one of {', '.join(SEGMENT_QUANTITIES)}")
        segments = (int(a), int(b))
    target = entry.get("target")
    low, high = entry.get("min"), entry.get("max")
    if target is None and low is None and high is None:
        _fail(path, where, "target", "a goal needs target, or min and/or max")
    if target is not None and (low is not None or high is not None):
        _fail(path, where, "target", "give target, or min/max, not both")
    target = None if target is None else float(_number(path, where, "target", target))
    low = None if low is None else float(_number(path, where, "min", low))
    high = None if high is None else float(_number(path, where, "max", high))
    if low is not None and high is not None and not low <= high:
        _fail(path, where, "min", f"expected min <= max, found {low:g} > {high:g}")
    weight = float(_number(path, where, "weight", entry.get("weight", 1.0), low=0.0,
                           low_open=True))
    return Goal(quantity, segments, target, low, high, weight)


def load_spec(path: str | Path) -> OptimizeSpec:
    """Read and check an optimize SPEC.toml (see the module docstring)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise OptionError(f"{path}: not valid TOML: {err}") from None
    except OSError as err:
        raise OptionError(f"{path}: {err.strerror or err}") from None
    top = "top level"
    _unknown(path, top, raw, TOP_KEYS)
    for key in ("track", "free", "goal"):
        if key not in raw:
            _fail(path, top, key, "missing")
    track, recipe = _load_track(path, raw["track"])
    seed = _number(path, top, "seed", raw.get("seed", 1), integer=True, low=1, high=2**31 - 1)
    population = _number(path, top, "population", raw.get("population", 64), integer=True,
                         low=2, high=MAX_POPULATION)
    generations = _number(path, top, "generations", raw.get("generations", 40), integer=True,
                          low=1, high=MAX_GENERATIONS)
    sigma = float(_number(path, top, "sigma", raw.get("sigma", 0.3), low=0.0, low_open=True,
                          high=1.0))
    end_state = raw.get("end_state")
    if end_state is not None and end_state not in END_STATES[1:]:
        _fail(path, top, "end_state", f"expected one of {', '.join(END_STATES[1:])}, "
                                      f"found {end_state!r}")
    train, params, options = _simulate(path, raw.get("simulate", {}))
    for key, kind in (("free", "[[free]]"), ("goal", "[[goal]]")):
        if not isinstance(raw[key], list) or not raw[key]:
            _fail(path, top, key, f"expected at least one {kind} table")
    free = tuple(_free(path, i, e, track, recipe) for i, e in enumerate(raw["free"]))
    goals = tuple(_goal(path, i, e, track, params) for i, e in enumerate(raw["goal"]))
    if any(v.op == "element" for v in free):
        for i, goal in enumerate(goals):
            if goal.segments is not None:
                _fail(path, f"[[goal]] #{i + 1}", "segments",
                      "not with op = 'element' free variables (an element's segment count "
                      "changes with its parameters); use a whole-ride quantity")
    return OptimizeSpec(str(path), track, int(seed), int(population), int(generations), sigma,
                        end_state, train, params, free, goals, options, recipe)


__all__ = ["AXES", "FREE_OPS", "FreeVar", "Goal", "OptimizeSpec", "SEGMENT_QUANTITIES",
           "load_spec"]
