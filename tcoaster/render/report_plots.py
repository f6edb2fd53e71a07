"""The figures of ``tcoaster report`` (matplotlib, Agg backend; ``docs/report.md``).

Each ``draw_*`` function draws one panel onto given axes, so the HTML page (one figure per
section, :func:`section_figures`) and the one-figure PNG (:func:`report_figure`,
:data:`tcoaster.render.report_text.PNG_SIZE` pixels) show the same plots.
"""
from __future__ import annotations

import io
import textwrap

import numpy as np

#: Colours of the behaviour bands (plain ``track`` has none).
BEHAVIOR_COLORS = {"lift": "tab:blue", "brake": "tab:red", "boost": "tab:orange",
                   "station": "tab:green", "shuttle_station": "tab:olive"}
#: Colour map of speed in the top and side views.
SPEED_CMAP = "plasma"
#: Labels and colours of the three g axes.
G_AXES = (("vert", "vertical g", "tab:blue"), ("lat", "lateral g (+ left)", "tab:green"),
          ("long", "longitudinal g (+ forward)", "tab:purple"))
#: Resolution of every figure (dots per inch).
DPI = 100


def pyplot():
    """matplotlib.pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_png(fig) -> bytes:
    """PNG bytes of ``fig`` at :data:`DPI` (its exact pixel size); closes the figure."""
    plt = pyplot()
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=DPI)
    finally:
        plt.close(fig)
    return buf.getvalue()


def _empty(ax, text: str = "no trace rows: the ride ended at once") -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


def draw_g(axes, series: dict) -> None:
    """Vertical, lateral and longitudinal g against time on three axes: the heartline values
    (first car, coloured) over the track values (trace, grey); airtime shaded on all three."""
    t = series["t"]
    for ax, (key, label, color) in zip(axes, G_AXES):
        ax.plot(t, series[f"g_{key}"], color="0.6", lw=0.8, label="track (h = 0)",
                gid=f"track_{key}")
        ax.plot(t, series[f"hl_{key}"], color=color, lw=1.0, label="heartline",
                gid=f"heartline_{key}")
        if series["airtime"].any():
            ax.fill_between(t, 0, 1, where=series["airtime"], color="gold", alpha=0.35,
                            transform=ax.get_xaxis_transform(), step="mid", lw=0,
                            label="airtime")
        ax.axhline(0.0, color="0.3", lw=0.5)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if len(t) == 0:
            _empty(ax)
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("ride time (s)")


def _broken(s: np.ndarray, length: float, *ys: np.ndarray):
    """``s`` and ``ys`` with a NaN inserted where ``s`` wraps round a circuit."""
    cut = np.nonzero(np.abs(np.diff(s)) > 0.5 * length)[0] + 1
    return [np.insert(np.asarray(a, dtype=np.float64), cut, np.nan) for a in (s, *ys)]


def _bands(ax, bands: list, seen: set) -> None:
    for s0, s1, kind in bands:
        label = kind if kind not in seen else None
        seen.add(kind)
        ax.axvspan(s0, s1, color=BEHAVIOR_COLORS.get(kind, "0.8"), alpha=0.18, lw=0,
                   label=label)


def draw_profile(ax_speed, ax_height, series: dict, bands: list, length: float) -> None:
    """Speed and height of the first car's front against arc length, behaviour bands behind."""
    s, v, y = _broken(series["s"], length, series["v"], series["y"])
    seen: set = set()
    for ax in (ax_speed, ax_height):
        _bands(ax, bands, seen)
        ax.grid(alpha=0.3)
        ax.set_xlim(0.0, length)
    ax_speed.plot(s, v, color="tab:red", lw=1.0, gid="speed")
    ax_height.plot(s, y, color="tab:brown", lw=1.0, gid="height")
    ax_speed.set_ylabel("speed (m/s)")
    ax_height.set_ylabel("height y (m)")
    ax_height.set_xlabel("arc length of the first car's front (m)")
    if bands:
        ax_speed.legend(loc="upper right", fontsize=8, ncol=len(seen))
    if len(series["t"]) == 0:
        _empty(ax_speed)


def side_axis(centreline: np.ndarray) -> int:
    """The horizontal axis of the side view: 0 (x) or 2 (z), whichever the track spans more."""
    span = centreline.max(axis=0) - centreline.min(axis=0)
    return 2 if span[2] > span[0] else 0


def _vmax(series: dict) -> float:
    v = series["v"]
    return float(v.max()) if len(v) and v.max() > 0 else 1.0


def draw_view(ax, centreline: np.ndarray, series: dict, which: str, vmax: float):
    """``which`` = ``"top"`` (x right, z down: looking down -y) or ``"side"`` (height against
    x or z, :func:`side_axis`): the traced first car's front coloured by speed (0..``vmax``
    m/s) over the grey centreline. Returns the scatter (for a colour bar)."""
    ix, iy = (0, 2) if which == "top" else (side_axis(centreline), 1)
    ax.plot(centreline[:, ix], centreline[:, iy], color="0.8", lw=2.5, zorder=1)
    keys = "xyz"
    sc = ax.scatter(series[keys[ix]], series[keys[iy]], c=series["v"], cmap=SPEED_CMAP, s=2,
                    vmin=0.0, vmax=vmax, zorder=2, lw=0)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.set_xlabel(f"{keys[ix]} (m)")
    if which == "top":
        ax.invert_yaxis()
        ax.set_ylabel("z (m)")
        ax.set_title("top view (looking down)", fontsize=10)
    else:
        ax.set_ylabel("height y (m)")
        ax.set_title("side view", fontsize=10)
    return sc


