"""Integrators that never report nonsense, and bounded options (issue 14, physics parts).

Extreme but valid variants end finite, with honest accounting, or as ``unstable``; stiff drag
is implicit (closed forms of quadratic drag); every option outside its documented range is a
one-line error with exit 2; the step counter is 64-bit.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import cli, straight

from tcoaster import Segment, Track
from tcoaster.errors import OptionError
from tcoaster.physics import (END_STATES, SUMMARY_KEYS, TRACE_COLUMNS, Car, SimParams, Train,
                              Variants, simulate)
from tcoaster.physics.simulation import RANGES
from tcoaster.resources import resolve_track
from tcoaster.track.coaster import read_track

COL = {name: i for i, name in enumerate(TRACE_COLUMNS)}
RHO = 1.2


def _default():
    return read_track(resolve_track("default"))


def _slope(length: float, angle_deg: float) -> Track:
    """An open straight going down at ``angle_deg`` from (0, h, 0)."""
    a = math.radians(angle_deg)
    d = np.array([math.cos(a), -math.sin(a), 0.0])
    p0 = np.array([0.0, length * math.sin(a) + 1.0, 0.0])
    seg = Segment(p0, p0 + d * length / 3, p0 + d * 2 * length / 3, p0 + d * length)
    return Track("slope", (seg,))


# -- the extreme sweep -----------------------------------------------------------------------

@pytest.mark.parametrize("integrator,dt", [("semi-implicit", 0.05), ("semi-implicit", 0.002),
                                           ("euler", 0.02), ("rk4", 0.05), ("rk4", 0.004)])
def test_extreme_variants_end_finite_with_honest_accounting(integrator, dt):
    """20 seeded variants per integrator and step over car mass 1e-3..1e6 kg (log-uniform),
    rolling 0..2 and drag 0..100 m^2 on the default track: nothing non-finite, distance at most
    ride time x max speed, and every end state agrees with its trace."""
    rng = np.random.default_rng(14)
    n = 20
    mass = 10.0 ** rng.uniform(-3, 6, n)
    rolling = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0, 2, n))
    drag = np.where(rng.random(n) < 0.2, 0.0, rng.uniform(0, 100, n))
    start = rng.uniform(60.0, 400.0, n)  # on the lift hill, the drop, the loop ...
    speed = rng.uniform(0.0, 30.0, n)
    params = SimParams(integrator=integrator, dt=dt, trace_every=0.5)
    res = simulate(_default(), Train(), params,
                   Variants(car_mass=mass, rolling=rolling, drag=drag, initial_position=start,
                            initial_speed=speed), duration=30.0, trace=True)
    for key in SUMMARY_KEYS[1:]:
        arr = getattr(res, key)
        ok = np.isfinite(arr)
        if key == "min_speed_mps":  # NaN (null) when the train never ran freely
            ok |= np.isnan(arr)
        if key in ("max_g_vert", "min_g_vert"):  # NaN: no g sample before a first-step end
            ok |= np.isnan(arr) & np.isclose(res.ride_time_s, dt)
        assert ok.all(), (key, arr[~ok])
    assert (np.abs(res.final_speed_mps) <= 1000.0).all()
    assert (res.distance_m <= res.ride_time_s * res.max_speed_mps * (1 + 1e-12) + 1e-9).all()
    for i in range(n):
        rows = res.trace_rows(i)
        end = END_STATES[res.end_state[i]]
        assert rows[-1, COL["state"]] == 3 + res.end_state[i], (i, end)
        assert rows[-1, COL["t"]] == pytest.approx(res.ride_time_s[i], abs=1e-9)
        assert np.isfinite(rows[:, :COL["state"]]).all()
        if end == "stalled":
            assert rows[-1, COL["v"]] == 0.0
        moving = rows[:, COL["state"]] == 0
        assert (rows[moving, COL["v"]] != 0.0).all()


def test_explicit_methods_end_unstable_instead_of_exploding():
    """RK4 at a step far beyond its stability limit (a 1 g car with 100 m^2 of drag at 20 m/s)
    ends as ``unstable`` with finite numbers; the semi-implicit drag stays stable there."""
    track = straight(200.0)
    var = Variants(car_mass=[1e-3], drag=[100.0], rolling=[0.0], initial_speed=[20.0],
                   initial_position=[20.0])
    rk4 = simulate(track, Train.uniform(1), SimParams(integrator="rk4", dt=0.05), var,
                   duration=5.0, trace=True)
    assert END_STATES[rk4.end_state[0]] == "unstable"
    assert rk4.ride_time_s[0] == pytest.approx(0.05)
    assert rk4.summary(0)["distance_m"] == 0.0  # the exploding step is not taken
    assert rk4.trace_rows(0)[-1, COL["state"]] == 3 + END_STATES.index("unstable")
    semi = simulate(track, Train.uniform(1), SimParams(dt=0.05), var, duration=5.0)
    assert END_STATES[semi.end_state[0]] in ("timeout", "stalled")
    assert 0.0 < semi.final_speed_mps[0] < 20.0


def test_cli_prints_a_one_line_hint_when_unstable(capsys):
    code = cli(["simulate", "straight", "--integrator", "rk4", "--car-mass", "0.001",
                "--cars", "1", "--drag", "100", "--initial-speed", "20",
                "--initial-position", "20", "--dt", "0.05", "--duration", "5", "--json"])
    out, err = capsys.readouterr()
    assert code == 0
    assert '"end_state": "unstable"' in out and "NaN" not in out and "Infinity" not in out
    assert len(err.strip().splitlines()) == 1 and "smaller --dt" in err


# -- implicit drag: closed forms ---------------------------------------------------------------

@pytest.mark.parametrize("mass,cda,dt", [(1.0, 1.0, 0.001), (1e-3, 100.0, 0.05)])
def test_terminal_velocity_on_a_steep_straight(mass, cda, dt):
    """v_t = sqrt(2 M g sin(theta) / (rho CdA)) without rolling resistance; the stiff case
    (dt k v_t = 32, far beyond explicit Euler's limit 1) reaches it too, without overshoot."""
    angle, g = 45.0, 9.81
    vt = math.sqrt(2 * mass * g * math.sin(math.radians(angle)) / (RHO * cda))
    params = SimParams(rolling=0.0, drag=cda, dt=dt, initial_position=2.0, trace_every=0.5)
    res = simulate(_slope(100.0, angle), Train((Car(mass=mass, length=1.0),)), params,
                   duration=8.0, trace=True)
    v = res.trace_rows(0)[:, COL["v"]]
    assert v[-1] == pytest.approx(vt, rel=1e-6)
    assert (v > 0).all()  # never reversed by an overshooting drag


def test_quadratic_drag_on_the_level_follows_the_closed_form():
    """Level, no rolling: v(t) = v0 / (1 + k v0 t), k = rho CdA / (2 M). Mild drag at dt = 1 ms
    within 1e-4; stiff drag (dt k v0 = 12) stays positive, decreasing, and within 2 % at
    1000 steps (the scheme's 1/v lags the exact one by k dt sum x/(1 + x), x = dt k v)."""
    v0 = 20.0
    for mass, cda, dt, t_end, rel in ((100.0, 1.0, 0.001, 10.0, 1e-4),
                                      (0.01, 1.0, 0.05, 50.0, 0.02)):
        k = RHO * cda / (2 * mass)
        params = SimParams(rolling=0.0, drag=cda, dt=dt, initial_speed=v0,
                           initial_position=2.0, trace_every=dt * round(1.0 / dt / 10))
        res = simulate(straight(400.0), Train((Car(mass=mass, length=1.0),)), params,
                       duration=t_end, trace=True)
        rows = res.trace_rows(0)
        t, v = rows[:, COL["t"]], rows[:, COL["v"]]
        exact = v0 / (1 + k * v0 * t)
        assert (v > 0).all() and (np.diff(v) < 0).all()
        assert v[-1] == pytest.approx(exact[-1], rel=rel)
        # the energy lost is the kinetic energy lost (level track, drag only)
        assert res.energy_lost_j[0] == pytest.approx(0.5 * mass * (v0 ** 2 - v[-1] ** 2),
                                                     rel=max(rel, 1e-3))


# -- bounded options and the step counter ------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["--dt", "1e-300"], ["--dt", "0.06"], ["--duration", "1e308"], ["--trace-every", "1e308"],
    ["--trace-every", "0"], ["--initial-speed", "1e308"], ["--initial-speed", "nan"],
    ["--cars", "nan"], ["--cars", "17"], ["--dt", "abc"], ["--dt", ""], ["--car-mass", "0"],
    ["--car-mass", "2e6"], ["--rolling", "2.5"], ["--drag", "-1"], ["--gravity", "inf"],
    ["--heartline", "1e9"], ["--initial-position", "-1"], ["--car-length", "1e-9"]])
