"""Figures of an optimization run: convergence, and the ride's g before and after."""
from __future__ import annotations

import numpy as np

from ..atomic import atomic_open
from ..geometry.table import build_table
from ..physics.simulation import SimParams, Train, simulate
from ..track.model import Track
from .rider import rider_g


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str) -> None:
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=100)


def plot_convergence(path: str, log: list[dict]) -> None:
    """Best-so-far and median objective per generation (log scale where positive)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    gen = [r["generation"] for r in log]
    best = np.array([r["best"] for r in log], dtype=float)
    median = np.array([r["median"] for r in log], dtype=float)
    ax.plot(gen, best, label="best so far", color="tab:blue")
    ax.plot(gen, median, label="generation median", color="tab:orange", alpha=0.7)
    finite = np.concatenate([best[np.isfinite(best)], median[np.isfinite(median)]])
    if finite.size and (finite > 0).all():
        ax.set_yscale("log")
    ax.set_xlabel("generation")
    ax.set_ylabel("objective")
    ax.set_title("tcoaster optimize: convergence")
    ax.legend()
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def ride_profile(track: Track, train: Train, params: SimParams) -> dict[str, np.ndarray]:
    """The first car's heartline vertical and lateral g against its arc position (m)."""
    table = build_table(track, ds=params.ds)
    rows = simulate(table, train, params, trace=True).trace_rows(0)
    g = rider_g(table, 0, rows, train, params)
    return {"s": g.position[:, 0], "vert": g.vert[:, 0], "lat": g.lat[:, 0],
            "time": g.time}


def plot_before_after(path: str, start: Track, result: Track, train: Train,
                      params: SimParams) -> None:
    """Vertical and lateral g (first car, heartline) against arc length, start vs result."""
    plt = _pyplot()
    a, b = ride_profile(start, train, params), ride_profile(result, train, params)
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for ax, key, label in ((axes[0], "vert", "vertical g"), (axes[1], "lat", "lateral g")):
        ax.plot(a["s"], a[key], ".", ms=1.5, label="start", color="0.55")
        ax.plot(b["s"], b[key], ".", ms=1.5, label="result", color="tab:red")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(markerscale=6)
    axes[1].set_xlabel("arc length of the first car's midpoint (m)")
    axes[0].set_title(f"{result.name}: g at the heartline, start vs result")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def write_log(path: str, log: list[dict]) -> None:
    """The per-generation log as CSV (``generation, best, median, sigma, evaluations,
    seconds, feasible``), atomically."""
    import csv

    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        cols = ("generation", "best", "median", "sigma", "evaluations", "seconds", "feasible")
        w.writerow(cols)
        for r in log:
            w.writerow([r["generation"]] + [f"{r[c]:.9g}" for c in cols[1:4]]
                       + [r["evaluations"], f"{r['seconds']:.3f}", r["feasible"]])


__all__ = ["plot_before_after", "plot_convergence", "ride_profile", "write_log"]
