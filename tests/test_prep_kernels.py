"""The physics tables made by Taichi kernels (``prepare(backend="kernel")``: kernels/prep.py,
kernels/chord.py) against the NumPy reference (``backend="numpy"``), and the chord solve
against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import arc_segments, random_track, straight, vertical_loop

from tcoaster import Track
from tcoaster.geometry.table import build_table
from tcoaster.physics.prep import chord_back_offsets, hermite_position, prepare
from tcoaster.resources import resolve_track
from tcoaster.track.coaster import read_track

INTEGER_KEYS = ("samp_seg", "seg_beh", "n_seg")


def _compare(table, lengths):
    a = prepare(table, lengths, backend="numpy")
    b = prepare(table, lengths)
    assert a.keys() == b.keys()
    for key in a:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.shape == y.shape, key
        if key in INTEGER_KEYS or key in ("tk", "seg_start", "seg_par", "run_end"):
            assert np.array_equal(x, y), key
            continue
        assert np.array_equal(np.isfinite(x), np.isfinite(y)), key
        fin = np.isfinite(x)
        scale = max(1.0, float(np.abs(x[fin]).max()))
        # rounding only: sums over a box and fused multiply-adds may round differently; the
        # chord solve stops within 1e-12 of a car length
        tol = 5e-12 if key == "back" else 1e-13 * scale
        assert np.abs(x[fin] - y[fin]).max() <= tol, key
    return a, b


@pytest.mark.parametrize("names", [("default", "shuttle", "straight"), ("classic", "loop")])
def test_kernel_tables_match_the_numpy_reference_on_bundled_tracks(names):
    tracks = [read_track(resolve_track(n)) for n in names]
    _compare(build_table(tracks, ds=0.1), np.array([1.5, 2.0, 3.1]))


def test_kernel_tables_match_on_short_random_and_linear_roll_tracks():
    rng = np.random.default_rng(5)
    tracks = [random_track(rng, 3), random_track(rng, 5, closed=True), straight(0.08),
              straight(0.16), vertical_loop(8.0)]
    assert tracks[2].roll_interpolation == "linear"
    table = build_table(tracks, ds=0.05)
    assert int(table.n_samples.min()) <= 3  # the two- and three-sample gradient branches
    _compare(table, np.array([0.5, 2.0]))


def test_chord_on_a_circle_and_a_straight_is_the_closed_form():
    radius = 12.0
    circle = Track("c", arc_segments((0.0, 1.0 + radius, 0.0), radius, -math.pi / 2,
                                     1.5 * math.pi, 32), closed=True)
    table = build_table([circle, straight(40.0)], ds=0.05)
    for length in (1.0, 2.5, 6.0):
        back = prepare(table, np.array([length]))["back"]
        n0, n1 = int(table.n_samples[0]), int(table.n_samples[1])
        arc = 2.0 * radius * math.asin(length / (2.0 * radius))
        # the Bézier circle is round to ~1e-6 R: the arc follows to ~1e-5 m
        assert np.abs(back[0, 0, :n0] - arc).max() < 2e-5
        assert (back[1, 0, :n1] == length).all()  # exactly: the chord is the arc


def test_chord_finds_the_first_point_on_a_hairpin():
    """A U-turn of radius 0.6 m under a 2 m car: behind a front point just past the turn
    the chord grows, falls across the hairpin and grows again; the car's back is the
    *first* point at 2 m behind."""
    from tcoaster import Segment

    r = 0.6
    k = 4.0 * (math.sqrt(2.0) - 1.0) / 3.0
    a = (Segment((0.0, 1.0, 0.0), (3.0, 1.0, 0.0), (7.0, 1.0, 0.0), (10.0, 1.0, 0.0)),)
    turn = (Segment((10.0, 1.0, 0.0), (10.0 + k * r, 1.0, 0.0), (10.0 + r, 1.0, r - k * r),
                    (10.0 + r, 1.0, r)),
            Segment((10.0 + r, 1.0, r), (10.0 + r, 1.0, r + k * r), (10.0 + k * r, 1.0, 2 * r),
                    (10.0, 1.0, 2 * r)),
            Segment((10.0, 1.0, 2 * r), (7.0, 1.0, 2 * r), (3.0, 1.0, 2 * r),
                    (0.0, 1.0, 2 * r)))
    track = Track("hairpin", a + turn)
    table = build_table(track, ds=0.02)
    n = int(table.n_samples[0])
    prep = prepare(table, np.array([2.0]))
    geo = prep["geo"][0, :n]
    ds, length = float(table.ds[0]), float(table.length[0])
    got = prep["back"][0, 0, :n]
    ref = chord_back_offsets(geo, ds, length, False, n, 2.0)
    assert np.abs(got - ref).max() < 5e-12
    s_f = np.arange(n) * ds
    s_f[-1] = length
    p_f = hermite_position(geo, ds, length, False, s_f)
    for i in range(0, n, 7):
        xs = np.linspace(0.0, got[i], 400)
        d = np.linalg.norm(hermite_position(geo, ds, length, False, s_f[i] - xs) - p_f[i],
                           axis=-1)
        assert abs(d[-1] - 2.0) < 1e-9  # at the answer the chord is the car length
        assert (d[:-1] < 2.0 + 1e-9).all()  # and nowhere before it
    assert got.max() > 2.5  # somewhere the back is across the hairpin, far along the arc


def test_kernel_tables_are_deterministic():
    table = build_table([read_track(resolve_track("default"))] * 3, ds=0.1)
    a = prepare(table, np.array([2.0]))
    b = prepare(build_table([read_track(resolve_track("default"))] * 3, ds=0.1),
                np.array([2.0]))
    for key in a:
        assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key
    # every track of a batch is the same as alone
    c = prepare(build_table(read_track(resolve_track("default")), ds=0.1), np.array([2.0]))
    assert np.array_equal(a["back"][2], c["back"][0])
    assert np.array_equal(a["sc_rows"].reshape(3, -1, a["sc_rows"].shape[1])[1],
                          c["sc_rows"])


def test_chain_kernel_matches_the_numpy_chain():
    from tcoaster.physics.prep import train_back_table, train_back_table_kernel

    tracks = [read_track(resolve_track(n)) for n in ("default", "shuttle", "loop")]
    tracks.append(vertical_loop(8.0))
    prep = prepare(build_table(tracks, ds=0.1), np.array([1.5, 2.0, 3.1]))
    car = np.zeros((6, 4))
    car[:, 0] = [0, 1, 2, 1, 0, 2]
    car[:, 1] = [0.3, 0.5, 0.2, 0.4, 0.1, 0.0]
    a, b = train_back_table(prep, car, 6), train_back_table_kernel(prep, car, 6)
    assert a.shape == b.shape == (4, prep["sc"].shape[1], 6)
    assert np.abs(a - b).max() <= 1e-12
    assert a[:, 1:, 0].max() > 1.4  # the first car's chord is a real length, not padding
    assert np.array_equal(a == 0.0, b == 0.0)  # padding stays zero in both
