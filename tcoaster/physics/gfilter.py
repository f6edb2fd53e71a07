"""The low-pass filter of the reported g (``--g-filter HZ``, ``SimParams.g_filter_hz``).

Accelerometer data are low-pass filtered before riders' loads are judged; so, on request, are
the simulator's g. The kernel then records every car's heartline g and every seat's (and the
trace's g columns) every ``k`` steps (:func:`record_every`), a rate of at least ten times the
cutoff, and at each variant's last step; :func:`filter_results` filters each series with
:func:`lowpass` (a zero-phase 4th-order Butterworth, ``scipy.signal.sosfiltfilt``) and takes
the summary's extremes and the trace's g columns from the filtered series. The model and its
figures: ``docs/physics.md``, "Filtered g".
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import OptionError

#: Order of the Butterworth design; applied forward and backward (zero phase), the magnitude
#: response is its square: -6 dB at the cutoff, -48 dB per octave above.
ORDER = 4
#: The record's rate is at least this many times the cutoff (fewer steps between rows only
#: where the time step allows no more).
RATE_FACTOR = 10
#: Largest step-response overshoot of :func:`lowpass` (fraction of the step), and as large an
#: undershoot just before the step (zero phase: the response is symmetric about it): 0.0681
#: for a finely sampled step, 0.0683 at 20 samples per cutoff period (``docs/physics.md``,
#: "Filtered g"); a single forward pass would overshoot by 0.108, after the step only.
STEP_OVERSHOOT = 0.0685
#: Most values a run's g record may hold at once (float64: 2 GiB); a run that needs more is
#: simulated in groups of variants, and one variant that alone needs more is refused.
MAX_RECORD_VALUES = 2**28


def record_every(cutoff_hz: float, dt: float) -> int:
    """Steps between rows of the g record for a cutoff (Hz) and time step ``dt`` (s): the most
    steps ``k`` with ``1 / (k dt) >= RATE_FACTOR * cutoff``, at least 1. ``OptionError`` when
    the cutoff is not below the record's Nyquist frequency ``1 / (2 k dt)``."""
    k = max(1, int(math.floor(1.0 / (RATE_FACTOR * cutoff_hz * dt) + 1e-9)))
    nyquist = 0.5 / (k * dt)
    if not cutoff_hz < nyquist:
        raise OptionError(f"--g-filter: expected a cutoff below the g record's Nyquist "
                          f"frequency {nyquist:g} Hz (one row every {k} step(s) of "
                          f"--dt {dt:g} s), found {cutoff_hz:g}")
    return k


def lowpass(x: np.ndarray, rate_hz: float, cutoff_hz: float, axis: int = 0) -> np.ndarray:
    """Zero-phase low-pass of the series ``x`` sampled at ``rate_hz`` (Hz) along ``axis``: a
    4th-order Butterworth with cutoff ``cutoff_hz`` (its -3 dB point) run forward and backward
    (``scipy.signal.sosfiltfilt``, odd extension at the ends, so a constant series comes out
    unchanged); ``OptionError`` unless ``0 < cutoff_hz < rate_hz / 2``. A series of one sample
    is returned as it is."""
    from scipy.signal import butter, sosfiltfilt

    if not (math.isfinite(cutoff_hz) and 0.0 < cutoff_hz < 0.5 * rate_hz):
        raise OptionError(f"--g-filter: expected a cutoff in (0, {0.5 * rate_hz:g}) Hz (the "
                          f"Nyquist frequency of a record at {rate_hz:g} Hz), found "
                          f"{cutoff_hz:g}")
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[axis]
    if n < 2:
        return x.copy()
    sos = butter(ORDER, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    padlen = 3 * (2 * len(sos) + 1)  # sosfiltfilt's default for this design
    return sosfiltfilt(sos, x, axis=axis, padlen=min(padlen, n - 1))


def series_count(n_cars: int, n_seats: int) -> int:
    """Columns of a g record row: the time (s), the trace's 3 g, then per car its heartline 3
    and 3 per seat."""
    return 4 + n_cars * 3 * (1 + n_seats)


def filter_results(res, record: np.ndarray, vncar: np.ndarray, n_seats: int, k: int,
                   dt: float, cutoff_hz: float) -> None:
    """Replace the g of the results ``res`` (:class:`~tcoaster.physics.simulation.Results`,
    changed in place) by those of the filtered g ``record[V, R, series_count]``: the
    summary's heartline extremes and airtime over all cars, each seat's, and the trace's g
    columns (the filtered trace series, linearly interpolated at the trace's times; after the
    record's last row, a step that ran off, its last value).

    Each variant's series are its leading rows with values (none after its end); the airtime
    counts ``k dt`` for each record row where some car's filtered vertical g < 0.
    """
    from ..kernels import train as kt

    rate = 1.0 / (k * dt)
    stride = 3 * (1 + n_seats)
    for v in range(record.shape[0]):
        ncar = int(vncar[v])
        written = np.isfinite(record[v, :, 0])
        n = int(np.argmin(written)) if not written.all() else written.size
        if n == 0:
            continue
        time = record[v, :n, 0]
        y = lowpass(record[v, :n, 1:4 + ncar * stride], rate, cutoff_hz)
        cars = y[:, 3:].reshape(n, ncar, 1 + n_seats, 3)
        heart = cars[:, :, 0]
        res.max_g_vert[v] = heart[..., 0].max()
        res.min_g_vert[v] = heart[..., 0].min()
        res.max_abs_g_lat[v] = np.abs(heart[..., 1]).max()
        res.max_abs_g_long[v] = np.abs(heart[..., 2]).max()
        res.airtime_s[v] = (heart[..., 0] < 0.0).any(axis=1).sum() * k * dt
        for j in range(n_seats):
            seat = cars[:, :, 1 + j]
            for q in range(3):
                res.seats[v, j, 2 * q] = seat[..., q].max()
                res.seats[v, j, 2 * q + 1] = seat[..., q].min()
            res.seats[v, j, kt.SA_AIR] = (seat[..., 0] < 0.0).any(axis=1).sum() * k * dt
        if res.trace is not None:
            rows = res.trace[v]
            ok = np.nonzero(~np.isnan(rows[:, kt.TR_T]))[0]
            for q in range(3):
                rows[ok, kt.TR_GV + q] = np.interp(rows[ok, kt.TR_T], time, y[:, q])
