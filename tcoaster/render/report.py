"""``tcoaster report``: one page a designer reads before riding (``docs/report.md``).

:func:`build_report` measures a track once (one table at ``params.ds``), runs
``tcoaster info``'s statistics, ``tcoaster validate``'s checks and one traced simulation, and
derives the plotted series (:func:`report_series`), the segment behaviour bands
(:func:`behavior_bands`) and the three moments of the stills (:func:`still_moments`).
:func:`write_report` writes it as one self-contained HTML file (every image a base64 data URI)
or as one PNG figure of :data:`PNG_SIZE` pixels (1600 x 2400);
:mod:`tcoaster.render.report_plots` draws the figures of both.

Conventions: g-forces follow ``docs/physics.md`` (vertical +1 at rest on flat track, lateral +
to the rider's left, longitudinal + forward). The *track* values are the trace's ``g_*`` (the
first car's front point at the track, h = 0); the *heartline* values are the first car's riders
(:func:`tcoaster.optimize.rider.rider_g`: the car's midpoint, ``params.heartline`` m above the
track). Airtime is shaded where some car's heartline vertical g is below 0, the summary's
definition of ``airtime_s``.
"""
from __future__ import annotations

import base64
import html
import io
import os
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from ..physics.simulation import SimParams, Train
from ..track.model import Track
from .report_text import (MOMENT_TITLES, PNG_SIZE, findings_lines, inputs_line, moment_caption,
                          stats_lines, summary_lines)

#: Output suffixes of :func:`write_report`.
HTML_SUFFIXES, PNG_SUFFIXES = (".html", ".htm"), (".png",)
#: Default pixel size of each on-ride still.
STILL_SIZE = (640, 360)
#: Names of the three stills, in page order.
MOMENTS = ("max_speed", "max_g", "min_g")
#: HTML section ids, in page order.
SECTIONS = ("stats", "summary", "findings", "g-forces", "profile", "views", "stills")


@dataclass(frozen=True)
class Moment:
    """One still: ``name`` (:data:`MOMENTS`), trace ``row``, ride time ``t`` (s), the first
    car's speed ``v`` (m/s) and heartline vertical g ``g_vert`` then."""

    name: str
    row: int
    t: float
    v: float
    g_vert: float


@dataclass(frozen=True)
class Report:
    """Everything the report shows.

    ``info`` is :func:`tcoaster.track.info.track_info`'s dict, ``findings`` the
    :func:`tcoaster.track.validate.validate` list, ``summary`` the ride summary
    (:meth:`tcoaster.physics.Results.summary`), ``series`` :func:`report_series`'s arrays,
    ``bands`` :func:`behavior_bands`' list, ``centreline`` the sampled track ``[n, 3]`` (m),
    ``moments`` the stills' moments and ``stills`` their RGB uint8 images (empty when stills
    were not rendered; ``stills_note`` says why), ``train`` and ``params`` the inputs.
    """

    track: Track
    train: Train
    params: SimParams
    info: dict
    findings: list
    summary: dict
    series: dict
    bands: list
    centreline: np.ndarray
    moments: list
    stills: list
    stills_note: str


def report_series(table, rows: np.ndarray, train: Train, params: SimParams) -> dict:
    """The series the report plots, one value per trace row.

    Parameters
    ----------
    table : TrackTable
        The table the ride was simulated on (track 0).
    rows : ndarray [n, 14]
        The ride's trace rows (:meth:`tcoaster.physics.Results.trace_rows`).
    train, params : the simulation's train and settings.

    Returns
    -------
    dict of ndarray [n]
        ``t`` (s), ``s`` (m, the first car's front, folded on a circuit), ``v`` (m/s),
        ``x``, ``y``, ``z`` (m, the first car's front), ``behavior`` (int, index into
        :data:`tcoaster.track.model.BEHAVIORS`), track g ``g_vert``, ``g_lat``, ``g_long``
        (the trace's), heartline g of the first car ``hl_vert``, ``hl_lat``, ``hl_long`` (NaN
        while its midpoint is off an open track) and ``airtime`` (bool: some car's heartline
        vertical g < 0).
    """
    from ..optimize.rider import rider_g

    rows = np.asarray(rows, dtype=np.float64).reshape(-1, 14)
    out = {name: rows[:, i].copy() for i, name in
           ((0, "t"), (1, "s"), (2, "v"), (4, "x"), (5, "y"), (6, "z"), (7, "g_vert"),
            (8, "g_lat"), (9, "g_long"))}
    out["behavior"] = rows[:, 12].astype(np.int64)
    if len(rows):
        rg = rider_g(table, 0, rows, train, params)
        vert, lat, lon = rg.vert, rg.lat, rg.long
    else:
        vert = lat = lon = np.zeros((0, len(train.cars)))
    out["hl_vert"], out["hl_lat"], out["hl_long"] = vert[:, 0], lat[:, 0], lon[:, 0]
    out["airtime"] = (np.where(np.isnan(vert), np.inf, vert) < 0.0).any(axis=1)
    return out


