"""NoLimits 2 CSV interchange: export layout, import fitting and roll recovery, bad files, CLI."""
from __future__ import annotations

import io
import math
import warnings

import numpy as np
import pytest

from conftest import cli, helix, vertical_loop
from tcoaster import Segment, Track
from tcoaster.errors import OptionError, TrackFormatError
from tcoaster.geometry import build_table
from tcoaster.track.coaster import read_track, write_track
from tcoaster.track.nl2csv import (DEFAULT_SPACING_M, HEADER, HEADER_LINE, export_nl2csv,
                                   fit_samples, format_nl2csv, import_nl2csv, parse_nl2csv,
                                   read_nl2csv)
from tcoaster.resources import bundled_tracks

EXPECTED_HEADER = ('"No."\t"PosX"\t"PosY"\t"PosZ"\t"FrontX"\t"FrontY"\t"FrontZ"\t"LeftX"\t'
                   '"LeftY"\t"LeftZ"\t"UpX"\t"UpY"\t"UpZ"')


def default_track() -> Track:
    return read_track(bundled_tracks()["default"])


def rolled_helix() -> Track:
    """Two turns of a helix (R 8 m, 6 m rise per turn) with +-20 deg rolls on some segments."""
    h = helix(8.0, 6.0, 2.0)
    segs = [s.replace(roll_deg=20.0 if i % 8 == 3 else (-20.0 if i % 8 == 6 else 0.0))
            for i, s in enumerate(h.segments)]
    return h.replace(segments=tuple(segs))


def roundtrip(track: Track, spacing: float = DEFAULT_SPACING_M, **kwargs):
    text = format_nl2csv(track, spacing)
    return fit_samples(parse_nl2csv(io.StringIO(text), "mem.csv"), **kwargs)


def deviation(original: Track, imported: Track) -> tuple[float, float]:
    """Largest distance (m) from a sample of ``original`` (every 5 cm) to the centreline of
    ``imported`` and the largest angle (deg) between the up vectors there, on resampled
    tables (the imported one every 5 mm, distances to its polyline edges)."""
    ta, tb = build_table(original, 0.05), build_table(imported, 0.005)
    na, nb = int(ta.n_samples[0]), int(tb.n_samples[0])
    pa, pb = ta.position[0, :na], tb.position[0, :nb]
    guess = np.rint(ta.distance(0) / ta.length[0] * (nb - 1)).astype(int)
    window = np.clip(guess[:, None] + np.arange(-400, 401)[None], 0, nb - 1)
    near = window[np.arange(na), np.argmin(np.linalg.norm(pb[window] - pa[:, None], axis=2),
                                           axis=1)]
    best = np.full(na, np.inf)
    for lo in (np.maximum(near - 1, 0), near):  # the two polyline edges at the nearest sample
        hi = np.minimum(lo + 1, nb - 1)
        e = pb[hi] - pb[lo]
        t = np.clip(np.sum((pa - pb[lo]) * e, axis=1) / np.maximum(np.sum(e * e, axis=1),
                                                                    1e-300), 0, 1)
        best = np.minimum(best, np.linalg.norm(pb[lo] + t[:, None] * e - pa, axis=1))
    cos = np.clip(np.sum(ta.up[0, :na] * tb.up[0, near], axis=1), -1.0, 1.0)
    return float(best.max()), float(np.degrees(np.arccos(cos)).max())


