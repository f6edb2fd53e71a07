"""The editor tools (tcoaster.track.editor) and ``tcoaster edit`` (tcoaster.cli.edit)."""
from __future__ import annotations

import argparse
import math
import os

import numpy as np
import pytest

from conftest import random_track, straight, vertical_loop
from tcoaster import Behavior, OptionError, Segment, Track, TrackError, build_table
from tcoaster.track import editor
from tcoaster.cli.edit import main_edit, register, split_ops
from tcoaster.track.coaster import format_track, read_track, write_track


def pts(seg: Segment) -> np.ndarray:
    return seg.points()


def two_segments(y: float = 10.0) -> Track:
    """Key point 1 at (10, y, 0) with its in aux 3 m before it and its out aux 4 m after it."""
    s0 = Segment((0, y, 0), (3, y, 0), (7, y, 0), (10, y, 0))
    s1 = Segment((10, y, 0), (14, y, 0), (17, y, 0), (20, y, 0))
    return Track("two", (s0, s1))


def along_z(roll: float = 90.0) -> Track:
    """A straight 20 m along +z at y = 5 whose segment adds ``roll`` degrees."""
    return Track("z", (Segment((0, 5, 0), (0, 5, 5), (0, 5, 15), (0, 5, 20), roll_deg=roll),))


# -- add / remove ---------------------------------------------------------------------------
def test_add_segment_puts_the_new_key_point_at_a_plus_2_5_d():
    out = editor.add_segment(straight(20.0))  # ends at A = (20, 1, 0), aux_end (40/3, 1, 0)
    new = out.segments[-1]
    d = 20.0 / 3.0
    assert new.start == (20.0, 1.0, 0.0)
    assert pts(new) == pytest.approx(np.array([[20, 1, 0], [20 + d, 1, 0],
                                               [20 + 1.5 * d, 1, 0], [20 + 2.5 * d, 1, 0]]))
    assert new.roll_deg == 0.0 and new.behavior == Behavior() and new.support is None
    again = editor.add_segment(out)  # the new end's in handle is d again
    assert again.segments[-1].end[0] == pytest.approx(20 + 5 * d)


def test_add_segment_in_3d_is_straight_and_g1():
    track = random_track(np.random.default_rng(3), 4)
    track = track.replace(segments=track.segments[:-1] + (track.segments[-1].replace(
        end=(30.0, 20.0, 5.0), aux_end=(28.0, 19.0, 6.0)),))
    out = editor.add_segment(track)
    a, d = np.array([30.0, 20.0, 5.0]), np.array([2.0, 1.0, -1.0])
    assert pts(out.segments[-1]) == pytest.approx(np.array([a, a + d, a + 1.5 * d, a + 2.5 * d]))
    assert not [w for w in out.continuity_warnings() if w.key_index == 4]


def test_add_segment_heading_into_the_ground_levels_out_on_it():
    seg = Segment((0, 6, 0), (3, 5, 0), (7, 3, 0), (10, 1, 0))  # A = (10, 1, 0), d = (3, -2, 0)
    out = editor.add_segment(Track("down", (seg,)))
    new = out.segments[-1]
    # A + 2.5 d = (17.5, -4, 0) -> (17.5, 0, 0); first aux pulled back to y = 0: A + d / 2
    assert new.end == pytest.approx((17.5, 0.0, 0.0))
    assert new.aux_start == pytest.approx((11.5, 0.0, 0.0))
    assert new.aux_end == pytest.approx((17.5 - math.sqrt(13.0), 0.0, 0.0))
    assert editor.min_height(new)[0] >= 0.0
    assert out.continuity_warnings() == []
    flat = Track("ground", (Segment((0, 2, 0), (3, 1, 0), (7, 1, 0), (10, 0, 0)),))
    with pytest.raises(TrackError, match="ground level heading down"):
        editor.add_segment(flat)
    under = Track("under", (Segment((0, 2, 0), (3, 1, 0), (7, 1, 0), (10, -1, 0)),))
    with pytest.raises(TrackError, match="ends below ground"):
        editor.add_segment(under)


def test_add_segment_refused_on_a_closed_track():
    with pytest.raises(TrackError, match="closed circuit"):
        editor.add_segment(vertical_loop())


