"""The schematic view (thesis Fig 5.30): lines, cubes, up vectors, selection, as PNG pixels."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from conftest import cli, straight, vertical_loop
from tcoaster import Segment, Track
from tcoaster.errors import OptionError
from tcoaster.render import schematic as sch


def load(path) -> np.ndarray:
    return cv2.imread(str(path))[:, :, ::-1]  # RGB


def mask(img, colour, tol=8):
    return np.all(np.abs(img.astype(int) - colour) <= tol, axis=-1)


def two_segment_track() -> Track:
    a = Segment((0, 1, 0), (10, 1, 0), (20, 1, 0), (30, 1, 0))
    b = Segment((30, 1, 0), (40, 1, 0), (50, 1, 0), (60, 1, 0))
    return Track("two", (a, b))


def test_top_view_draws_spline_cubes_and_first_key_biggest(tmp_path):
    out = tmp_path / "top.png"
    info = sch.render_schematic(two_segment_track(), out, camera="top", size=(600, 200))
    img = load(out)
    assert img.shape == (200, 600, 3) and info["selected"] is None
    red = mask(img, sch.FIRST_KEY)
    white = mask(img, sch.KEY)
    aux = mask(img, sch.AUX)
    assert red.sum() > 0 and white.sum() > 0 and aux.sum() > 0
    # the first key point (x = 0) is on the left and its cube is the biggest
    ys, xs = np.nonzero(red)
    assert xs.mean() < 100
    wy, wx = np.nonzero(white)
    right = wx > 500  # the last key point's cube at x = 60 m
    assert right.any() and red.sum() > 1.5 * right.sum()
    # the spline (under its collinear handle lines and the cubes) runs along the middle row
    row = img[100:101, 150:450]
    assert (~mask(row, sch.BACKGROUND, tol=2)).all()
    assert mask(row, sch.SPLINE, tol=30).sum() > 50 and mask(row, sch.HANDLE, tol=30).sum() > 50
    assert (~mask(img[90:91, 150:450], sch.BACKGROUND, tol=2)).sum() < 60  # thin lines only
    assert not mask(img, sch.SELECTED).any()


def test_selected_segment_is_highlighted_on_its_side_only(tmp_path):
    out = tmp_path / "sel.png"
    sch.render_schematic(two_segment_track(), out, camera="top", size=(600, 200), select=-1)
    yellow = mask(load(out), sch.SELECTED)
    assert yellow.sum() > 100
    xs = np.nonzero(yellow)[1]
    assert xs.min() > 250  # segment 1 spans the right half (x = 30..60 m)


def test_front_view_of_the_loop_shows_the_circle_and_up_vectors(tmp_path):
    out = tmp_path / "front.png"
    sch.render_schematic(vertical_loop(), out, camera="front", size=(400, 400))
    img = load(out)
    drawn = ~mask(img, sch.BACKGROUND, tol=2)
    ys, xs = np.nonzero(drawn)
    assert ys.max() - ys.min() > 300 and xs.max() - xs.min() > 300  # the 20 m circle fills it
    assert mask(img, sch.UP, tol=40).sum() > 50
    assert not drawn[200, 200]  # the centre of the circle stays empty


def test_cli_schematic_and_errors(tmp_path, capsys):
    out = tmp_path / "v.png"
    assert cli(["render", "loop", "--schematic", "--camera", "side", "-o", out, "--select",
                "2", "--size", "320x240"]) == 0
    assert load(out).shape == (240, 320, 3)
    capsys.readouterr()
    for argv, needle in ((["-o", tmp_path / "v.mp4"], ".png"),
                         (["-o", out, "--select", "9"], "out of range"),
                         (["-o", out, "--camera", "chase"], "schematic view takes")):
        assert cli(["render", "loop", "--schematic", *argv]) == 2
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1
    assert cli(["render", "loop", "-o", out, "--select", "1"]) == 2
    assert "only with --schematic" in capsys.readouterr().err


def test_bad_camera_in_api():
    with pytest.raises(OptionError):
        sch.render_schematic(straight(), "x.png", camera="onride")
