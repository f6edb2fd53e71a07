"""``tcoaster report``: the HTML page and the PNG figure of every bundled track, the plotted
series against the simulator's trace, and bad input (docs/report.md)."""
from __future__ import annotations

import base64
import struct
from html.parser import HTMLParser

import numpy as np
import pytest

from conftest import cli
from tcoaster.physics.simulation import SimParams, Train, simulate
from tcoaster.render import report as rep
from tcoaster.resources import bundled_tracks
from tcoaster.track.coaster import read_track

#: Small stills keep the whole file within its ~60 s budget on 2 shared cores.
STILL = (96, 54)


def png_size(data: bytes) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


class Page(HTMLParser):
    """Collects section ids, image sources and every URL-like attribute of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.sections, self.images, self.links, self.tags = [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "section":
            self.sections.append(a.get("id"))
        if tag == "img":
            self.images.append(a["src"])
        self.links += [v for k, v in attrs if k in ("src", "href") and v is not None]


@pytest.fixture(scope="module")
def default_report():
    return rep.build_report(read_track(bundled_tracks()["default"]), Train(), SimParams(),
                            still_size=STILL)


@pytest.mark.parametrize("name", sorted(bundled_tracks()))
def test_html_report_of_every_bundled_track(name, tmp_path, default_report):
    track = read_track(bundled_tracks()[name])
    report = default_report if name == "default" else rep.build_report(
        track, Train(), SimParams(), still_size=STILL)
    out = tmp_path / "r.html"
    assert rep.write_report(report, out) == "html"
    page = Page()
    page.feed(out.read_text(encoding="utf-8"))
    page.close()
    assert page.sections == list(rep.SECTIONS)
    assert page.tags[0] == "html" and "script" not in page.tags and "link" not in page.tags
    # self-contained: every reference is an embedded image
    assert page.links == page.images and all(s.startswith("data:image/png;base64,")
                                             for s in page.images)
    pngs = [base64.b64decode(s.partition(",")[2], validate=True) for s in page.images]
    sizes = [png_size(p) for p in pngs]
    # 4 plots (g-forces, profile, top, side), then one still per moment
    assert len(report.stills) == (0 if name == "straight" else len(report.moments))
    assert len(pngs) == 4 + len(report.stills)
    assert sizes[4:] == [STILL] * len(report.stills)
    assert [m.name for m in report.moments] == list(rep.MOMENTS)
    if name == "straight":
        # the train stalls at once; the renderer's own train (the style's 13.2 m of cars)
        # does not fit behind the track's start, so the page carries a note, not stills
        assert report.stills == [] and report.stills_note.startswith("no stills: ")
        assert "--initial-position" in report.stills_note
    for im in report.stills:
        assert im.shape == (STILL[1], STILL[0], 3) and im.dtype == np.uint8
        assert im.std() > 0  # a picture, not a blank frame
    assert report.summary["end_state"] in out.read_text()


def test_series_equal_the_trace(default_report):
    """The report's arrays are the trace's at chosen times, the plotted lines are those arrays,
    and the heartline values obey closed forms where the train stands still on the flat."""
    from tcoaster.render import report_plots as rp

    rows = simulate(read_track(bundled_tracks()["default"]), Train(), SimParams(),
                    trace=True).trace_rows(0)
    s = default_report.series
    assert len(s["t"]) == len(rows)
    for t in (1.0, 20.0, 36.5, 47.0, 60.0):
        i = int(np.argmin(np.abs(rows[:, 0] - t)))
        assert abs(rows[i, 0] - t) < 1e-9
        for col, key in ((1, "s"), (2, "v"), (4, "x"), (5, "y"), (6, "z"), (7, "g_vert"),
                         (8, "g_lat"), (9, "g_long")):
            assert s[key][i] == rows[i, col], (t, key)
    # waiting in the flat station at rest: the heartline's g is gravity's, exactly 1 g up
    still = np.nonzero((rows[:, 13] == 2) & (rows[:, 2] == 0.0))[0]
    assert len(still) > 100
    np.testing.assert_allclose(s["hl_vert"][still], 1.0, atol=1e-9)
    np.testing.assert_allclose(s["hl_lat"][still], 0.0, atol=1e-9)
    # airtime shading: the rows' share of airtime is the summary's (every step) within 5 %
    dt_row = rows[1, 0] - rows[0, 0]
    assert s["airtime"].sum() * dt_row == pytest.approx(default_report.summary["airtime_s"],
                                                        rel=0.05)
    # the stills' moments are the extrema of the plotted series
    m = {x.name: x for x in default_report.moments}
    assert m["max_speed"].v == s["v"].max()
    assert m["max_speed"].v == pytest.approx(default_report.summary["max_speed_mps"], abs=0.02)
    assert m["max_g"].g_vert == np.nanmax(s["hl_vert"])
    assert m["min_g"].g_vert == np.nanmin(s["hl_vert"]) < 0.0
    # the g figure draws exactly these arrays (track and heartline on each axis)
    fig = rp.section_figures(default_report)["g-forces"]
    lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.lines if ln.get_gid()}
    for key in ("vert", "lat", "long"):
        for kind, prefix in (("track", "g"), ("heartline", "hl")):
            line = lines[f"{kind}_{key}"]
            np.testing.assert_array_equal(line.get_xdata(), s["t"])
            np.testing.assert_array_equal(line.get_ydata(), s[f"{prefix}_{key}"])
    # speed and height against arc length: the same arrays, cut (NaN) where s wraps round
    fig = rp.section_figures(default_report)["profile"]
    lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.lines if ln.get_gid()}
    for gid, key in (("speed", "v"), ("height", "y")):
        x, y = np.asarray(lines[gid].get_xdata()), np.asarray(lines[gid].get_ydata())
        keep = ~np.isnan(x)
        assert np.isnan(y[~keep]).all() and (~keep).sum() <= 2  # one lap, maybe a wrap
        np.testing.assert_array_equal(x[keep], s["s"])
        np.testing.assert_array_equal(y[keep], s[key])
    # the views: the trace's positions, coloured by its speed
    figs = rp.section_figures(default_report)
    side = "xyz"[rp.side_axis(default_report.centreline)]
    assert side == "x"  # default's long axis
    for which, cols in (("top", ("x", "z")), ("side", (side, "y"))):
        sc = [c for c in figs[which].axes[0].collections if c.get_array() is not None][0]
        off = sc.get_offsets()
        np.testing.assert_array_equal(np.asarray(sc.get_array()), s["v"])
        np.testing.assert_array_equal(off[:, 0], s[cols[0]])
        np.testing.assert_array_equal(off[:, 1], s[cols[1]])
    rp.pyplot().close("all")


def test_png_figure_holds_every_panel(default_report):
    from tcoaster.render import report_plots as rp

    fig = rp.report_figure(default_report)
    try:
        assert tuple(fig.get_size_inches() * fig.dpi) == rep.PNG_SIZE
        gids = {ln.get_gid() for ax in fig.axes for ln in ax.lines}
        assert {f"{k}_{a}" for k in ("track", "heartline") for a in ("vert", "lat", "long")} \
            | {"speed", "height"} <= gids
        titles = [ax.get_title(loc="left") or ax.get_title() for ax in fig.axes]
        for t in ("Track statistics", "Ride summary", "Validation", "top view (looking down)",
                  "side view"):
            assert t in titles
        stills = [ax for ax in fig.axes if ax.images]
        assert len(stills) == 3 and [ax.get_title().split(":")[0] for ax in stills] == \
            [rep.MOMENT_TITLES[m] for m in rep.MOMENTS]
        assert np.array_equal(stills[0].images[0].get_array(), default_report.stills[0])
    finally:
        rp.pyplot().close(fig)


def test_behaviour_bands_follow_the_segments(default_report):
    """Bands cover exactly the segments of each behaviour other than plain track."""
    track = default_report.track
    bands = default_report.bands
    kinds = [seg.behavior.kind for seg in track.segments]
    assert {k for _, _, k in bands} == set(kinds) - {"track"}
    total = default_report.info["length_m"]
    for s0, s1, kind in bands:
        assert 0.0 <= s0 < s1 <= total + 1e-9
    # the station band starts the track (default starts in its station)
    assert bands[0][0] == 0.0 and bands[0][2] == kinds[0]


def test_cli_report_png(tmp_path, capsys):
    out = tmp_path / "r.png"
    assert cli(["report", "loop", "-o", out, "--still-size", "64x36", "--cars", "3"]) == 0
    text = capsys.readouterr().out
    assert png_size(out.read_bytes()) == rep.PNG_SIZE == (1600, 2400)  # docs/report.md
    assert text.startswith(f"wrote {out} (png):") and "3 stills" in text


def test_cli_report_with_seats_and_g_filter(tmp_path, capsys, default_report):
    """--seat and --g-filter as simulate has them: each seat's line and the worst over the
    seats in the summary, and every g of the page low-passed (the first car's heartline peak
    below its unfiltered one, the summary's too)."""
    out = tmp_path / "r.html"
    assert cli(["report", "default", "-o", out, "--no-stills", "--seat", "0.5,1.0",
                "--seat=-0.5,1.0", "--g-filter", "2"]) == 0
    page = out.read_text()
    for needle in ("seat 0.5,1 m", "seat -0.5,1 m", "seats_worst", "g_filter",
                   "seats 0.5,1 -0.5,1 m; g filtered at 2 Hz"):
        assert needle in page, needle
    params = SimParams(seats=((0.5, 1.0),), g_filter_hz=2.0)
    filtered = rep.build_report(read_track(bundled_tracks()["default"]), Train(), params,
                                stills=False)
    lines = dict(rep.summary_lines(filtered.summary))
    assert lines["seat 0.5,1 m"].startswith("vertical ")
    hl = filtered.series["hl_vert"]
    # the first car's peak: at most the filtered summary's over all cars, and lower than its
    # own unfiltered peak
    assert np.nanmax(hl) <= filtered.summary["max_g_vert"] + 0.01
    assert filtered.summary["max_g_vert"] < default_report.summary["max_g_vert"] - 0.005
    assert np.nanmax(hl) < np.nanmax(default_report.series["hl_vert"]) - 0.005
    from tcoaster.render.report_plots import g_title
    assert g_title(filtered).endswith("low-passed at 2 Hz")
    assert g_title(default_report) == "g-forces, heartline (first car) and track"


@pytest.mark.parametrize("argv, needle", [
    (["report", "no-such-track", "-o", "r.html"], "TRACK: no such file or bundled track"),
    (["report", "default", "-o", "r.pdf"], "-o: expected a .html or .png file"),
    (["report", "default", "-o", "r.html", "--cars", "0"], "--cars: expected 1.."),
    (["report", "default", "-o", "r.html", "--dt", "-1"], "--dt: expected"),
    (["report", "default", "-o", "r.html", "--still-size", "0x9"], "--still-size: expected"),
    (["report", "default", "-o", "r.html", "--integrator", "leapfrog"], "--integrator"),
    (["report", "default"], "-o/--output"),
    (["report", "default", "-o", "r.html", "--style", "nosuch"], "--style: no such file"),
    (["report", "bad.coaster", "-o", "r.html"], "bad.coaster:2: closed: expected"),
])
def test_cli_report_bad_input_is_one_line(argv, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.coaster").write_text("hello world\n")  # a corrupt track file
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.coaster"]  # nothing written


def test_output_kind():
    assert rep.output_kind("a/B.HTML") == "html" and rep.output_kind("x.htm") == "html"
    assert rep.output_kind("x.png") == "png"
    with pytest.raises(rep.OptionError, match="-o: expected"):
        rep.output_kind("x.svg")


def test_findings_are_listed(tmp_path):
    """A track below ground lists its validate findings (HTML list and PNG text)."""
    from conftest import straight

    report = rep.build_report(straight(40.0, y=-0.5), Train(), SimParams(initial_position=14.0),
                              stills=False)
    kinds = [f.kind for f in report.findings]
    assert "below_ground" in kinds
    assert report.stills == [] and report.stills_note == "stills not rendered (--no-stills)"
    page = rep.report_html(report)
    assert page.count("<li>") == len(report.findings) and "below_ground segment 0" in page
    assert "stills not rendered" in page
    out = tmp_path / "r.png"
    rep.write_report(report, out)
    assert png_size(out.read_bytes()) == rep.PNG_SIZE


def test_an_empty_trace_has_no_moments():
    from tcoaster.geometry.table import build_table

    track = read_track(bundled_tracks()["loop"])
    series = rep.report_series(build_table(track), np.zeros((0, 14)), Train(), SimParams())
    assert all(len(v) == 0 for v in series.values()) and rep.still_moments(series) == []
