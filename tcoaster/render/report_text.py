"""The words of ``tcoaster report`` (``docs/report.md``): the sections' lines, shared by the
HTML page (:mod:`tcoaster.render.report`) and the PNG figure
(:mod:`tcoaster.render.report_plots`)."""
from __future__ import annotations

import math

#: Pixel size (width, height) of the one-figure PNG report.
PNG_SIZE = (1600, 2400)
#: Captions of the three stills (:data:`tcoaster.render.report.MOMENTS`).
MOMENT_TITLES = {"max_speed": "maximum speed", "max_g": "maximum vertical g",
                 "min_g": "minimum vertical g"}
#: Units of the summary keys (``tcoaster simulate``'s); every other key is in g.
SUMMARY_UNITS = {"ride_time_s": "s", "distance_m": "m", "max_speed_mps": "m/s",
                 "min_speed_mps": "m/s", "airtime_s": "s", "energy_lost_j": "J"}


def _num(value) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def summary_lines(summary: dict) -> list[tuple[str, str]]:
    """``(key, value with unit)`` of the ride summary, as ``tcoaster simulate`` prints it:
    the scalars, then with seats one line per seat (``seat LEFT,UP``: vertical, lateral and
    longitudinal max / min g over all cars, airtime) and the worst over the seats, and with
    a g filter its cutoff."""
    out = [("end_state", str(summary["end_state"]))]
    for key, value in summary.items():
        if key in ("end_state", "seats", "seats_worst", "g_filter_hz"):
            continue
        out.append((key, "n/a" if value is None else f"{value:.4g} {SUMMARY_UNITS.get(key, 'g')}"))
    for seat in summary.get("seats", ()):
        out.append((f"seat {seat['left']:g},{seat['up']:g} m",
                    f"vertical {_num(seat['max_g_vert'])} / {_num(seat['min_g_vert'])} g, "
                    f"lateral {_num(seat['max_g_lat'])} / {_num(seat['min_g_lat'])} g, "
                    f"longitudinal {_num(seat['max_g_long'])} / {_num(seat['min_g_long'])} g, "
                    f"airtime {_num(seat['airtime_s'])} s"))
    if "seats_worst" in summary:
        out.append(("seats_worst", ", ".join(f"{k} {_num(v)} g"
                                             for k, v in summary["seats_worst"].items())))
    if "g_filter_hz" in summary:
        out.append(("g_filter", f"{summary['g_filter_hz']:g} Hz (every g on this page: "
                                f"zero-phase 4th-order Butterworth low-pass)"))
    return out


def stats_lines(info: dict) -> list[tuple[str, str]]:
    """``(label, value)`` of :func:`tcoaster.track.info.format_info`'s lines."""
    from ..track.info import format_info

    out = []
    for line in format_info(info).splitlines():
        label, sep, value = line.partition(":")
        if sep and not line.startswith(" "):
            out.append((label.strip(), value.strip()))
        else:
            out.append(("", line.strip()))
    return out


def findings_lines(findings: list) -> list[str]:
    """One line per validate finding (``kind segment s = ... m: message``); none when clean."""
    return [f"{f.kind} segment {f.segment} s = {f.s_m:.2f} m: {f.message}" for f in findings]


def inputs_line(report) -> str:
    """The train and the main simulation settings in one line."""
    tr, p = report.train, report.params
    car = tr.cars[0]
    line = (f"{len(tr.cars)} cars x {car.mass:g} kg, {car.length:g} m (gap {car.gap:g} m); "
            f"rolling {p.rolling:g}, drag {p.drag:g} m^2, g {p.gravity:g} m/s^2, heartline "
            f"{p.heartline:g} m, dt {p.dt:g} s, {p.integrator}, {p.friction_model} friction")
    if p.seats:
        line += "; seats " + " ".join(f"{left:g},{up:g}" for left, up in p.seats) + " m"
    if p.g_filter_hz is not None:
        line += f"; g filtered at {p.g_filter_hz:g} Hz"
    return line


def moment_caption(m) -> str:
    """``maximum speed: t = 12.34 s, 25.1 m/s, 3.12 g``."""
    g = "n/a" if not math.isfinite(m.g_vert) else f"{m.g_vert:.2f} g"
    return f"{MOMENT_TITLES[m.name]}: t = {m.t:.2f} s, {m.v:.1f} m/s, {g}"
