"""G-forces where riders sit (issue 15 section 2): the heartline g of the kernel against the
exact kinematics of the heartline point, and the trace's choice of place (``trace_g``)."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import cli

from tcoaster.geometry.table import build_table
from tcoaster.physics import TRACE_COLUMNS, Car, SimParams, Train, simulate
from tcoaster.physics.simulation import setup
from tcoaster.resources import resolve_track
from tcoaster.track.coaster import read_track

COL = {name: i for i, name in enumerate(TRACE_COLUMNS)}
G = 9.81


def _fold(s, length, closed):
    return s - length * np.floor(s / length) if closed else np.clip(s, 0.0, length)


def _hermite(geo, ds, length, closed, s, f, fd):
    """Cubic Hermite of the columns ``f:f+3`` (derivatives ``fd:fd+3``) of the prepared
    ``geo`` table: the kernel's interpolation of the centreline and of the up vector."""
    sw = _fold(s, length, closed)
    i = np.clip(np.floor(sw / ds).astype(np.int64), 0, geo.shape[0] - 2)
    w = ((sw - i * ds) / ds)[:, None]
    w2, w3 = w * w, w * w * w
    return ((2 * w3 - 3 * w2 + 1) * geo[i, f:f + 3] + (w3 - 2 * w2 + w) * ds * geo[i, fd:fd + 3]
            + (-2 * w3 + 3 * w2) * geo[i + 1, f:f + 3] + (w3 - w2) * ds * geo[i + 1, fd:fd + 3])


def _frame(geo, ds, length, closed, s):
    sw = _fold(s, length, closed)
    i = np.clip(np.floor(sw / ds).astype(np.int64), 0, geo.shape[0] - 2)
    w = ((sw - i * ds) / ds)[:, None]
    t = geo[i, 3:6] + w * (geo[i + 1, 3:6] - geo[i, 3:6])
    u = geo[i, 6:9] + w * (geo[i + 1, 6:9] - geo[i, 6:9])
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    u -= (u * t).sum(1, keepdims=True) * t
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return t, u, np.cross(u, t)


def _smooth_binormal(table, geo, ds, length, closed, s):
    """``b = u x t`` of the Hermite-interpolated up and tangent (the tangent's slopes: the
    table's curvature vectors), orthonormalized: a C1 frame between the samples."""
    n = geo.shape[0]
    tk = np.concatenate([geo[:, 3:6], table.curvature[0, :n]], axis=1)
    t = _hermite(tk, ds, length, closed, s, 0, 3)
    u = _hermite(geo, ds, length, closed, s, 6, 9)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    u -= (u * t).sum(1, keepdims=True) * t
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return np.cross(u, t)


def heartline_mismatch(track, v0: float = 0.0, h: float = 1.1, every: float = 0.005,
                       lag: int = 2, duration: float = 120.0,
                       left: float = 0.0, exclude=(1, 4, 5)) -> dict[str, np.ndarray]:
    """Kernel heartline g of the default train's first car (trace, ``trace_g="heartline"``)
    minus the second difference in time (over +-``lag`` rows) of the heartline point
    ``p + h u`` at that car's midpoint (the chord chain's, as the kernel's), plus gravity,
    projected on the frame; rows where the train runs freely (no lift, station or end) over
    the whole difference window. With ``left`` != 0 the same at the seat ``(left, h)``
    (``trace_g="seat"``): the point ``p + h u + left b``."""
    table = build_table(track)
    seat = dict(trace_g="seat", seats=((left, h),)) if left else dict(trace_g="heartline")
    params = SimParams(trace_every=every, heartline=h, initial_speed=v0, duration=duration,
                       **seat)
    run = setup(table, Train(), params)  # the default train: its first car's chord chain
    n = int(table.n_samples[0])
    geo, chain = run.track.geo[0, :n], run.track.chain[0, :n, 0]
    ds, length, closed = float(table.ds[0]), float(table.length[0]), bool(table.closed[0])
    rows = simulate(table, Train(), params, trace=True).trace_rows(0)
    front = rows[:, COL["s"]]
    i = np.clip(np.floor(front / ds).astype(np.int64), 0, n - 2)
    w = front / ds - i
    s = front - 0.5 * (chain[i] + w * (chain[i + 1] - chain[i]))  # the first car's midpoint
    x = _hermite(geo, ds, length, closed, s, 0, 3) + h * _hermite(geo, ds, length, closed, s,
                                                                   6, 9)
    if left:
        x = x + left * _smooth_binormal(table, geo, ds, length, closed, s)
    m = lag
    acc = (x[2 * m:] - 2 * x[m:-m] + x[:-2 * m]) / (m * every) ** 2
    acc[:, 1] += G
    t, u, b = _frame(geo, ds, length, closed, s[m:-m])
    beh, state = rows[:, COL["behavior"]], rows[:, COL["state"]]
    free = (state == 0) & ~np.isin(beh, exclude)  # moving, not on a lift or in a station
    free[1:] &= np.abs(np.diff(rows[:, COL["s"]])) < 1.0  # no lap wrap in the window
    window = np.ones(len(rows) - 2 * m, dtype=bool)
    for j in range(2 * m + 1):
        window &= free[j:len(rows) - 2 * m + j]
    assert window.sum() > 500
    return {key: (rows[m:-m, COL[key]] - (acc * e).sum(1) / G)[window]
            for key, e in (("g_vert", u), ("g_lat", b), ("g_long", t))}