def test_remove_last_and_its_refusals():
    track = editor.add_segment(straight(20.0)).replace(initial_train_position=30.0)
    out = editor.remove_last(track)
    assert out.segments == straight(20.0).segments
    assert out.initial_train_position == pytest.approx(20.0, abs=1e-9)  # clamped
    with pytest.raises(TrackError, match="only segment"):
        editor.remove_last(straight())
    with pytest.raises(TrackError, match="open it first"):
        editor.remove_last(vertical_loop())


# -- close / open ---------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_close_inserts_a_g1_segment_and_matches_the_up_vectors(seed):
    track = random_track(np.random.default_rng(seed), 5)
    track = track.replace(segments=tuple(s.replace(
        start=tuple(np.add(s.start, (0, 40, 0))), aux_start=tuple(np.add(s.aux_start, (0, 40, 0))),
        aux_end=tuple(np.add(s.aux_end, (0, 40, 0))), end=tuple(np.add(s.end, (0, 40, 0))))
        for s in track.segments))
    out = editor.close(track)
    assert out.closed and out.n_segments == 6
    last, first, closing = track.segments[-1], track.segments[0], out.segments[-1]
    e, s = np.array(last.end), np.array(first.start)
    assert pts(closing) == pytest.approx(np.array(
        [e, 2 * e - np.array(last.aux_end), 2 * s - np.array(first.aux_start), s]))
    assert out.continuity_warnings() == []
    table = build_table(out)
    assert abs(table.closing_mismatch_deg()[0]) < 1e-6
    assert table.up[0, table.n_samples[0] - 1] == pytest.approx(table.up[0, 0], abs=1e-8)
    assert out.segments[:-1] == track.segments  # the existing part is unchanged
    assert editor.open_circuit(out) == track


def test_close_when_the_ends_already_meet_only_fixes_the_roll():
    loop = vertical_loop()
    twisted = loop.replace(closed=False, segments=loop.segments[:-1] +
                           (loop.segments[-1].replace(roll_deg=25.0),))
    out = editor.close(twisted)
    assert out.closed and out.n_segments == loop.n_segments
    assert out.segments[-1].roll_deg == pytest.approx(0.0, abs=1e-6)
    assert abs(build_table(out).closing_mismatch_deg()[0]) < 1e-6


def test_close_refusals():
    with pytest.raises(TrackError, match="already a closed circuit"):
        editor.close(vertical_loop())
    dive = Track("dive", (Segment((0, 1, 0), (3, 1, 0), (10, 5, 0), (10, 1, 0)),))
    with pytest.raises(TrackError, match="segment 1 goes below ground") as info:
        editor.close(dive)  # the closing segment leaves (10, 1, 0) towards (10, -3, 0)
    assert info.value.segment == 1


def test_open_circuit():
    loop = vertical_loop()
    out = editor.open_circuit(loop)
    assert not out.closed and out.segments == loop.segments[:-1]
    with pytest.raises(TrackError, match="not a closed circuit"):
        editor.open_circuit(out)


# -- attach ---------------------------------------------------------------------------------
def test_attach_maps_the_prefab_into_the_rolled_end_frame():
    # the track ends at (0, 5, 20) going +z, rolled +90 deg: up = -x, binormal (left) = +y.
    prefab = Track("pre", (Segment((0, 1, 0), (3, 1, 0), (7, 1, 0), (10, 1, 0)),
                           Segment((10, 1, 0), (13, 1, 0), (15, 3, 1), (15, 4, 2))))
    out = editor.attach(along_z(90.0), prefab)
    assert out.n_segments == 3
    # prefab offset (ox, oy, oz) from its start = ox t + oy u - oz b -> (-oy, -oz, ox) + (0, 5, 20)
    assert pts(out.segments[1]) == pytest.approx(np.array(
        [[0, 5, 20], [0, 5, 23], [0, 5, 27], [0, 5, 30]]), abs=1e-9)
    assert pts(out.segments[2]) == pytest.approx(np.array(
        [[0, 5, 30], [0, 5, 33], [-2, 4, 35], [-3, 3, 35]]), abs=1e-9)
    assert out.continuity_warnings() == []
    # the frames of the attached part are the prefab's, rotated: compare the end up vectors
    rot = np.column_stack([[0, 0, 1], [-1, 0, 0], [0, 1, 0]]) @ \
        np.column_stack([[1, 0, 0], [0, 1, 0], [0, 0, -1]]).T
    up_pre = build_table(prefab).up[0]
    t_out = build_table(out)
    assert t_out.up[0, t_out.n_samples[0] - 1] == pytest.approx(
        rot @ up_pre[build_table(prefab).n_samples[0] - 1], abs=1e-5)