def behavior_bands(track: Track, table) -> list[tuple[float, float, str]]:
    """``(s_start, s_end, behaviour)`` (m) for each run of consecutive segments with the same
    behaviour other than plain ``track``, in track order."""
    starts = np.asarray(table.seg_start[0], dtype=np.float64)
    bands: list[tuple[float, float, str]] = []
    for k, seg in enumerate(track.segments):
        kind = seg.behavior.kind
        s0, s1 = float(starts[k]), float(starts[k + 1])
        if kind == "track":
            continue
        if bands and bands[-1][2] == kind and bands[-1][1] == s0:
            bands[-1] = (bands[-1][0], s1, kind)
        else:
            bands.append((s0, s1, kind))
    return bands


def still_moments(series: dict) -> list[Moment]:
    """The moments of maximum speed, maximum and minimum heartline vertical g of the first
    car (first row of each extremum; empty when the ride has no trace rows)."""
    v, g = series["v"], series["hl_vert"]
    if len(v) == 0:
        return []
    rows = {"max_speed": int(np.argmax(v))}
    finite = np.isfinite(g)
    if finite.any():
        rows["max_g"] = int(np.argmax(np.where(finite, g, -np.inf)))
        rows["min_g"] = int(np.argmin(np.where(finite, g, np.inf)))
    return [Moment(name, r, float(series["t"][r]), float(v[r]), float(g[r]))
            for name, r in rows.items()]


def build_report(track: Track, train: Train | None = None, params: SimParams | None = None, *,
                 stills: bool = True, still_size: tuple[int, int] = STILL_SIZE,
                 style=None) -> Report:
    """Measure, check and simulate ``track`` and collect the report.

    Parameters
    ----------
    track : Track
    train : Train, optional
        Default :class:`tcoaster.physics.Train`.
    params : SimParams, optional
        Simulation settings (default :class:`tcoaster.physics.SimParams`); the table of the
        statistics, the checks and the ride is sampled every ``params.ds`` m.
    stills : bool
        Render the three on-ride stills (:func:`tcoaster.render.ride.render_stills`).
    still_size : (int, int)
        Pixel size of each still.
    style : str or Style, optional
        Style of the stills (default: the track's).

    Returns
    -------
    Report
    """
    from .. import runtime
    from ..geometry.table import build_table
    from ..physics.simulation import simulate
    from ..styles import style_for_track
    from ..track.info import track_info
    from ..track.validate import validate

    train = train if train is not None else Train()
    params = params if params is not None else SimParams()
    sty = style_for_track(track, style) if stills else None  # a bad style fails first
    runtime.ensure_init()
    table = build_table(track, ds=params.ds)
    info = track_info(track, table)
    findings = validate(track, ds=params.ds, table=table)
    res = simulate(table, train, params, trace=True)
    series = report_series(table, res.trace_rows(0), train, params)
    moments = still_moments(series)
    images, note = [], ""
    if not stills:
        note = "stills not rendered (--no-stills)"
    elif not moments:
        note = "no stills: the ride ended before its first trace row"
    else:
        images, note = _render_stills(track, moments, train, params, still_size, sty)
    n = int(table.n_samples[0])
    return Report(track, train, params, info, findings, res.summary(0), series,
                  behavior_bands(track, table), np.array(table.position[0, :n]), moments,
                  images, note)


def _render_stills(track, moments, train, params, size, style) -> tuple[list, str]:
    """The on-ride stills at the moments' times (one simulation of the renderer's own, with
    the style's car); a train the renderer cannot place (``OptionError``, e.g. the style's
    longer cars do not fit behind the start of an open track) gives a note instead."""
    from . import ride

    try:
        images = ride.render_stills(
            track, [m.t for m in moments], size=tuple(size), style=style, camera="onride",
            world=True, hud=False, train=True, cars=len(train.cars),
            car_mass=float(train.cars[0].mass), rolling=params.rolling, drag=params.drag,
            initial_speed=params.initial_speed)
    except OptionError as err:
        return [], f"no stills: {err}"
    return [np.asarray(im, dtype=np.uint8) for im in images], ""


