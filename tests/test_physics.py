"""Train physics against closed forms, the NumPy oracle, and itself (batch vs single)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conftest import arc_segments, random_track
from tcoaster import Behavior, OptionError, Segment, Track, build_table, read_track
from tcoaster.kernels import physics as kp
from tcoaster.physics import TRACE_COLUMNS, Car, SimParams, Train, Variants, simulate
from tcoaster.physics.reference.numpy_twin import simulate_numpy
from tcoaster.physics.reference.python_loop import simulate_python
from tcoaster.resources import resolve_track

G = 9.81
FRICTIONLESS = dict(rolling=0.0, drag=0.0)
COL = {name: i for i, name in enumerate(TRACE_COLUMNS)}


def polyline(points, behaviors=None, closed=False, up=(0.0, 1.0, 0.0), name="line") -> Track:
    """Straight segments through ``points`` (aux points at thirds)."""
    pts = [np.asarray(p, dtype=float) for p in points]
    segs = []
    for j in range(len(pts) - 1):
        a, b = pts[j], pts[j + 1]
        beh = behaviors[j] if behaviors else Behavior()
        segs.append(Segment(a, a + (b - a) / 3, a + 2 * (b - a) / 3, b, behavior=beh))
    return Track(name, segs, closed=closed, up_vector=up)


def circle(radius: float, n: int = 16, plane: str = "xy", bottom: float = 1.0, up=None) -> Track:
    """A closed circle of ``n`` Bézier arcs (radial error ~1e-6 R at n = 16)."""
    if plane == "xy":
        segs = arc_segments((0.0, bottom + radius, 0.0), radius, -math.pi / 2, 1.5 * math.pi, n)
        return Track("circle", segs, closed=True)
    segs = arc_segments((0.0, bottom, 0.0), radius, 0.0, 2 * math.pi, n, plane="xz")
    return Track("flat circle", segs, closed=True, up_vector=up or (0.0, 1.0, 0.0))


def hilly_circuit() -> Track:
    """A closed, non-planar G1 circuit: an ellipse in x-z with two hills."""
    n = 12

    def pos(th):
        return np.array([40 * math.cos(th), 6 + 4 * math.sin(2 * th), 25 * math.sin(th)])

    def vel(th):
        return np.array([-40 * math.sin(th), 8 * math.cos(2 * th), 25 * math.cos(th)])

    segs = []
    step = 2 * math.pi / n
    for j in range(n):
        a, b = j * step, (j + 1) * step
        pa, pb = pos(a), pos(b) if j < n - 1 else pos(0.0)
        segs.append(Segment(pa, pa + vel(a) * step / 3, pb - vel(b) * step / 3, pb))
    return Track("hills", segs, closed=True)


def one_car(length: float = 1.0, mass: float = 500.0, **kw) -> Train:
    return Train((Car(mass=mass, length=length, **kw),))


# -- closed forms ------------------------------------------------------------------------------

@pytest.mark.parametrize("integrator", ["semi-implicit", "rk4"])
def test_frictionless_drop_speed(integrator):
    h, v0 = 20.0, 3.0
    top, bot = h + 1.0, 1.0
    segs = [Segment((0, top, 0), (7, top, 0), (14, top, 0), (20, top, 0)),
            Segment((20, top, 0), (40, top, 0), (40, bot, 0), (60, bot, 0)),
            Segment((60, bot, 0), (120, bot, 0), (180, bot, 0), (260, bot, 0))]
    track = Track("drop", segs)
    res = simulate(track, one_car(), SimParams(**FRICTIONLESS, integrator=integrator,
                                               initial_speed=v0, initial_position=10.0),
                   duration=9.0)
    assert res.end_state_names() == ["timeout"]
    expected = math.sqrt(v0 ** 2 + 2 * G * h)
    assert res.final_speed_mps[0] == pytest.approx(expected, rel=1e-3)
    assert res.max_speed_mps[0] == pytest.approx(expected, rel=1e-3)


def test_circular_loop_g_difference_is_six():
    radius = 10.0
    v0 = 1.2 * math.sqrt(5 * G * radius)
    res = simulate(circle(radius), one_car(0.5), SimParams(**FRICTIONLESS, heartline=0.0,
                                                           initial_speed=v0), duration=10.0)
    assert res.end_state_names() == ["completed"]
    assert res.max_g_vert[0] - res.min_g_vert[0] == pytest.approx(6.0, rel=5e-3)
    assert res.max_g_vert[0] == pytest.approx(1 + v0 ** 2 / (G * radius), rel=5e-3)


def test_loop_g_at_the_heartline():
    radius, h = 10.0, 1.1
    v0 = 1.2 * math.sqrt(5 * G * radius)
    res = simulate(circle(radius), one_car(0.5), SimParams(**FRICTIONLESS, heartline=h,
                                                           initial_speed=v0), duration=10.0)
    # the rider circles at radius R - h with speed v (R - h) / R
    scale = (radius - h) / (G * radius ** 2)
    v_top2 = v0 ** 2 - 4 * G * radius
    assert res.max_g_vert[0] == pytest.approx(1 + v0 ** 2 * scale, rel=5e-3)
    assert res.min_g_vert[0] == pytest.approx(v_top2 * scale - 1, rel=5e-3)


def heartline_roll_closed_form(length: float, h: float, v0: float, x0: float = 0.0,
                               x1: float | None = None) -> dict:
    """A frictionless rider on :func:`tcoaster.track.elements.heartline_roll`'s design curve.

    The heart moves on the straight level heartline, so its specific force is
    ``(a_x, g, 0)`` with ``a_x`` from the track speed ``v^2 = v0^2 - 2 g y_track`` and the
    heart's speed ``v dx/ds``; projected on the design frame. Returns the summary extrema over
    the stretch ``x0 <= x <= x1``.
    """
    from tcoaster.track.elements.fit import ease

    x = np.linspace(0.0, length, 20001)
    phi = 2 * math.pi * ease(x / length)
    dphi = 2 * math.pi / length * (1 - np.cos(2 * math.pi * x / length))
    v2 = v0 ** 2 - 2 * G * h * (1 - np.cos(phi))
    q = np.sqrt(1 + (h * dphi) ** 2)  # ds/dx
    v_heart = np.sqrt(v2) / q
    a_x = v_heart * np.gradient(v_heart, x)
    t = np.stack([np.ones_like(x), h * np.sin(phi) * dphi, -h * np.cos(phi) * dphi], 1) / q[:, None]
    u = np.stack([0 * x, np.cos(phi), np.sin(phi)], 1)
    b = np.cross(u, t)
    f = np.stack([a_x, np.full_like(x, G), 0 * x], 1)
    vert, lat, lon = ((f * e).sum(1) / G for e in (u, b, t))
    dtime = q / np.sqrt(v2) * np.gradient(x)
    on = (x >= x0) & (x <= (length if x1 is None else x1))
    vert, lat, lon, dtime = vert[on], lat[on], lon[on], dtime[on]
    return {"min_g_vert": vert.min(), "max_g_vert": vert.max(),
            "max_abs_g_lat": np.abs(lat).max(), "max_abs_g_long": np.abs(lon).max(),
            "airtime_s": dtime[vert < 0].sum()}


@pytest.mark.parametrize("length,v0", [(30.0, 20.0), (15.0, 25.0)])
def test_heartline_roll_g_at_the_heartline(length, v0):
    """A roll about the heartline: the heart moves straight, so its vertical g is gravity's
    component only (cos of the roll: -1 inverted) although the track centre pulls 5-24 g.

    Tolerances: the fitted track rolls linearly per segment, and each roll-rate jump is a true
    lateral impulse at the heartline that the tables spread over FRAME_SMOOTHING_M (1 m);
    that and the fit's fine-scale roll error cost up to ~0.15 g on the 15 m roll at 25 m/s.
    The car rides from 1.5 m after the start to ~1.5 m before the end: the fit's first and last
    pieces (>= 0.25 m) bend the centreline itself (a curvature jump of up to 0.09/m where they
    meet the next piece, ~6 g lateral at the track at 25 m/s), which is geometry, not heartline.
    """
    from tcoaster.track import elements

    h, start, car = 1.1, 1.5, one_car(0.1)
    table = build_table(elements.heartline_roll(length=length, height=h), ds=0.05)
    duration = (float(table.length[0]) - 2 * start) / v0
    params = SimParams(**FRICTIONLESS, initial_speed=v0, initial_position=start, heartline=h)
    res = simulate(table, car, params, duration=duration)
    assert res.end_state_names() == ["timeout"]
    centre = simulate(table, car, dataclasses.replace(params, heartline=0.0), duration=duration)
    assert centre.max_g_vert[0] > 4.0  # the track centre circles the heartline

    def x_at(s_mid):
        return float(np.interp(s_mid, np.arange(int(table.n_samples[0])) * float(table.ds[0]),
                               table.position[0, :int(table.n_samples[0]), 0]))

    cf = heartline_roll_closed_form(length, h, v0, x_at(start - 0.05),
                                    x_at(res.final_position_m[0] - 0.05))
    assert cf["min_g_vert"] < -0.999
    assert res.min_g_vert[0] == pytest.approx(-1.0, abs=0.03)
    assert 0.9 < res.max_g_vert[0] < 1.15
    assert res.airtime_s[0] == pytest.approx(cf["airtime_s"], rel=0.05)
    assert res.max_abs_g_lat[0] == pytest.approx(cf["max_abs_g_lat"], rel=0.05)
    assert res.max_abs_g_long[0] == pytest.approx(cf["max_abs_g_long"], rel=0.05)


def test_heartline_terms_match_a_finite_difference_of_the_heartline():
    """Per sample, ``v^2 (kappa + h u'')`` from the prepared tables equals the second
    difference (over +-1 m, the smoothing scale) of the heartline point ``p + h u`` of the
    sampled table, projected on the frame, at constant speed (no kernel involved)."""
    from tcoaster.track import elements
    from tcoaster.physics.prep import prepare

    h, v, ds = 1.1, 20.0, 0.05
    table = build_table(elements.heartline_roll(length=20.0, height=h), ds=ds)
    n = int(table.n_samples[0])
    sc = prepare(table, np.array([1.0]))["sc"][0, :n]
    heart = table.position[0, :n] + h * table.up[0, :n]
    m = int(round(1.0 / ds))
    acc = (heart[2 * m:] - 2 * heart[m:-m] + heart[:-2 * m]) / (m * ds) ** 2 * v * v / G
    inner = slice(m, n - m)
    frame = {"u": table.up[0, inner], "b": table.binormal[0, inner],
             "t": table.tangent[0, inner]}
    ours = {"u": sc[inner, kp.SC_KU] + h * sc[inner, kp.SC_DDUU],
            "b": sc[inner, kp.SC_KB] + h * sc[inner, kp.SC_DDUB],
            "t": h * sc[inner, kp.SC_DDUT]}
    centre = np.abs(sc[inner, kp.SC_KU]).max() * v * v / G
    assert centre > 9.0  # the centre's own vertical g, which the heartline terms cancel
    for axis in "ubt":
        fd = (acc * frame[axis]).sum(1)
        diff = ours[axis] * v * v / G - fd
        assert np.sqrt(np.mean(diff ** 2)) < 0.05, axis
        assert np.abs(diff).max() < 0.25, axis


def test_banked_turn_has_no_lateral_g():
    radius, v = 30.0, 15.0
    beta = math.atan(v * v / (G * radius))
    # the circle starts at (R, y, 0) moving +z; its centre is towards -x
    up = (-math.sin(beta), math.cos(beta), 0.0)
    res = simulate(circle(radius, plane="xz", up=up), one_car(),
                   SimParams(**FRICTIONLESS, heartline=0.0, initial_speed=v), duration=4.0)
    assert res.max_abs_g_lat[0] < 0.01
    assert res.max_g_vert[0] == pytest.approx(1 / math.cos(beta), rel=5e-3)
    assert res.min_g_vert[0] == pytest.approx(1 / math.cos(beta), rel=5e-3)
    assert res.final_speed_mps[0] == pytest.approx(v, rel=1e-9)


def test_level_stopping_distance_and_no_creep():
    mu, v0 = 0.02, 10.0
    track = polyline([(0, 1, 0), (500, 1, 0)])
    params = SimParams(rolling=mu, drag=0.0, initial_speed=v0, initial_position=5.0,
                       continue_after_end=True, trace_every=0.1)
    res = simulate(track, one_car(), params, duration=80.0, trace=True)
    assert res.end_state_names() == ["stalled"]
    expected = v0 ** 2 / (2 * mu * G)
    assert res.distance_m[0] == pytest.approx(expected, rel=5e-3)
    assert res.ride_time_s[0] == pytest.approx(v0 / (mu * G), rel=5e-3)
    assert res.energy_lost_j[0] == pytest.approx(0.5 * 500.0 * v0 ** 2, rel=5e-3)
    rows = res.trace_rows(0)
    after = rows[rows[:, COL["t"]] > res.ride_time_s[0]]
    assert len(after) > 100
    assert (after[:, COL["v"]] == 0.0).all()
    assert (after[:, COL["s"]] == after[0, COL["s"]]).all()


def test_held_on_a_gentle_slope_without_creep():
    # slope 1 % < mu = 2 %: once stopped, static friction holds the train
    track = polyline([(0, 6, 0), (500, 1, 0)])
    params = SimParams(rolling=0.02, drag=0.0, initial_speed=-4.0, initial_position=300.0,
                       continue_after_end=True, trace_every=0.1)
    res = simulate(track, one_car(), params, duration=60.0, trace=True)
    assert res.end_state_names() == ["stalled"]
    rows = res.trace_rows(0)
    after = rows[rows[:, COL["t"]] > res.ride_time_s[0]]
    assert (after[:, COL["v"]] == 0.0).all() and np.ptp(after[:, COL["s"]]) == 0.0


@pytest.mark.parametrize("integrator,limit", [("rk4", 1e-6), ("semi-implicit", 1e-3)])
def test_energy_drift_on_frictionless_circuit(integrator, limit):
    params = SimParams(**FRICTIONLESS, initial_speed=12.0, integrator=integrator,
                       continue_after_end=True,
                       trace_every=0.05)
    res = simulate(hilly_circuit(), Train.uniform(3, length=1.5), params, duration=60.0,
                   trace=True)
    energy = res.trace_rows(0)[:, COL["energy"]]
    drift = np.abs(energy - energy[0]).max() / energy[0]
    assert drift < limit
    assert res.energy_lost_j[0] == 0.0


# -- behaviours --------------------------------------------------------------------------------

def test_lift_delivers_lift_speed_at_the_crest():
    lift = Behavior("lift", min_speed=3.0)
    segs = [Segment((0, 1, 0), (10, 1, 0), (20, 1, 0), (30, 1, 0)),
            Segment((30, 1, 0), (50, 1, 0), (50, 11, 0), (70, 11, 0), behavior=lift),
            Segment((70, 11, 0), (90, 11, 0), (110, 11, 0), (130, 11, 0))]
    track = Track("lift", segs)
    tab = build_table(track)
    lift_start, lift_end = tab.seg_start[0, 1], tab.seg_start[0, 2]
    train = Train.uniform(3)
    res = simulate(tab, train, SimParams(initial_speed=2.0, initial_position=29.0), duration=40.0,
                   trace=True)
    rows = res.trace_rows(0)
    s, v = rows[:, COL["s"]], rows[:, COL["v"]]
    first_on = s > lift_start + 1.05  # the first car's midpoint is on the lift
    crest = np.argmax(s >= lift_end)
    assert s[crest] >= lift_end and v[crest] >= 3.0
    on_lift = first_on & (s <= lift_end + 5.5)  # until the last car's midpoint (5.6 m) leaves
    assert on_lift.sum() > 100 and v[on_lift].min() >= 3.0 - 1e-12


def test_brake_exit_speed_below_max_speed():
    brake = Behavior("brake", friction=0.5, max_speed=5.0)
    track = polyline([(0, 1, 0), (40, 1, 0), (70, 1, 0), (150, 1, 0)],
                     [Behavior(), brake, Behavior()])
    train = Train.uniform(3)
    res = simulate(track, train, SimParams(initial_speed=15.0, initial_position=20.0),
                   duration=25.0, trace=True)
    rows = res.trace_rows(0)
    s, v = rows[:, COL["s"]], rows[:, COL["v"]]
    exit_row = np.argmax(s >= 70.0 + 3 * 2.3)  # the last car has left the brake
    assert s[exit_row] >= 76.9
    assert v[exit_row] <= 5.0 and v[exit_row] > 4.0
    assert res.energy_lost_j[0] > 0.5 * train.mass * (15.0 ** 2 - 5.0 ** 2) * 0.9


def test_station_cycle_repeats_on_a_closed_track():
    track = read_track(resolve_track("default"))
    params = SimParams(continue_after_end=True, trace_every=0.1)
    res = simulate(track, Train(), params, duration=200.0, trace=True)
    assert res.end_state_names() == ["completed"]
    assert res.n_dispatches[0] >= 2
    state = res.trace_rows(0)[:, COL["state"]]
    waiting = state == 2.0
    starts = np.flatnonzero(np.diff(waiting.astype(int)) == 1) + 1
    ends = np.flatnonzero(np.diff(waiting.astype(int)) == -1) + 1
    assert len(starts) >= 2 and len(ends) >= 2  # arrive, stop, wait, dispatch, twice
    assert (ends[:2] - starts[:2]) * 0.1 == pytest.approx([5.0, 5.0], abs=0.15)
    moving = state == 0.0
    assert moving[starts[0]:starts[1]].any()


def test_shuttle_station_launches_and_returns():
    shuttle = Behavior("shuttle_station", friction=0.5, max_speed=2.0, min_speed=1.0,
                       force=10000.0)
    segs = [Segment((-40, 25, 0), (-30, 5, 0), (-20, 1, 0), (0, 1, 0)),
            Segment((0, 1, 0), (10, 1, 0), (20, 1, 0), (30, 1, 0), behavior=shuttle),
            Segment((30, 1, 0), (50, 1, 0), (60, 5, 0), (70, 25, 0))]
    track = Track("shuttle", segs)
    tab = build_table(track)
    start = float(tab.seg_start[0, 1])
    res = simulate(tab, Train.uniform(2), SimParams(initial_position=start + 12.0),
                   duration=120.0, trace=True)
    assert res.end_state_names() == ["completed"]
    assert res.n_dispatches[0] == 1 and res.max_speed_mps[0] > 7.0
    v = res.trace_rows(0)[:, COL["v"]]
    assert v.min() < -5.0  # it ran back through the station
    assert res.final_position_m[0] == pytest.approx(float(tab.seg_start[0, 2]), abs=1e-9)


def test_thesis_friction_matches_hand_computation():
    theta, phi, mu, w = math.radians(10.0), math.radians(30.0), 0.01, 4.0
    d = np.array([math.cos(theta), -math.sin(theta), 0.0])
    up0 = np.array([math.sin(theta), math.cos(theta), 0.0])
    up = math.cos(phi) * up0 + math.sin(phi) * np.array([0.0, 0.0, 1.0])
    track = polyline([(0, 20, 0), tuple(np.array([0, 20, 0]) + 60 * d)], up=tuple(up))
    for model, expected in [
            ("thesis", G * math.sin(theta) - mu * G * math.cos(theta)
             * (w * math.cos(phi) + w / 2 * math.sin(phi))),
            ("dynamic", G * math.sin(theta) - mu * G * math.cos(theta)
             * (math.cos(phi) + math.sin(phi)))]:
        params = SimParams(rolling=mu, drag=0.0, friction_model=model, integrator="euler",
                           initial_speed=2.0, initial_position=5.0, trace_every=0.001)
        res = simulate(track, one_car(wheel_sets=w), params, duration=0.01, trace=True)
        a = res.trace_rows(0)[0, COL["a"]]
        assert a == pytest.approx(expected, rel=1e-9, abs=1e-12)


# -- oracle, batch, compilation ------------------------------------------------------------------

SUMMARY_FIELDS = ("ride_time_s", "distance_m", "max_speed_mps", "min_speed_mps", "max_g_vert",
                  "min_g_vert", "max_abs_g_lat", "max_abs_g_long", "airtime_s", "energy_lost_j",
                  "final_position_m", "final_speed_mps")


def random_variants(rng: np.random.Generator, n: int, length: float) -> Variants:
    return Variants(car_mass=rng.uniform(300, 900, n), n_cars=rng.integers(1, 5, n),
                    rolling=rng.uniform(0.0, 0.03, n), drag=rng.uniform(0.0, 1.0, n),
                    gravity=rng.uniform(9.0, 10.5, n), initial_speed=rng.uniform(-3, 12, n),
                    initial_position=rng.uniform(12.0, length - 5.0, n),
                    boost_scale=rng.uniform(0.5, 2, n), brake_scale=rng.uniform(0.5, 2, n),
                    lift_scale=rng.uniform(0.5, 2, n), heartline=rng.uniform(0.0, 1.5, n))


def assert_close(a, b, rtol):
    for key in SUMMARY_FIELDS:
        x, y = getattr(a, key), getattr(b, key)
        np.testing.assert_allclose(x, y, rtol=rtol, atol=rtol, equal_nan=True, err_msg=key)
    assert (a.end_state == b.end_state).all() and (a.n_dispatches == b.n_dispatches).all()


def behaviour_track(rng: np.random.Generator) -> Track:
    """A random track whose segments carry every behaviour."""
    base = random_track(rng, 8)
    kinds = [Behavior(), Behavior("lift", min_speed=2.5), Behavior("brake", friction=0.4,
                                                                   max_speed=6.0),
             Behavior("boost", force=3000.0),
             Behavior("station", friction=0.5, max_speed=2.0, min_speed=1.5),
             Behavior("shuttle_station", friction=0.5, max_speed=2.0, min_speed=1.0,
                      force=5000.0), Behavior(), Behavior()]
    return base.replace(segments=tuple(s.replace(behavior=b)
                                       for s, b in zip(base.segments, kinds)))


@pytest.mark.parametrize("integrator,friction,gmethod", [
    ("semi-implicit", "dynamic", "analytic"), ("rk4", "thesis", "analytic"),
    ("euler", "dynamic", "difference"), ("rk4", "dynamic", "difference")])
def test_numpy_reference_agrees_with_kernel(integrator, friction, gmethod):
    rng = np.random.default_rng(7)
    tab = build_table(behaviour_track(rng))
    var = random_variants(rng, 12, float(tab.length[0]))
    train = Train((Car(700, 2.0, 0.3, 2.0), Car(500, 1.5, 0.5), Car(600, 2.0, 0.3),
                   Car(650, 2.5, 0.2)))
    params = SimParams(integrator=integrator, friction_model=friction, g_method=gmethod,
                       station_wait=0.4, chunk_seconds=0.7, trace_every=0.05)
    a = simulate(tab, train, params, var, duration=2.5, trace=True)
    b = simulate_numpy(tab, train, params, var, duration=2.5, trace=True)
    # second differences of positions divide rounding by dt^2: 1e-6 for the difference method
    rtol = 1e-9 if gmethod == "analytic" else 1e-6
    assert_close(a, b, rtol)
    ta = a.trace[:, :b.trace.shape[1]]
    np.testing.assert_allclose(ta, b.trace, rtol=rtol, atol=rtol, equal_nan=True)


def test_numpy_reference_agrees_on_a_batch_of_tracks():
    rng = np.random.default_rng(11)
    tracks = [random_track(rng, n) for n in (3, 6, 4)] + [circle(12.0)]
    tab = build_table(tracks)
    var = Variants(initial_speed=[8.0, 4.0, 0.0, 30.0], initial_position=[15.0, 20.0, 12.0, 3.0])
    a = simulate(tab, Train.uniform(3), SimParams(), var, duration=2.0)
    b = simulate_numpy(tab, Train.uniform(3), SimParams(), var, duration=2.0)
    assert_close(a, b, 1e-9)
    alone = simulate(tracks[1], Train.uniform(3), SimParams(initial_speed=4.0,
                                                            initial_position=20.0), duration=2.0)
    for key in SUMMARY_FIELDS:
        assert getattr(alone, key)[0] == getattr(a, key)[1], key


def test_pure_python_loop_agrees_with_kernel():
    track = read_track(resolve_track("default"))
    params = SimParams(initial_speed=6.0, initial_position=60.0)
    a = simulate(track, Train(), params, duration=3.0)
    b = simulate_python(track, Train(), params, duration=3.0)
    assert_close(a, b, 1e-9)


def test_batch_equals_single_bit_identical():
    track = read_track(resolve_track("default"))
    tab = build_table(track)
    rng = np.random.default_rng(3)
    n = 10_000
    var = random_variants(rng, n, float(tab.length[0]))
    params = SimParams(chunk_seconds=0.5)
    batch = simulate(tab, Train(), params, var, duration=1.5)
    for i in (0, 4321, n - 1):
        one = Variants(**{name: (None if value is None else np.asarray(value)[i:i + 1])
                          for name, value in vars(var).items()})
        alone = simulate(tab, Train(), params, one, duration=1.5)
        for key in SUMMARY_FIELDS:
            assert np.array_equal(getattr(alone, key), getattr(batch, key)[i:i + 1],
                                  equal_nan=True), key
        assert alone.end_state[0] == batch.end_state[i]


def test_chunking_and_top_level_api_do_not_change_results():
    import tcoaster

    track = read_track(resolve_track("default"))
    var = Variants(initial_speed=[0.0, 5.0, 9.0], initial_position=[28.0, 120.0, 300.0])
    a = simulate(track, Train(), SimParams(chunk_seconds=0.37), var, duration=4.0)
    b = tcoaster.simulate(track, Train(), SimParams(chunk_seconds=5.0), var, duration=4.0)
    for key in SUMMARY_FIELDS:
        assert np.array_equal(getattr(a, key), getattr(b, key), equal_nan=True), key


def test_no_recompilation_when_counts_or_values_change():
    simulate(circle(10.0), one_car(), SimParams(initial_speed=25.0), duration=0.1)
    kernel = kp.kernel_simulate
    count = len(kernel._primal.compiled_kernels)
    assert count == 1
    rng = np.random.default_rng(2)
    tab = build_table([random_track(rng, 5), random_track(rng, 9)], ds=0.08)
    simulate(tab, Train.uniform(7, mass=400.0), SimParams(integrator="rk4",
                                                          friction_model="thesis",
                                                          g_method="difference", dt=0.002),
             Variants(initial_position=[16.0, 20.0]), duration=0.5, trace=True)
    simulate(read_track(resolve_track("default")), Train.uniform(2), SimParams(),
             Variants(car_mass=np.linspace(400, 800, 50)), duration=0.3)
    assert len(kernel._primal.compiled_kernels) == count


def test_g_from_velocity_difference_agrees_with_analytic():
    radius = 12.0
    v0 = 1.15 * math.sqrt(5 * G * radius)
    out = {}
    for method in ("analytic", "difference"):
        params = SimParams(rolling=0.01, drag=0.3, initial_speed=v0, g_method=method,
                           heartline=1.1, trace_every=0.01)
        out[method] = simulate(circle(radius), Train.uniform(3, length=1.5), params,
                               duration=6.0, trace=True)
    a, d = out["analytic"], out["difference"]
    for key in ("max_g_vert", "min_g_vert", "max_abs_g_long"):
        assert getattr(d, key)[0] == pytest.approx(getattr(a, key)[0], abs=0.01), key
    assert d.max_abs_g_lat[0] < 1e-6 and a.max_abs_g_lat[0] < 1e-9
    ra, rd = a.trace_rows(0), d.trace_rows(0)
    for col in ("g_vert", "g_long"):
        # the difference method reports the g of one step earlier (central difference)
        np.testing.assert_allclose(rd[5:, COL[col]], ra[5:, COL[col]], atol=0.01)


def test_default_track_completes_with_default_train():
    track = read_track(resolve_track("default"))
    res = simulate(track, Train(), SimParams())
    s = res.summary(0)
    assert s["end_state"] == "completed"
    assert 40.0 < s["ride_time_s"] < 200.0
    assert s["max_g_vert"] > 2.0 and s["min_g_vert"] < 0.5 and s["max_speed_mps"] > 15.0
    assert s["energy_lost_j"] > 0.0 and s["distance_m"] >= build_table(track).length[0]


@pytest.mark.parametrize("make", [
    lambda: SimParams(dt=0.0), lambda: SimParams(dt=-1.0), lambda: SimParams(duration=0.0),
    lambda: SimParams(integrator="leapfrog"), lambda: SimParams(friction_model="coulomb"),
    lambda: SimParams(rolling=-0.1), lambda: Car(mass=-5.0), lambda: Car(length=0.0),
    lambda: Train(()), lambda: Train.uniform(0), lambda: Train.uniform(17)])
def test_bad_options_raise_option_error(make):
    with pytest.raises(OptionError):
        make()


def test_bad_variants_raise_option_error():
    for var in (Variants(car_mass=[-1.0, 500.0]), Variants(n_cars=[0]), Variants(n_cars=[6]),
                Variants(rolling=[0.1, 0.2], drag=[0.1, 0.2, 0.3]), Variants(gravity=[0.0])):
        with pytest.raises(OptionError):
            simulate(polyline([(0, 1, 0), (50, 1, 0)]), Train(), SimParams(), var,
                     duration=0.01)
    with pytest.raises(OptionError, match="variants: expected a tcoaster.Variants, found dict"):
        simulate(polyline([(0, 1, 0), (50, 1, 0)]), Train(), SimParams(),
                 {"car_mass": [500.0]}, duration=0.01)


@pytest.mark.parametrize("position, needle", [
    (150.0, "at most the open track's length 100.000 m"),
    (5.0, "needs 11.200 m of open track behind its front"),
])
def test_train_must_start_on_an_open_track(position, needle):
    from conftest import straight

    track = straight(100.0)
    with pytest.raises(OptionError, match=needle):
        simulate(track, Train(), SimParams(initial_position=position, duration=1.0))
    ok = simulate(track, Train(), SimParams(initial_position=11.2, duration=1.0)).summary(0)
    assert ok["end_state"] in ("stalled", "timeout")  # on the track, at rest on the level


# -- the kernel's row table (physics_prep.kernel_rows) ---------------------------------------

def test_kernel_rows_hold_the_segment_lookup_and_the_height_derivative():
    from tcoaster.kernels import train as kt
    from tcoaster.physics.prep import kernel_rows, prepare, segment_at

    rng = np.random.default_rng(5)
    tab = build_table([behaviour_track(rng), circle(9.0)], ds=0.07)
    prep = prepare(tab, np.array([2.0]))
    rows = kernel_rows(prep["sc"], tab).reshape(prep["sc"].shape[:2] + (kt.NSC_ROW,))
    for k in range(2):
        n, ds = int(tab.n_samples[k]), float(tab.ds[k])
        sc, r = prep["sc"][k], rows[k]
        np.testing.assert_array_equal(r[:n, :kt.NSC], sc[:n])
        # segment, next start and behaviour agree with the host's segment search
        for i in rng.integers(0, n - 1, 40):
            for w in (0.0, 0.37, 0.999):
                s = (i + w) * ds
                g = int(r[i, kt.SC_SEG])
                if s < r[i, kt.SC_NEXT]:
                    assert g == segment_at(prep, k, s)
                    assert int(r[i, kt.SC_BEH]) == int(tab.seg_behavior[k, g])
        # dy/ds = TY + w (DYB + w DYC) is the Hermite derivative of the same samples
        i = np.arange(n - 1)
        w = rng.uniform(0, 1, n - 1)
        y0, m0, y1, m1 = sc[i, kt.SC_Y], sc[i, kt.SC_TY], sc[i + 1, kt.SC_Y], sc[i + 1, kt.SC_TY]
        hermite = ((6 * w * w - 6 * w) * (y0 - y1) / ds + (3 * w * w - 4 * w + 1) * m0
                   + (3 * w * w - 2 * w) * m1)
        poly = m0 + w * (r[i, kt.SC_DYB] + w * r[i, kt.SC_DYC])
        np.testing.assert_allclose(poly, hermite, rtol=0, atol=1e-12)


def test_segments_shorter_than_a_sample_interval_agree_with_the_reference():
    """A 2 cm boost and a 3 cm brake between 5 cm samples: the kernel's row lookup must fall
    back to the segment search exactly where the NumPy reference's search finds them."""
    pts = [(0, 5, 0), (0, 5, -12), (0, 5, -12.02), (0, 5, -20), (0, 5, -20.03), (0, 5, -40)]
    behs = [Behavior(), Behavior("boost", force=4e5), Behavior(),
            Behavior("brake", friction=30.0, max_speed=0.5), Behavior()]
    tab = build_table(polyline(pts, behs), ds=0.05)
    assert (np.diff(tab.seg_start[0, :6]) < 0.05).sum() == 2
    var = Variants(initial_speed=np.linspace(2.0, 6.0, 9), n_cars=[1, 2, 3] * 3)
    params = SimParams(initial_position=8.0, rolling=0.0, drag=0.0)
    a = simulate(tab, Train.uniform(3, length=1.0), params, var, duration=6.0)
    b = simulate_numpy(tab, Train.uniform(3, length=1.0), params, var, duration=6.0)
    assert_close(a, b, 1e-9)
    # the boost acted (faster than the initial speed) and the brake too (lost energy)
    assert (a.max_speed_mps > var.initial_speed + 0.5).all()
    assert (a.energy_lost_j > 0).all()


