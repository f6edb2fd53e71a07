"""Track-shape optimization: autobank (closed forms) and the optimize SPEC (CMA-ES)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import cli
from tcoaster import Segment, Track, build_table, read_track, simulate
from tcoaster.errors import OptionError
from tcoaster.optimize import autobank
from tcoaster.optimize.autobank import free_keys, key_rolls, max_lateral, ride
from tcoaster.physics import SimParams, Train

G = 9.81
ONE_CAR = Train.uniform(1, 600.0, 2.0, 0.3)


def flat_turn(radius: float = 30.0, pieces: int = 6, lead: float = 20.0) -> Track:
    """A level straight, a 90 deg circular left turn in ``pieces`` Bézier segments, a straight."""
    step = (math.pi / 2) / pieces
    handle = 4.0 / 3.0 * math.tan(step / 4.0) * radius
    centre = np.array([lead, 1.0, -radius])

    def point(a):
        return centre + radius * np.array([math.sin(a), 0.0, math.cos(a)])

    def tangent(a):
        return np.array([math.cos(a), 0.0, -math.sin(a)])

    segs = [Segment((0.0, 1.0, 0.0), (lead / 3, 1.0, 0.0), (2 * lead / 3, 1.0, 0.0),
                    (lead, 1.0, 0.0))]
    for i in range(pieces):
        a0, a1 = i * step, (i + 1) * step
        p0, p3 = point(a0), point(a1)
        segs.append(Segment(tuple(p0), tuple(p0 + handle * tangent(a0)),
                            tuple(p3 - handle * tangent(a1)), tuple(p3)))
    end, d = point(math.pi / 2), tangent(math.pi / 2)
    segs.append(Segment(tuple(end), tuple(end + d * lead / 3), tuple(end + d * 2 * lead / 3),
                        tuple(end + d * lead)))
    return Track("flat turn", tuple(segs))


FREE_RUN = SimParams(rolling=0.0, drag=0.0, initial_speed=15.0, initial_position=2.0,
                     duration=8.0)


def test_autobank_banks_a_flat_turn_at_the_closed_form_angle():
    v, radius = 15.0, 30.0
    result = autobank(flat_turn(radius), ONE_CAR, FREE_RUN)
    assert result.converged and result.iterations <= 10
    assert result.track.roll_interpolation == "smooth"
    apex = key_rolls(result.track)[4]          # key 4: the middle of the six arc pieces
    expected = math.degrees(math.atan(v * v / (G * radius)))
    assert -apex == pytest.approx(expected, abs=1.0)   # a left turn banks left: negative roll
    after = ride(result.track, ONE_CAR, FREE_RUN)
    assert max_lateral(after, {2, 3, 4, 5}) <= 0.1     # the middle of the turn
    before = ride(flat_turn(radius), ONE_CAR, FREE_RUN)
    assert max_lateral(before, {2, 3, 4, 5}) == pytest.approx(v * v / (G * radius), rel=0.02)
    assert result.before_max_lat > 0.7 and result.after_max_lat < result.before_max_lat


def test_autobank_keeps_inverted_key_points_unless_asked():
    turn = flat_turn()
    segs = list(turn.segments)
    segs[3] = segs[3].replace(roll_deg=180.0)  # upside down from key 4 on
    segs[4] = segs[4].replace(roll_deg=-180.0)
    inverted = turn.replace(segments=tuple(segs))
    result = autobank(inverted, ONE_CAR, FREE_RUN, max_iterations=2)
    assert 4 not in result.keys and key_rolls(result.track)[4] == pytest.approx(180.0)
    result = autobank(inverted, ONE_CAR, FREE_RUN, max_iterations=2, include_inversions=True)
    assert 4 in result.keys


def test_curvature_steps_keep_least_squares_weights_nearby():
    """The flat turn's curvature steps from 0 to 1/30 1/m at s = 20 m and 20 + 15 pi m: the
    samples within 20 m of them, and only those, are near a step; `default` (eased bends, G2)
    has none."""
    from tcoaster.geometry import build_table
    from tcoaster.optimize.autobank import STEP_WINDOW_M, near_curvature_steps
    table = build_table(flat_turn(), ds=0.05)
    s, near = table.distance(0), near_curvature_steps(table)
    ends = (20.0, 20.0 + 15.0 * math.pi)
    gap = np.min([np.abs(s - e) for e in ends], axis=0)
    assert STEP_WINDOW_M == 20.0
    assert near[gap <= STEP_WINDOW_M - 0.1].all()  # within a sample or two of the window edge
    assert not near[gap > STEP_WINDOW_M + 0.1].any()  # either way is left open
    # near: [0, 40] and [47.1, 87.1] m, all but the 7.1 m around the apex
    assert np.count_nonzero(near) * float(table.ds[0]) == pytest.approx(
        float(table.length[0]) - (ends[1] - ends[0] - 2 * STEP_WINDOW_M), abs=0.2)
    assert not near[np.argmin(np.abs(s - 43.56))]  # the apex
    default = build_table(read_track("tracks/default.coaster"), ds=0.05)
    assert not near_curvature_steps(default).any()
    with pytest.raises(OptionError, match="power"):
        autobank(flat_turn(), ONE_CAR, FREE_RUN, power=1.0)


def test_free_keys_default_and_ranges():
    track = read_track("tracks/default.coaster")
    keys = free_keys(track)
    kinds = [s.behavior.kind for s in track.segments]
    assert all(kinds[j - 1] == "track" or kinds[j] == "track" for j in keys)
    assert 0 not in keys and 4 not in keys       # key 4 joins two lift segments
    assert free_keys(track, (18, 21)) == [19, 20, 21]
    with pytest.raises(OptionError, match="holds no key point"):
        free_keys(track, (5, 5))
    with pytest.raises(OptionError, match="0 <= A <= B"):
        free_keys(track, (3, 99))


def test_autobank_cli_on_default(tmp_path, capsys):
    # the bundled default is smooth (0.7 g at the heartline); its linear-roll version has the
    # 2.3 g lateral impulses at the bank ramps' key points that autobank must remove
    linear = tmp_path / "linear.coaster"
    assert cli(["edit", "default", "roll-mode", "linear", "-o", linear]) == 0
    capsys.readouterr()
    out = tmp_path / "banked.coaster"
    assert cli(["autobank", linear, "-o", out, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["before_max_abs_g_lat"] > 1.0
    # the acceptance: below 0.3 g at the heartline, the ride still completing (0.26 g,
    # converged in 9 rounds; plain least squares, power 2, left 0.35 g: docs/optimize.md)
    assert summary["after_max_abs_g_lat"] < 0.3
    assert summary["after"]["max_abs_g_lat"] < 0.3  # the whole ride's summary too
    assert summary["after"]["end_state"] == "completed" and summary["converged"]
    banked = read_track(out)
    assert banked.roll_interpolation == "smooth"
    np.testing.assert_allclose(key_rolls(banked)[summary["keys"]], summary["rolls_after_deg"],
                               atol=1e-6)


def test_autobank_cli_bad_input_writes_nothing(tmp_path, capsys):
    out = tmp_path / "x.coaster"
    assert cli(["autobank", "default", "-o", out, "--segments", "9:2"]) == 2
    assert cli(["autobank", "default", "-o", out, "--segments", "nine"]) == 2
    assert cli(["autobank", "default", "-o", out, "--dt", "0"]) == 2
    assert not out.exists()
    src = tmp_path / "in.coaster"
    src.write_text(open("tracks/straight.coaster").read() if False else
                   (__import__("tcoaster").track.format_track(flat_turn())))
    assert cli(["autobank", src, "-o", src]) == 2
    err = capsys.readouterr().err
    assert "refusing to overwrite" in err


# -- optimize SPEC -------------------------------------------------------------------------
SPEC = """
track = "hill_start.coaster"
seed = 1
population = 8
generations = 2
[simulate]
initial_speed = 20.0
initial_position = 12.0
[[free]]
op = "move-key"
index = 2
axis = "y"
range = [-4.0, 2.0]
[[goal]]
quantity = "min_g_vert"
segments = [1, 2]
target = 0.0
"""


def _spec(tmp_path, text=SPEC, name="spec.toml"):
    from tcoaster.track import format_track
    from tcoaster.tracks.examples.make_examples import hill_start

    (tmp_path / "hill_start.coaster").write_text(format_track(hill_start()))
    path = tmp_path / name
    path.write_text(text)
    return path


def test_load_spec_reads_the_schema(tmp_path):
    from tcoaster.optimize import load_spec

    spec = load_spec(_spec(tmp_path))
    assert spec.population == 8 and spec.generations == 2 and spec.seed == 1
    assert spec.params.initial_speed == 20.0 and len(spec.train.cars) == 5
    (var,) = spec.free
    assert (var.op, var.index, var.axis, var.low, var.high) == ("move-key", 2, "y", -4.0, 2.0)
    (goal,) = spec.goals
    assert goal.segments == (1, 2) and goal.target == 0.0
    assert goal.penalty(0.1) == pytest.approx(0.01)


@pytest.mark.parametrize("edit,needle", [
    (("seed = 1", "seed = 1\ncolour = 'red'"), "top level: key 'colour': unknown key"),
    (("index = 2", "index = 12"), "[[free]] #1: key 'index': 12 is out of range"),
    (("range = [-4.0, 2.0]", "range = [2.0, -4.0]"), "[[free]] #1: key 'range': expected low < high"),
    (("range = [-4.0, 2.0]", "range = [1.0, 1.0]"), "[[free]] #1: key 'range'"),
    (("range = [-4.0, 2.0]", "range = [-1e300, 2.0]"),
     "[[free]] #1: key 'range': expected offsets within +-100000 m"),
    (("op = \"move-key\"\nindex = 2\naxis = \"y\"\nrange = [-4.0, 2.0]",
      "op = \"roll\"\nindex = 1\nrange = [-4000.0, 2.0]"),
     "[[free]] #1: key 'range': expected offsets within +-3600 degrees"),
    (("quantity = \"min_g_vert\"", "quantity = \"fun\""), "[[goal]] #1: key 'quantity'"),
    (("target = 0.0", "weight = 2.0"), "[[goal]] #1: key 'target': a goal needs target"),
    (("track = \"hill_start.coaster\"", "track = \"nosuch.coaster\""), "top level: key 'track'"),
    (("initial_speed = 20.0", "initial_speed = 'fast'"), "[simulate]: key 'initial_speed'"),
    (("axis = \"y\"", "axis = \"w\""), "[[free]] #1: key 'axis'"),
    (("segments = [1, 2]", "segments = [1, 9]"), "[[goal]] #1: key 'segments'"),
    (("initial_speed = 20.0", "seat = [0.5, 1.0]"), "[simulate]: key 'seat': expected a list"),
    (("initial_speed = 20.0", "g_filter = 60.0"),
     "[simulate]: g_filter: expected a cutoff below the trace's Nyquist frequency 50 Hz"),
    (("quantity = \"min_g_vert\"\nsegments = [1, 2]", "quantity = \"seat_min_g_vert\""),
     "[[goal]] #1: key 'quantity': 'seat_min_g_vert' needs seats"),
])
def test_bad_specs_name_file_table_and_key(tmp_path, capsys, edit, needle):
    path = _spec(tmp_path, SPEC.replace(*edit))
    out = tmp_path / "out.coaster"
    assert cli(["optimize", path, "-o", out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and needle in err, err
    assert not out.exists()


SEAT_FILTER_SPEC = """
track = "classic"
population = 4
generations = 1
[simulate]
{simulate}
[[free]]
op = "roll"
index = 41
range = [-5.0, 5.0]
[[goal]]
quantity = "seat_max_abs_g_lat"
max = 1.0
[[goal]]
quantity = "min_g_vert"
min = -1.5
[[goal]]
quantity = "min_g_vert"
segments = [0, 92]
min = -1.5
"""


def test_seat_and_g_filter_goals_read_what_simulate_reports(tmp_path):
    """[simulate] seat and g_filter (``--seat``, ``--g-filter``): the seat_* quantities are the
    summary's ``seats_worst``, the whole-ride g the filtered summary's, and a per-segment goal
    over the whole track filters the trace's rider g the same way (within 0.03 g of the
    summary). On ``classic`` the filter matters: its curvature steps give -1.06 g unfiltered,
    -0.66 g at 2 Hz."""
    from tcoaster.optimize import load_spec
    from tcoaster.optimize.search import goal_values

    values = {}
    for name, sim in (("raw", "seat = [[0.5, 1.0], [-0.5, 1.0]]"),
                      ("filtered", "seat = [[0.5, 1.0], [-0.5, 1.0]]\ng_filter = 2.0")):
        path = tmp_path / f"{name}.toml"
        path.write_text(SEAT_FILTER_SPEC.format(simulate=sim))
        spec = load_spec(path)
        assert spec.params.seats == ((0.5, 1.0), (-0.5, 1.0))
        assert spec.params.g_filter_hz == (2.0 if name == "filtered" else None)
        table = build_table([spec.track], ds=spec.params.ds)
        results = simulate(table, spec.train, spec.params, trace=True)
        summary = results.summary(0)
        got = goal_values(spec, table, results, 0, 0)
        assert got[0] == summary["seats_worst"]["max_abs_g_lat"]
        assert got[1] == summary["min_g_vert"]
        # the summary filters its g record (20 Hz at 2 Hz: --g-filter's 10 rows a cutoff
        # period), the goal the 100 Hz trace rows: the rows' sampling differs, not the filter
        assert got[2] == pytest.approx(summary["min_g_vert"], abs=0.03)
        values[name] = got
    assert values["raw"][1] < -1.0 and values["filtered"][1] > -0.7
    assert values["filtered"][2] > -0.7


def _small_spec(tmp_path, population=8, generations=2, extra=""):
    from tcoaster.optimize import load_spec

    text = SPEC.replace("population = 8", f"population = {population}") \
        .replace("generations = 2", f"generations = {generations}") + extra
    return load_spec(_spec(tmp_path, text))


def test_each_generation_is_one_build_and_one_simulate(tmp_path, monkeypatch):
    from tcoaster.optimize import search

    spec = _small_spec(tmp_path, population=6, generations=2)
    calls = {"build": [], "simulate": []}
    real_build, real_sim = search.build_table, search.simulate

    def build(tracks, **kw):
        calls["build"].append(len(tracks))
        return real_build(tracks, **kw)

    def sim(table, *a, **kw):
        calls["simulate"].append(table.n_tracks)
        return real_sim(table, *a, **kw)

    monkeypatch.setattr(search, "build_table", build)
    monkeypatch.setattr(search, "simulate", sim)
    result = search.optimize(spec)
    # the start track (built and ridden), the start track once more for the intersection
    # screen (built only), then one batch of the whole population per generation (a
    # candidate the editor refuses is not built)
    assert calls["build"][:2] == [1, 1] and calls["simulate"][0] == 1
    assert len(calls["build"]) == 4 and len(calls["simulate"]) == 3
    assert all(2 <= n <= 6 for n in calls["build"][2:])
    assert calls["build"][2:] == calls["simulate"][1:]
    assert result.evaluations == 13 and len(result.log) == 2


def test_screened_out_candidates_are_not_ridden(tmp_path, monkeypatch):
    """A candidate that fails the screening costs INFEASIBLE * (1 + failed checks) without a
    ride; the others are ridden as one batch and score as they do alone; the start track is
    ridden even when it fails the screening (its end state is what candidates must match)."""
    from tcoaster.optimize import search

    spec = _small_spec(tmp_path)
    offsets = [np.array([0.0]), np.array([-3.9]), np.array([1.5])]
    calls = []
    real_sim = search.simulate

    def sim(table, *a, **kw):
        calls.append(table.n_tracks)
        return real_sim(table, *a, **kw)

    monkeypatch.setattr(search, "simulate", sim)
    real_screen = search.screen

    def screen_fails_second(tracks, table, intersections=None):
        fails = real_screen(tracks, table, intersections)
        fails[1] += 2  # as if two checks failed
        return fails

    monkeypatch.setattr(search, "screen", screen_fails_second)
    evals = search.evaluate(spec, offsets, None, search.Timing())
    assert calls == [2]
    assert evals[1].objective == search.INFEASIBLE * (1 + 2 + int(real_screen(
        [evals[1].track], search.build_table([evals[1].track], ds=spec.params.ds))[0]))
    assert evals[1].end_state is None and evals[1].values is None
    monkeypatch.setattr(search, "screen", real_screen)
    for i in (0, 2):
        alone = search.evaluate(spec, [offsets[i]], None, search.Timing())[0]
        assert evals[i].objective == alone.objective and evals[i].values == alone.values
        assert evals[i].end_state == alone.end_state is not None
    monkeypatch.setattr(search, "screen", lambda tracks, table, i=None: np.ones(len(tracks),
                                                                               dtype=np.int64))
    calls.clear()
    start = search.evaluate(spec, [offsets[0]], None, search.Timing(), ride_all=True)[0]
    assert calls == [1] and start.end_state is not None
    assert start.objective == search.INFEASIBLE * 2


def test_chunked_population_gives_the_same_result(tmp_path):
    from tcoaster.optimize import search

    spec = _small_spec(tmp_path, population=6, generations=2)
    whole = search.optimize(spec)
    per_track = search.chunk_size(spec) and search.chunk_size(spec, 1)
    assert per_track == 1
    chunked = search.optimize(spec, max_batch_bytes=1)   # one candidate per chunk
    assert chunked.chunk_size == 1 and whole.chunk_size == 6
    assert chunked.objective == whole.objective and chunked.offsets == whole.offsets
    assert [r["best"] for r in chunked.log] == [r["best"] for r in whole.log]


def test_optimize_is_deterministic_and_writes_its_outputs(tmp_path, capsys):
    spec = _spec(tmp_path, SPEC.replace("generations = 2", "generations = 3"))
    outs = []
    for run in range(2):
        out = tmp_path / f"best{run}.coaster"
        log = tmp_path / f"gens{run}.csv"
        args = ["optimize", spec, "-o", out, "--log", log, "--json"]
        if run == 0:
            args += ["--plot", tmp_path / "conv.png", "--report", tmp_path / "ba.png"]
        assert cli(args) == 0
        summary = json.loads(capsys.readouterr().out)
        outs.append((out.read_bytes(), summary["objective"], summary["offsets"]))
        rows = log.read_text().splitlines()
        assert rows[0] == "generation,best,median,sigma,evaluations,seconds,feasible"
        assert len(rows) == 4
        feasible = [int(r.split(",")[-1]) for r in rows[1:]]
        assert all(0 <= f <= 8 for f in feasible) and max(feasible) > 0
    assert outs[0] == outs[1]
    import cv2

    for name, size in (("conv.png", (400, 700)), ("ba.png", (600, 900))):
        img = cv2.imread(str(tmp_path / name))
        assert img is not None and img.shape[:2] == size
    from tcoaster.track.validate import validate

    assert validate(read_track(tmp_path / "best0.coaster")) == []
    assert summary["goals"][0]["final"] is not None
    assert summary["goals"][0]["start"] == pytest.approx(-0.2618, abs=2e-3)


def test_no_feasible_candidate_is_exit_1_and_writes_nothing(tmp_path, capsys):
    spec = _spec(tmp_path, SPEC.replace("seed = 1", "seed = 1\nend_state = \"completed\""))
    out = tmp_path / "out.coaster"
    assert cli(["optimize", spec, "-o", out, "-q"]) == 1
    assert "no feasible candidate" in capsys.readouterr().err
    assert not out.exists()


def test_interrupt_returns_the_best_so_far(tmp_path):
    from tcoaster.optimize import search

    spec = _small_spec(tmp_path, population=6, generations=5)
    seen = []

    def stop(row):
        seen.append(row["generation"])
        if row["generation"] == 2:
            raise KeyboardInterrupt

    result = search.optimize(spec, on_generation=stop)
    assert result.interrupted and seen == [1, 2] and result.track is not None
    assert result.objective <= result.start_objective


def test_airtime_hill_example_reaches_zero_g():
    """docs/optimize.md's worked example, as shipped: the crest floats at 0.0 +- 0.05 g."""
    from pathlib import Path

    import tcoaster
    import tcoaster.tracks.examples as examples  # the examples ship as package data

    result = tcoaster.optimize(Path(examples.__file__).parent / "airtime_hill.toml")
    assert result.feasible and not result.interrupted
    (goal,) = result.goals
    assert goal["start"] < -0.2 and abs(goal["final"]) <= 0.05
    assert result.evaluations == 1 + 25 * 16