def test_attach_keeps_segment_settings_and_drops_the_prefab_header():
    prefab = Track("pre", (Segment((5, 9, 5), (5, 9, 8), (5, 9, 12), (5, 9, 15), roll_deg=45.0,
                                   draw="none", behavior=Behavior("boost", force=900.0),
                                   support=0.25),), style="other",
                   initial_train_position=3.0)
    out = editor.attach(straight(20.0), prefab)  # prefab goes +z, the track ends going +x
    seg = out.segments[1]
    assert (seg.roll_deg, seg.draw, seg.behavior.force, seg.support) == (45.0, "none", 900.0, 0.25)
    assert (out.name, out.style, out.initial_train_position) == ("straight", "default", 0.0)
    assert pts(seg) == pytest.approx(np.array([[20, 1, 0], [23, 1, 0], [27, 1, 0], [30, 1, 0]]),
                                     abs=1e-9)


def test_attach_in_general_position_is_a_rigid_motion_into_the_end_frame():
    track = random_track(np.random.default_rng(4), 4)
    prefab = random_track(np.random.default_rng(9), 3)
    lift = np.array([0.0, 80.0, 0.0])
    track, prefab = (t.replace(segments=tuple(s.replace(
        start=tuple(s.start + lift), aux_start=tuple(s.aux_start + lift),
        aux_end=tuple(s.aux_end + lift), end=tuple(s.end + lift)) for s in t.segments))
        for t in (track, prefab))
    out = editor.attach(track, prefab)
    end, start = editor.end_frame(track), build_table(prefab)
    f_a = np.column_stack([end["tangent"], end["up"], end["binormal"]])
    f_b = np.column_stack([start.tangent[0, 0], start.up[0, 0], start.binormal[0, 0]])
    rot = f_a @ f_b.T
    assert np.linalg.det(rot) == pytest.approx(1.0) and rot @ rot.T == pytest.approx(np.eye(3))
    origin = np.array(prefab.segments[0].start)
    for seg, new in zip(prefab.segments, out.segments[track.n_segments:]):
        assert pts(new) == pytest.approx((pts(seg) - origin) @ rot.T + track.segments[-1].end)
        assert new.roll_deg == seg.roll_deg
    assert out.segments[:track.n_segments] == track.segments
    assert not [w for w in out.continuity_warnings() if w.key_index == track.n_segments]
    table = build_table(out)
    assert table.up[0, table.n_samples[0] - 1] == pytest.approx(
        rot @ start.up[0, start.n_samples[0] - 1], abs=1e-4)


def test_attach_refusals():
    prefab = Track("pre", (Segment((0, 1, 0), (3, 1, 0), (7, 1, 0), (10, 1, 0)),
                           Segment((10, 1, 0), (13, 1, 0), (15, 3, 4), (15, 4, 6))))
    with pytest.raises(TrackError, match="below ground") as info:
        editor.attach(along_z(90.0), prefab)  # oz = 6 maps to y = 5 - 6
    assert info.value.segment == 2
    with pytest.raises(TrackError, match="neither may be closed"):
        editor.attach(vertical_loop(), straight())
    with pytest.raises(TrackError, match="attached spline is a closed"):
        editor.attach(straight(), vertical_loop())
    with pytest.raises(OptionError):
        editor.attach(straight(), "pre.coaster")


# -- roll -----------------------------------------------------------------------------------
def test_roll_set_add_zero_and_indices():
    track = two_segments()
    assert editor.set_roll(track, 1, 30.0).segments[1].roll_deg == 30.0
    assert editor.set_roll(track, -1, 30.0).segments[1].roll_deg == 30.0
    plus = editor.add_roll(editor.add_roll(track, 0, 90.0), 0, -90.0 - 45.0)
    assert plus.segments[0].roll_deg == -45.0
    assert editor.zero_roll(plus, -2).segments[0].roll_deg == 0.0
    for bad in (2, -3, 1.5, True, "1"):
        with pytest.raises(OptionError, match="index"):
            editor.set_roll(track, bad, 10.0)
    with pytest.raises(OptionError, match="finite"):
        editor.set_roll(track, 0, math.nan)


