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


def ride(track, closed: bool):
    """g extrema (max vertical, min vertical, max |lateral|) at the 1.1 m heartline over one
    frictionless lap started fast enough to clear the highest point."""
    table = build_table(track, 0.5)
    n = int(table.n_samples[0])
    y = table.position[0, :n, 1]
    v0 = math.sqrt(2 * 9.81 * (y.max() - y[0]) + 36.0)
    v = np.sqrt(np.maximum(v0 ** 2 - 2 * 9.81 * (y - y[0]), 1.0))
    lap = float(np.sum(float(table.ds[0]) / v))
    params = SimParams(rolling=0.0, drag=0.0, initial_speed=v0, duration=lap, dt=0.002,
                       initial_position=None if closed else 12.0)
    r = simulate(track, params=params)
    return np.array([r.max_g_vert[0], r.min_g_vert[0], r.max_abs_g_lat[0]])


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


# -- the ride is the same from any export spacing ---------------------------------------------
@pytest.mark.parametrize("name,spacings,to_original", [("loop", (0.1, 0.5, 2.0), 0.1),
                                                       ("default", (0.5, 2.0), 0.11)])
def test_noisy_exports_ride_alike_and_validate_clean(name, spacings, to_original):
    """Every import of a jittered export rides the same (g extrema within 0.1 g of each
    other), is clean for ``validate`` and has segments about the knot spacing long.

    Against the original: the loop (no roll) rides within 0.1 g. The default track's least
    vertical g (-1.97 g) is where its curvature stops growing (s = 353 m, the curvature's slope
    steps from 0.01 1/m^2 to 0); the fit rounds that corner by about 3 %, 0.06 g from 0.5 m
    rows and 0.10 g from 2 m rows. Its heartline lateral g comes out 0.1-0.15 g above the
    original's even from noise-free rows (the roll is PCHIP through 1 m key points instead of
    the original's 46), so only its vertical g is compared with the original."""
    track = plain(name)
    original = ride(track, track.closed)
    extrema = []
    for spacing in spacings:
        result = import_rows(jittered_rows(track, spacing))
        imported = result.track
        assert result.mode == "noisy" and imported.roll_interpolation == "smooth"
        assert imported.closed == track.closed
        assert validate(imported) == []
        assert imported.continuity_warnings() == []
        lengths = np.diff(build_table(imported, 0.05).seg_start[0, :imported.n_segments + 1])
        assert lengths.min() > 0.9 * KNOT_SPACING_M
        extrema.append(ride(imported, track.closed))
    extrema = np.array(extrema)
    assert np.ptp(extrema, axis=0).max() <= 0.1, extrema
    compared = 3 if name == "loop" else 2
    assert np.abs(extrema - original)[:, :compared].max() <= to_original, (extrema, original)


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
    clean = fit_samples(parse_nl2csv(io.StringIO(csv_text(track_rows(plain("loop"), 0.5)))))
    assert clean.mode == "exact" and clean.track.roll_interpolation == "linear"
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
    track = read_track(out)
    assert track.roll_interpolation == "smooth" and 25 <= track.n_segments <= 40
    assert cli(["import", csv_path, "-o", out, "--fit", "exact", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["fit"] == "exact"
    assert cli(["import", csv_path, "-o", out, "--fit", "wild"]) == 2
    assert cli(["import", csv_path, "-o", out, "--knot-spacing", "0.1"]) == 2
