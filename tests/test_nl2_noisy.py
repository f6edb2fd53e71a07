"""NL2 CSV imports of noisy rows (as NoLimits writes them) and of files in NL2's variants.

The noisy files are the bundled tracks' own exports with seeded jitter: every row's frame
(Front, Left, Up together) turned by a random rotation vector with independent N(0, 0.2 deg)
components (so Front and Up scatter 0.2 deg in each direction across them) and 1 mm of normal
noise on each position coordinate.
"""
from __future__ import annotations

import io
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import cli
from tcoaster.errors import TrackFormatError
from tcoaster.geometry import build_table
from tcoaster.physics import SimParams, simulate
from tcoaster.resources import bundled_tracks
from tcoaster.track.coaster import read_track
from tcoaster.track.model import Behavior
from tcoaster.track.nl2csv import (HEADER, HEADER_LINE, fit_samples, parse_nl2csv, read_nl2csv,
                                   track_rows)
from tcoaster.track.nl2noise import KNOT_SPACING_M, estimate_noise
from tcoaster.track.validate import validate

ANGLE_DEG = 0.2
POSITION_M = 1e-3


def plain(name: str):
    """A bundled track without behaviours (an import has none), train at 0."""
    track = read_track(bundled_tracks()[name])
    return track.replace(segments=tuple(s.replace(behavior=Behavior()) for s in track.segments),
                         initial_train_position=0.0)


def jittered_rows(track, spacing: float, seed: int = 1) -> np.ndarray:
    rows = track_rows(track, spacing)
    rng = np.random.default_rng(seed)
    n = len(rows)
    turn = Rotation.from_rotvec(rng.normal(0.0, math.radians(ANGLE_DEG), (n, 3)))
    out = rows.copy()
    out[:, :3] += rng.normal(0.0, POSITION_M, (n, 3))
    for c in (3, 6, 9):
        out[:, c:c + 3] = turn.apply(rows[:, c:c + 3])
    return out


def csv_text(rows: np.ndarray, sep: str = "\t", header=None, decimal: str = ".") -> str:
    names = header if header is not None else [f'"{h}"' for h in HEADER]
    lines = [sep.join(names)]
    for i, r in enumerate(rows):
        values = [f"{v:.6f}" for v in r[:3]] + [f"{v:.9f}" for v in r[3:]]
        lines.append(sep.join([str(i + 1)] + [v.replace(".", decimal) for v in values]))
    return "\n".join(lines) + "\n"


def import_rows(rows: np.ndarray, **kwargs):
    return fit_samples(parse_nl2csv(io.StringIO(csv_text(rows)), "jitter.csv"), **kwargs)


def rides(tracks, reference) -> np.ndarray:
    """g extrema ``[len(tracks), 4]``: max / min vertical, max |lateral| and max |longitudinal|
    g at the 1.1 m heartline over all cars (``simulate``'s summary, as ``simulate --json``),
    one frictionless lap of each track (one batched run) from a start speed that clears the
    highest point of ``reference``."""
    table = build_table(reference, 0.5)
    n = int(table.n_samples[0])
    y = table.position[0, :n, 1]
    v0 = math.sqrt(2 * 9.81 * (y.max() - y[0]) + 36.0)
    v = np.sqrt(np.maximum(v0 ** 2 - 2 * 9.81 * (y - y[0]), 1.0))
    lap = float(np.sum(float(table.ds[0]) / v))
    params = SimParams(rolling=0.0, drag=0.0, initial_speed=v0, duration=lap, dt=0.002,
                       initial_position=None if reference.closed else 12.0)
    r = simulate(list(tracks), params=params)
    return np.stack([r.max_g_vert, r.min_g_vert, r.max_abs_g_lat, r.max_abs_g_long], axis=1)


# -- noise estimate ---------------------------------------------------------------------------
def test_noise_is_estimated_from_the_rows():
    track = plain("default")
    for spacing in (0.1, 2.0):
        rows = jittered_rows(track, spacing)
        sp, sf, su = estimate_noise(rows[:, :3], rows[:, 3:6], rows[:, 9:12])
        assert sp == pytest.approx(POSITION_M, rel=0.15), (spacing, sp)
        assert math.degrees(sf) == pytest.approx(ANGLE_DEG, rel=0.15), (spacing, sf)
        assert math.degrees(su) == pytest.approx(ANGLE_DEG, rel=0.15), (spacing, su)
    clean = track_rows(track, 0.5)  # only the 6/9 decimals of the file: far below the floors
    sp, sf, su = estimate_noise(clean[:, :3], clean[:, 3:6], clean[:, 9:12])
    assert sp < 2e-6 and sf < 2e-6 and su < 2e-6


