"""The track model's own rules (shared by the parser and the editor)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import straight, vertical_loop
from tcoaster import Behavior, Segment, Track, TrackError

SEG = Segment((0, 1, 0), (1, 1, 0), (2, 1, 0), (3, 1, 0))


@pytest.mark.parametrize("name", ["a\x00b", "\ufeffname", "has # hash", " padded", ""])
def test_names_a_file_cannot_hold_are_refused(name):
    with pytest.raises(TrackError) as err:
        Track(name, (SEG,))
    assert err.value.field == "name"


@pytest.mark.parametrize("draw", ["a#b", "x\x07", "two words", ""])
def test_bad_draw_names_are_refused(draw):
    with pytest.raises(TrackError) as err:
        SEG.replace(draw=draw)
    assert err.value.field == "draw"


@pytest.mark.parametrize("value", [True, "3", float("nan"), -1.0])
def test_behaviour_parameters_must_be_finite_non_negative_numbers(value):
    with pytest.raises(TrackError):
        Behavior("lift", min_speed=value)


def test_behaviour_parameter_sets():
    assert Behavior.from_params("station", [0.5, 2, 1.5]).params == (0.5, 2.0, 1.5)
    np.testing.assert_array_equal(Behavior("boost", force=9000).as_row(), [0, 0, 0, 9000])
    with pytest.raises(TrackError, match="takes 4"):
        Behavior.from_params("shuttle_station", [1, 2, 3])
    with pytest.raises(TrackError, match="takes no"):
        Behavior("track", force=3.0)


def test_chain_and_closure_rules():
    far = Segment((3.1, 1, 0), (4, 1, 0), (5, 1, 0), (6, 1, 0))
    with pytest.raises(TrackError) as err:
        Track("t", (SEG, far))
    assert (err.value.segment, err.value.field) == (1, "start")
    near = far.replace(start=(3 + 5e-7, 1, 0))
    assert Track("t", (SEG, near)).n_segments == 2
    with pytest.raises(TrackError) as err:
        Track("t", (SEG,), closed=True)
    assert err.value.field == "end"


def test_up_vector_rules():
    with pytest.raises(TrackError, match="zero"):
        Track("t", (SEG,), up_vector=(0, 0, 0))
    with pytest.raises(TrackError, match="parallel"):
        Track("t", (SEG,), up_vector=(-2, 0, 0))


def test_continuity_warnings_name_the_key_point():
    loop = vertical_loop()
    assert loop.continuity_warnings() == []
    segs = list(loop.segments)
    s2 = segs[2]
    segs[2] = s2.replace(aux_start=tuple(np.asarray(s2.aux_start) + [0.0, 0.0, 2.0]))
    warnings = Track("kinked", segs, closed=True).continuity_warnings()
    assert [w.key_index for w in warnings] == [2]
    assert warnings[0].angle_deg > 5.0 and "key point 2" in str(warnings[0])


def test_arrays_and_equality():
    tr = straight(12.0)
    assert tr.control_points.shape == (1, 4, 3)
    assert tr == straight(12.0) and tr != straight(13.0)
    assert hash(tr) == hash(straight(12.0))
    assert tr.key_points.tolist() == [[0, 1, 0], [12, 1, 0]]
    assert vertical_loop().key_points.shape == (4, 3)
