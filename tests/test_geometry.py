"""Arc-length tables and frames: kernels against closed forms and the NumPy oracle."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import QUARTER_K, arc_segments, helix, random_track, straight, vertical_loop
from tcoaster import BEHAVIORS, Behavior, OptionError, Segment, Track, build_table
from tcoaster.geometry.reference import build_table_numpy
from tcoaster.kernels import arclength, frames


def polyline_length(ctrl: np.ndarray, n: int) -> float:
    """Length of the chord polyline through n+1 points at uniform t (independent reference)."""
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    u = 1.0 - t
    p = u**3 * ctrl[0] + 3 * u * u * t * ctrl[1] + 3 * u * t * t * ctrl[2] + t**3 * ctrl[3]
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def reference_length(ctrl: np.ndarray) -> float:
    """High-resolution arc length: polylines with 2^20 and 2^21 chords, Richardson-extrapolated."""
    a, b = polyline_length(ctrl, 2**20), polyline_length(ctrl, 2**21)
    return (4.0 * b - a) / 3.0


@pytest.mark.parametrize("aux", [(1 / 3, 2 / 3), (0.05, 0.1), (0.6, 0.95)])
def test_straight_line_length_and_frame(aux):
    tab = build_table(straight(20.0, aux=aux), ds=0.05)
    assert tab.length[0] == pytest.approx(20.0, rel=1e-12)
    n = tab.n_samples[0]
    assert n == 401 and tab.ds[0] == pytest.approx(0.05, rel=1e-12)
    s = tab.distance(0)
    np.testing.assert_allclose(tab.position[0, :n, 0], s, atol=1e-9)
    np.testing.assert_allclose(tab.tangent[0, :n], np.tile([1.0, 0, 0], (n, 1)), atol=1e-12)
    np.testing.assert_allclose(tab.up[0, :n], np.tile([0.0, 1, 0], (n, 1)), atol=1e-12)
    # binormal = up x tangent points to the rider's left: -z when moving +x with y up
    np.testing.assert_allclose(tab.binormal[0, :n], np.tile([0.0, 0, -1], (n, 1)), atol=1e-12)
    assert np.abs(tab.curvature[0, :n]).max() < 1e-9


@pytest.mark.parametrize("ctrl", [
    np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [30, 0, 0]]),
    np.array([[1.0, 2, 3], [1.5, 2.2, 3], [9, 6, 3.5], [10, 7, 4]]),
    np.array([[10.0, 0, 0], [10, QUARTER_K * 10, 0], [QUARTER_K * 10, 10, 0], [0, 10, 0]]),
    np.array([[0.0, 0, 0], [0, 0, 55 * QUARTER_K], [55 - 55 * QUARTER_K, 0, 55], [55, 0, 55]]),
])
def test_segment_length_matches_high_resolution_reference(ctrl):
    arc = np.zeros((1, 33))
    arclength.kernel_arc_table(np.ascontiguousarray(ctrl[None]), 1, 32, arc)
    ref = reference_length(ctrl)
    assert abs(arc[0, -1] - ref) / ref <= 1e-9


def test_inverse_map_hits_requested_arc_length():
    ctrl = np.array([[1.0, 2, 3], [1.5, 2.2, 3], [9, 6, 3.5], [10, 7, 4]])
    tr = Track("one", (Segment(*ctrl),))
    tab = build_table(tr, ds=0.25)
    n = tab.n_samples[0]
    for i in range(0, n, 7):
        t = tab.t[0, i]
        sub = np.array([ctrl[0], ctrl[0] + t * (ctrl[1] - ctrl[0]),
                        ctrl[0] + 2 * t * (ctrl[1] - ctrl[0]) + t * t * (ctrl[2] - 2 * ctrl[1] + ctrl[0]),
                        tab.position[0, i]])  # de Casteljau left half of the curve at t
        if i:
            assert reference_length(sub) == pytest.approx(tab.distance(0)[i], rel=1e-9)


def test_vertical_loop_up_turns_toward_centre():
    radius = 10.0
    tab = build_table(vertical_loop(radius), ds=0.02)
    n = tab.n_samples[0]
    centre = np.array([0.0, 11.0, 0.0])
    to_centre = centre - tab.position[0, :n]
    to_centre /= np.linalg.norm(to_centre, axis=1, keepdims=True)
    cos = np.sum(tab.up[0, :n] * to_centre, axis=1)
    assert cos.min() > 1.0 - 1e-6  # thesis Fig 4.5a: the rider's head points to the centre
    top = np.argmax(tab.position[0, :n, 1])
    np.testing.assert_allclose(tab.up[0, top], [0.0, -1.0, 0.0], atol=2e-3)
    assert abs(tab.closing_mismatch_deg()[0]) < 1e-6
    kappa = tab.curvature_norm()[0, :n]
    assert kappa.mean() == pytest.approx(1.0 / radius, rel=2e-3)
    # curvature vector points to the centre
    assert np.sum(tab.curvature[0, :n] * to_centre, axis=1).min() > 0


@pytest.mark.parametrize("rise", [15.0, -15.0, 40.0])
def test_helix_rmf_twist_matches_closed_form(rise):
    radius = 12.0
    tab = build_table(helix(radius, rise, turns=1.0, per_turn=48), ds=0.01)
    n = tab.n_samples[0]
    c = rise / (2 * math.pi)
    # (R sin th, c th, R cos th) is a right-handed helix about +y (z x x = y): its torsion is
    # tau = c / (R^2 + c^2); writing the RMF up vector as cos(a) N + sin(a) B in the Frenet
    # frame, U' || T gives a' = -tau, and the Frenet frame is periodic, so after one turn the up
    # vector has turned by -tau * L about the tangent (right-hand rule).
    length = 2 * math.pi * math.hypot(radius, c)
    tau = c / (radius**2 + c**2)
    expected = -tau * length
    u0, u1, t0 = tab.up[0, 0], tab.up[0, n - 1], tab.tangent[0, 0]
    np.testing.assert_allclose(tab.tangent[0, n - 1], t0, atol=1e-6)
    got = math.atan2(float(np.cross(u0, u1) @ t0), float(u0 @ u1))
    assert got == pytest.approx(expected, abs=2e-4)


@pytest.mark.parametrize("track, final", [
    (random_track(np.random.default_rng(7), 6), 1.0),
    (helix(12.0, 15.0, turns=1.0, per_turn=48), 0.15),
])
def test_projection_and_rmf_converge_as_ds_shrinks(track, final):
    errors = []
    for ds in (0.4, 0.1, 0.025):
        a = build_table(track, ds=ds, frame_method="rmf")
        b = build_table(track, ds=ds, frame_method="thesis")
        n = a.n_samples[0]
        cos = np.clip(np.sum(a.up[0, :n] * b.up[0, :n], axis=1), -1, 1)
        errors.append(float(np.degrees(np.arccos(cos)).max()))
    # the projection method is first order in ds: 4x finer spacing, ~4x smaller difference
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0
    assert errors[2] < final


def test_roll_sign_and_arc_length_interpolation():
    # aux points bunched at the start: t is far from uniform in arc length
    tr = straight(20.0, aux=(0.05, 0.1), roll_deg=90.0)
    tab = build_table(tr, ds=0.05)
    n = tab.n_samples[0]
    # positive roll turns up to the rider's right (+z when moving +x): clockwise from behind
    np.testing.assert_allclose(tab.up[0, n - 1], [0.0, 0.0, 1.0], atol=1e-12)
    mid = (n - 1) // 2
    assert tab.distance(0)[mid] == pytest.approx(10.0)
    assert math.degrees(tab.roll[0, mid]) == pytest.approx(45.0, abs=1e-9)
    np.testing.assert_allclose(tab.up[0, mid], [0.0, math.sqrt(0.5), math.sqrt(0.5)], atol=1e-12)


def test_roll_accumulates_over_segments():
    segs = [Segment((10.0 * i, 1, 0), (10.0 * i + 3, 1, 0), (10.0 * i + 7, 1, 0),
                    (10.0 * i + 10, 1, 0), roll_deg=r) for i, r in enumerate((30.0, 60.0, -45.0))]
    tab = build_table(Track("rolls", segs), ds=0.1)
    s = tab.distance(0)
    for dist, expected in ((10.0, 30.0), (20.0, 90.0), (25.0, 67.5), (30.0, 45.0)):
        i = int(np.argmin(np.abs(s - dist)))
        assert math.degrees(tab.roll[0, i]) == pytest.approx(expected, abs=1e-9)
    np.testing.assert_array_equal(tab.segment[0, [0, 99, 100, 299, 300]], [0, 0, 1, 2, 2])
    assert tab.seg_start[0, :4].tolist() == pytest.approx([0.0, 10.0, 20.0, 30.0])


def test_closing_mismatch_reports_roll_error():
    tr = vertical_loop()
    segs = list(tr.segments)
    segs[1] = segs[1].replace(roll_deg=20.0)
    tab = build_table(tr.replace(segments=tuple(segs)), ds=0.05)
    # the end up vector is rolled +20 deg; turning it back to the start needs -20 deg
    assert tab.closing_mismatch_deg()[0] == pytest.approx(-20.0, abs=1e-6)
    assert math.isnan(build_table(straight(), ds=0.1).closing_mismatch_deg()[0])


def test_up_vector_is_projected_onto_the_normal_plane():
    tr = straight(10.0).replace(up_vector=(0.3, 2.0, 0.0))
    tab = build_table(tr, ds=0.1)
    np.testing.assert_allclose(tab.up[0, 0], [0.0, 1.0, 0.0], atol=1e-12)


def test_batch_of_variants_equals_single_builds_bit_for_bit():
    rng = np.random.default_rng(3)
    trs = [random_track(rng, n) for n in (2, 7, 4)] + [vertical_loop(8.0)]
    batch = build_table(trs, ds=0.1)
    assert batch.position.shape[:2] == (4, int(batch.n_samples.max()))
    for k, tr in enumerate(trs):
        one = build_table(tr, ds=0.1)
        n = one.n_samples[0]
        assert batch.n_samples[k] == n
        for name in ("position", "tangent", "up", "binormal", "curvature", "roll", "t",
                     "segment", "behavior"):
            np.testing.assert_array_equal(getattr(batch, name)[k, :n], getattr(one, name)[0])
        assert not batch.position[k, n:].any()


def test_results_are_deterministic():
    tr = random_track(np.random.default_rng(11), 5)
    a, b = build_table(tr, ds=0.05), build_table(tr, ds=0.05)
    for name in ("position", "up", "curvature", "t"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes()


def test_no_recompilation_for_new_sizes_or_methods():
    build_table(straight(5.0), ds=0.5)
    kernels = [arclength.kernel_arc_table, frames.kernel_table]
    counts = [len(k._primal.compiled_kernels) for k in kernels]
    assert counts == [1, 1]
    rng = np.random.default_rng(5)
    build_table([random_track(rng, 9), random_track(rng, 3)], ds=0.07, frame_method="thesis")
    build_table(vertical_loop(30.0), ds=0.003)
    assert [len(k._primal.compiled_kernels) for k in kernels] == counts


@pytest.mark.parametrize("ds", [0.0, 0.0009, -1.0, float("nan"), float("inf")])
def test_bad_spacing_is_refused(ds):
    with pytest.raises(OptionError, match="ds"):
        build_table(straight(), ds=ds)


def test_smallest_spacing_and_memory_guard():
    tab = build_table(straight(2.0), ds=0.001)
    assert tab.n_samples[0] == 2001
    with pytest.raises(OptionError, match="GiB"):
        build_table(straight(2.0), ds=0.001, max_bytes=1000)
    with pytest.raises(OptionError, match="frame_method"):
        build_table(straight(), frame_method="frenet")


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 6),
       ds=st.sampled_from([0.05, 0.13, 0.5]), method=st.sampled_from(["rmf", "thesis"]))
def test_kernels_match_numpy_oracle_and_frames_are_orthonormal(seed, n, ds, method):
    tr = random_track(np.random.default_rng(seed), n)
    a = build_table(tr, ds=ds, frame_method=method)
    b = build_table_numpy(tr, ds=ds, frame_method=method)
    m = a.n_samples[0]
    assert b.n_samples[0] == m and a.length[0] == pytest.approx(b.length[0], rel=1e-12)
    for name in ("position", "tangent", "up", "binormal", "roll", "t"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, rtol=0)
    scale = max(1.0, float(np.abs(b.curvature).max()))
    np.testing.assert_allclose(a.curvature, b.curvature, atol=1e-9 * scale, rtol=0)
    np.testing.assert_array_equal(a.segment, b.segment)
    t, u, bn = a.tangent[0, :m], a.up[0, :m], a.binormal[0, :m]
    for v in (t, u, bn):
        assert np.abs(np.linalg.norm(v, axis=1) - 1.0).max() < 1e-9
    assert np.abs(np.sum(t * u, axis=1)).max() < 1e-9
    assert np.abs(np.sum(t * bn, axis=1)).max() < 1e-9
    assert np.abs(np.sum(u * bn, axis=1)).max() < 1e-9
    np.testing.assert_allclose(np.cross(u, t), bn, atol=1e-9)


def test_arc_segments_helper_builds_g1_circle():
    segs = arc_segments((0, 5, 0), 5.0, 0.0, math.pi, 3, plane="xz")
    tr = Track("half", segs)
    assert tr.continuity_warnings() == []
    tab = build_table(tr, ds=0.05)
    assert tab.length[0] == pytest.approx(5.0 * math.pi, rel=2e-5)  # 60-degree Bézier arcs


def _reference_roll_rates(track, seg_len, roll_rad):
    """Roll rates at the key points, one knot at a time: the three-point slope limited by
    Hyman's filter inside (periodic knots for closed tracks), scipy's PCHIP end rule at open
    ends."""
    from scipy.interpolate import PchipInterpolator

    knots = [0.0] + list(np.cumsum(seg_len))
    values = [0.0] + list(np.cumsum(roll_rad))
    n = len(knots) - 1
    ends = PchipInterpolator(knots, values).derivative()([knots[0], knots[-1]])
    rates = []
    for j in range(n + 1):
        if not track.closed and j in (0, n):
            rates.append(float(ends[0 if j == 0 else 1]))
            continue
        jl, jr = (j - 1) % n, (j + 1) % n if j < n else 1
        xl, yl = knots[jl] - (knots[n] if jl >= j else 0.0), \
            values[jl] - (values[n] if jl >= j else 0.0)
        xr, yr = knots[jr] + (knots[n] if jr <= j else 0.0), \
            values[jr] + (values[n] if jr <= j else 0.0)
        h_l, h_r = knots[j] - xl, xr - knots[j]
        m_l, m_r = (values[j] - yl) / h_l, (yr - values[j]) / h_r
        if m_l == 0.0 or m_r == 0.0 or (m_l > 0.0) != (m_r > 0.0):
            rates.append(0.0)
            continue
        d = (h_r * m_l + h_l * m_r) / (h_l + h_r)
        limit = 3.0 * min(abs(m_l), abs(m_r))
        rates.append(max(-limit, min(limit, d)))
    return np.array(rates)


def test_smooth_roll_slopes_are_exact_on_a_parabola():
    """Key rolls sampled from a quadratic in arc length: the interpolated roll rate at every
    inner key point is the parabola's own (second-order slopes; PCHIP's harmonic mean is off
    by about (phi'' h)^2 / (4 phi') there), and the rule never overshoots."""
    from tcoaster.geometry.table import roll_profile

    lengths = np.array([3.0, 5.0, 4.0, 6.0, 2.5])
    knots = np.concatenate([[0.0], np.cumsum(lengths)])
    phi = 0.02 + 0.004 * knots + 0.0015 * knots ** 2  # rad, increasing: no limiter, no extremum
    roll = np.diff(phi)
    segs = [Segment((x, 0, 0), (x + L / 3, 0, 0), (x + 2 * L / 3, 0, 0), (x + L, 0, 0),
                    roll_deg=0.0) for x, L in zip(knots[:-1], lengths)]
    track = Track("parabola", tuple(segs), roll_interpolation="smooth")
    got = roll_profile([track], np.array([0, len(lengths)]), lengths, roll)["roll_slope"]
    exact = 0.004 + 0.003 * knots
    np.testing.assert_allclose(got[1:, 0], exact[1:-1], rtol=0, atol=1e-14)
    np.testing.assert_allclose(got[:-1, 1], exact[1:-1], rtol=0, atol=1e-14)


def test_vectorized_roll_profile_matches_the_per_knot_rule():
    from tcoaster.geometry.reference import arc_table
    from tcoaster.geometry.table import roll_profile, segment_arrays

    rng = np.random.default_rng(17)
    tracks = [random_track(rng, n).replace(roll_interpolation="smooth") for n in (2, 3, 6, 9)]
    tracks += [vertical_loop(8.0).replace(roll_interpolation="smooth"),
               random_track(rng, 4), helix(12.0, 15.0, turns=1.0, per_turn=8)
               .replace(roll_interpolation="smooth"), straight().replace(roll_interpolation="smooth")]
    seg = segment_arrays(tracks)
    seg_len = arc_table(seg["ctrl"])[:, -1]
    offset = seg["seg_offset"]
    got = roll_profile(tracks, offset, seg_len, seg["roll_rad"])
    for k, tr in enumerate(tracks):
        a, b = offset[k], offset[k + 1]
        np.testing.assert_array_equal(got["roll_before"][a + 1:b],
                                      np.cumsum(seg["roll_rad"][a:b])[:-1])
        smooth = tr.roll_interpolation == "smooth" and b - a >= 2
        assert (got["roll_smooth"][a:b] == int(smooth)).all()
        if smooth:
            rate = _reference_roll_rates(tr, seg_len[a:b], seg["roll_rad"][a:b])
            np.testing.assert_allclose(got["roll_slope"][a:b, 0], rate[:-1], rtol=0, atol=1e-12)
            np.testing.assert_allclose(got["roll_slope"][a:b, 1], rate[1:], rtol=0, atol=1e-12)
        else:
            assert not got["roll_slope"][a:b].any()


def test_per_track_cpu_tasks_restores_the_compile_settings():
    from taichi.lang import impl

    from tcoaster import runtime
    from tcoaster.geometry.table import per_track_cpu_tasks

    build_table(straight(), ds=0.5)
    cfg = impl.current_cfg()
    names = ("make_cpu_multithreading_loop", "cpu_block_dim_adaptive", "default_cpu_block_dim")
    before = [getattr(cfg, n) for n in names]
    with per_track_cpu_tasks():
        if runtime.current_arch() == "cpu":  # one task per track; GPUs keep their settings
            assert [getattr(cfg, n) for n in names] == [False, False, 1]
        else:
            assert [getattr(cfg, n) for n in names] == before
    assert [getattr(cfg, n) for n in names] == before


def test_binormal_and_behavior_are_derived_on_first_read():
    rng = np.random.default_rng(21)
    short, long_ = straight(3.0), random_track(rng, 4)
    kinds = [Behavior("lift", min_speed=3.0), Behavior(),
             Behavior("brake", friction=0.2, max_speed=5.0), Behavior()]
    long_ = Track(long_.name, [dataclasses.replace(s, behavior=b)
                               for s, b in zip(long_.segments, kinds)])
    tab = build_table([short, long_], ds=0.1)
    held = tab.nbytes()
    assert "binormal" not in tab.__dict__ and "behavior" not in tab.__dict__
    b = tab.binormal
    assert tab.nbytes() == held + b.nbytes
    np.testing.assert_array_equal(b, np.cross(tab.up, tab.tangent))
    n = int(tab.n_samples[1])
    ids = tab.seg_behavior[1, tab.segment[1, :n]]
    np.testing.assert_array_equal(tab.behavior[1, :n], ids)
    assert set(ids.tolist()) == {BEHAVIORS.index(k) for k in ("track", "lift", "brake")}
    m = int(tab.n_samples[0])
    assert tab.behavior.dtype == np.int32 and not tab.behavior[0, m:].any()
    assert not b[0, m:].any()


def test_select_takes_tracks_bit_for_bit():
    """``TrackTable.select``: the chosen tracks' rows, in the given order, equal to a table
    built of those tracks alone (within their samples and segments; padding is the source's)."""
    rng = np.random.default_rng(5)
    tracks = [random_track(rng, n) for n in (2, 5, 3, 4)]
    whole = build_table(tracks, ds=0.1)
    sub = whole.select([2, 0])
    alone = build_table([tracks[2], tracks[0]], ds=0.1)
    assert sub.n_tracks == 2 and sub.tracks == (tracks[2], tracks[0])
    for k in range(2):
        n, g = int(alone.n_samples[k]), int(alone.n_segments[k])
        assert sub.n_samples[k] == n and sub.n_segments[k] == g
        for name in ("position", "tangent", "up", "curvature", "roll", "segment", "t"):
            np.testing.assert_array_equal(getattr(sub, name)[k, :n], getattr(alone, name)[k, :n])
        np.testing.assert_array_equal(sub.seg_start[k, :g + 1], alone.seg_start[k, :g + 1])
        np.testing.assert_array_equal(sub.binormal[k, :n], alone.binormal[k, :n])
    assert (sub.ds == alone.ds).all() and (sub.length == alone.length).all()
    with pytest.raises(IndexError):
        whole.select([4])