def test_loop_example_meets_its_peak_and_top_g():
    """docs/optimize.md's loop example, as shipped: a teardrop loop's peak stays <= 4.5 g with
    >= 0.3 g at the top, found by varying the element recipe's loop parameters; every goal met
    is objective 0, and the search stops there."""
    from pathlib import Path

    import tcoaster
    import tcoaster.tracks.examples as examples
    from tcoaster.physics import SimParams, Train, simulate
    from tcoaster.track.validate import validate

    spec_path = Path(examples.__file__).parent / "loop.toml"
    spec = tcoaster.optimize.load_spec(spec_path)
    result = tcoaster.optimize(spec)
    assert result.feasible and result.objective == 0.0
    peak, top = result.goals
    assert peak["start"] <= 4.5 and top["start"] < -0.5  # the start hangs riders at the top
    assert peak["final"] <= 4.5 and top["final"] >= 0.3
    assert result.generations < spec.generations  # stopped once every goal was met
    assert validate(result.track) == []
    ride = simulate(result.track, Train.uniform(5, 600.0, 2.0, 0.3, 1.0),
                    SimParams(initial_speed=20.0, initial_position=12.0))
    summary = ride.summary(0)
    assert summary["max_g_vert"] == pytest.approx(peak["final"], abs=1e-9)
    assert summary["min_g_vert"] == pytest.approx(top["final"], abs=1e-9)


