"""The bundled coaster collection (issue 5, "Bundled collection"): shuttle, classic, bluefire and
nemesis validate clean, complete their ride with the default train and meet the issue's stats.
Every bundled track (the collection and `tracks/_build.py`'s default, straight and loop) is what
its generator builds, uses smooth roll, and its default ride stays within 1.0 g lateral at the
heartline and ends as `tracks/COLLECTION.md` documents."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tcoaster.geometry import build_table
from tcoaster.track.coaster import read_track
from tcoaster.physics import SimParams, Train, simulate
from tcoaster.resources import bundled_tracks
from tcoaster.tracks import _build, _collection
from tcoaster.track.validate import validate

NAMES = ("shuttle", "classic", "bluefire", "nemesis")
ALL_NAMES = NAMES + tuple(f[:-len(".coaster")] for f in _build.TRACKS)  # default, straight, loop
_CACHE: dict[str, dict] = {}


def ride(name: str) -> dict:
    """Track, sampled table (ds = 0.05 m) and default-train run of a bundled track (cached)."""
    if name not in _CACHE:
        track = read_track(bundled_tracks()[name])
        table = build_table(track, ds=0.05)
        res = simulate(table, Train(), SimParams(), trace=name == "shuttle")
        n = int(table.n_samples[0])
        _CACHE[name] = {"track": track, "table": table, "res": res, "summary": res.summary(0),
                        "y": table.position[0, :n, 1], "up_y": table.up[0, :n, 1]}
    return _CACHE[name]


@pytest.mark.parametrize("name", NAMES)
def test_bundled_track_validates_clean(name):
    r = ride(name)
    assert validate(r["track"], table=r["table"]) == []
    assert r["track"].continuity_warnings() == []
    assert r["y"].min() >= 0.5  # nothing below y = 0.5 m


@pytest.mark.parametrize("name", NAMES)
def test_bundled_track_completes_with_the_default_train(name):
    assert ride(name)["summary"]["end_state"] == "completed"


def _fresh_builds() -> dict:
    out = dict(_collection.build_all())
    out.update({f[:-len(".coaster")]: build() for f, (build, _) in _build.TRACKS.items()})
    return out


def test_generator_reproduces_the_bundled_files():
    fresh_all = _fresh_builds()
    assert set(fresh_all) == set(ALL_NAMES) <= set(bundled_tracks())
    for name, fresh in fresh_all.items():
        bundled = read_track(bundled_tracks()[name])
        assert bundled.n_segments == fresh.n_segments, name
        assert np.abs(bundled.control_points - fresh.control_points).max() < 1e-6, name
        assert np.abs(bundled.roll_deg - fresh.roll_deg).max() < 1e-6, name
        assert [s.behavior for s in bundled.segments] == [s.behavior for s in fresh.segments]
        assert (bundled.name, bundled.style, bundled.closed, bundled.roll_interpolation,
                bundled.up_vector) == (fresh.name, fresh.style, fresh.closed,
                                       fresh.roll_interpolation, fresh.up_vector), name
        assert bundled.initial_train_position == pytest.approx(fresh.initial_train_position,
                                                               abs=1e-6), name


def _documented() -> dict[str, dict[str, str]]:
    text = (Path(_collection.__file__).parent / "COLLECTION.md").read_text()
    return _collection.read_overview(text)


@pytest.mark.parametrize("name", ALL_NAMES)
def test_bundled_track_is_smooth_and_within_1g_lateral_at_the_heartline(name):
    """The default ride (`tcoaster simulate TRACK`: default train, heartline 1.1 m) of every
    bundled track: smooth roll (continuous roll rate), at most 1.0 g lateral at the heartline,
    and the end state and lateral g that COLLECTION.md's overview documents."""
    r = ride(name)
    assert r["track"].roll_interpolation == "smooth"
    assert SimParams().heartline == pytest.approx(1.1)
    s = r["summary"]
    assert _collection.MAX_LATERAL_G == 1.0
    assert s["max_abs_g_lat"] <= _collection.MAX_LATERAL_G
    doc = _documented()[name]
    assert s["end_state"] == doc["end state"]
    assert s["end_state"] == ("completed" if name in NAMES + ("default",) else "stalled")
    assert abs(s["max_abs_g_lat"] - float(doc["max lateral g (heartline)"])) <= 0.015


def test_overview_documents_every_bundled_track():
    assert set(_documented()) == set(ALL_NAMES)
    assert all(row["roll"] == "smooth" for row in _documented().values())


def test_inversions_counts_stretches_of_negative_up_y():
    assert _collection.inversions(np.array([1.0, 0.5, -0.2, -1.0, 0.3, -0.1, 0.9])) == 2
    assert _collection.inversions(np.array([-1.0, 1.0])) == 1
    assert _collection.inversions(np.ones(5)) == 0


def test_bluefire_launch_speed_and_g():
    r = ride("bluefire")
    s, track = r["summary"], r["track"]
    assert track.closed and track.style == "bluefire"
    assert {"station", "boost", "brake"} <= set(track.behaviors_used())
    assert 95.0 <= s["max_speed_mps"] * 3.6 <= 105.0
    assert s["max_g_vert"] <= 4.5
    assert 36.0 <= r["y"].max() <= 40.0  # the 38 m top
    assert _collection.inversions(r["up_y"]) >= 3  # loop, zero-G roll, heartline roll


def test_classic_lift_speed_and_g():
    r = ride("classic")
    s, track = r["summary"], r["track"]
    assert track.closed and {"station", "lift", "brake"} <= set(track.behaviors_used())
    assert abs(r["y"].max() - 34.0) <= 2.0
    assert abs(s["max_speed_mps"] * 3.6 - 89.0) <= 6.0
    assert s["max_g_vert"] <= 5.0
    assert _collection.inversions(r["up_y"]) == 1  # the clothoid loop


def test_nemesis_is_inverted_with_four_inversions():
    r = ride("nemesis")
    assert r["track"].closed and r["track"].style == "inverted"
    assert _collection.inversions(r["up_y"]) == 4


def test_shuttle_launches_forward_and_runs_back_into_its_station():
    r = ride("shuttle")
    track, res = r["track"], r["res"]
    assert not track.closed
    assert "shuttle_station" in track.behaviors_used()
    assert r["summary"]["end_state"] == "completed"  # came to rest in the station
    v = res.trace_rows(0)[:, 2]
    assert v.max() > 10.0 and v.min() < -8.0  # launched out, ran back through the station
