"""Track validation: one hand-made bad track per finding kind, bundled tracks clean, CLI."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import arc_segments, cli, helix, straight, vertical_loop
from tcoaster import Segment, Track
from tcoaster.errors import OptionError
from tcoaster.geometry import build_table
from tcoaster.track.coaster import read_track, write_track
from tcoaster.resources import bundled_tracks
from tcoaster.track.validate import (DEFAULT_MAX_CURVATURE, KINDS, Finding, close_pairs,
                                     format_findings, validate)


def kinds(findings) -> list[str]:
    return [f.kind for f in findings]


@pytest.mark.parametrize("name", sorted(bundled_tracks()))
def test_every_bundled_track_is_clean(name):
    track = read_track(bundled_tracks()[name])
    assert validate(track) == [], format_findings(validate(track), name)


def test_clean_builders():
    assert validate(straight()) == []
    assert validate(vertical_loop()) == []  # R 10 m: neighbours along the loop are ignored
    assert validate(helix(8.0, 6.0, 2.0)) == []  # turns 6 m apart


def test_self_intersection_of_a_tight_helix():
    track = helix(8.0, 1.0, 2.0)  # the second turn runs 1 m above the first
    found = [f for f in validate(track) if f.kind == "self_intersection"]
    assert len(found) == 1  # one finding for the whole stretch
    f = found[0]
    assert f.value == pytest.approx(1.0, abs=0.01)
    assert 0 <= f.segment < track.n_segments and "within" in f.message
    assert validate(track, clearance=0.9) == []  # below the rise: clean
    assert kinds(validate(helix(8.0, 1.4, 2.0))) == ["self_intersection"]


def test_crossing_at_different_heights():
    """The track turns round and crosses its first straight 1 m above it."""
    segs = (Segment((0, 2, 0), (5, 2, 0), (15, 2, 0), (20, 2, 0)),
            Segment((20, 2, 0), (40, 2, 0), (10, 3, 30), (10, 3, 20)),
            Segment((10, 3, 20), (10, 3, 10), (10, 3, -10), (10, 3, -20)))
    track = Track("crossing", segs)
    found = validate(track, max_curvature=1.0)  # the turn is tight (radius 1.25 m)
    assert kinds(found) == ["self_intersection"], format_findings(found)
    f = found[0]
    assert f.value == pytest.approx(1.0, abs=0.01)
    assert f.segment == 0 and f.s_m == pytest.approx(10.0, abs=0.05)
    assert "segment 2" in f.message
    assert validate(track, clearance=0.99, max_curvature=1.0) == []


def test_spatial_hash_matches_brute_force():
    rng = np.random.default_rng(7)
    pts = rng.uniform(0.0, 12.0, size=(600, 3))
    s = np.cumsum(rng.uniform(0.05, 0.3, size=600))
    i, j, d = close_pairs(pts, s, 1.5, 2.0)
    full = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    gap = np.abs(s[:, None] - s[None])
    want = {(a, b) for a, b in zip(*np.nonzero((full < 1.5) & (gap > 2.0))) if a < b}
    assert set(zip(i.tolist(), j.tolist())) == want
    np.testing.assert_allclose(d, full[i, j])


def test_curvature_limit():
    track = Track("tight", arc_segments((0.0, 5.0, 0.0), 2.0, -math.pi / 2, 0.0, 1))
    found = validate(track)
    assert kinds(found) == ["curvature"]
    assert found[0].value == pytest.approx(0.5, rel=0.02)  # radius 2 m
    assert validate(track, max_curvature=0.6) == []
    assert DEFAULT_MAX_CURVATURE == pytest.approx(1 / 3)


def test_g1_break():
    segs = (Segment((0, 2, 0), (3, 2, 0), (7, 2, 0), (10, 2, 0)),
            Segment((10, 2, 0), (10 + 3 * math.cos(0.2), 2, 3 * math.sin(0.2)),
                    (10 + 7 * math.cos(0.2), 2, 7 * math.sin(0.2)),
                    (10 + 10 * math.cos(0.2), 2, 10 * math.sin(0.2))))
    found = validate(Track("kink", segs))
    assert kinds(found) == ["g1_break"]
    f = found[0]
    assert f.segment == 1 and f.value == pytest.approx(math.degrees(0.2), abs=1e-6)
    assert f.s_m == pytest.approx(10.0, abs=1e-6) and f.position == (10.0, 2.0, 0.0)
    assert validate(Track("kink", segs), g1_tolerance_deg=12.0) == []


def test_below_ground():
    seg = Segment((0, 1, 0), (5, -1, 0), (15, -1, 0), (20, 1, 0))
    found = validate(Track("dip", (seg,)))
    assert kinds(found) == ["below_ground"]
    f = found[0]
    assert f.value == pytest.approx(-0.5) and f.position[1] == pytest.approx(-0.5)
    half = build_table(Track("dip", (seg,)), 0.05).length[0] / 2  # symmetric: lowest halfway
    assert f.s_m == pytest.approx(half, abs=1e-3) and f.position[0] == pytest.approx(10.0)


def test_closing_mismatch():
    loop = vertical_loop()
    segs = list(loop.segments)
    segs[2] = segs[2].replace(roll_deg=5.0)
    found = validate(loop.replace(segments=tuple(segs)))
    assert kinds(found) == ["closing_mismatch"]
    assert abs(found[0].value) == pytest.approx(5.0, abs=1e-3)
    assert found[0].segment == 3
    assert validate(loop.replace(segments=tuple(segs)), max_closing_mismatch_deg=6.0) == []


def test_short_segment():
    segs = (Segment((0, 2, 0), (3, 2, 0), (7, 2, 0), (10, 2, 0)),
            Segment((10, 2, 0), (10.01, 2, 0), (10.04, 2, 0), (10.05, 2, 0)),
            Segment((10.05, 2, 0), (13, 2, 0), (17, 2, 0), (20, 2, 0)))
    found = validate(Track("short", segs))
    assert kinds(found) == ["short_segment"]
    assert found[0].segment == 1 and found[0].value == pytest.approx(0.05, abs=1e-6)
    assert validate(Track("short", segs), min_segment_length=0.01) == []


def test_findings_are_ordered_and_serialisable():
    seg0 = Segment((0, 1, 0), (5, -1, 0), (15, -1, 0), (20, 1, 0))
    seg1 = Segment((20, 1, 0), (23, 1, 3), (27, 1, 3), (30, 1, 3))  # kinked
    found = validate(Track("two", (seg0, seg1)))
    assert kinds(found) == ["below_ground", "g1_break"]
    assert [f.s_m for f in found] == sorted(f.s_m for f in found)
    d = found[0].as_dict()
    assert set(d) == {"kind", "segment", "s_m", "position", "message", "value"}
    json.dumps(d)
    assert set(KINDS) >= set(kinds(found))
    assert "2 findings" in format_findings(found, "two")
    assert isinstance(found[0], Finding)


@pytest.mark.parametrize("kwargs", [{"clearance": -1.0}, {"max_curvature": 0.0},
                                    {"min_segment_length": math.nan}, {"clearance": True}])
def test_bad_thresholds(kwargs):
    with pytest.raises(OptionError):
        validate(straight(), **kwargs)


def test_cli_validate(tmp_path, capsys):
    assert cli(["validate", "default"]) == 0
    assert capsys.readouterr().out.strip().endswith("clean")
    assert cli(["validate", "loop", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"findings": [], "clean": True}
    bad = tmp_path / "dip.coaster"
    write_track(Track("dip", (Segment((0, 1, 0), (5, -1, 0), (15, -1, 0), (20, 1, 0)),)), bad)
    assert cli(["validate", bad, "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["clean"] is False and [f["kind"] for f in out["findings"]] == ["below_ground"]
    assert cli(["validate", bad]) == 1
    assert "below_ground" in capsys.readouterr().out
    assert cli(["validate", "loop", "--max-curvature", "0.05"]) == 1
    assert cli(["validate", "loop", "--clearance", "-1"]) == 2


def test_a_track_running_along_itself_for_kilometres_is_one_finding_in_bounded_work():
    # out 3 km along x and back on the same line: every sample has partners on the way back
    seg = Segment((0.0, 2.0, 0.0), (4000.0, 2.0, 0.0), (4000.0, 2.0, 0.0), (10.0, 2.0, 0.0))
    track = Track("there and back", (seg,))
    findings = validate(track)
    hits = [f for f in findings if f.kind == "self_intersection"]
    assert len(hits) == 1
    assert hits[0].value < 0.2  # the two passes lie on one line
