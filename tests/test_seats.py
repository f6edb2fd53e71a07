"""G-forces at every seat (issue 15 section 2): ``SimParams.seats`` / ``--seat LEFT,UP``
against closed forms (a banked turn, a vertical loop), the exact kinematics of the seat point
(a finite difference along a bundled ride), the NumPy oracle, and the CLI's option errors."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import cli
from test_physics import (FRICTIONLESS, assert_close, behaviour_track, circle, one_car,
                          random_variants)
from test_riders import heartline_mismatch

from tcoaster import build_table, read_track
from tcoaster.physics import TRACE_COLUMNS, Car, SimParams, Train, simulate
from tcoaster.physics.reference.numpy_twin import simulate_numpy
from tcoaster.physics.simulation import SEAT_KEYS
from tcoaster.resources import resolve_track

G = 9.81
COL = {name: i for i, name in enumerate(TRACE_COLUMNS)}
SEAT = {key: q for q, key in enumerate(SEAT_KEYS)}


def test_seats_on_a_banked_turn_match_the_closed_form():
    """A flat circle of radius R banked by beta (not the balanced bank), constant speed v:
    the seat ``p + up u + left b`` circles the same vertical axis at radius
    ``R_q = R - up sin(beta) + left cos(beta)`` (the turn is to the right, so the left seat is
    outside), with the frame's angular rate ``w = v / R``: ``f = w^2 R_q n + g y`` (``n``
    horizontal towards the centre), ``g_vert = (w^2 R_q sin(beta) + g cos(beta)) / g``,
    ``g_lat = (g sin(beta) - w^2 R_q cos(beta)) / g``, ``g_long = 0``."""
    radius, v, beta = 30.0, 15.0, math.radians(30.0)
    seats = ((0.6, 1.1), (-0.6, 1.1), (0.0, -1.5), (1.2, 0.0))
    up = (-math.sin(beta), math.cos(beta), 0.0)  # the centre is towards -x from the start
    res = simulate(circle(radius, plane="xz", up=up), one_car(),
                   SimParams(**FRICTIONLESS, heartline=0.0, initial_speed=v, seats=seats),
                   duration=4.0)
    assert res.final_speed_mps[0] == pytest.approx(v, rel=1e-9)
    w2 = (v / radius) ** 2
    for j, (left, h) in enumerate(seats):
        r_q = radius - h * math.sin(beta) + left * math.cos(beta)
        vert = (w2 * r_q * math.sin(beta) + G * math.cos(beta)) / G
        lat = (G * math.sin(beta) - w2 * r_q * math.cos(beta)) / G
        got = res.seats[0, j]
        for key in ("max_g_vert", "min_g_vert"):
            assert got[SEAT[key]] == pytest.approx(vert, abs=2e-3), (j, key)
        for key in ("max_g_lat", "min_g_lat"):
            assert got[SEAT[key]] == pytest.approx(lat, abs=2e-3), (j, key)
        assert max(abs(got[SEAT["max_g_long"]]), abs(got[SEAT["min_g_long"]])) < 2e-3
    # the seat 0.6 m left (outside) against the one 0.6 m right: w^2 1.2 m cos(beta)^2 / g
    # more push towards the centre (0.023 g)
    lat_0, lat_1 = res.seats[0, 0, SEAT["max_g_lat"]], res.seats[0, 1, SEAT["max_g_lat"]]
    assert lat_1 - lat_0 == pytest.approx(w2 * 1.2 * math.cos(beta) ** 2 / G, rel=1e-3)


def test_seats_on_a_vertical_loop_match_the_closed_form():
    """A frictionless circular loop of radius R: a seat ``up`` m along the track's up (towards
    the centre) circles at radius ``R - up`` with the frame's angular rate ``v / R``, so its
    speed is ``v (1 - up / R)`` and its acceleration towards the centre
    ``v^2 (R - up) / R^2``: vertical g ``1 + v_bottom^2 (R - up) / (g R^2)`` at the bottom and
    ``v_top^2 (R - up) / (g R^2) - 1`` at the top. A left offset moves the seat out of the
    loop's plane along ``b``, which stays horizontal: the same vertical g, no lateral g."""
    radius = 10.0
    v0 = 1.2 * math.sqrt(5 * G * radius)
    seats = ((0.0, 1.1), (0.5, 0.6), (-0.4, -0.5))
    res = simulate(circle(radius), one_car(0.5),
                   SimParams(**FRICTIONLESS, heartline=1.1, initial_speed=v0, seats=seats),
                   duration=10.0)
    assert res.end_state_names() == ["completed"]
    v_top2 = v0 ** 2 - 4 * G * radius
    for j, (left, h) in enumerate(seats):
        scale = (radius - h) / (G * radius ** 2)
        got = res.seats[0, j]
        assert got[SEAT["max_g_vert"]] == pytest.approx(1 + v0 ** 2 * scale, rel=5e-3), j
        assert got[SEAT["min_g_vert"]] == pytest.approx(v_top2 * scale - 1, rel=5e-3), j
        assert max(abs(got[SEAT["max_g_lat"]]), abs(got[SEAT["min_g_lat"]])) < 1e-6, j
    # the seat at the heartline is the heartline
    for key, q in (("max_g_vert", "max_g_vert"), ("min_g_vert", "min_g_vert")):
        assert res.seats[0, 0, SEAT[q]] == pytest.approx(getattr(res, key)[0], abs=1e-12)