def test_jerk_operator_is_the_third_derivative_at_clamped_ends():
    """On a clamped spline the roughness operator gives ``h^3`` times the third derivative on
    every span, the end spans included (scipy's derivative of the spline as the check); third
    differences of the coefficients are that only away from the bunched clamped knots."""
    from scipy.interpolate import BSpline

    from tcoaster.track.nl2noise import _Basis, difference_operator, jerk_operator

    basis = _Basis(10.0, 10, periodic=False)
    coef = np.random.default_rng(3).normal(size=basis.n_coef)
    mid = basis.h * (np.arange(basis.n_span) + 0.5)
    jerk = BSpline(basis.t, coef, 3).derivative(3)(mid) * basis.h ** 3
    np.testing.assert_allclose(jerk_operator(basis.t, basis.h) @ coef, jerk, atol=1e-9)
    third = difference_operator(basis.n_coef, False) @ coef
    np.testing.assert_allclose(third[3:-3], jerk[3:-3], atol=1e-9)
    assert np.abs(third[0] - jerk[0]) > 0.1


# -- the ride is the same from any export spacing ---------------------------------------------
SPACINGS = (0.1, 0.5, 2.0)
#: How close (g) the imports ride to the original, for vertical and lateral g (columns 0-2),
#: on tracks whose curvature and roll rate are smooth where their g peaks (docs/interchange.md
#: has every track's figures; the others' curvature steps by up to 0.1 1/m at key points, a
#: step of several g that the fit spreads over its smoothing length).
TO_ORIGINAL = {"loop": 0.05, "straight": 0.05, "default": 0.1, "bluefire": 0.1}


@pytest.fixture(scope="module")
def jittered_imports():
    """Every bundled track's jittered exports at 0.1, 0.5 and 2 m, imported, and the g
    extrema of the original (row 0) and of the imports (rows 1-3)."""
    out = {}
    for name in sorted(bundled_tracks()):
        track = plain(name)
        results = [import_rows(jittered_rows(track, spacing)) for spacing in SPACINGS]
        out[name] = track, results, rides([track] + [r.track for r in results], track)
    return out


@pytest.mark.parametrize("name", sorted(bundled_tracks()))
def test_noisy_exports_ride_alike_and_validate_clean(jittered_imports, name):
    """Every import of a jittered export rides the same: vertical, lateral and longitudinal g
    extrema within 0.1 g of each other across 0.1, 0.5 and 2 m rows; each is a noisy fit
    with ``rollInterpolation smooth``, clean for ``validate``, G1, with segments about the
    knot spacing long, and the heartline-independent maximum vertical g stays within 0.25 g
    of the original's (closer on smooth tracks, :data:`TO_ORIGINAL`)."""
    track, results, extrema = jittered_imports[name]
    for result in results:
        imported = result.track
        assert result.mode == "noisy" and imported.roll_interpolation == "smooth"
        assert imported.closed == track.closed
        assert validate(imported) == []
        assert imported.continuity_warnings() == []
        lengths = np.diff(build_table(imported, 0.05).seg_start[0, :imported.n_segments + 1])
        assert lengths.min() > 0.9 * KNOT_SPACING_M
    assert np.ptp(extrema[1:], axis=0).max() <= 0.1, extrema
    if name in TO_ORIGINAL:
        assert np.abs(extrema[1:, :3] - extrema[0, :3]).max() <= TO_ORIGINAL[name], extrema


def test_noisy_import_passes_the_heartline_check(jittered_imports):
    """The kernel's heartline lateral g on an import of 2 m rows matches the exact kinematics
    of the heartline point (issue 15 section 2): <= 0.03 g rms, <= 0.1 g max."""
    from test_riders import heartline_mismatch

    diff = heartline_mismatch(jittered_imports["default"][1][2].track, v0=22.0,
                              duration=30.0)["g_lat"]
    assert np.sqrt(np.mean(diff ** 2)) <= 0.03
    assert np.abs(diff).max() <= 0.1


def test_noisy_import_is_deterministic_and_close_to_the_original():
    track = plain("loop")
    rows = jittered_rows(track, 0.5)
    a, b = import_rows(rows).track, import_rows(rows).track
    assert a == b
    ta, tb = build_table(track, 0.05), build_table(a, 0.05)
    na, nb = int(ta.n_samples[0]), int(tb.n_samples[0])
    # nearest imported sample to every original sample: within a few mm (1 mm noise)
    d = np.linalg.norm(ta.position[0, :na, None] - tb.position[0, None, :nb], axis=2)
    assert d.min(axis=1).max() < 0.01
    assert abs(float(tb.length[0]) - float(ta.length[0])) < 0.02
    assert abs(float(tb.closing_mismatch_deg()[0])) < 0.1


