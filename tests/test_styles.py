"""Style files: bundled styles load, validation names file and field, generators, cars."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tcoaster.errors import OptionError
from tcoaster.resources import bundled_styles
from tcoaster.styles import (StyleError, beam_mesh, circle_profile, load_style, resolve_style,
                             transform_car)

BASE = """\
name = "mini"
[[rails]]
name = "a"
points = [[0.1, 0.0], [0.0, 0.1], [-0.1, 0.0]]
normals = [[1, 0], [0, 1], [-1, 0]]
[[sleepers]]
name = "s"
vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
normals = [[0, 0, 1], [0, 0, 1], [0, 0, 1]]
triangles = [[0, 1, 2]]
[geometry.track]
rails = ["a"]
[[lod]]
seglines = 8
sleepers = [{ mesh = "s", spacing = 1.0 }]
[[lod]]
seglines = 4
"""


def _write(tmp_path, text, name="mini.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_every_bundled_style_loads():
    styles = bundled_styles()
    assert {"default", "triangular", "inverted", "bluefire"} <= set(styles)
    for name, path in styles.items():
        st = load_style(path)
        assert st.name == name
        assert "track" in st.geometries
        assert st.n_levels >= 2
        for i in range(1, st.n_levels):
            assert st.lod[i - 1].seglines % st.lod[i].seglines == 0
        assert st.car.length > 0
        for lv in range(st.n_levels):
            for rail in st.rails:
                assert st.rail_profile(lv, rail).edge_count >= 3
    assert resolve_style("inverted").train_side == "below"
    assert resolve_style("triangular").train_side == "above"


def test_minimal_style_and_defaults(tmp_path):
    st = load_style(_write(tmp_path, BASE))
    assert st.rails["a"].edge_count == 3
    assert st.lod[0].sleepers[0].offset == 0.5      # default: half the spacing
    assert st.lod[0].support_edges == 12
    assert st.geometry("none") is None
    assert st.geometry("station").name == "track"   # unknown names draw as track
    np.testing.assert_allclose(st.level_thresholds(), [st.lod_distance])
    assert st.car.source == "box"


@pytest.mark.parametrize("change, field", [
    (lambda t: "colour = [1, 0, 0]\n" + t, "colour"),
    (lambda t: t + "colour = [1, 0, 0]\n", "lod[1].colour"),
    (lambda t: "lod_distance = 'far'\n" + t, "lod_distance"),
    (lambda t: "lod_distance = -5.0\n" + t, "lod_distance"),
    (lambda t: t.replace('points = [[0.1, 0.0], [0.0, 0.1], [-0.1, 0.0]]',
                         'circle = { radius = -0.2, edges = 8 }').replace(
        'normals = [[1, 0], [0, 1], [-1, 0]]\n', ''), "rails[0].circle.radius"),
    (lambda t: t.replace("normals = [[1, 0], [0, 1], [-1, 0]]", "normals = [[1, 0], [0, 1]]"),
     "rails[0].normals"),
    (lambda t: t.replace("seglines = 4", "seglines = 3"), "lod[1].seglines"),
    (lambda t: t.replace("[geometry.track]", "[geometry.station]"), "geometry.track"),
    (lambda t: t.replace("triangles = [[0, 1, 2]]", "triangles = [[0, 1, 3]]"),
     "sleepers[0].triangles[0][2]"),
    (lambda t: t.replace('mesh = "s"', 'mesh = "nope"'), "lod[0].sleepers[0].mesh"),
    (lambda t: t.replace("[[0.1, 0.0], [0.0, 0.1], [-0.1, 0.0]]",
                         "[[-0.1, 0.0], [0.0, 0.1], [0.1, 0.0]]"), "rails[0].points"),
    (lambda t: t.replace('rails = ["a"]', 'rails = ["b"]'), "geometry.track.rails[0]"),
    (lambda t: t.replace("spacing = 1.0", "spacing = 0"), "lod[0].sleepers[0].spacing"),
    (lambda t: t.replace("seglines = 8", "seglines = 8.5"), "lod[0].seglines"),
    (lambda t: t + "[support]\nradius = 0.0\n", "support.radius"),
    (lambda t: t + "[colors]\nrail = [2, 0, 0]\n", "colors.rail"),
    (lambda t: t.replace("seglines = 4", "seglines = 4\nrail_edges = { a = 5 }"),
     "lod[1].rail_edges.a"),
    (lambda t: t + "[car]\nobj = 'missing.obj'\n", "car.obj"),
    (lambda t: t + "[car]\nbox = { min = [0, 0, 0], max = [1, 1, 0] }\n", "car.box.max"),
    (lambda t: t + "oops = = 1\n", "toml"),
])
def test_validation_errors_name_file_and_field(tmp_path, change, field):
    path = _write(tmp_path, change(BASE))
    with pytest.raises(StyleError) as info:
        load_style(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: {field}: expected "), msg
    assert ", found " in msg
    assert info.value.field == field


def test_resolve_style_unknown_name():
    with pytest.raises(OptionError, match="bundled: .*triangular"):
        resolve_style("no-such-style")


def test_circle_profiles_smooth_and_flat():
    pts, nrm = circle_profile((0.5, -0.2), 0.1, 6, flat=False)
    assert pts.shape == (6, 2)
    np.testing.assert_allclose(np.linalg.norm(pts - [0.5, -0.2], axis=1), 0.1)
    np.testing.assert_allclose(nrm, (pts - [0.5, -0.2]) / 0.1, atol=1e-12)
    pts, nrm = circle_profile((0.0, 0.0), 1.0, 6, flat=True)   # thesis Fig 5.7 b: 12 and 12
    assert pts.shape == (12, 2) and nrm.shape == (12, 2)
    # every edge between distinct points is flat: both ends share the face normal
    for i in range(12):
        j = (i + 1) % 12
        if np.linalg.norm(pts[i] - pts[j]) > 1e-12:
            np.testing.assert_allclose(nrm[i], nrm[j], atol=1e-12)
            mid = 0.5 * (pts[i] + pts[j])
            np.testing.assert_allclose(nrm[i], mid / np.linalg.norm(mid), atol=1e-12)


def test_flat_box_rail_counts_edges_not_points():
    spine = resolve_style("default").rails["spine"]
    assert len(spine.points) == 8
    assert spine.edge_count == 4


def test_beam_is_four_sided_and_outward():
    v, n, t = beam_mesh((0.5, 0, 0), (-0.5, 0, 0), 0.1, 0.2)
    assert v.shape == (16, 3) and t.shape == (8, 3)
    face = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    assert np.all(np.einsum("ij,ij->i", face, n[t[:, 0]]) > 0)
    assert np.allclose(np.abs(v[:, 1:]).max(axis=0), [0.05, 0.1]) or \
        np.allclose(np.abs(v[:, 1:]).max(axis=0), [0.1, 0.05])


def test_obj_car_translate_scale_rotate_length(tmp_path):
    # a 4 x 1 x 1 box along x; thesis 5.6.1: translate, then scale, then rotate about Y
    obj = tmp_path / "car.obj"
    corners = [(x, y, z) for x in (0, 4) for y in (0, 1) for z in (0, 1)]
    lines = [f"v {x} {y} {z}" for x, y, z in corners]
    lines += ["f 1 2 4 3", "f 5 7 8 6", "f 1 5 6 2", "f 3 4 8 7", "f 1 3 7 5", "f 2 6 8 4"]
    obj.write_text("\n".join(lines) + "\n")
    text = BASE + ("[car]\nobj = 'car.obj'\ntranslate = [1.0, 0.0, 0.0]\nscale = 0.5\n"
                   "rotate_y_deg = 90.0\n")
    st = load_style(_write(tmp_path, text))
    assert st.car.triangles.shape == (12, 3)
    assert math.isclose(st.car.length, 2.0, abs_tol=1e-12)     # 0.5 * 4, now along z
    assert math.isclose(st.car.front, -0.5, abs_tol=1e-12)     # x = 0 -> 0.5 * 1 -> z = -0.5
    v, _ = transform_car(np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]),
                         (1.0, 0.0, 0.0), 0.5, 90.0)
    np.testing.assert_allclose(v, [[0.0, 0.0, -0.5]], atol=1e-12)


def test_default_box_car_length():
    car = resolve_style("triangular").car
    assert math.isclose(car.length, 2.4) and math.isclose(car.front, 0.0)


def test_single_level_style(tmp_path):
    text = BASE.replace("[[lod]]\nseglines = 4\n", "")
    st = load_style(_write(tmp_path, text))
    assert st.n_levels == 1 and st.level_thresholds().shape == (0,)