def test_local_roll_keeps_the_absolute_roll_of_the_following_segments():
    track = random_track(np.random.default_rng(7), 5)
    out = editor.local_roll(track, 1, 77.0)
    assert out.segments[1].roll_deg == 77.0
    assert out.segments[2].roll_deg == pytest.approx(
        track.segments[2].roll_deg + track.segments[1].roll_deg - 77.0)
    a, b = build_table(track), build_table(out)
    assert a.n_samples[0] == b.n_samples[0]
    s = a.distance(0)
    before_1 = s < a.seg_start[0, 1] - 1e-9
    after_2 = s > a.seg_start[0, 3] + 1e-9
    assert b.roll[0, :a.n_samples[0]][before_1] == pytest.approx(a.roll[0, before_1], abs=1e-12)
    assert b.roll[0, :a.n_samples[0]][after_2] == pytest.approx(a.roll[0, after_2], abs=1e-9)
    assert b.up[0, :a.n_samples[0]][after_2] == pytest.approx(a.up[0, after_2], abs=1e-9)
    # a plain set_roll turns everything after the segment
    plain = build_table(editor.set_roll(track, 1, 77.0))
    assert abs(plain.roll[0, a.n_samples[0] - 1] - a.roll[0, a.n_samples[0] - 1]) > 0.1
    # the last segment has no follower: local and plain agree
    assert editor.local_roll(track, -1, 5.0) == editor.set_roll(track, -1, 5.0)


def test_snap_sign_and_angle_by_hand():
    rolled = two_segments().replace(segments=(two_segments().segments[0].replace(roll_deg=30.0),
                                              two_segments().segments[1]))
    assert editor.snap_angle_deg(rolled, 0, "up") == pytest.approx(-30.0, abs=1e-9)
    assert editor.snap(rolled, 0, "up").segments[0].roll_deg == pytest.approx(0.0, abs=1e-9)
    assert editor.snap(rolled, 0, "down").segments[0].roll_deg == pytest.approx(180.0, abs=1e-9)
    # a climbing straight (45 deg) rolled 40: straight up projected is its unrolled up
    c = 1 / math.sqrt(2)
    climb = Track("climb", (Segment((0, 1, 0), (3 * c, 1 + 3 * c, 0), (7 * c, 1 + 7 * c, 0),
                                    (10 * c, 1 + 10 * c, 0), roll_deg=40.0),))
    assert editor.snap(climb, 0, "up").segments[0].roll_deg == pytest.approx(0.0, abs=1e-9)
    assert editor.end_frame(editor.snap(climb, 0, "up"))["up"] == pytest.approx(
        [-c, c, 0.0], abs=1e-12)


@pytest.mark.parametrize("direction", ["up", "down"])
def test_snap_points_the_end_up_vector_straight_up_or_down(direction):
    track = random_track(np.random.default_rng(11), 5)
    out = editor.snap(track, 2, direction)
    frame = editor.end_frame(out, 2)
    world = np.array([0.0, 1.0 if direction == "up" else -1.0, 0.0])
    target = world - (world @ frame["tangent"]) * frame["tangent"]
    target /= np.linalg.norm(target)
    angle = math.degrees(math.acos(min(1.0, float(frame["up"] @ target))))
    assert angle < 1e-6
    assert abs(editor.snap_angle_deg(out, 2, direction)) < 1e-6


def test_snap_local_keeps_the_following_frames():
    track = random_track(np.random.default_rng(12), 4)
    out = editor.snap(track, 1, "up", local=True)
    assert abs(editor.snap_angle_deg(out, 1, "up")) < 1e-6
    assert editor.end_frame(out, 2)["up"] == pytest.approx(editor.end_frame(track, 2)["up"],
                                                          abs=1e-9)


def test_snap_refuses_a_vertical_end_tangent():
    up = Track("up", (Segment((0, 1, 0), (0, 4, 0), (0, 8, 0), (0, 11, 0)),), up_vector=(1, 0, 0))
    with pytest.raises(TrackError, match="vertical"):
        editor.snap(up, 0, "up")
    with pytest.raises(OptionError, match="'up' or 'down'"):
        editor.snap(two_segments(), 0, "left")