BUNDLED = {"default": 0.0, "classic": 0.0, "nemesis": 0.0, "bluefire": 0.0, "shuttle": 0.0,
           "loop": 16.0, "straight": 10.0}


@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_heartline_lateral_matches_the_exact_kinematics_on_bundled_tracks(name):
    """<= 0.03 g rms and <= 0.1 g max lateral difference between the kernel's heartline g and
    a 10 ms second difference of ``p + h u`` (the default train's ride)."""
    diff = heartline_mismatch(read_track(resolve_track(name)), v0=BUNDLED[name],
                              duration=60.0)["g_lat"]
    assert np.sqrt(np.mean(diff ** 2)) <= 0.03
    assert np.abs(diff).max() <= 0.1


def test_heartline_lateral_matches_the_exact_kinematics_on_an_imported_track(tmp_path):
    """The default track through ``tcoaster export`` and ``tcoaster import`` (fitted again from
    0.25 m rows), ridden with smooth roll from 22 m/s: the same bound."""
    csv, out = tmp_path / "default.csv", tmp_path / "imported.coaster"
    assert cli(["export", "default", "-o", csv]) == 0
    assert cli(["import", csv, "-o", out]) == 0
    track = read_track(str(out)).replace(roll_interpolation="smooth")
    diff = heartline_mismatch(track, v0=22.0, duration=30.0)["g_lat"]
    assert np.sqrt(np.mean(diff ** 2)) <= 0.03
    assert np.abs(diff).max() <= 0.1


def test_trace_g_chooses_the_place_of_the_trace_columns():
    """``trace_g="track"`` is the heartline formula at h = 0 (bit for bit, as the trace at
    ``heartline=0``); ``heartline`` at h: one car, a trace row every step, so the trace's
    extrema are the summary's."""
    track = read_track(resolve_track("default"))
    train = Train((Car(mass=600.0, length=2.0),))
    base = dict(trace_every=0.001, duration=40.0)
    at_h = simulate(track, train, SimParams(trace_g="heartline", **base), trace=True)
    rows = at_h.trace_rows(0)
    assert rows[:, COL["g_vert"]].max() == at_h.max_g_vert[0]
    assert rows[:, COL["g_vert"]].min() == at_h.min_g_vert[0]
    assert np.abs(rows[:, COL["g_lat"]]).max() == pytest.approx(at_h.max_abs_g_lat[0],
                                                                 abs=1e-12)
    track_g = simulate(track, train, SimParams(trace_g="track", **base), trace=True)
    zero_h = simulate(track, train, SimParams(trace_g="heartline", heartline=0.0, **base),
                      trace=True)
    cols = [COL["g_vert"], COL["g_lat"], COL["g_long"]]
    assert np.array_equal(track_g.trace_rows(0)[:, cols], zero_h.trace_rows(0)[:, cols])
    assert not np.allclose(track_g.trace_rows(0)[:, cols], at_h.trace_rows(0)[:, cols])


@pytest.mark.parametrize("car_length", [2.0, 4.0])
def test_a_curvature_step_reaches_the_heartline_spread_over_the_car(car_length):
    """A level straight meeting a valley arc of radius R (G1, curvature steps by 1/R): the
    heartline's longitudinal g peaks at ``h v^2 (1/R) / (L g)`` -- the rigid car's pitch
    acceleration, the curvature's change across its length L (docs/physics.md, "G-forces") --
    not at the point-frame impulse, whose sampled peak would grow as the box shrinks."""
    import math

    from conftest import arc_segments

    from tcoaster import Segment, Track

    radius, v, h = 25.0, 20.0, 1.1
    lead = Segment((0.0, 1.0, 0.0), (10.0, 1.0, 0.0), (20.0, 1.0, 0.0), (30.0, 1.0, 0.0))
    arc = arc_segments((30.0, 1.0 + radius, 0.0), radius, -math.pi / 2, -math.pi / 2 + 0.8, 4)
    track = Track("step", (lead, *arc), roll_interpolation="smooth")
    # one car: with more, the train's deceleration as its front climbs reaches the riders
    # behind, on the level, as longitudinal g of its own
    train = Train((Car(600.0, car_length, 0.3),))
    params = SimParams(initial_speed=v, initial_position=12.0, rolling=0.0, drag=0.0,
                       heartline=h)
    res = simulate(track, train, params, duration=1.2).summary(0)
    # the box is a whole number of samples: 41 x 5 cm for 2 m
    box = (2 * round(0.5 * car_length / params.ds) + 1) * params.ds
    expected = h * v * v / radius / box / G  # 0.88 g at L = 2 m, 0.44 g at 4 m
    assert res["max_abs_g_long"] == pytest.approx(expected, rel=0.01)
