"""G-forces where the riders sit, along a traced ride, from the table's frame (NumPy).

The simulator's summary holds whole-ride extrema; the optimizer's per-segment goals and
autobank need the g of every car at every trace row, and where on the track it was. This module
evaluates the analytic heartline formula of ``docs/physics.md`` at each car's midpoint for each
trace row, with the same frame terms as the kernel (:func:`tcoaster.physics.prep.heartline_terms`):
``a = a_t (t + h u') + v^2 (kappa + h u'')``, ``f = a - g_vec``, vertical ``f.u / g``, lateral
``f.b / g`` (+ = the rider's left), longitudinal ``f.t / g``. Values are read at the nearest
sample (``ds``) and at the trace rows' times (``trace_every``), so extrema between rows are
missed; the summary's whole-ride extrema come from every step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.prep import _periodic_gradient, frame_smoothing, heartline_terms
from ..physics.simulation import SimParams, Train


@dataclass(frozen=True)
class RiderG:
    """Per trace row ``r`` and car ``c``: where the car's midpoint was and its heartline g.

    ``segment[r, c]`` (-1 off the track), ``position[r, c]`` (m, folded on a circuit),
    ``vert``/``lat``/``long[r, c]`` (g, NaN off the track), ``speed[r]`` (m/s), ``time[r]``
    (s)."""

    segment: np.ndarray
    position: np.ndarray
    vert: np.ndarray
    lat: np.ndarray
    long: np.ndarray
    speed: np.ndarray
    time: np.ndarray


def frame_terms(table, k: int, width: float | None = None) -> dict[str, np.ndarray]:
    """Per-sample frame projections of track ``k`` (``[n_samples]`` each): ``ty``, ``uy``,
    ``by``, ``ku``, ``kb`` and the heartline terms ``dut``, ``dub``, ``ddut``, ``dduu``,
    ``ddub`` (``docs/physics.md``, "G-forces"), with the roll-rate smoothing ``width`` (m;
    default: the simulator's own for this track, :func:`tcoaster.physics.prep.frame_smoothing`)."""
    n = int(table.n_samples[k])
    ds, closed = float(table.ds[k]), bool(table.closed[k])
    t, u = table.tangent[k, :n], table.up[k, :n]
    b = np.cross(u, t)  # TrackTable.binormal of this track alone
    kap = table.curvature[k, :n]
    ku, kb = (kap * u).sum(-1), (kap * b).sum(-1)
    tau = (_periodic_gradient(u, ds, closed) * b).sum(-1)
    if width is None:
        width = frame_smoothing(table.tracks[k])  # the simulator's own smoothing
    dut, dub, ddut, dduu, ddub = heartline_terms(ku, kb, tau, ds, closed, width)
    return {"ty": t[:, 1], "uy": u[:, 1], "by": b[:, 1], "ku": ku, "kb": kb, "dut": dut,
            "dub": dub, "ddut": ddut, "dduu": dduu, "ddub": ddub}


def car_midpoints(train: Train) -> np.ndarray:
    """Distance (m) from the train's front to each car's midpoint."""
    out, front = [], 0.0
    for car in train.cars:
        out.append(front + car.length / 2.0)
        front += car.length + car.gap
    return np.array(out)


def rider_g(table, k: int, rows: np.ndarray, train: Train, params: SimParams,
            terms: dict[str, np.ndarray] | None = None) -> RiderG:
    """Heartline g of every car of ``train`` at every trace row ``rows[n, 14]`` of track ``k``
    (``params.heartline`` m above the track, ``params.gravity``). With ``params.g_filter_hz``
    each car's series is low-passed as the simulator's summary is
    (:func:`tcoaster.physics.gfilter.lowpass`, the rows taken as ``params.trace_every``
    apart; a car's values while its midpoint is off an open track are of the nearest end's
    sample, then masked)."""
    terms = terms if terms is not None else frame_terms(table, k)
    n = int(table.n_samples[k])
    ds, length, closed = float(table.ds[k]), float(table.length[k]), bool(table.closed[k])
    x = rows[:, 1:2] - car_midpoints(train)[None, :]
    if closed:
        x = np.mod(x, length)
    on = (x >= 0.0) & (x <= length)
    idx = np.clip(np.rint(np.clip(x, 0.0, length) / ds).astype(np.int64), 0, n - 1)
    c = {name: arr[idx] for name, arr in terms.items()}
    h, g = params.heartline, params.gravity
    v2, at = (rows[:, 2] ** 2)[:, None], rows[:, 3:4]
    vert = (v2 * (c["ku"] + h * c["dduu"]) + g * c["uy"]) / g
    lat = (at * h * c["dub"] + v2 * (c["kb"] + h * c["ddub"]) + g * c["by"]) / g
    lon = (at * (1.0 + h * c["dut"]) + v2 * h * c["ddut"] + g * c["ty"]) / g
    seg = np.where(on, table.segment[k, idx], -1)

    if params.g_filter_hz is not None and len(rows) > 1:  # the g the summary reports: filtered
        from ..physics.gfilter import lowpass

        rate = 1.0 / params.trace_every
        vert, lat, lon = (lowpass(a, rate, float(params.g_filter_hz), axis=0)
                          for a in (vert, lat, lon))

    def off(a):
        return np.where(on, a, np.nan)

    return RiderG(seg, np.clip(x, 0.0, length), off(vert), off(lat), off(lon), rows[:, 2],
                  rows[:, 0])


__all__ = ["RiderG", "car_midpoints", "frame_terms", "rider_g"]