# -- key points and aux points --------------------------------------------------------------
def test_move_key_moves_its_aux_points_with_it():
    out = editor.move_key(two_segments(), 1, (11.0, 12.0, 1.0))  # offset (1, 2, 1)
    s0, s1 = out.segments
    assert s0.end == s1.start == (11.0, 12.0, 1.0)
    assert s0.aux_end == (8.0, 12.0, 1.0) and s1.aux_start == (15.0, 12.0, 1.0)
    assert (s0.start, s0.aux_start, s1.aux_end, s1.end) == \
        ((0, 10, 0), (3, 10, 0), (17, 10, 0), (20, 10, 0))
    last = editor.move_key(two_segments(), -1, (20.0, 12.0, 0.0))
    assert last.segments[1].aux_end == (17.0, 12.0, 0.0)


def test_move_key_zero_of_a_closed_track_moves_both_ends():
    loop = vertical_loop()
    out = editor.move_key(loop, 0, (0.0, 2.0, 0.0))  # bottom of the loop, offset (0, 1, 0)
    assert out.segments[0].start == out.segments[-1].end == (0.0, 2.0, 0.0)
    assert out.segments[-1].aux_end == pytest.approx(np.add(loop.segments[-1].aux_end, (0, 1, 0)))
    assert out.segments[0].aux_start == pytest.approx(np.add(loop.segments[0].aux_start, (0, 1, 0)))
    with pytest.raises(OptionError, match="out of range"):
        editor.move_key(loop, 4, (0.0, 2.0, 0.0))  # 4 key points on a closed 4-segment loop


def test_move_key_below_ground_is_refused():
    with pytest.raises(TrackError, match="below ground"):
        editor.move_key(two_segments(), 1, (10.0, -0.5, 0.0))
    dip = Track("dip", (Segment((0, 5, 0), (5, 5, 0), (9, 1, 0), (10, 4, 0)),))
    # the key stays above ground, but its aux moves to y = -2.5 and the curve dips under
    with pytest.raises(TrackError, match="segment 0 goes below ground") as info:
        editor.move_key(dip, 1, (10.0, 0.5, 0.0))
    assert info.value.segment == 0


def test_move_aux_keeps_g1_or_c1_by_hand():
    track = two_segments()  # key 1 at (10, 10, 0), in aux 3 m before, out aux 4 m after
    g1 = editor.move_aux(track, 1, "in", (6.0, 13.0, 0.0))  # K - A' = (4, -3, 0), |.| = 5
    assert g1.segments[0].aux_end == (6.0, 13.0, 0.0)
    assert g1.segments[1].aux_start == pytest.approx((13.2, 7.6, 0.0))  # 4 m along (.8, -.6)
    c1 = editor.move_aux(track, 1, "in", (6.0, 13.0, 0.0), c1=True)
    assert c1.segments[1].aux_start == pytest.approx((14.0, 7.0, 0.0))  # 5 m
    out = editor.move_aux(track, 1, "out", (13.0, 14.0, 0.0))  # K - A' = (-3, -4, 0)
    assert out.segments[0].aux_end == pytest.approx((8.2, 7.6, 0.0))  # 3 m along (-.6, -.8)
    for t in (g1, c1, out):
        assert t.continuity_warnings() == []
    first = editor.move_aux(track, 0, "out", (2.0, 11.0, 0.0))  # nothing to balance
    assert first.segments[0].aux_start == (2.0, 11.0, 0.0)


def test_move_aux_on_a_closed_track_and_refusals():
    loop = vertical_loop()
    out = editor.move_aux(loop, 0, "in", (-3.0, 1.0, 0.0), c1=True)
    assert out.segments[0].aux_start == pytest.approx((3.0, 1.0, 0.0))
    assert out.continuity_warnings() == []
    with pytest.raises(OptionError, match="no 'in' aux point"):
        editor.move_aux(two_segments(), 0, "in", (1, 1, 1))
    with pytest.raises(OptionError, match="no 'out' aux point"):
        editor.move_aux(two_segments(), 2, "out", (1, 1, 1))
    with pytest.raises(OptionError, match="cannot sit on its key point"):
        editor.move_aux(two_segments(), 1, "in", (10, 10, 0))
    with pytest.raises(OptionError, match="'in' or 'out'"):
        editor.move_aux(two_segments(), 1, "both", (1, 1, 1))
    with pytest.raises(OptionError, match="3 coordinates"):
        editor.move_aux(two_segments(), 1, "in", (1, 1))


