"""Batch train physics: trains, run parameters, variants, :func:`simulate` and :class:`Results`.

Units are SI (m, s, kg, N, m/s); g-forces are in multiples of each variant's gravity. The model
and every convention are in ``docs/physics.md``; the kernels are :mod:`tcoaster.kernels.physics`
and the NumPy oracle is :mod:`tcoaster.physics.reference.numpy_twin`.

The kernel's arrays travel in three documented groups, each with an ``args()`` that yields
its part of the kernel's argument list in order: :class:`~tcoaster.physics.prep.TrackArrays`
(the prepared track tables), :class:`VariantArrays` (the train and the per-variant parameters)
and :class:`RunState` (what each launch continues from and writes back). :class:`Run` holds
them with the run configuration; the NumPy oracle reads the same objects.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Callable

import numpy as np

from ..errors import OptionError
from ..geometry.table import TrackTable, build_table
from ..track.model import Track
from .prep import TrackArrays

MAX_CARS = 16
INTEGRATORS = ("semi-implicit", "rk4", "euler")
FRICTION_MODELS = ("dynamic", "thesis")
G_METHODS = ("analytic", "difference")
#: Where the trace's g columns are taken on the first car: at the track, at the heartline, or
#: at its first seat (``SimParams.seats[0]``).
TRACE_G = ("track", "heartline", "seat")
#: Most seats per car (:attr:`SimParams.seats`).
MAX_SEATS = 16
#: Per-seat summary keys (``Results.seats[..., j]`` in this order, then ``left``/``up`` m).
SEAT_KEYS = ("max_g_vert", "min_g_vert", "max_g_lat", "min_g_lat", "max_g_long",
             "min_g_long", "airtime_s")
END_STATES = ("running", "completed", "stalled", "ran_off_end", "timeout", "unstable")
TRACE_STATES = ("moving", "stopped", "waiting") + END_STATES
TRACE_COLUMNS = ("t", "s", "v", "a", "x", "y", "z", "g_vert", "g_lat", "g_long", "energy",
                 "segment", "behavior", "state")
SUMMARY_KEYS = ("end_state", "ride_time_s", "distance_m", "max_speed_mps", "min_speed_mps",
                "max_g_vert", "min_g_vert", "max_abs_g_lat", "max_abs_g_long", "airtime_s",
                "energy_lost_j")
#: The documented physical range (inclusive) of every number of a run: name -> (low, high,
#: unit). Values outside are refused with a one-line :class:`~tcoaster.errors.OptionError`
#: naming the option (``docs/physics.md``, "Ranges").
RANGES = {
    "car_mass": (1e-3, 1e6, "kg"), "car_length": (0.1, 50.0, "m"), "gap": (0.0, 50.0, "m"),
    "wheel_sets": (0.1, 16.0, ""), "rolling": (0.0, 2.0, ""), "drag": (0.0, 100.0, "m^2"),
    "gravity": (0.1, 100.0, "m/s^2"), "initial_speed": (-200.0, 200.0, "m/s"),
    "initial_position": (0.0, 1e7, "m"), "boost_scale": (0.0, 100.0, ""),
    "brake_scale": (0.0, 100.0, ""), "lift_scale": (0.0, 100.0, ""),
    "heartline": (0.0, 5.0, "m"), "dt": (1e-5, 0.05, "s"), "duration": (1e-5, 1e7, "s"),
    "trace_every": (1e-5, 1e7, "s"), "air_density": (0.0, 100.0, "kg/m^3"),
    "station_wait": (0.0, 1e6, "s"), "chunk_seconds": (1e-5, 1e5, "s"),
}
#: The same for the numbers whose option is not ``--`` + a :class:`SimParams` field's name: a
#: seat's offsets (``--seat LEFT,UP``, ``SimParams.seats``) and the g filter's cutoff
#: (``--g-filter``, ``SimParams.g_filter_hz``).
OPTION_RANGES = {
    "seat_left": (-5.0, 5.0, "m"), "seat_up": (-10.0, 10.0, "m"),
    "g_filter_hz": (1e-3, 1e4, "Hz"),
}
#: Most trace rows of one run (variants x rows; 14 float64 each: 2.2 GB).
MAX_TRACE_ROWS = 20_000_000


def check_range(name: str, value, option: str | None = None) -> None:
    """Raise :class:`~tcoaster.errors.OptionError` unless every ``value`` (a number or an
    array) is finite and within :data:`RANGES` ``[name]``; the message names ``option``
    (default ``--name-with-dashes``); ``name`` is a key of :data:`RANGES` or
    :data:`OPTION_RANGES`."""
    lo, hi, unit = RANGES[name] if name in RANGES else OPTION_RANGES[name]
    arr = np.asarray(value, dtype=np.float64)
    bad = ~(np.isfinite(arr) & (arr >= lo) & (arr <= hi))
    if bad.any():
        found = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        label = option or "--" + name.replace("_", "-")
        raise OptionError(f"{label}: expected a number in {lo:g}..{hi:g}"
                          f"{' ' + unit if unit else ''}, found {found:g}")


#: Names of the per-variant parameters (:class:`Variants` fields, CLI option names with '-').
VARIANT_FIELDS = ("car_mass", "n_cars", "rolling", "drag", "gravity", "initial_speed",
                  "initial_position", "boost_scale", "brake_scale", "lift_scale", "heartline")


def _check(cond: bool, message: str) -> None:
    if not cond:
        raise OptionError(message)


@dataclass(frozen=True)
class Car:
    """One car of a train.

    Parameters
    ----------
    mass : float
        Loaded mass in kg (> 0), acting at the car's midpoint.
    length : float
        Front-to-back length in m (> 0): the Euclidean distance between its edge points.
    gap : float
        Distance in m along the track from this car's back to the next car's front (>= 0).
    wheel_sets : float
        Wheel sets ``w`` per car, used only by the ``thesis`` friction model (eq. 4.5).
    """

    mass: float = 600.0
    length: float = 2.0
    gap: float = 0.3
    wheel_sets: float = 1.0

    def __post_init__(self) -> None:
        for name, key in (("mass", "car_mass"), ("length", "car_length"), ("gap", "gap"),
                          ("wheel_sets", "wheel_sets")):
            value = float(getattr(self, name))
            check_range(key, value)
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class Train:
    """A train of 1..16 cars, front car first.

    The default is the CLI's default train: 5 cars of 2 m, 600 kg loaded, 0.3 m gaps.
    """

    cars: tuple[Car, ...] = (Car(),) * 5

    def __post_init__(self) -> None:
        object.__setattr__(self, "cars", tuple(self.cars))
        _check(1 <= len(self.cars) <= MAX_CARS,
               f"cars: expected 1..{MAX_CARS} cars, found {len(self.cars)}")

    @classmethod
    def uniform(cls, n_cars: int = 5, mass: float = 600.0, length: float = 2.0,
                gap: float = 0.3, wheel_sets: float = 1.0) -> "Train":
        """``n_cars`` identical cars."""
        _check(isinstance(n_cars, (int, np.integer)) and 1 <= n_cars <= MAX_CARS,
               f"cars: expected 1..{MAX_CARS} cars, found {n_cars}")
        return cls((Car(mass, length, gap, wheel_sets),) * int(n_cars))

    @property
    def mass(self) -> float:
        """Total mass (kg)."""
        return sum(c.mass for c in self.cars)


@dataclass(frozen=True)
class SimParams:
    """Run settings and the default value of every per-variant parameter.

    Physical defaults (overridden per variant by :class:`Variants`): ``rolling`` (rolling
    coefficient mu, dimensionless), ``drag`` (CdA of the train, m^2), ``gravity`` (m/s^2),
    ``initial_speed`` (m/s, along the track), ``initial_position`` (m from the track start to
    the first car's front; None = the track's ``initial_train_position``), ``boost_scale``,
    ``brake_scale``, ``lift_scale`` (factors on every boost force, brake/station friction and
    lift/station speed), ``heartline`` (m above the track where g-forces are reported).

    Run settings: ``dt`` (s), ``duration`` (s), ``integrator`` (semi-implicit | rk4 | euler),
    ``friction_model`` (dynamic | thesis), ``g_method`` (analytic | difference),
    ``air_density`` (kg/m^3), ``station_wait`` (s), ``continue_after_end`` (keep simulating
    after completed/stalled; the first end state is reported), ``chunk_seconds`` (simulated
    seconds per kernel launch), ``trace_every`` (s between trace rows), ``trace_g`` (where the
    trace's g columns are taken on the first car: ``track``, ``heartline`` or ``seat``, its
    first seat), ``ds`` (sample spacing when a Track is given), ``seats`` (a tuple of up to
    :data:`MAX_SEATS` ``(left, up)`` offsets in m from the track centre, ``left`` along the
    binormal ``b`` to the rider's left, ``up`` along the track's up ``u``: the g at each seat of
    each car is reported in ``Results.seats``; empty: none, and no seat work),
    ``g_filter_hz`` (None, or the cutoff in Hz of the zero-phase low-pass applied to every
    reported g, :mod:`tcoaster.physics.gfilter`). Every number has a range (:data:`RANGES`).
    """

    rolling: float = 0.015
    drag: float = 0.5
    gravity: float = 9.81
    initial_speed: float = 0.0
    initial_position: float | None = None
    boost_scale: float = 1.0
    brake_scale: float = 1.0
    lift_scale: float = 1.0
    heartline: float = 1.1
    dt: float = 0.001
    duration: float = 600.0
    integrator: str = "semi-implicit"
    friction_model: str = "dynamic"
    g_method: str = "analytic"
    air_density: float = 1.2
    station_wait: float = 5.0
    continue_after_end: bool = False
    chunk_seconds: float = 2.0
    trace_every: float = 0.01
    trace_g: str = "track"
    ds: float = 0.05
    seats: tuple = ()
    g_filter_hz: float | None = None

    def __post_init__(self) -> None:
        _check(self.integrator in INTEGRATORS,
               f"--integrator: expected one of {', '.join(INTEGRATORS)}, found "
               f"{self.integrator!r}")
        _check(self.friction_model in FRICTION_MODELS,
               f"--friction-model: expected one of {', '.join(FRICTION_MODELS)}, found "
               f"{self.friction_model!r}")
        _check(self.trace_g in TRACE_G,
               f"--trace-g: expected one of {', '.join(TRACE_G)}, found {self.trace_g!r}")
        _check(self.g_method in G_METHODS,
               f"g_method: expected one of {', '.join(G_METHODS)}, found {self.g_method!r}")
        for name in ("dt", "duration", "chunk_seconds", "trace_every", "gravity", "rolling",
                     "drag", "air_density", "station_wait", "boost_scale", "brake_scale",
                     "lift_scale", "heartline", "initial_speed"):
            check_range(name, getattr(self, name))
        if self.initial_position is not None:
            check_range("initial_position", self.initial_position)
        _check(self.dt <= self.duration, f"--dt: expected at most --duration "
               f"({self.duration:g} s), found {self.dt:g}")
        object.__setattr__(self, "seats", _check_seats(self.seats))
        _check(self.trace_g != "seat" or bool(self.seats),
               "--trace-g: 'seat' needs at least one --seat")
        _check(not self.seats or self.g_method == "analytic",
               "--seat: needs --g-method analytic (the difference method has no seats)")
        if self.g_filter_hz is not None:
            check_range("g_filter_hz", self.g_filter_hz, "--g-filter")
            _check(self.g_method == "analytic", "--g-filter: needs --g-method analytic")
            from .gfilter import record_every

            record_every(float(self.g_filter_hz), self.dt)  # below the record's Nyquist


def _check_seats(seats) -> tuple:
    """``seats`` as a tuple of ``(left, up)`` float pairs, each within :data:`RANGES`
    (``OptionError`` naming ``--seat``)."""
    try:
        pairs = tuple((float(left), float(up)) for left, up in seats)
    except (TypeError, ValueError):
        raise OptionError(f"--seat: expected (left, up) pairs of numbers, found "
                          f"{seats!r}") from None
    _check(len(pairs) <= MAX_SEATS, f"--seat: expected at most {MAX_SEATS} seats, found "
           f"{len(pairs)}")
    for left, up in pairs:
        check_range("seat_left", left, "--seat LEFT")
        check_range("seat_up", up, "--seat UP")
    return pairs


@dataclass
class Variants:
    """Per-variant parameters; each field is None (use :class:`SimParams`/:class:`Train`),
    a scalar, or an array of length ``n_variants`` (all given arrays must agree).

    ``car_mass`` (kg, every car), ``n_cars`` (1..len(train.cars); the first cars of the
    train), ``rolling``, ``drag`` (m^2), ``gravity`` (m/s^2), ``initial_speed`` (m/s),
    ``initial_position`` (m), ``boost_scale``, ``brake_scale``, ``lift_scale``, ``heartline``
    (m); ``track_index`` (int) picks the table track of each variant (default: 0, or one
    variant per track when the table holds several tracks).
    """

    car_mass: object = None
    n_cars: object = None
    rolling: object = None
    drag: object = None
    gravity: object = None
    initial_speed: object = None
    initial_position: object = None
    boost_scale: object = None
    brake_scale: object = None
    lift_scale: object = None
    heartline: object = None
    track_index: object = None

    def size(self) -> int | None:
        """The common length of the array fields (None when all are scalars or None)."""
        sizes = {np.size(getattr(self, f.name)) for f in fields(self)
                 if getattr(self, f.name) is not None and np.ndim(getattr(self, f.name)) > 0}
        _check(len(sizes) <= 1, f"variants: array fields differ in length: {sorted(sizes)}")
        return sizes.pop() if sizes else None


def seats_worst(seats: np.ndarray) -> dict[str, float]:
    """The worst over every seat of one variant's ``Results.seats[i]`` (``[n_seats, 7]``,
    :data:`SEAT_KEYS`): ``max_g_vert``, ``min_g_vert``, ``max_abs_g_lat``, ``max_abs_g_long``
    (g; NaN where no seat has a value)."""
    with np.errstate(invalid="ignore"):
        return {"max_g_vert": float(np.max(seats[:, 0])),
                "min_g_vert": float(np.min(seats[:, 1])),
                "max_abs_g_lat": float(np.max(np.abs(seats[:, 2:4]))),
                "max_abs_g_long": float(np.max(np.abs(seats[:, 4:6])))}


@dataclass
class Results:
    """Per-variant summaries, arrays of shape ``[n_variants]``.

    ``end_state`` (int8 index into :data:`END_STATES`), ``ride_time_s`` (s to the end state,
    or the duration), ``distance_m`` (path of the first car's front), ``max_speed_mps``
    (max |v|), ``min_speed_mps`` (min |v| while running freely, outside stations; NaN if
    never), ``max_g_vert``/``min_g_vert``, ``max_abs_g_lat``, ``max_abs_g_long`` (over all cars
    at the heartline), ``airtime_s`` (time with some car's vertical g < 0),
    ``energy_lost_j`` (work of rolling resistance, drag and brakes), ``n_dispatches``
    (station dispatches), ``final_position_m`` (unwrapped s), ``final_speed_mps``.
    ``trace`` is ``[n_variants, n_rows, 14]`` (columns :data:`TRACE_COLUMNS`) or None; rows a
    variant did not reach are NaN. ``state`` is the raw final kernel state ``[n_variants, 20]``
    (layout ``ST_*`` in :mod:`tcoaster.kernels.train`). With ``g_filter_hz`` (Hz) every g
    value (summary, seats, trace) is of the filtered g. With seats (``SimParams.seats``,
    listed in ``seat_positions`` as ``(left, up)`` m), ``seats[n_variants, n_seats, 7]`` holds
    each seat's extremes over all cars, :data:`SEAT_KEYS` (g; airtime s; NaN: no sample).
    """

    end_state: np.ndarray
    ride_time_s: np.ndarray
    distance_m: np.ndarray
    max_speed_mps: np.ndarray
    min_speed_mps: np.ndarray
    max_g_vert: np.ndarray
    min_g_vert: np.ndarray
    max_abs_g_lat: np.ndarray
    max_abs_g_long: np.ndarray
    airtime_s: np.ndarray
    energy_lost_j: np.ndarray
    n_dispatches: np.ndarray
    final_position_m: np.ndarray
    final_speed_mps: np.ndarray
    trace: np.ndarray | None = None
    state: np.ndarray | None = field(default=None, repr=False)
    seats: np.ndarray | None = None
    seat_positions: tuple = ()
    g_filter_hz: float | None = None

    @property
    def n_variants(self) -> int:
        return int(self.end_state.shape[0])

    def end_state_names(self) -> list[str]:
        """End states as words."""
        return [END_STATES[int(e)] for e in self.end_state]

    def summary(self, i: int = 0) -> dict:
        """Variant ``i``'s summary with the ``--json`` keys (NaN becomes None)."""
        out: dict = {"end_state": END_STATES[int(self.end_state[i])]}
        for key in SUMMARY_KEYS[1:]:
            value = float(getattr(self, key)[i])
            out[key] = value if math.isfinite(value) else None
        if self.seat_positions:
            out.update(self.seat_summary(i))
        if self.g_filter_hz is not None:
            out["g_filter_hz"] = float(self.g_filter_hz)
        return out

    def seat_summary(self, i: int = 0) -> dict:
        """Variant ``i``'s seats: ``seats`` (one dict per seat: ``left``, ``up`` m and the
        :data:`SEAT_KEYS` over all cars) and ``seats_worst`` (over every seat:
        ``max_g_vert``, ``min_g_vert``, ``max_abs_g_lat``, ``max_abs_g_long``); NaN is None.
        Empty without seats."""
        if not self.seat_positions:
            return {}

        def num(x) -> float | None:
            x = float(x)
            return x if math.isfinite(x) else None

        a = self.seats[i]
        rows = [{"left": left, "up": up, **{k: num(a[j, q]) for q, k in enumerate(SEAT_KEYS)}}
                for j, (left, up) in enumerate(self.seat_positions)]
        worst = {k: num(v) for k, v in seats_worst(a).items()}
        return {"seats": rows, "seats_worst": worst}

    def columns(self) -> dict[str, np.ndarray]:
        """Every summary key as an array (end_state as words)."""
        out: dict[str, np.ndarray] = {"end_state": np.array(self.end_state_names())}
        for key in SUMMARY_KEYS[1:]:
            out[key] = getattr(self, key)
        for j in range(len(self.seat_positions)):  # seat j's extremes: seat<j>_<key>
            for q, key in enumerate(SEAT_KEYS):
                out[f"seat{j}_{key}"] = self.seats[:, j, q]
        return out

    def trace_rows(self, i: int = 0) -> np.ndarray:
        """Variant ``i``'s trace rows that were written, ``[n, 14]``."""
        if self.trace is None:
            raise OptionError("no trace: run simulate(..., trace=True)")
        rows = self.trace[i]
        return rows[~np.isnan(rows[:, 0])]


def _table(track_or_table, ds: float) -> TrackTable:
    if isinstance(track_or_table, TrackTable):
        return track_or_table
    if isinstance(track_or_table, Track) or (
            isinstance(track_or_table, (list, tuple)) and track_or_table
            and all(isinstance(t, Track) for t in track_or_table)):
        return build_table(track_or_table, ds=ds)
    raise OptionError("simulate: expected a Track, a list of Tracks or a TrackTable, found "
                      f"{type(track_or_table).__name__}")


@dataclass(frozen=True)
class VariantArrays:
    """The train and the per-variant parameters of a run: the physics kernel's variant
    arguments (:class:`tcoaster.kernels.train.VariantTables`). ``V`` variants; float64 unless
    marked int32.

    Attributes
    ----------
    car : ndarray, shape [16, 4]
        Per car of the train (front first, unused rows 0): index into the run's distinct car
        lengths, gap (m) after the car, wheel sets, 0 (:func:`car_array`).
    vtrack : ndarray of int32, shape [V]
        Table track of each variant.
    vncar : ndarray of int32, shape [V]
        Cars of each variant (the train's first cars).
    vpar : ndarray, shape [V, 10]
        Per-variant parameters, columns ``VP_*`` of :mod:`tcoaster.kernels.train`: rolling
        coefficient, CdA (m^2), gravity (m/s^2), initial speed (m/s), initial position (m),
        boost, brake and lift scales, heartline height (m), train mass (kg).
    vmass : ndarray, shape [V, 16]
        Mass (kg) of each car of each variant (0 past its last car).
    seat : ndarray, shape [max(n_seats, 1), 2]
        Each seat's offset (left, up) from the track centre (m), the same for every car and
        variant (``SimParams.seats``; one unused row without seats).
    seat_dkb : ndarray, shape [K * S], or [1] without seats
        ``d kb / ds`` (1/m^2) per sample of every track, rows as the kernel's ``sc``
        (:func:`seat_kb_rate`).
    """

    car: np.ndarray
    vtrack: np.ndarray
    vncar: np.ndarray
    vpar: np.ndarray
    vmass: np.ndarray
    seat: np.ndarray = field(default_factory=lambda: np.zeros((1, 2)))
    seat_dkb: np.ndarray = field(default_factory=lambda: np.zeros(1))

    @property
    def n_variants(self) -> int:
        return int(self.vtrack.shape[0])

    def first(self, n: int) -> "VariantArrays":
        """The first ``n`` variants only."""
        return VariantArrays(self.car, self.vtrack[:n], self.vncar[:n], self.vpar[:n],
                             self.vmass[:n], self.seat, self.seat_dkb)

    def args(self) -> tuple[np.ndarray, ...]:
        """The kernel's variant arguments ``car .. seat_dkb`` in the order of
        :func:`tcoaster.kernels.physics.kernel_simulate`."""
        return (self.car, self.vtrack, self.vncar, self.vpar, self.vmass, self.seat,
                self.seat_dkb)


@dataclass(frozen=True)
class RunState:
    """What a run carries from one kernel launch to the next; the kernel reads the arrays at
    the start of a launch and writes them back in place at its end. ``V`` variants, float64.

    Attributes
    ----------
    state : ndarray, shape [V, 20]
        Per variant: position, speed, time, phase, station timer, ... (columns ``ST_*`` of
        :mod:`tcoaster.kernels.train`; SI units, codes as float64).
    acc : ndarray, shape [V, 10]
        Per-variant accumulators: distance, speed and g extremes, airtime, energy lost, ...
        (columns ``AC_*``).
    gst : ndarray, shape [V, 17, 7], or [1, 1, 7] with analytic g-forces (unused then)
        The velocity-difference g-forces' memory per car and for car 0 at the track (slot 16):
        previous heartline point (m), previous half-step velocity (m/s), previous midpoint
        arc length (m).
    sacc : ndarray, shape [V, n_seats, 7], or [1, 1, 7] without seats (unused then)
        Per seat: max and min vertical, lateral and longitudinal g over all cars, airtime (s)
        (columns ``SA_*``).
    """

    state: np.ndarray
    acc: np.ndarray
    gst: np.ndarray
    sacc: np.ndarray = field(default_factory=lambda: np.zeros((1, 1, 7)))

    def args(self) -> tuple[np.ndarray, ...]:
        """The kernel's run-state arguments ``state, acc, gst, sacc`` in order."""
        return (self.state, self.acc, self.gst, self.sacc)


def variant_arrays(table: TrackTable, train: Train, params: SimParams,
                   variants: Variants | None, car: np.ndarray) -> VariantArrays:
    """The kernel's :class:`VariantArrays` for ``train`` (its :func:`car_array` ``car``) and
    ``variants``; validates every value (``OptionError``)."""
    from ..kernels import physics as kp

    variants = Variants() if variants is None else variants
    _check(isinstance(variants, Variants),
           f"variants: expected a tcoaster.Variants, found {type(variants).__name__}")
    n = variants.size()
    k_count = table.n_tracks
    if variants.track_index is None and k_count > 1:
        _check(n is None or n == k_count,
               f"variants: {n} variants for {k_count} tracks (give track_index)")
        n = k_count
        track_index = np.arange(k_count)
    else:
        track_index = variants.track_index if variants.track_index is not None else 0
    n = n or 1

    def col(name: str, default) -> np.ndarray:
        value = getattr(variants, name)
        arr = np.broadcast_to(np.asarray(default if value is None else value,
                                         dtype=np.float64), (n,)).copy()
        _check(bool(np.isfinite(arr).all()), f"{name}: expected finite numbers")
        return arr

    tidx = np.broadcast_to(np.asarray(track_index), (n,)).astype(np.int64)
    _check(bool(((tidx >= 0) & (tidx < k_count)).all()),
           f"track_index: expected 0..{k_count - 1}")
    ncar = col("n_cars", len(train.cars))
    _check(bool(((ncar >= 1) & (ncar <= len(train.cars)) & (ncar == np.round(ncar))).all()),
           f"--cars: expected whole numbers 1..{len(train.cars)}, found "
           f"{ncar[(ncar < 1) | (ncar > len(train.cars)) | (ncar != np.round(ncar))][:1]}")
    mass = np.zeros((n, MAX_CARS))
    mass[:, :len(train.cars)] = [c.mass for c in train.cars]
    if variants.car_mass is not None:
        cm = col("car_mass", 0.0)
        check_range("car_mass", cm)
        mass[:, :len(train.cars)] = cm[:, None]
    vpar = np.zeros((n, kp.NVP))
    names = {"rolling": kp.VP_MU, "drag": kp.VP_CDA, "gravity": kp.VP_G,
             "initial_speed": kp.VP_V0, "boost_scale": kp.VP_BOOST,
             "brake_scale": kp.VP_BRAKE, "lift_scale": kp.VP_LIFT, "heartline": kp.VP_H}
    for name, j in names.items():
        vpar[:, j] = col(name, getattr(params, name))
        check_range(name, vpar[:, j])
    default_s0 = [table.tracks[k].initial_train_position for k in tidx] \
        if params.initial_position is None else params.initial_position
    vpar[:, kp.VP_S0] = col("initial_position", default_s0)
    check_range("initial_position", vpar[:, kp.VP_S0])
    ncar_i = ncar.astype(np.int32)
    # On an open track the whole train must start on it: front <= length, back >= 0 (the
    # chord-placed train spans at least its cars' lengths plus gaps in arc length).
    reach = np.cumsum([c.length + c.gap for c in train.cars]) - [c.gap for c in train.cars]
    span = reach[ncar_i - 1]
    s0, length = vpar[:, kp.VP_S0], table.length[tidx]
    is_open = ~table.closed[tidx]
    past = is_open & (s0 > length)
    _check(not past.any(), f"--initial-position: expected at most the open track's length "
           f"{length[past][0]:.3f} m, found {s0[past][0]:.3f} m" if past.any() else "")
    short = is_open & (s0 < span)
    _check(not short.any(), f"--initial-position: the train needs {span[short][0]:.3f} m of "
           f"open track behind its front, found {s0[short][0]:.3f} m" if short.any() else "")
    # On a circuit the train must fit: a train as long as the circuit would chase its tail
    # (the chord of a car is found on the track ahead of itself).
    around = ~is_open & (span >= length)
    _check(not around.any(), f"--cars/--car-length: the train's {span[around][0]:.3f} m of cars "
           f"and gaps do not fit on the closed track of {length[around][0]:.3f} m; use fewer "
           "or shorter cars" if around.any() else "")
    for i in range(MAX_CARS):
        mass[ncar_i <= i, i] = 0.0
    vpar[:, kp.VP_MASS] = mass.sum(axis=1)
    seat = np.array(params.seats, dtype=np.float64).reshape(-1, 2) if params.seats \
        else np.zeros((1, 2))
    return VariantArrays(car=car, vtrack=tidx.astype(np.int32), vncar=ncar_i, vpar=vpar,
                         vmass=mass, seat=np.ascontiguousarray(seat))


_PREP_CACHE: "weakref.WeakKeyDictionary" = None  # type: ignore[assignment]


def _prepared(table: TrackTable, lengths: np.ndarray, backend: str = "kernel") -> dict:
    """:func:`tcoaster.physics.prep.prepare`, cached per table, car lengths and backend."""
    global _PREP_CACHE
    import weakref

    from .prep import prepare

    if _PREP_CACHE is None:
        _PREP_CACHE = weakref.WeakKeyDictionary()
    per_table = _PREP_CACHE.setdefault(table, {})
    key = (backend, *(float(x) for x in lengths))
    if key not in per_table:
        per_table[key] = prepare(table, lengths, backend=backend)
    return per_table[key]


def _chain(table: TrackTable, prep: dict, lengths: np.ndarray, car: np.ndarray,
           n_cars: int, backend: str = "kernel") -> np.ndarray:
    """:func:`tcoaster.physics.prep.train_back_table`, cached per table, train and the
    backend that prepared ``prep``."""
    from .prep import train_back_table, train_back_table_kernel

    per_table = _PREP_CACHE.setdefault(table, {})
    key = ("chain", backend, tuple(float(x) for x in lengths), car[:n_cars].tobytes())
    if key not in per_table:
        make = train_back_table if backend == "numpy" else train_back_table_kernel
        per_table[key] = make(prep, car, n_cars)
    return per_table[key]


def seat_kb_rate(table: TrackTable, sc: np.ndarray, car_lengths=()) -> np.ndarray:
    """``kb' = d kb / ds`` (1/m^2) at every sample of every track, ``[K * S]`` (track-major, as
    the kernel's rows), for the seats' ``b''.t = -kb' + tau ku``: central differences of
    ``kb`` (``sc[..., SC_KB]``) smoothed like the heartline's ``ku'`` (box-averaged over the
    track's roll-rate width before, over the car length after:
    :func:`tcoaster.physics.prep.curvature_rate_width`, :func:`~tcoaster.physics.prep.heartline_terms`),
    cached per table and car lengths. A table of its own, so the tables of a run without seats stay as
    they were."""
    from ..kernels import train as kt
    from .prep import _periodic_gradient, _smooth, curvature_rate_width, frame_smoothing

    per_table = _prepared_cache().setdefault(table, {})
    key = ("seat_dkb", *(float(x) for x in np.atleast_1d(car_lengths)))
    if key not in per_table:
        k_count, s_max = sc.shape[:2]
        out = np.zeros((k_count, s_max))
        for k in range(k_count):
            n, ds, closed = int(table.n_samples[k]), float(table.ds[k]), bool(table.closed[k])
            width = frame_smoothing(table.tracks[k])
            kb = _smooth(sc[k, :n, kt.SC_KB], ds, closed, width)
            out[k, :n] = _smooth(_periodic_gradient(kb, ds, closed), ds, closed,
                                 curvature_rate_width(width, car_lengths))
        per_table[key] = out.reshape(-1)
    return per_table[key]


def _prepared_cache():
    global _PREP_CACHE
    import weakref

    if _PREP_CACHE is None:
        _PREP_CACHE = weakref.WeakKeyDictionary()
    return _PREP_CACHE


def car_array(train: Train) -> tuple[np.ndarray, np.ndarray]:
    """``car[16, 4]`` (length-table index, gap m, wheel sets, 0) and the distinct lengths."""
    lengths = sorted({c.length for c in train.cars})
    car = np.zeros((MAX_CARS, 4))
    for i, c in enumerate(train.cars):
        car[i] = (lengths.index(c.length), c.gap, c.wheel_sets, 0.0)
    return car, np.array(lengths)


def config_array(params: SimParams) -> np.ndarray:
    """``cfg[10]`` of the kernel (layout ``CFG_*`` in :mod:`tcoaster.kernels.physics`)."""
    from ..kernels import physics as kp

    cfg = np.zeros(kp.NCFG)
    cfg[kp.CFG_DT] = params.dt
    cfg[kp.CFG_RHO] = params.air_density
    cfg[kp.CFG_WAIT] = params.station_wait
    cfg[kp.CFG_INTEGRATOR] = INTEGRATORS.index(params.integrator)
    cfg[kp.CFG_FRICTION] = FRICTION_MODELS.index(params.friction_model)
    cfg[kp.CFG_GMETHOD] = G_METHODS.index(params.g_method)
    cfg[kp.CFG_CONTINUE] = float(params.continue_after_end)
    cfg[kp.CFG_TRACE_G] = 1.0 if params.trace_g == "heartline" else 0.0
    cfg[kp.CFG_NSEAT] = len(params.seats)
    cfg[kp.CFG_TRACE_SEAT] = 1.0 if params.trace_g == "seat" else 0.0
    return cfg


def initial_state(track: TrackArrays, variants: VariantArrays,
                  g_difference: bool, n_seats: int = 0) -> RunState:
    """The :class:`RunState` at t = 0 (a front car in a station: arriving); ``gst`` is
    allocated per variant only for the velocity-difference g-forces (``g_difference``),
    ``sacc`` only with ``n_seats`` seats (maxima -inf, minima +inf, airtime 0)."""
    from ..kernels import physics as kp
    from .prep import STATION_IDS

    n = variants.n_variants
    state = np.zeros((n, kp.NST))
    s0 = variants.vpar[:, kp.VP_S0]
    state[:, kp.ST_S] = s0
    state[:, kp.ST_SSTART] = s0
    state[:, kp.ST_V] = variants.vpar[:, kp.VP_V0]
    vtrack = variants.vtrack.astype(np.int64)
    for k in np.unique(vtrack):  # vectorized per track (100k variants in milliseconds)
        idx = np.nonzero(vtrack == k)[0]
        length, closed = track.tk[k, 1], track.tk[k, 2] > 0.5
        s_k = s0[idx]
        sw = s_k - length * np.floor(s_k / length) if closed else s_k
        ng = int(track.n_seg[k])
        g = np.clip(np.searchsorted(track.seg_start[k, 1:ng], sw, side="right"), 0, ng - 1)
        at = np.isin(track.seg_beh[k, g], STATION_IDS) & (closed | (s_k <= length))
        i = idx[at]
        state[i, kp.ST_PHASE] = kp.PH_ARRIVING
        state[i, kp.ST_STSEG] = g[at]
        state[i, kp.ST_TARGET] = s_k[at] + track.run_end[k, g[at]] - sw[at]
    acc = np.zeros((n, kp.NACC))
    acc[:, kp.AC_VMIN] = np.inf
    acc[:, kp.AC_GVMAX] = -np.inf
    acc[:, kp.AC_GVMIN] = np.inf
    gst = np.zeros((n, MAX_CARS + 1, 7) if g_difference else (1, 1, 7))
    sacc = np.zeros((n, n_seats, kp.NSA) if n_seats else (1, 1, kp.NSA))
    if n_seats:
        sacc[..., 0:6:2] = -np.inf
        sacc[..., 1:6:2] = np.inf
    return RunState(state, acc, gst, sacc)


@dataclass
class Run:
    """Everything one simulation needs, as kernel-ready arrays (shared with the NumPy oracle).

    ``track``, ``variants`` and ``carry`` are the kernel's argument groups; ``cfg[10]`` the run
    configuration (``CFG_*``, :func:`config_array`); ``n_total`` the steps of the whole run,
    ``every`` the steps between trace rows (0: no trace), ``chunk`` the steps per launch,
    ``g_every`` the steps between rows of the g record (0: none; with ``g_filter_hz``, the
    cutoff in Hz, :func:`tcoaster.physics.gfilter.record_every`).
    The trace has ``ceil(n_total / every)`` rows: row ``r`` holds step ``(r + 1) every``, or
    the step in ``(r every, (r + 1) every)`` where the variant ended.
    """

    track: TrackArrays
    variants: VariantArrays
    cfg: np.ndarray
    carry: RunState
    n_total: int
    every: int
    chunk: int
    g_every: int = 0
    g_filter_hz: float | None = None


def setup(track_or_table, train: Train | None = None, params: SimParams | None = None,
          variants: Variants | None = None, duration: float | None = None,
          dt: float | None = None, trace: bool = False, prep_backend: str = "kernel") -> Run:
    """Validate the inputs and build the arrays of a run (no physics kernel runs; the
    prepared tables are made by Taichi kernels unless ``prep_backend="numpy"``, the NumPy
    references' path, :func:`tcoaster.physics.prep.prepare`)."""
    params = params or SimParams()
    changes = {k: v for k, v in (("duration", duration), ("dt", dt)) if v is not None}
    if changes:
        import dataclasses

        params = dataclasses.replace(params, **changes)
    train = train or Train()
    _check(isinstance(train, Train), f"train: expected a Train, found {type(train).__name__}")
    table = _table(track_or_table, params.ds)
    car, lengths = car_array(train)
    var = variant_arrays(table, train, params, variants, car)
    prep = _prepared(table, lengths, prep_backend)
    track = TrackArrays.from_prepared(prep, _chain(table, prep, lengths, car, len(train.cars),
                                                         prep_backend))
    if params.seats:
        import dataclasses

        var = dataclasses.replace(var, seat_dkb=seat_kb_rate(table, track.sc, lengths))
    carry = initial_state(track, var, params.g_method == "difference", len(params.seats))
    n = var.n_variants
    from ..kernels import train as kt

    # the kernel masks its row indices to ROW_BITS (kernels/train.py, func_row)
    rows = track.sc.shape[0] * track.sc.shape[1]
    _check(rows < kt.ROW_MASK, f"tracks: {track.sc.shape[0]} tracks of "
           f"{track.sc.shape[1]} samples exceed the kernel's {kt.ROW_MASK} table rows; "
           "use fewer track variants per run or a larger sample spacing")
    _check(n < kt.ROW_MASK, f"variants: {n} exceed the kernel's {kt.ROW_MASK} per run")
    n_total = max(1, int(round(params.duration / params.dt)))
    every = max(1, int(round(params.trace_every / params.dt))) if trace else 0
    chunk = min(max(1, int(round(params.chunk_seconds / params.dt))), 1 << 30)  # i32 loop
    g_every = 0
    if params.g_filter_hz is not None:
        from .gfilter import record_every

        g_every = record_every(float(params.g_filter_hz), params.dt)
    return Run(track, var, config_array(params), carry, n_total, every, chunk, g_every,
               params.g_filter_hz)


def finish(run: Run, trace: np.ndarray | None) -> Results:
    """Results from the final state and accumulators of a run."""
    from ..kernels import physics as kp

    st, ac = run.carry.state, run.carry.acc
    end = st[:, kp.ST_END].astype(np.int8)
    ride = np.where(end == kp.END_NONE, st[:, kp.ST_T], st[:, kp.ST_ENDT])
    end = np.where(end == kp.END_NONE, kp.END_TIMEOUT, end).astype(np.int8)
    vmin = np.where(ac[:, kp.AC_NRUN] > 0, ac[:, kp.AC_VMIN], np.nan)
    # no g sample (ran off or unstable in the first step): no measurement, NaN (JSON null)
    gmax = np.where(np.isfinite(ac[:, kp.AC_GVMAX]), ac[:, kp.AC_GVMAX], np.nan)
    gmin = np.where(np.isfinite(ac[:, kp.AC_GVMIN]), ac[:, kp.AC_GVMIN], np.nan)
    n_seats = int(run.cfg[kp.CFG_NSEAT])
    seats = np.where(np.isfinite(run.carry.sacc), run.carry.sacc, np.nan) if n_seats else None
    positions = tuple((float(a), float(b)) for a, b in run.variants.seat[:n_seats])
    return Results(end_state=end, ride_time_s=ride, distance_m=ac[:, kp.AC_DIST].copy(),
                   max_speed_mps=ac[:, kp.AC_VMAX].copy(), min_speed_mps=vmin,
                   max_g_vert=gmax, min_g_vert=gmin,
                   max_abs_g_lat=ac[:, kp.AC_GLAT].copy(),
                   max_abs_g_long=ac[:, kp.AC_GLONG].copy(), airtime_s=ac[:, kp.AC_AIR].copy(),
                   energy_lost_j=ac[:, kp.AC_ELOST].copy(),
                   n_dispatches=st[:, kp.ST_NDISP].astype(np.int64),
                   final_position_m=st[:, kp.ST_S].copy(), final_speed_mps=st[:, kp.ST_V].copy(),
                   trace=trace, state=st, seats=seats, seat_positions=positions,
                   g_filter_hz=run.g_filter_hz)


def simulate(track_or_table, train: Train | None = None, params: SimParams | None = None,
             variants: Variants | None = None, duration: float | None = None,
             dt: float | None = None, trace: bool = False,
             progress: Callable[[float], None] | None = None) -> Results:
    """Simulate ``n_variants`` trains in parallel (Taichi kernels).

    Parameters
    ----------
    track_or_table : Track, list of Track, or TrackTable
        The track(s); a list or a multi-track table runs one variant per track unless
        ``variants.track_index`` says otherwise.
    train : Train, optional
        Cars (default :class:`Train`: 5 x 600 kg x 2 m, 0.3 m gaps).
    params : SimParams, optional
        Run settings and default per-variant values.
    variants : Variants, optional
        Per-variant values (arrays of length ``n_variants``).
    duration, dt : float, optional
        Override ``params.duration`` / ``params.dt`` (s).
    trace : bool
        Record ``Results.trace`` every ``params.trace_every`` s (memory ``n_variants x rows``).
    progress : callable, optional
        Called with the simulated fraction in [0, 1] after each kernel launch.

    Returns
    -------
    Results
        Per-variant summaries ``[n_variants]`` (and the trace).
    """
    from .. import runtime

    runtime.ensure_init()
    from ..kernels import physics as kp

    run = setup(track_or_table, train, params, variants, duration, dt, trace)
    if not run.g_every:
        return finish(run, *_launches(run, progress)[:1])
    from .gfilter import MAX_RECORD_VALUES, filter_results, series_count

    n = run.variants.n_variants
    n_seats = int(run.cfg[kp.CFG_NSEAT])
    per_variant = (-(-run.n_total // run.g_every) + 1) * \
        series_count(int(run.variants.vncar.max()), n_seats)
    _check(per_variant <= MAX_RECORD_VALUES,
           f"--g-filter: the g record of one variant ({per_variant} values, one row every "
           f"{run.g_every} step(s) over --duration) exceeds the {MAX_RECORD_VALUES} values "
           "held at once; use a shorter --duration or a lower cutoff")
    group = max(1, MAX_RECORD_VALUES // per_variant)
    parts = []
    for a in range(0, n, group):  # variants in groups whose records fit the bound
        sub = _subrun(run, a, min(n, a + group)) if group < n else run

        def part_progress(frac, a=a, m=sub.variants.n_variants):
            if progress is not None:
                progress((a + frac * m) / n)

        tr, rec = _launches(sub, part_progress)
        res = finish(sub, tr)
        filter_results(res, rec, sub.variants.vncar, n_seats, sub.g_every,
                       float(run.cfg[kp.CFG_DT]), float(run.g_filter_hz))
        parts.append(res)
    return parts[0] if len(parts) == 1 else _concat_results(parts)


def _launches(run: Run, progress) -> tuple:
    """Launch the kernel chunk by chunk until every variant ended or the duration is
    reached; returns the merged trace and g record (None where not asked)."""
    from ..kernels import physics as kp
    from ..geometry.table import per_track_cpu_tasks
    from .gfilter import series_count

    n = run.variants.n_variants
    every, g_every = run.every, run.g_every
    rows = run.chunk // every + 2 if every else 1  # trace rows one launch can write
    g_rows = run.chunk // g_every + 2 if g_every else 1
    width = series_count(int(run.variants.vncar.max()), int(run.cfg[kp.CFG_NSEAT]))
    chunks: list[tuple[int, np.ndarray]] = []
    g_chunks: list[tuple[int, np.ndarray]] = []
    dummy = np.zeros((1, 1, kp.NTR))
    g_dummy = np.zeros((1, 1, 1))
    step = 0
    while step < run.n_total:
        row0 = step // every if every else 0
        g_row0 = step // g_every if g_every else 0
        _check(not every or n * (row0 + rows) <= MAX_TRACE_ROWS + n * rows,
               f"--trace-every: the trace of {n} variants exceeds {MAX_TRACE_ROWS} rows at "
               f"t = {step * run.cfg[kp.CFG_DT]:g} s; trace fewer variants, a shorter "
               "--duration or a larger --trace-every")
        buf = np.full((n, rows, kp.NTR), np.nan) if every else dummy
        g_buf = np.full((n, g_rows, width), np.nan) if g_every else g_dummy
        # one CPU task per variant: Taichi otherwise runs <= 512 variants (an optimize
        # population) on one thread (geometry.table.per_track_cpu_tasks)
        with per_track_cpu_tasks():
            kp.kernel_simulate(*run.track.args(), *run.variants.args(), run.cfg, run.chunk,
                               run.n_total, every, row0, g_every, g_row0, *run.carry.args(),
                               buf, g_buf)
        step += run.chunk
        if every:
            chunks.append((row0, buf))
        if g_every:
            g_chunks.append((g_row0, g_buf))
        if progress is not None:
            progress(min(1.0, step / run.n_total))
        if (run.carry.state[:, kp.ST_DONE] > 0.5).all():
            break
    return (_merge_trace(chunks, n) if every else None,
            _merge_trace(g_chunks, n, width) if g_every else None)


def _subrun(run: Run, a: int, b: int) -> Run:
    """The run of variants ``a .. b-1`` of ``run`` only (state copied)."""
    import dataclasses

    v, c = run.variants, run.carry
    per = v.n_variants
    var = dataclasses.replace(v, vtrack=v.vtrack[a:b], vncar=v.vncar[a:b], vpar=v.vpar[a:b],
                              vmass=v.vmass[a:b])

    def part(x):
        return np.ascontiguousarray(x[a:b]) if x.shape[0] == per and per > 1 else x

    carry = RunState(part(c.state), part(c.acc), part(c.gst), part(c.sacc))
    return dataclasses.replace(run, variants=var, carry=carry)


def _concat_results(parts: list) -> Results:
    """One :class:`Results` of the variants of ``parts``, in order (traces padded with NaN)."""
    out = {}
    for f in fields(Results):
        values = [getattr(p, f.name) for p in parts]
        if f.name in ("seat_positions", "g_filter_hz"):
            out[f.name] = values[0]
        elif values[0] is None:
            out[f.name] = None
        elif f.name == "trace":
            rows = max(x.shape[1] for x in values)
            out[f.name] = np.concatenate([np.pad(x, ((0, 0), (0, rows - x.shape[1]), (0, 0)),
                                                 constant_values=np.nan) for x in values])
        else:
            out[f.name] = np.concatenate(values)
    return Results(**out)


def _merge_trace(chunks: list, n: int, width: int | None = None) -> np.ndarray:
    """The run's trace ``[n, rows, NTR]`` (or g record, ``width`` columns) from each launch's
    ``(row0, buffer)``, up to the last row written (a row is written by exactly one launch;
    the others leave it NaN)."""
    from ..kernels import physics as kp

    last = -1
    for row0, buf in chunks:
        written = np.nonzero(~np.isnan(buf[:, :, 0]).all(axis=0))[0]
        if written.size:
            last = max(last, row0 + int(written[-1]))
    out = np.full((n, last + 1, width or kp.NTR), np.nan)
    for row0, buf in chunks:
        part = buf[:, :max(0, min(buf.shape[1], last + 1 - row0))]
        view = out[:, row0:row0 + part.shape[1]]
        np.copyto(view, part, where=~np.isnan(part[:, :, :1]))
    return out