def test_options_outside_their_range_exit_2_with_one_line(argv, capsys):
    assert cli(["simulate", "default", *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1, err
    assert argv[0] in err


@pytest.mark.parametrize("name", sorted(set(RANGES) - {"car_mass", "car_length", "gap",
                                                       "wheel_sets", "initial_position"}))
def test_sim_params_refuse_values_outside_their_range(name):
    lo, hi, _ = RANGES[name]
    with pytest.raises(OptionError, match="--" + name.replace("_", "-")):
        SimParams(**{name: hi * 2 + 1})
    with pytest.raises(OptionError):
        SimParams(**{name: math.nan})
    if lo > 0:
        with pytest.raises(OptionError):
            SimParams(**{name: lo / 2})


def test_variants_are_range_checked():
    for var in (Variants(car_mass=[500.0, 1e7]), Variants(drag=[101.0]),
                Variants(initial_speed=[1e9]), Variants(rolling=[np.inf])):
        with pytest.raises(OptionError):
            simulate(straight(100.0), Train(), SimParams(initial_position=20.0), var,
                     duration=0.01)


def test_step_counter_is_64_bit():
    """2.2e9 steps of 1 ms exceed a 32-bit counter: the ride still ends as usual, and a trace
    interval longer than the ride gives one row, the end."""
    base = simulate(_default(), Train(), SimParams()).summary(0)
    long = simulate(_default(), Train(), SimParams(duration=2.2e6, trace_every=3e6),
                    trace=True)
    assert long.summary(0) == base
    rows = long.trace_rows(0)
    assert rows.shape[0] == 1 and rows[0, COL["state"]] == 3 + END_STATES.index("completed")
    assert rows[0, COL["t"]] == pytest.approx(base["ride_time_s"])


def test_a_stall_between_trace_rows_gets_its_own_row():
    """A level stop from 1 m/s (mu = 0.02: v0 / (mu g) = 5.10 s) with rows every second: the
    last row is at the stall, carrying the word, with v = 0."""
    params = SimParams(rolling=0.02, drag=0.0, initial_speed=1.0, initial_position=2.0,
                       trace_every=1.0)
    res = simulate(straight(50.0), Train((Car(mass=500.0, length=1.0),)), params,
                   duration=20.0, trace=True)
    rows = res.trace_rows(0)
    assert END_STATES[res.end_state[0]] == "stalled"
    assert rows[:-1, COL["t"]].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert rows[-1, COL["t"]] == pytest.approx(res.ride_time_s[0])
    assert 5.09 < rows[-1, COL["t"]] < 5.11
    assert rows[-1, COL["state"]] == 3 + END_STATES.index("stalled") and rows[-1, COL["v"]] == 0