# -- export -----------------------------------------------------------------------------------
def test_export_layout(tmp_path):
    track = vertical_loop()
    path = tmp_path / "loop.csv"
    rows = export_nl2csv(track, path, spacing=0.5)
    text = path.read_text()
    lines = text.split("\n")
    assert HEADER_LINE == EXPECTED_HEADER and lines[0] == EXPECTED_HEADER
    assert text.endswith("\n") and "\r" not in text
    table = build_table(track, ds=0.5)
    n = int(table.n_samples[0])
    assert rows == n == len(lines) - 2
    data = np.array([[float(x) for x in line.split("\t")] for line in lines[1:-1]])
    assert data.shape == (n, len(HEADER))
    np.testing.assert_array_equal(data[:, 0], np.arange(1, n + 1))
    np.testing.assert_allclose(data[:, 1:4], table.position[0, :n], atol=1e-6)
    np.testing.assert_allclose(data[:, 4:7], table.tangent[0, :n], atol=1e-9)
    np.testing.assert_allclose(data[:, 7:10], table.binormal[0, :n], atol=1e-9)
    np.testing.assert_allclose(data[:, 10:13], table.up[0, :n], atol=1e-9)
    # Left = Up x Front (the rider's left): at the bottom of the loop, moving +x with Y up,
    # the left is -z
    np.testing.assert_allclose(data[0, 7:10], [0.0, 0.0, -1.0], atol=1e-9)
    np.testing.assert_allclose(np.cross(data[:, 10:13], data[:, 4:7]), data[:, 7:10], atol=1e-8)
    # a closed track's last row repeats the first position
    np.testing.assert_allclose(data[-1, 1:4], data[0, 1:4], atol=1e-6)