def test_exact_rows_keep_the_exact_fit():
    """Rows without scatter get the exact fit, written with ``rollInterpolation smooth`` when
    PCHIP through its key points follows every row's roll within the angle tolerance (the
    bundled tracks' smooth rolls; linear rolls with roll-rate jumps stay linear,
    tests/test_nl2csv.py)."""
    clean = fit_samples(parse_nl2csv(io.StringIO(csv_text(track_rows(plain("loop"), 0.5)))))
    assert clean.mode == "exact" and clean.track.roll_interpolation == "smooth"
    assert clean.max_up_error_deg <= 0.1 and clean.max_position_error_m <= 0.01
    forced = fit_samples(parse_nl2csv(io.StringIO(csv_text(track_rows(plain("loop"), 0.5)))),
                         mode="noisy")
    assert forced.mode == "noisy" and forced.max_position_error_m < 1e-3


# -- NL2's file variants ----------------------------------------------------------------------
def _variants(rows: np.ndarray) -> dict[str, str]:
    base = csv_text(rows)
    bare = [h for h in HEADER]
    out = {
        "semicolon, decimal comma": csv_text(rows, ";", decimal=","),
        "comma, unquoted": csv_text(rows, ",", header=bare),
        "CRLF + BOM": "\ufeff" + base.replace("\n", "\r\n"),
        "spaced names, other case": csv_text(rows, header=['"No."'] + [
            f'"{h[:-1].lower()} {h[-1]}"' for h in HEADER[1:]]),
    }
    # an extra column, the columns in another order, no counter and no Left
    order = [4, 5, 6, 1, 2, 3, 10, 11, 12]
    lines = ["Distance\t" + "\t".join(f'"{HEADER[i]}"' for i in order)]
    for k, r in enumerate(rows):
        full = [0.0] + list(r)
        lines.append(f"{0.5 * k:.3f}\t" + "\t".join(f"{full[i]:.9f}" for i in order))
    out["extra column, reordered, no No./Left"] = "\n".join(lines) + "\n"
    return out


def test_header_and_separator_variants_parse_alike():
    rows = track_rows(plain("loop"), 2.0)
    base = parse_nl2csv(io.StringIO(csv_text(rows)))
    for label, text in _variants(rows).items():
        got = parse_nl2csv(io.StringIO(text), label)
        np.testing.assert_allclose(got.position, base.position, atol=1e-6, err_msg=label)
        np.testing.assert_allclose(got.up, base.up, atol=1e-8, err_msg=label)
        np.testing.assert_allclose(got.left, base.left, atol=1e-8, err_msg=label)
        np.testing.assert_array_equal(got.lines, base.lines, err_msg=label)


def test_utf16_file_and_errors_name_file_line_column(tmp_path):
    rows = track_rows(plain("loop"), 2.0)
    path = tmp_path / "wide.csv"
    path.write_bytes(csv_text(rows).encode("utf-16"))
    assert read_nl2csv(path).n_rows == len(rows)
    text = csv_text(rows, ";", decimal=",").split("\n")
    fields = text[3].split(";")
    fields[5] = "x"  # FrontY of the third row
    text[3] = ";".join(fields)
    with pytest.raises(TrackFormatError) as info:
        parse_nl2csv(io.StringIO("\n".join(text)), "semi.csv")
    assert str(info.value).startswith("semi.csv:4: FrontY: expected a number")
    text = csv_text(rows, ",").split("\n")
    text[5] = ",".join(text[5].split(",")[:9])
    with pytest.raises(TrackFormatError) as info:
        parse_nl2csv(io.StringIO("\n".join(text)), "short.csv")
    assert (info.value.line, info.value.field) == (6, "LeftZ")
    with pytest.raises(TrackFormatError) as info:
        parse_nl2csv(io.StringIO(HEADER_LINE.replace('"PosY"', '"Height"') + "\n"), "h.csv")
    assert info.value.field == "header" and "PosY" in info.value.found


def test_cli_import_noisy(tmp_path, capsys):
    import json

    csv_path = tmp_path / "noisy.csv"
    csv_path.write_text(csv_text(jittered_rows(plain("loop"), 0.5)))
    out = tmp_path / "noisy.coaster"
    assert cli(["import", csv_path, "-o", out, "--json", "--knot-spacing", "2"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["fit"] == "noisy" and summary["noise_front_deg"] == pytest.approx(0.2, rel=0.2)
    assert summary["roll_interpolation"] == "smooth"
    track = read_track(out)
    assert track.roll_interpolation == "smooth" and 25 <= track.n_segments <= 40
    clean_path = tmp_path / "clean.csv"
    clean_path.write_text(csv_text(track_rows(plain("loop"), 0.5)))
    assert cli(["import", clean_path, "-o", out, "--fit", "exact", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["fit"] == "exact" and summary["roll_interpolation"] == "smooth"
    assert read_track(out).roll_interpolation == "smooth"
    assert cli(["import", csv_path, "-o", out, "--fit", "wild"]) == 2
    assert cli(["import", csv_path, "-o", out, "--knot-spacing", "0.1"]) == 2