def output_kind(path) -> str:
    """``"html"`` or ``"png"`` from the output's suffix (``OptionError`` naming ``-o``)."""
    low = os.fspath(path).lower()
    if low.endswith(HTML_SUFFIXES):
        return "html"
    if low.endswith(PNG_SUFFIXES):
        return "png"
    raise OptionError(f"-o: expected a .html or .png file, found {os.fspath(path)!r}")


def write_report(report: Report, path) -> str:
    """Write ``report`` atomically as HTML or PNG (by the suffix of ``path``); returns the
    kind written."""
    from ..atomic import atomic_open
    from . import report_plots as rp

    kind = output_kind(path)
    if kind == "html":
        text = report_html(report)
        with atomic_open(os.fspath(path), "w") as fh:
            fh.write(text)
    else:
        data = rp.figure_png(rp.report_figure(report))
        with atomic_open(os.fspath(path), "wb") as fh:
            fh.write(data)
    return kind


# ---------------------------------------------------------------- HTML

_CSS = ("body{font-family:sans-serif;margin:1.5em auto;max-width:1100px;color:#222}"
        "table{border-collapse:collapse}td{padding:2px 10px 2px 0;vertical-align:top}"
        "td.k{color:#555}img{max-width:100%;height:auto}.stills{display:flex;gap:8px;"
        "flex-wrap:wrap}.stills figure{margin:0}figcaption{font-size:90%;color:#444}"
        "section{margin-bottom:1.5em}.clean{color:#060}.finding{color:#900}")


def png_data_uri(png: bytes) -> str:
    """``data:image/png;base64,...`` of PNG bytes."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def rgb_png(image: np.ndarray) -> bytes:
    """PNG bytes of an RGB uint8 image ``[H, W, 3]`` (exactly its pixels)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import image as mimage

    buf = io.BytesIO()
    mimage.imsave(buf, np.ascontiguousarray(image, dtype=np.uint8), format="png")
    return buf.getvalue()


def _table_html(rows: list[tuple[str, str]]) -> str:
    body = "".join(f"<tr><td class=k>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>"
                   for k, v in rows)
    return f"<table>{body}</table>"


def _img(png: bytes, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="{png_data_uri(png)}">'


def report_html(report: Report) -> str:
    """The report as one self-contained HTML document (no external references)."""
    from . import report_plots as rp

    name = html.escape(report.track.name)
    findings = findings_lines(report.findings)
    if findings:
        fhtml = (f"<p class=finding>{len(findings)} finding{'s' if len(findings) != 1 else ''}"
                 "</p><ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in findings) + "</ul>")
    else:
        fhtml = "<p class=clean>clean: no findings</p>"
    figs = {key: rp.figure_png(fig) for key, fig in rp.section_figures(report).items()}
    stills = "".join(
        f"<figure>{_img(rgb_png(im), MOMENT_TITLES[m.name])}<figcaption>"
        f"{html.escape(moment_caption(m))}</figcaption></figure>"
        for m, im in zip(report.moments, report.stills))
    if not report.stills:
        stills = f"<p>{html.escape(report.stills_note)}</p>"
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>tcoaster report: {name}</title><style>{_CSS}</style></head><body>",
        f"<h1>{name}</h1><p>{html.escape(inputs_line(report))}</p>",
        f'<section id="stats"><h2>Track statistics</h2>{_table_html(stats_lines(report.info))}'
        "</section>",
        f'<section id="summary"><h2>Ride summary</h2>'
        f"{_table_html(summary_lines(report.summary))}</section>",
        f'<section id="findings"><h2>Validation</h2>{fhtml}</section>',
        f'<section id="g-forces"><h2>G-forces against time</h2>'
        f"{_img(figs['g-forces'], 'g-forces against time')}</section>",
        f'<section id="profile"><h2>Speed and height along the track</h2>'
        f"{_img(figs['profile'], 'speed and height against arc length')}</section>",
        f'<section id="views"><h2>Top and side views, coloured by speed</h2>'
        f"{_img(figs['top'], 'top view')}{_img(figs['side'], 'side view')}</section>",
        f'<section id="stills"><h2>On-ride stills</h2><div class=stills>{stills}</div>'
        "</section>",
        "</body></html>", ""]
    return "\n".join(parts)


__all__ = ["HTML_SUFFIXES", "MOMENTS", "MOMENT_TITLES", "Moment", "PNG_SIZE", "PNG_SUFFIXES",
           "Report", "SECTIONS", "STILL_SIZE", "behavior_bands", "build_report", "output_kind",
           "report_html", "report_series", "still_moments", "write_report"]