def test_equal_length_uses_the_mean_distance():
    out = editor.equal_length(two_segments(), 1)  # 3 m and 4 m
    assert out.segments[0].aux_end == pytest.approx((6.5, 10.0, 0.0))
    assert out.segments[1].aux_start == pytest.approx((13.5, 10.0, 0.0))
    with pytest.raises(OptionError, match="only one aux point"):
        editor.equal_length(two_segments(), 0)


def test_min_height_is_the_exact_minimum_of_the_curve():
    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    for _ in range(20):
        p = rng.normal(size=(4, 3)) * 5
        seg = Segment(*map(tuple, p))
        curve = ((1 - t) ** 3 * p[0] + 3 * (1 - t) ** 2 * t * p[1] + 3 * (1 - t) * t ** 2 * p[2]
                 + t ** 3 * p[3])
        low, at = editor.min_height(seg)
        assert low <= curve[:, 1].min() + 1e-12
        assert low == pytest.approx(curve[:, 1].min(), abs=1e-6)
        assert 0.0 <= at <= 1.0


# -- segment options and settings ----------------------------------------------------------
def test_support_behavior_style_name():
    track = two_segments()
    assert editor.set_support(track, 0, 0.5).segments[0].support == 0.5
    assert editor.set_support(editor.set_support(track, 0, 0.5), 0, None).segments[0].support \
        is None
    with pytest.raises(OptionError, match=r"\[0, 1\]"):
        editor.set_support(track, 0, 1.5)
    brake = editor.set_behavior(track, -1, "brake", (0.5, 3.0)).segments[1].behavior
    assert brake == Behavior("brake", friction=0.5, max_speed=3.0)
    with pytest.raises(TrackError, match="takes 2 parameters"):
        editor.set_behavior(track, 0, "brake", (0.5,))
    with pytest.raises(TrackError, match="unknown behaviour"):
        editor.set_behavior(track, 0, "brakes")
    assert editor.set_draw(track, 0, "none").segments[0].draw == "none"
    assert editor.set_style(track, "bluefire").style == "bluefire"
    assert editor.set_name(track, "Blue Fire").name == "Blue Fire"
    with pytest.raises(TrackError):
        editor.set_name(track, "bad # name")


def test_train_position_is_clamped_into_the_track():
    track = straight(20.0)
    assert editor.set_train_position(track, 7.5).initial_train_position == 7.5
    assert editor.set_train_position(track, -5.0).initial_train_position == 0.0
    assert editor.set_train_position(track, 1e9).initial_train_position == pytest.approx(20.0)
    with pytest.raises(OptionError):
        editor.set_train_position(track, math.inf)


def test_tools_do_not_change_their_input():
    track = two_segments()
    text = format_track(track)
    editor.move_key(track, 1, (11, 11, 1))
    editor.snap(editor.close(track), 0, "up")
    assert format_track(track) == text


