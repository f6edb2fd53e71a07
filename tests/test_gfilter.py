"""The low-pass filter of the reported g (``--g-filter HZ``, issue 15 section 2): the filter on
a step (zero phase, the documented overshoot, exact steady state), a ride whose lateral g
steps, a constant-g ride, the NumPy oracle, the record's memory bound and the option errors."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import arc_segments, cli
from test_physics import FRICTIONLESS, circle, one_car

from tcoaster import OptionError, Segment, Track, build_table
from tcoaster.physics import TRACE_COLUMNS, Car, SimParams, Train, Variants, simulate
from tcoaster.physics import gfilter
from tcoaster.physics.reference.numpy_twin import simulate_numpy

G = 9.81
COL = {name: i for i, name in enumerate(TRACE_COLUMNS)}


def _crossing(t, y, level):
    """The time where ``y`` first crosses ``level`` (linear interpolation)."""
    j = int(np.nonzero(y >= level)[0][0])
    return t[j - 1] + (level - y[j - 1]) / (y[j] - y[j - 1]) * (t[j] - t[j - 1])


@pytest.mark.parametrize("rate", [50.0, 100.0, 1000.0])
def test_lowpass_of_a_step_is_zero_phase_with_the_documented_overshoot(rate):
    """A unit step between two samples at 10, 20 and 200 samples per cutoff period (5 Hz):
    the output crosses 1/2 at the step (zero phase: within a sample, here exactly by
    symmetry), overshoots by at most STEP_OVERSHOOT after it (and undershoots as much before
    it), and is exact away from the step (steady state) and at both ends."""
    cutoff = 5.0
    n = int(20 * rate)
    t = np.arange(n) / rate
    x = np.where(np.arange(n) >= n // 2, 1.0, 0.0)
    y = gfilter.lowpass(x, rate, cutoff)
    t_step = 0.5 * (t[n // 2 - 1] + t[n // 2])
    assert abs(_crossing(t, y, 0.5) - t_step) < 1e-9 / rate + 1.0 / rate
    assert abs(_crossing(t, y, 0.5) - t_step) < 1e-9  # symmetric about the step
    overshoot = y.max() - 1.0
    assert 0.066 < overshoot <= gfilter.STEP_OVERSHOOT
    assert -y.min() == pytest.approx(overshoot, rel=1e-6)  # the undershoot before the step
    far = np.abs(t - t_step) > 3.0  # 15 cutoff periods
    assert np.abs(y - x)[far].max() < 1e-9
    assert y[0] == pytest.approx(0.0, abs=1e-12) and y[-1] == pytest.approx(1.0, abs=1e-12)
    # a constant series comes through unchanged
    assert np.abs(gfilter.lowpass(np.full(n, 1.7), rate, cutoff) - 1.7).max() < 1e-12


@pytest.mark.parametrize("cutoff", [0.0, -1.0, 25.0, 60.0, math.nan])
def test_lowpass_refuses_a_cutoff_outside_the_records_band(cutoff):
    with pytest.raises(OptionError, match="--g-filter"):
        gfilter.lowpass(np.zeros(100), 50.0, cutoff)


def _straight_into_a_flat_arc(radius: float = 30.0) -> Track:
    """60 m level straight along +x, then a level 3/4 circle of ``radius`` to the left
    (the curvature, hence the lateral g at constant speed, steps at x = 60 m)."""
    segs = [Segment((0.0, 1.0, 0.0), (20.0, 1.0, 0.0), (40.0, 1.0, 0.0), (60.0, 1.0, 0.0))]
    segs += arc_segments((60.0, 1.0, -radius), radius, 0.5 * math.pi, -math.pi, 12,
                         plane="xz")
    return Track("step", segs)


def test_a_lateral_step_in_a_ride_is_filtered_with_zero_phase():
    """A one-car train at constant speed from a straight into a flat arc: its lateral g
    steps from 0 to v^2 / (g R). Filtered at 5 Hz, the trace's lateral g crosses half the
    step within one record interval (10 ms at dt = 1 ms) of the unfiltered crossing, is the
    unfiltered value away from the step, and the filtered extreme is the plateau plus at
    most the documented overshoot."""
    radius, v = 30.0, 15.0
    track = _straight_into_a_flat_arc(radius)
    base = dict(FRICTIONLESS, heartline=0.0, initial_speed=v, initial_position=10.0,
                trace_every=0.002, trace_g="track")
    raw = simulate(track, one_car(0.5), SimParams(**base), duration=6.0, trace=True)
    flt = simulate(track, one_car(0.5), SimParams(g_filter_hz=5.0, **base), duration=6.0,
                   trace=True)
    plateau = v * v / (G * radius)
    a, b = raw.trace_rows(0), flt.trace_rows(0)
    t, lat_raw, lat = a[:, COL["t"]], np.abs(a[:, COL["g_lat"]]), np.abs(b[:, COL["g_lat"]])
    assert lat_raw.max() == pytest.approx(plateau, rel=2e-3)
    assert abs(_crossing(t, lat, 0.5 * plateau) - _crossing(t, lat_raw, 0.5 * plateau)) < 0.01
    t_step = _crossing(t, lat_raw, 0.5 * plateau)
    far = (np.abs(t - t_step) > 1.5) & (t < t[-1] - 0.5)
    assert np.abs(lat - lat_raw)[far].max() < 2e-4 * plateau  # the arcs vary by ~1e-4
    assert plateau * (1 - 2e-3) < flt.max_abs_g_lat[0] <= plateau * (1 + gfilter.STEP_OVERSHOOT)
    assert flt.max_abs_g_lat[0] > raw.max_abs_g_lat[0] + 0.05 * plateau  # the overshoot
    assert flt.summary(0)["g_filter_hz"] == 5.0 and "g_filter_hz" not in raw.summary(0)


def test_a_constant_g_ride_is_the_same_filtered():
    """Constant g come through the filter unchanged: on a level straight at constant speed
    (every g exactly constant) the filtered summary, seats and trace equal the unfiltered
    ones to 1e-12; on a banked circle (constant up to the Bezier circle's own wobble of
    ~4e-5 g at the heartline) every filtered value lies within the unfiltered range."""
    from conftest import straight

    cols = [COL["g_vert"], COL["g_lat"], COL["g_long"]]
    base = dict(FRICTIONLESS, initial_speed=12.0, initial_position=5.0,
                seats=((0.6, 1.1), (0.0, -1.5)), trace_g="seat")
    raw = simulate(straight(80.0), one_car(), SimParams(**base), duration=4.0, trace=True)
    flt = simulate(straight(80.0), one_car(), SimParams(g_filter_hz=2.0, **base),
                   duration=4.0, trace=True)
    assert raw.max_g_vert[0] == 1.0 and raw.min_g_vert[0] == 1.0
    for key in ("max_g_vert", "min_g_vert", "max_abs_g_lat", "max_abs_g_long", "airtime_s"):
        assert getattr(flt, key)[0] == pytest.approx(getattr(raw, key)[0], abs=1e-12), key
    np.testing.assert_allclose(flt.seats, raw.seats, atol=1e-12)
    np.testing.assert_allclose(flt.trace_rows(0)[:, cols], raw.trace_rows(0)[:, cols],
                               atol=1e-12)
    radius, v, beta = 30.0, 15.0, math.radians(30.0)
    track = circle(radius, plane="xz", up=(-math.sin(beta), math.cos(beta), 0.0))
    base.update(initial_speed=v, initial_position=None)
    raw = simulate(track, one_car(), SimParams(**base), duration=3.0, trace=True)
    flt = simulate(track, one_car(), SimParams(g_filter_hz=2.0, **base), duration=3.0,
                   trace=True)
    lo, hi = raw.min_g_vert[0], raw.max_g_vert[0]
    assert hi - lo < 1e-4
    assert lo - 1e-12 <= flt.min_g_vert[0] <= flt.max_g_vert[0] <= hi + 1e-12
    for j in range(2):
        for q in range(3):
            lo, hi = raw.seats[0, j, 2 * q + 1], raw.seats[0, j, 2 * q]
            assert lo - 1e-12 <= flt.seats[0, j, 2 * q + 1] <= flt.seats[0, j, 2 * q] \
                <= hi + 1e-12, (j, q)


def test_numpy_reference_filters_as_the_kernel():
    """Kernel and NumPy oracle with seats and a filter: the same record, so the same filtered
    summary, seats and trace (1e-9); a run split into variant groups by the record's bound
    gives the same bits as one group."""
    from conftest import random_track

    tab = build_table(random_track(np.random.default_rng(3), 5))
    var = Variants(initial_speed=[6.0, 9.0, 12.0], initial_position=[12.0, 14.0, 16.0],
                   n_cars=[1, 2, 2])
    train = Train((Car(600, 2.0, 0.3), Car(500, 1.5, 0.3)))
    params = SimParams(seats=((0.5, 1.0),), g_filter_hz=10.0, trace_every=0.004,
                       trace_g="seat", chunk_seconds=0.3)
    a = simulate(tab, train, params, var, duration=0.9, trace=True)
    b = simulate_numpy(tab, train, params, var, duration=0.9, trace=True)
    for key in ("max_g_vert", "min_g_vert", "max_abs_g_lat", "max_abs_g_long", "airtime_s"):
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=1e-9, atol=1e-9,
                                   err_msg=key)
    np.testing.assert_allclose(a.seats, b.seats, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.trace[:, :b.trace.shape[1]], b.trace, rtol=1e-9, atol=1e-9,
                               equal_nan=True)
    import tcoaster.physics.gfilter as gf

    old = gf.MAX_RECORD_VALUES
    try:
        gf.MAX_RECORD_VALUES = 2 * (1 + 900 // 10 + 1) * gf.series_count(2, 1)  # 2 per group
        c = simulate(tab, train, params, var, duration=0.9, trace=True)
        gf.MAX_RECORD_VALUES = 10
        with pytest.raises(OptionError, match="--g-filter: the g record of one variant"):
            simulate(tab, train, params, var, duration=0.9)
    finally:
        gf.MAX_RECORD_VALUES = old
    for key in ("max_g_vert", "max_abs_g_lat", "airtime_s"):
        assert np.array_equal(getattr(a, key), getattr(c, key)), key
    assert np.array_equal(a.seats, c.seats)
    assert np.array_equal(a.trace[:, :c.trace.shape[1]], c.trace[:, :a.trace.shape[1]],
                          equal_nan=True)


def test_simulate_names_the_filter(capsys):
    assert cli(["simulate", "loop", "--initial-speed", "16", "--duration", "6", "--json",
                "--g-filter", "5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["g_filter_hz"] == 5.0
    assert cli(["simulate", "loop", "--initial-speed", "16", "--duration", "6",
                "--g-filter", "5"]) == 0
    assert "cutoff 5 Hz" in capsys.readouterr().out


@pytest.mark.parametrize("argv,needle", [
    (["--g-filter", "0"], "--g-filter: expected a number in 0.001..10000 Hz, found 0"),
    (["--g-filter", "-2"], "--g-filter: expected a number in"),
    (["--g-filter", "600"], "--g-filter: expected a cutoff below the g record's Nyquist "
                            "frequency 500 Hz"),
    (["--g-filter", "300", "--dt", "0.002"], "Nyquist frequency 250 Hz"),
    (["--g-filter", "5", "--g-method", "difference"], "--g-filter: needs --g-method analytic"),
])
def test_bad_filter_options_are_one_line_errors(argv, needle, capsys):
    assert cli(["simulate", "default", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err