def draw_still(ax, image, caption: str) -> None:
    """One on-ride still with its caption (no axes)."""
    ax.imshow(image, interpolation="nearest")
    ax.set_title(caption, fontsize=9)
    ax.set_axis_off()


def _length(report) -> float:
    return float(report.info["length_m"])


def g_title(report) -> str:
    """The g panel's title: what is plotted, and the filter's cutoff when the g are filtered."""
    hz = report.params.g_filter_hz
    return "g-forces, heartline (first car) and track" + \
        ("" if hz is None else f", low-passed at {hz:g} Hz")


def section_figures(report) -> dict:
    """The HTML page's figures: ``g-forces``, ``profile``, ``top`` and ``side``."""
    plt = pyplot()
    name = report.track.name
    out = {}
    fig, axes = plt.subplots(3, 1, figsize=(11, 7.5), sharex=True, layout="constrained")
    draw_g(axes, report.series)
    axes[0].set_title(f"{name}: {g_title(report)}", fontsize=10)
    out["g-forces"] = fig
    fig, (a, b) = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True, layout="constrained")
    draw_profile(a, b, report.series, report.bands, _length(report))
    out["profile"] = fig
    for which in ("top", "side"):
        fig, ax = plt.subplots(figsize=(5.4, 4.6), layout="constrained")
        sc = draw_view(ax, report.centreline, report.series, which, _vmax(report.series))
        fig.colorbar(sc, ax=ax, label="speed (m/s)", shrink=0.8)
        out[which] = fig
    return out


def _text_panel(ax, title: str, lines: list[str], max_lines: int = 16, width: int = 52) -> None:
    wrapped: list[str] = []
    for line in lines:
        wrapped += textwrap.wrap(line, width, subsequent_indent="    ") or [""]
    if len(wrapped) > max_lines:
        more = len(wrapped) - (max_lines - 1)
        wrapped = wrapped[:max_lines - 1] + [f"... {more} more lines (see the HTML report)"]
    ax.set_axis_off()
    ax.set_title(title, fontsize=11, loc="left")
    ax.text(0.0, 1.0, "\n".join(wrapped), va="top", ha="left", family="monospace",
            fontsize=9, transform=ax.transAxes)


def report_figure(report):
    """The whole report as one figure of :data:`tcoaster.render.report_text.PNG_SIZE` pixels:
    statistics, summary and findings; the g-forces; speed and height; the two views; the
    stills."""
    from . import report_text as rep

    plt = pyplot()
    w, h = rep.PNG_SIZE
    fig = plt.figure(figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(8, 3, height_ratios=[2.0, 1.3, 1.3, 1.3, 1.2, 1.2, 3.0, 2.4])
    fig.suptitle(f"tcoaster report: {report.track.name}\n{rep.inputs_line(report)}",
                 fontsize=12)
    _text_panel(fig.add_subplot(grid[0, 0]), "Track statistics",
                [f"{k + ':' if k else ''} {v}".strip() for k, v in rep.stats_lines(report.info)])
    _text_panel(fig.add_subplot(grid[0, 1]), "Ride summary",
                [f"{k:<16} {v}" for k, v in rep.summary_lines(report.summary)])
    findings = rep.findings_lines(report.findings)
    _text_panel(fig.add_subplot(grid[0, 2]), "Validation",
                [f"{len(findings)} findings"] + findings if findings else ["clean: no findings"])
    g_axes = [fig.add_subplot(grid[1, :])]
    g_axes += [fig.add_subplot(grid[i, :], sharex=g_axes[0]) for i in (2, 3)]
    draw_g(g_axes, report.series)
    a = fig.add_subplot(grid[4, :])
    draw_profile(a, fig.add_subplot(grid[5, :], sharex=a), report.series, report.bands,
                 _length(report))
    views = [fig.add_subplot(grid[6, 0:2]), fig.add_subplot(grid[6, 2])]
    for ax, which in zip(views, ("top", "side")):
        sc = draw_view(ax, report.centreline, report.series, which, _vmax(report.series))
    fig.colorbar(sc, ax=views, label="speed (m/s)", shrink=0.8)
    for i in range(3):
        ax = fig.add_subplot(grid[7, i])
        if i < len(report.stills):
            m = report.moments[i]
            draw_still(ax, report.stills[i], rep.moment_caption(m))
        else:
            ax.set_axis_off()
            if i == 0:
                ax.text(0.0, 0.5, report.stills_note, transform=ax.transAxes)
    return fig


__all__ = ["BEHAVIOR_COLORS", "draw_g", "draw_profile", "draw_still", "draw_view", "g_title",
           "figure_png", "report_figure", "section_figures", "side_axis"]