# -- command line ---------------------------------------------------------------------------
def run(capsys, *argv):
    code = main_edit(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture()
def two_file(tmp_path):
    path = tmp_path / "two.coaster"
    write_track(two_segments(), path)
    return path


def test_docs_list_every_operation():
    from pathlib import Path

    from tcoaster.cli.edit import OPS, PARSERS
    assert list(PARSERS) == list(OPS)  # every documented operation has its parser, in order
    text = (Path(__file__).resolve().parents[1] / "docs" / "edit.md").read_text()
    headings = "\n".join(line for line in text.splitlines() if line.startswith("### "))
    for name, synopsis in OPS.items():
        row = " ".join((name, synopsis)).strip().replace("|", "\\|")
        assert f"| `{row}` |" in text, row
        assert f"`{name}" in headings, name


def test_split_ops():
    assert split_ops(["roll", "2", "30,", "snap", "2", "up"]) == [["roll", "2", "30"],
                                                                  ["snap", "2", "up"]]
    assert split_ops(["a", ",", "b", ",c", "d,"]) == [["a"], ["b"], ["c", "d"]]
    with pytest.raises(OptionError, match="empty operation"):
        split_ops(["a", ",", ","])


def test_cli_chained_edits_equal_sequential_ones(capsys, tmp_path, two_file):
    prefab = tmp_path / "pre.coaster"
    write_track(along_z(0.0), prefab)
    chain = ["move-aux", "1", "in", "6", "13", "0", "--c1", ",", "roll", "-1", "-90,",
             "local-roll", "0", "30", ",", "snap", "-1", "up", ",", "add-segment", ",",
             "attach", str(prefab), ",", "support", "0", "0.25", ",", "behavior", "1", "brake",
             "0.5", "3", ",", "train-position", "12", ",", "style", "bluefire", ",", "name",
             "Two", "Parts"]
    code, out, err = run(capsys, str(two_file), *chain, "-o", str(tmp_path / "chain.coaster"))
    assert code == 0 and err == ""
    assert out.count("\n") == 1 and "11 operations applied" in out and "chain.coaster" in out
    src = str(two_file)
    for n, group in enumerate(split_ops(chain)):  # -o onto the input is refused: a new file
        step = tmp_path / f"step{n}.coaster"
        assert run(capsys, src, *group, "-o", str(step))[0] == 0
        src = str(step)
    assert (tmp_path / "chain.coaster").read_bytes() == step.read_bytes()
    api = editor.move_aux(two_segments(), 1, "in", (6, 13, 0), c1=True)
    api = editor.snap(editor.local_roll(editor.set_roll(api, -1, -90), 0, 30), -1, "up")
    api = editor.attach(editor.add_segment(api), read_track(prefab))
    api = editor.set_behavior(editor.set_support(api, 0, 0.25), 1, "brake", (0.5, 3))
    api = editor.set_name(editor.set_style(editor.set_train_position(api, 12), "bluefire"),
                          "Two Parts")
    assert read_track(step) == api


@pytest.mark.parametrize("ops", [
    ["roll", "5", "30"],                                   # segment out of range
    ["roll", "1", "30", ",", "move-key", "1", "10", "-1", "0"],  # second op below ground
    ["snap", "0", "sideways"],
    ["roll", "1"],
    ["roll", "x", "30"],
    ["roll", "1", "nan"],
    ["frobnicate"],
    ["close", ",", "add-segment"],                          # closed: add refused
    ["attach", "missing.coaster"],
    [],
])
def test_cli_errors_leave_the_file_untouched(capsys, two_file, ops):
    before = two_file.read_bytes()
    stamp = os.stat(two_file).st_mtime_ns
    code, out, err = run(capsys, str(two_file), *ops, "--in-place")
    assert code == 2 and out == ""
    assert err.startswith("tcoaster: error: ") and err.count("\n") == 1
    assert two_file.read_bytes() == before and os.stat(two_file).st_mtime_ns == stamp
    assert sorted(p.name for p in two_file.parent.iterdir()) == ["two.coaster"]


def test_cli_in_place_options_anywhere_and_negative_numbers(capsys, two_file):
    code, out, _ = run(capsys, "--in-place", str(two_file), "roll-add", "-2", "-45")
    assert code == 0 and str(two_file) in out
    assert read_track(two_file).segments[0].roll_deg == -45.0
    code, _, _ = run(capsys, str(two_file), "roll-zero", "-2", "--in-place")
    assert code == 0 and read_track(two_file).segments[0].roll_deg == 0.0


def test_cli_output_option_rules(capsys, tmp_path, two_file):
    for argv in ([str(two_file), "close"],
                 [str(two_file), "close", "--in-place", "-o", str(tmp_path / "x.coaster")],
                 ["straight", "close", "--in-place"]):
        code, _, err = run(capsys, *argv)
        assert code == 2 and err.count("\n") == 1
    assert not (tmp_path / "x.coaster").exists()
    code, _, _ = run(capsys, "straight", "close", "-o", str(tmp_path / "x.coaster"))
    assert code == 0 and read_track(tmp_path / "x.coaster").closed


def test_register_adds_the_edit_subcommand(tmp_path, two_file):
    parser = argparse.ArgumentParser(prog="tcoaster")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["edit", str(two_file), "roll", "-1", "-30", "-o",
                              str(tmp_path / "o.coaster")])
    assert args.func(args) == 0
    assert read_track(tmp_path / "o.coaster").segments[1].roll_deg == -30.0