def test_tables_beyond_the_kernels_row_limit_are_refused(monkeypatch):
    from tcoaster.kernels import train as kt

    monkeypatch.setattr(kt, "ROW_MASK", 300)  # the host check reads it; 20 m at 5 cm: 401 rows
    with pytest.raises(OptionError, match="tracks: 1 tracks of 401 samples exceed"):
        simulate(polyline([(0, 5, 0), (0, 5, -20)]), one_car(), SimParams(initial_speed=2.0,
                                                                          initial_position=2.0),
                 duration=0.1)


def test_a_train_longer_than_its_circuit_is_refused():
    """Five 2 m cars (11.2 m) on a closed loop of 0.94 m: one line, not a ride whose cars
    overlap themselves (which used to 'complete' at 1e7 g)."""
    r = 0.15
    tiny = Track("tiny", arc_segments((0.0, 1.0 + r, 0.0), r, -math.pi / 2, 1.5 * math.pi, 4),
                 closed=True)
    with pytest.raises(OptionError, match=r"--cars/--car-length: the train's 11\.200 m of cars "
                                          r"and gaps do not fit on the closed track of 0\.94"):
        simulate(tiny, Train(), SimParams(initial_speed=1.0), duration=0.5)
    ok = simulate(tiny, Train((Car(600.0, 0.1, 0.05),)), SimParams(initial_speed=1.0),
                  duration=0.5).summary(0)
    assert ok["end_state"] in ("completed", "timeout", "stalled")