def test_export_rejects_bad_spacing_and_keeps_the_old_file(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("old")
    for spacing in (0.0, -1.0, math.nan, 1e-5):
        with pytest.raises(OptionError):
            export_nl2csv(vertical_loop(), path, spacing=spacing)
    assert path.read_text() == "old"


# -- import: round trips ----------------------------------------------------------------------
@pytest.mark.parametrize("name,spacing", [("default", DEFAULT_SPACING_M),
                                          ("loop", DEFAULT_SPACING_M), ("loop", 1.0),
                                          ("rolled_helix", DEFAULT_SPACING_M)])
def test_roundtrip_within_1cm_and_half_a_degree(name, spacing):
    """The rolled helix's roll rate jumps by 12.7 deg/m at its roll joints, between samples:
    without the inserted kink samples a straight line between samples would miss by up to
    12.7 * 0.25 / 4 = 0.8 deg there."""
    track = {"default": default_track, "loop": vertical_loop, "rolled_helix": rolled_helix}[name]()
    result = roundtrip(track, spacing)
    imported = result.track
    assert imported.closed == track.closed
    assert result.max_position_error_m <= 0.01
    assert result.max_up_error_deg <= 0.5
    pos_err, up_err = deviation(track, imported)
    assert pos_err <= 0.01, pos_err
    assert up_err <= 0.5, up_err
    assert imported.continuity_warnings() == []
    # the bundled track's smooth roll comes back smooth; the helix's roll-rate jumps linear
    assert imported.roll_interpolation == ("linear" if name == "rolled_helix" else "smooth")
    length_a = build_table(track, 0.05).length[0]
    table_b = build_table(imported, 0.05)
    assert abs(table_b.length[0] - length_a) < 0.01 * 0.01 * length_a + 0.02
    if track.closed:
        assert abs(table_b.closing_mismatch_deg()[0]) < 0.5


def test_roll_is_recovered_per_segment():
    """A straight track rolled 90 deg over its second half comes back with the same rolls."""
    segs = (Segment((0, 5, 0), (5, 5, 0), (15, 5, 0), (20, 5, 0)),
            Segment((20, 5, 0), (25, 5, 0), (35, 5, 0), (40, 5, 0), roll_deg=90.0))
    track = Track("rolled", segs)
    imported = roundtrip(track, spacing=0.5).track
    table = build_table(imported, 0.05)
    n = int(table.n_samples[0])
    np.testing.assert_allclose(table.up[0, n - 1], [0, 0, 1], atol=1e-6)  # rolled right
    assert math.isclose(float(np.sum(imported.roll_deg)), 90.0, abs_tol=1e-6)
    # the roll is linear in arc length over the second half, so the key point at 20 m is kept
    starts = [s.start[0] for s in imported.segments]
    assert any(abs(x - 20.0) < 1e-6 for x in starts)
    pos_err, up_err = deviation(track, imported)
    assert pos_err < 1e-3 and up_err < 0.05
    assert imported.roll_interpolation == "linear"  # the roll rate jumps at 20 m


def test_roll_rate_jump_between_samples_gets_a_key_point():
    segs = (Segment((0, 5, 0), (7, 5, 0), (14, 5, 0), (21, 5, 0)),
            Segment((21, 5, 0), (27, 5, 0), (34, 5, 0), (40, 5, 0), roll_deg=90.0))
    track = Track("rolled", segs)
    ds = build_table(track, 0.3).ds[0]
    assert 0.2 < (21.0 / ds) % 1.0 < 0.8  # the roll starts between two rows
    result = roundtrip(track, spacing=0.3)
    assert result.inserted >= 1
    assert min(abs(s.start[0] - 21.0) for s in result.track.segments) < 0.01
    pos_err, up_err = deviation(track, result.track)
    assert pos_err < 1e-3 and up_err < 0.1
    assert result.track.roll_interpolation == "linear"


def test_import_writes_a_coaster_file_that_reads_back(tmp_path):
    csv_path = tmp_path / "My Ride.csv"
    export_nl2csv(vertical_loop(), csv_path)
    track = import_nl2csv(csv_path, style="inverted")
    assert track.name == "My Ride" and track.style == "inverted" and track.closed
    out = tmp_path / "ride.coaster"
    write_track(track, out)
    assert read_track(out) == track


def test_closed_detection_and_override():
    loop = vertical_loop()
    text = format_nl2csv(loop, 0.5)
    samples = parse_nl2csv(io.StringIO(text))
    assert fit_samples(samples).track.closed
    opened = fit_samples(samples, closed=False).track
    assert not opened.closed
    # an export that does not repeat the first point still closes (the gap is one spacing)
    lines = text.split("\n")
    gap = parse_nl2csv(io.StringIO("\n".join(lines[:-2]) + "\n"))
    closed = fit_samples(gap).track
    assert closed.closed and closed.continuity_warnings() == []
    assert fit_samples(gap, closed=False).track.closed is False
    # an open helix stays open; forcing it closed bridges its ends with one closing segment
    one_turn = helix(8.0, 6.0, 1.0)
    assert not roundtrip(one_turn).track.closed
    forced = roundtrip(one_turn, closed=True).track
    assert forced.closed and forced.segments[-1].end == forced.segments[0].start


def test_import_tolerance_trades_segments():
    track = default_track()
    coarse = roundtrip(track, tolerance=0.05, angle_tolerance_deg=0.4)
    fine = roundtrip(track)
    assert coarse.track.n_segments < fine.track.n_segments
    assert coarse.max_position_error_m <= 0.05
    with pytest.raises(OptionError):
        roundtrip(track, tolerance=0.0)


# -- malformed files --------------------------------------------------------------------------
def _rows(n: int = 6) -> list[list[str]]:
    out = []
    for i in range(n):
        out.append([str(i + 1), f"{i * 1.0:.6f}", "1.000000", "0.000000", "1", "0", "0",
                    "0", "0", "-1", "0", "1", "0"])
    return out


def _text(rows, header: str = EXPECTED_HEADER) -> str:
    return "\n".join([header] + ["\t".join(r) for r in rows]) + "\n"


def _error(text: str) -> TrackFormatError:
    with pytest.raises(TrackFormatError) as info:
        parse_nl2csv(io.StringIO(text), "bad.csv")
    err = info.value
    assert str(err).startswith(f"bad.csv:{err.line}: {err.field}: expected ")
    assert "\n" not in str(err)
    return err


def test_good_variants_parse():
    rows = _rows()
    base = parse_nl2csv(io.StringIO(_text(rows)))
    assert base.n_rows == 6
    quoted = [[f'"{x}"' for x in r] for r in rows]
    for text in (_text(quoted), _text(rows).replace("\n", "\r\n"),
                 _text([r + [""] for r in rows]), _text(rows) + "\n\n"):
        np.testing.assert_array_equal(parse_nl2csv(io.StringIO(text)).position, base.position)


def test_wrong_header():
    err = _error(_text(_rows(), EXPECTED_HEADER.replace('\t"UpZ"', "")))
    assert (err.line, err.field) == (1, "header") and "UpZ" in err.found
    err = _error(_text(_rows(), EXPECTED_HEADER.replace("PosX", "X")))
    assert err.field == "header"
    assert _error("").field == "header"


def test_missing_column():
    rows = _rows()
    rows[2] = rows[2][:11]
    err = _error(_text(rows))
    assert (err.line, err.field) == (4, "UpY")


@pytest.mark.parametrize("value,expected", [("abc", "a number"), ("nan", "a finite number"),
                                            ("inf", "a finite number")])
def test_non_numeric_and_nan(value, expected):
    rows = _rows()
    rows[1][5] = value
    err = _error(_text(rows))
    assert (err.line, err.field, err.expected) == (3, "FrontY", expected)


@pytest.mark.parametrize("column,value,field,expected", [
    (1, "1e300", "PosX", "a coordinate within +-100000 m"),
    (3, "-100000.5", "PosZ", "a coordinate within +-100000 m"),
    (4, "1e300", "FrontX", "a unit-vector component within +-1"),
    (12, "-7", "UpZ", "a unit-vector component within +-1")])
def test_out_of_range_numbers_are_refused_where_they_stand(column, value, field, expected):
    # 1e300 passed the finite check and then overflowed the step lengths (a RuntimeWarning
    # and a misleading "Front 90 degrees off")
    rows = _rows()
    rows[2][column] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        err = _error(_text(rows))
    assert (err.line, err.field, err.expected) == (4, field, expected)


def test_non_unit_and_non_orthogonal_frames():
    rows = _rows()
    rows[3][12] = "0.2"  # every component within +-1, the length 1.02
    err = _error(_text(rows))
    assert (err.line, err.field) == (5, "UpX..UpZ")
    rows = _rows()
    rows[2][4:7] = ["0.99995", "0.01", "0"]  # unit, but 0.57 deg off the Up
    err = _error(_text(rows))
    assert err.line == 4 and err.field == "Front/Up"
    rows = _rows()
    rows[2][7:10] = ["0", "0", "1"]  # a left-handed frame (Left = Front x Up)
    err = _error(_text(rows))
    assert err.line == 4 and err.field == "LeftX..LeftZ"


def test_too_few_rows_duplicates_backwards_and_counter():
    err = _error(_text(_rows(3)))
    assert err.field == "rows" and err.found == "3"
    rows = _rows()
    rows[3][1:4] = rows[2][1:4]
    err = _error(_text(rows))
    assert (err.line, err.field) == (5, "PosX..PosZ")
    rows = _rows()
    for r in rows:
        r[4], r[7:10], r[12] = "-1", ["0", "0", "1"], "0"
    err = _error(_text(rows))
    assert err.field == "FrontX..FrontZ"
    rows = _rows()
    rows[2][0] = "7"
    err = _error(_text(rows))
    assert (err.line, err.field) == (4, "No.")


def test_read_reports_the_file_name(tmp_path):
    path = tmp_path / "short.csv"
    path.write_bytes(_text(_rows(2)).encode())
    with pytest.raises(TrackFormatError, match=r"short\.csv:3: rows"):
        read_nl2csv(path)
    path.write_bytes(b'\xef\xbb\xbf' + _text(_rows()).encode())  # a byte-order mark is fine
    assert read_nl2csv(path).n_rows == 6
    path.write_bytes(_text(_rows()).encode() + b"\xff\n")
    with pytest.raises(TrackFormatError, match="UTF-8"):
        read_nl2csv(path)


# -- CLI ----------------------------------------------------------------------------------------
def test_cli_export_import(tmp_path, capsys):
    csv_path = tmp_path / "loop.csv"
    assert cli(["export", bundled_tracks()["loop"], "-o", csv_path, "--format", "nl2csv",
                    "--spacing", "0.5"]) == 0
    assert csv_path.read_text().startswith(EXPECTED_HEADER + "\n")
    out = tmp_path / "loop.coaster"
    assert cli(["import", csv_path, "-o", out, "--name", "Back again", "--json"]) == 0
    import json

    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["closed"] and summary["max_position_error_m"] <= 0.01
    track = read_track(out)
    assert track.name == "Back again" and track.closed


def test_cli_import_error_leaves_output_untouched(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text(_text(_rows(2)))
    out = tmp_path / "out.coaster"
    out.write_text("keep")
    assert cli(["import", bad, "-o", out]) == 2
    assert out.read_text() == "keep"
    assert cli(["export", "loop", "-o", "x.csv", "--format", "obj"]) == 2