@pytest.mark.parametrize("free,needle", [
    ('op = "element"\nindex = 5\nparam = "radius"\nrange = [-1.0, 1.0]', "key 'index': 5 is out"),
    ('op = "element"\nindex = 1\nparam = "colour"\nrange = [-1.0, 1.0]', "key 'param'"),
    ('op = "element"\nindex = 1\nparam = "kind"\nrange = [-1.0, 1.0]', "must be a number"),
])
def test_bad_element_variables(tmp_path, capsys, free, needle):
    import shutil

    import tcoaster.tracks.examples as examples

    src = Path(examples.__file__).parent
    shutil.copy(src / "loop_start.toml", tmp_path / "loop_start.toml")
    text = (src / "loop.toml").read_text()
    head, _, _ = text.partition("[[free]]")
    spec = tmp_path / "s.toml"
    spec.write_text(head + "[[free]]\n" + free + "\n[[goal]]\nquantity = \"max_g_vert\"\nmax = 4.5\n")
    assert cli(["optimize", spec, "-o", tmp_path / "o.coaster"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


def test_element_variables_need_a_recipe_and_whole_ride_goals(tmp_path, capsys):
    path = _spec(tmp_path, SPEC.replace('op = "move-key"', 'op = "element"\nparam = "radius"')
                 .replace('axis = "y"\n', ""))
    assert cli(["optimize", path, "-o", tmp_path / "o.coaster"]) == 2
    assert "needs a track built from an element recipe" in capsys.readouterr().err


def test_incremental_intersection_screen_agrees_with_the_full_check(tmp_path):
    """Only the moved segments are re-checked, yet every verdict equals the full check, and
    moving the return leg onto the outgoing one is caught."""
    from tcoaster import build_table
    from tcoaster.optimize import load_spec
    from tcoaster.optimize.search import (IntersectionScreen, _self_intersects, candidate,
                                          changed_segments)
    from tcoaster.track import editor, elements, format_track

    track = editor.attach(elements.straight(30.0), elements.turn(radius=6.0, angle_deg=180.0))
    track = editor.attach(track, elements.straight(30.0))
    segs = tuple(s.replace(**{f: tuple(np.add(getattr(s, f), (0.0, 1.0, 0.0)))
                              for f in ("start", "aux_start", "aux_end", "end")})
                 for s in track.segments)
    (tmp_path / "u.coaster").write_text(format_track(track.replace(segments=segs)))
    last = len(segs)
    (tmp_path / "u.toml").write_text(f"""
track = "u.coaster"
[[free]]
op = "move-key"
index = {last}
axis = "z"
range = [-1.0, 12.0]
[[goal]]
quantity = "max_g_vert"
max = 3.0
""")
    spec = load_spec(tmp_path / "u.toml")
    assert changed_segments(spec) == {last - 1}
    screen = IntersectionScreen(spec)
    verdicts = []
    for z in (0.0, 4.0, 8.0, 11.5):
        cand = candidate(spec, [z])
        table = build_table(cand, ds=0.05)
        n = int(table.n_samples[0])
        full = _self_intersects(table.position[0, :n], table.distance(0), False,
                                float(table.length[0]), 1.5)
        assert screen.fails(table, 0, False) == full
        verdicts.append(full)
    assert verdicts[0] is False and verdicts[-1] is True
