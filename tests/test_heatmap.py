"""The sweep heatmap: stalled and timed-out variants are a neutral hatched grey with a legend
entry, never coloured by their metric (``tcoaster.physics.sweep.heatmap_figure``)."""
from __future__ import annotations

import numpy as np
import pytest

from tcoaster.physics.sweep import (NO_RIDE_HATCHES, Range, grid, heatmap_figure,
                                    plot_heatmap, require_pyplot)

NX, NY = 5, 4
STALLED, TIMEOUT, OFF_END = (3, 7), (11,), (15,)


def _table():
    """A 5 x 4 grid of car mass x rolling; ride times 60..80 s, two stalled cells with a
    'ride time' of 500 s (their stall time) and one timeout at 150 s."""
    t = dict(grid([Range("car-mass", 300.0, 900.0, NX), Range("rolling", 0.01, 0.05, NY)]))
    z = np.linspace(60.0, 80.0, NX * NY)
    ends = np.array(["completed"] * (NX * NY), dtype="<U11")
    ends[list(STALLED)], z[list(STALLED)] = "stalled", 500.0
    ends[list(TIMEOUT)], z[list(TIMEOUT)] = "timeout", 150.0
    ends[list(OFF_END)] = "ran_off_end"
    t["ride_time_s"], t["end_state"] = z, ends
    return t


def _cell_pixels(fig, ax, x, y, half=6):
    """RGB pixels of a (2 half)^2 window around data point (x, y) of the drawn figure."""
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float) / 255.0
    px, py = ax.transData.transform((x, y))
    r, c = int(round(img.shape[0] - py)), int(round(px))
    return img[r - half:r + half, c - half:c + half].reshape(-1, 3)


def test_stalled_cells_are_hatched_grey_not_coloured():
    table = _table()
    plt = require_pyplot()
    fig = heatmap_figure(table, "car-mass", "rolling", "ride_time_s", (NX, NY))
    try:
        ax = fig.axes[0]
        mesh = ax.collections[0]
        values = mesh.get_array()
        no_ride = np.zeros(NX * NY, bool)
        no_ride[list(STALLED + TIMEOUT)] = True
        # the colour mesh leaves the no-ride cells out, so they do not set the colour scale
        assert np.array_equal(np.ma.getmaskarray(values).ravel(), no_ride)
        assert mesh.norm.vmin == 60.0 and mesh.norm.vmax == 80.0
        # one hatched grey collection per no-ride state, one rectangle per cell
        coll = {c.get_gid(): c for c in ax.collections if c.get_gid()}
        for state, cells in (("stalled", STALLED), ("timeout", TIMEOUT)):
            c = coll[f"no_ride_{state}"]
            assert c.get_hatch() == NO_RIDE_HATCHES[state]
            assert len(c.get_paths()) == len(cells)
            face = c.get_facecolor()[0][:3]
            assert np.ptp(face) == 0.0  # grey: R = G = B
            # each rectangle is centred on its cell's grid point
            for path, cell in zip(c.get_paths(), cells):
                centre = path.get_extents().get_points().mean(axis=0)
                np.testing.assert_allclose(centre, (table["car-mass"][cell],
                                                    table["rolling"][cell]), rtol=1e-12)
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert labels == ["stalled (2): no ride, not coloured",
                          "timeout (1): no ride, not coloured", "ran_off_end (1)"]
        # pixels: a stalled cell is grey with darker hatch lines; a completed one its colour
        grey = _cell_pixels(fig, ax, table["car-mass"][3], table["rolling"][3])
        assert np.abs(grey - grey.mean(axis=1, keepdims=True)).max() < 0.02  # no hue
        assert grey.max() > 0.8 and grey.min() < 0.5  # light face and dark hatch strokes
        done = _cell_pixels(fig, ax, table["car-mass"][0], table["rolling"][0])
        want = np.array(mesh.cmap(mesh.norm(60.0))[:3])
        assert np.abs(done - want).max() < 0.01
    finally:
        plt.close(fig)


def test_scatter_marks_no_ride_points_grey(tmp_path):
    table = _table()
    plt = require_pyplot()
    fig = heatmap_figure(table, "car-mass", "rolling", "ride_time_s", None)
    try:
        ax = fig.axes[0]
        coloured = ax.collections[0]
        assert len(coloured.get_offsets()) == NX * NY - 3  # every point but the no-ride ones
        assert coloured.norm.vmax == 80.0
        coll = {c.get_gid(): c for c in ax.collections if c.get_gid()}
        assert len(coll["no_ride_stalled"].get_offsets()) == 2
        assert coll["no_ride_timeout"].get_hatch() == "xxx"
    finally:
        plt.close(fig)
    out = tmp_path / "h.png"
    plot_heatmap(str(out), table, "car-mass", "rolling", "ride_time_s", (NX, NY))
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_all_completed_has_no_legend():
    table = _table()
    table["end_state"][:] = "completed"
    plt = require_pyplot()
    fig = heatmap_figure(table, "car-mass", "rolling", "ride_time_s", (NX, NY))
    try:
        assert fig.legends == [] and not np.ma.getmaskarray(fig.axes[0].collections[0]
                                                            .get_array()).any()
        assert fig.axes[0].collections[0].norm.vmax == pytest.approx(500.0)
    finally:
        plt.close(fig)