def test_seat_g_match_the_exact_kinematics_of_the_seat_point():
    """The first car's outer seat along the default track's ride: the kernel's g against a
    10 ms second difference in time of ``p + up u + left b`` (the smooth Hermite frame),
    <= 0.03 g rms and <= 0.1 g max on every axis. Brakes and boosts are left out with lifts
    and stations: their force switches within a step, which the 20 ms window smears."""
    diff = heartline_mismatch(read_track(resolve_track("default")), h=1.1, left=0.6,
                              duration=60.0, exclude=(1, 2, 3, 4, 5))
    for axis, d in diff.items():
        assert np.sqrt(np.mean(d ** 2)) <= 0.03, axis
        # the longitudinal g hold the curvature rates, which are averaged over the car
        # length (a rigid car pitches with the chord between its wheels; docs/physics.md,
        # "G-forces"), not the point frame's: where the curvature changes within a car
        # length they differ from the point's kinematics (0.12 g at most on default)
        assert np.abs(d).max() <= (0.15 if axis == "g_long" else 0.1), axis


def test_numpy_reference_agrees_with_the_kernel_at_the_seats():
    """Per-seat extremes, airtime and the trace's seat g of random variants on a track with
    every behaviour: kernel and NumPy oracle to 1e-9, the other results unchanged by the seats
    (bit for bit)."""
    rng = np.random.default_rng(7)
    tab = build_table(behaviour_track(rng))
    var = random_variants(rng, 6, float(tab.length[0]))
    train = Train((Car(700, 2.0, 0.3), Car(500, 1.5, 0.5), Car(600, 2.0, 0.3),
                   Car(650, 2.5, 0.2)))
    seats = ((0.5, 1.2), (-0.7, 0.4), (0.0, -1.0))
    base = dict(station_wait=0.2, chunk_seconds=0.5, trace_every=0.05)
    params = SimParams(seats=seats, trace_g="seat", **base)
    a = simulate(tab, train, params, var, duration=0.8, trace=True)
    b = simulate_numpy(tab, train, params, var, duration=0.8, trace=True)
    assert_close(a, b, 1e-9)
    assert np.isfinite(a.seats).all() and a.seats.shape == (6, 3, len(SEAT_KEYS))
    np.testing.assert_allclose(a.seats, b.seats, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.trace[:, :b.trace.shape[1]], b.trace, rtol=1e-9, atol=1e-9,
                               equal_nan=True)
    plain = simulate(tab, train, SimParams(**base), var, duration=0.8)
    for key in ("max_g_vert", "min_g_vert", "max_abs_g_lat", "airtime_s", "energy_lost_j",
                "final_position_m"):
        assert np.array_equal(getattr(plain, key), getattr(a, key), equal_nan=True), key
    assert plain.seats is None and "seats" not in plain.summary(0)


def test_simulate_json_reports_every_seat(capsys):
    """``--seat`` (repeatable, ``--seat=-0.5,1.1`` for a negative LEFT) adds ``seats`` and
    ``seats_worst`` to the JSON summary; a seat at the heartline repeats the heartline's."""
    assert cli(["simulate", "loop", "--initial-speed", "16", "--duration", "8", "--json",
                "--seat", "0,1.1", "--seat=-0.5,1.1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [(s["left"], s["up"]) for s in out["seats"]] == [(0.0, 1.1), (-0.5, 1.1)]
    assert out["seats"][0]["max_g_vert"] == pytest.approx(out["max_g_vert"], abs=1e-12)
    assert out["seats"][0]["min_g_vert"] == pytest.approx(out["min_g_vert"], abs=1e-12)
    worst = out["seats_worst"]
    assert worst["max_g_vert"] == max(s["max_g_vert"] for s in out["seats"])
    assert worst["max_abs_g_lat"] == max(max(abs(s["max_g_lat"]), abs(s["min_g_lat"]))
                                         for s in out["seats"])


@pytest.mark.parametrize("argv,needle", [
    (["--seat", "1"], "--seat: expected LEFT,UP"),
    (["--seat", "a,b"], "--seat: expected LEFT,UP"),
    (["--seat", "1,2,3"], "--seat: expected LEFT,UP"),
    (["--seat", "9,0"], "--seat LEFT: expected a number in -5..5 m, found 9"),
    (["--seat", "0,11"], "--seat UP: expected a number in -10..10 m, found 11"),
    (["--seat", "0,nan"], "--seat UP: expected a number"),
    (["--trace-g", "seat"], "--trace-g: 'seat' needs at least one --seat"),
    (["--seat", "0,1", "--g-method", "difference"], "--seat: needs --g-method analytic"),
    ([a for i in range(17) for a in ("--seat", f"0,{i * 0.1:g}")],
     "--seat: expected at most 16 seats, found 17"),
])
def test_bad_seat_options_are_one_line_errors(argv, needle, capsys):
    assert cli(["simulate", "default", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err
