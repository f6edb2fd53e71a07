"""The Taichi rasterizer (tcoaster.render.raster) against analytic and NumPy expectations."""
from __future__ import annotations

import numpy as np
import pytest

from tcoaster.errors import OptionError
from tcoaster.render.raster import (DESIGNS, Rasterizer, kernels_compiled, look_at,
                                    orthographic, perspective)

WHITE = (1.0, 1.0, 1.0)


def mesh(tris, color=WHITE, normal=(0.0, 0.0, 1.0)):
    """Vertices, normals, colours and indices for a list of triangles (3 points each)."""
    v = np.asarray(tris, dtype=np.float64).reshape(-1, 3)
    n = np.tile(np.asarray(normal, dtype=float), (len(v), 1))
    c = np.tile(np.asarray(color, dtype=float), (len(v), 1))
    return v, n, c, np.arange(len(v)).reshape(-1, 3)


def join(*meshes):
    vs, ns, cs, ids, base = [], [], [], [], 0
    for v, n, c, i in meshes:
        vs.append(v)
        ns.append(n)
        cs.append(c)
        ids.append(i + base)
        base += len(v)
    return np.concatenate(vs), np.concatenate(ns), np.concatenate(cs), np.concatenate(ids)


def flat(**kw):
    """Unlit shading: the albedo itself (ambient 1, no sun)."""
    return dict(ambient=1.0, sun_intensity=0.0, **kw)


def project(points, view, proj, w, h):
    """Screen pixels (x right, y down) of world points (all in front of the camera)."""
    p = np.c_[np.asarray(points, float), np.ones(len(points))] @ (proj @ view).T
    ndc = p[:, :3] / p[:, 3:]
    return np.c_[(ndc[:, 0] + 1) * 0.5 * w, (1 - ndc[:, 1]) * 0.5 * h]


def snap(points):
    """Screen points on the rasterizer's 1/16-pixel grid."""
    return np.round(np.asarray(points) * 16.0) / 16.0


def polygon_mask(poly, w, h):
    """Pixel centres inside a convex screen polygon (NumPy reference rasterizer)."""
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    poly = np.asarray(poly)
    area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    inside = np.ones((h, w), bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        e = (b[0] - a[0]) * (ys - a[1]) - (b[1] - a[1]) * (xs - a[0])
        inside &= (e * np.sign(area)) >= 0
    return inside


def covered(img, background=(0, 0, 0)):
    return np.any(img != np.asarray(background, np.uint8), axis=2)


@pytest.fixture(scope="module", params=DESIGNS)
def design(request):
    return request.param


def test_matrices():
    view = look_at((1.0, 2.0, 3.0), (1.0, 2.0, -7.0))
    assert np.allclose(view @ [1.0, 2.0, -7.0, 1.0], [0.0, 0.0, -10.0, 1.0])
    proj = perspective(90.0, 2.0, 1.0, 100.0)
    near = proj @ [0.0, 0.0, -1.0, 1.0]
    far = proj @ [0.0, 0.0, -100.0, 1.0]
    assert np.isclose(near[2] / near[3], -1.0) and np.isclose(far[2] / far[3], 1.0)
    edge = proj @ [2.0, 1.0, -1.0, 1.0]  # 90 deg vertical fov, aspect 2: corner of the image
    assert np.allclose(edge[:2] / edge[3], [1.0, 1.0])
    ortho = orthographic(2.0, 1.0, 0.5, 10.0)
    assert np.allclose(ortho @ [2.0, -1.0, -0.5, 1.0], [1.0, -1.0, -1.0, 1.0])
    with pytest.raises(OptionError):
        look_at((0, 0, 0), (0, 5, 0))
    with pytest.raises(OptionError):
        perspective(60, 1, 0.0, 10)


def test_big_triangle_area(design):
    size = 256
    view = look_at((0.0, 0.0, 0.0), (0.0, 0.0, -1.0))
    proj = perspective(60.0, 1.0, 0.1, 100.0)
    tri = [(-2.0, -1.5, -4.0), (2.5, -1.0, -5.0), (-0.5, 2.0, -6.0)]
    img = Rasterizer(size, size, design=design).render(*mesh(tri), view, proj, **flat())
    s = project(tri, view, proj, size, size)
    area = 0.5 * abs((s[1, 0] - s[0, 0]) * (s[2, 1] - s[0, 1])
                     - (s[2, 0] - s[0, 0]) * (s[1, 1] - s[0, 1]))
    assert area > 5000
    assert abs(covered(img).sum() - area) <= 0.005 * area
    # centres exactly on an edge may go either way in the inclusive reference
    assert np.sum(covered(img) != polygon_mask(snap(s), size, size)) <= 2


def test_shared_edge_no_gaps_or_double_cover(design):
    """A quad split along a diagonal that runs through pixel centres: each centre belongs to
    exactly one of the two triangles (top-left style tie rule), none is lost."""
    size = 64
    view, proj = np.eye(4), orthographic(1.0, 1.0, 0.1, 10.0)

    def ndc(x, y):  # the world point drawn at screen pixel coordinates (x, y)
        return (x / 32.0 - 1.0, 1.0 - y / 32.0, -1.0)

    a, b, c, d = ndc(8.5, 8.5), ndc(5.2, 60.1), ndc(56.5, 40.5), ndc(60.3, 3.7)
    r = Rasterizer(size, size, design=design)
    m1 = covered(r.render(*mesh([a, b, c]), view, proj, cull_backfaces=False, **flat()))
    m2 = covered(r.render(*mesh([a, c, d]), view, proj, cull_backfaces=False, **flat()))
    both = r.render(*join(mesh([a, b, c], (1.0, 0.0, 0.0)), mesh([a, c, d], (0.0, 0.0, 1.0))),
                    view, proj, cull_backfaces=False, **flat())
    assert not (m1 & m2).any()
    assert np.array_equal(m1 | m2, covered(both))
    assert np.array_equal(both[..., 0] == 255, m1)
    on_edge = [(8 + 3 * k, 8 + 2 * k) for k in range(1, 16)]  # (x, y) centres on a-c
    assert all(m1[y, x] != m2[y, x] for x, y in on_edge)
    s = project([a, b, c, d], view, proj, size, size)
    assert np.sum((m1 | m2) != polygon_mask(snap(s), size, size)) <= 2


def test_watertight_fan(design):
    """Slanted triangles fanned around an inner point: no centre is covered twice or lost."""
    size = 64
    view, proj = np.eye(4), orthographic(1.0, 1.0, 0.1, 10.0)
    rng = np.random.default_rng(11)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 13))
    radii = rng.uniform(0.5, 0.95, 13)
    ring = np.c_[radii * np.cos(angles), radii * np.sin(angles), -np.ones(13)]
    centre = np.array([0.0123, -0.0456, -1.0])
    r = Rasterizer(size, size, design=design)
    count = np.zeros((size, size), int)
    tris = []
    for i in range(13):
        tri = [centre, ring[i], ring[(i + 1) % 13]]
        tris.append(tri)
        count += covered(r.render(*mesh(tri), view, proj, cull_backfaces=False, **flat()))
    assert count.max() == 1
    whole = covered(r.render(*mesh(np.concatenate(tris)), view, proj, cull_backfaces=False,
                             **flat()))
    assert np.array_equal(whole, count == 1)
    assert whole.sum() > 1000


def test_z_order(design):
    size = 64
    view = look_at((0.0, 0.0, 3.0), (0.0, 0.0, 0.0))
    proj = perspective(60.0, 1.0, 0.1, 50.0)
    near = mesh([(-1, -1, 0.5), (1, -1, 0.5), (0, 1, 0.5)], (1.0, 0.0, 0.0))
    far = mesh([(-1.5, -1.2, -0.5), (1.5, -1.2, -0.5), (0, 1.4, -0.5)], (0.0, 1.0, 0.0))
    r = Rasterizer(size, size, design=design)
    for scene in (join(near, far), join(far, near)):
        img = r.render(*scene, view, proj, **flat())
        assert tuple(img[size // 2, size // 2]) == (255, 0, 0)
        assert tuple(img[size // 2, 3]) in ((0, 0, 0), (0, 255, 0))


def test_near_plane_clipping(design):
    """A triangle running from behind the camera to far ahead is clipped, never wrapped."""
    size = 96
    near_d = 0.5
    view = np.eye(4)  # camera at the origin looking down -z
    proj = perspective(70.0, 1.0, near_d, 100.0)
    a, b, c = np.array([-1.0, -1.0, 3.0]), np.array([1.5, -1.0, -8.0]), np.array([-2.0, 0.5, -6.0])
    img = Rasterizer(size, size, design=design).render(*mesh([a, b, c]), view, proj,
                                                       cull_backfaces=False, **flat())
    # reference: clip the polygon against z = -near in eye space, project, rasterize in NumPy
    poly = []
    for p, q in ((a, b), (b, c), (c, a)):
        if p[2] <= -near_d:
            poly.append(p)
        if (p[2] + near_d) * (q[2] + near_d) < 0:
            t = (-near_d - p[2]) / (q[2] - p[2])
            poly.append(p + t * (q - p))
    expected = polygon_mask(project(poly, view, proj, size, size), size, size)
    got = covered(img)
    assert expected.sum() > 500
    assert np.sum(got != expected) <= 0.005 * expected.sum()
    # wholly behind the camera: nothing at all
    behind = mesh([(-1, -1, 2.0), (1, -1, 2.0), (0, 1, 3.0)])
    img = Rasterizer(size, size, design=design).render(*behind, view, proj,
                                                       cull_backfaces=False, **flat())
    assert not covered(img).any()


def test_degenerate_and_camera_inside(design):
    size = 48
    view = look_at((0.0, 0.0, 0.0), (0.3, 0.2, -1.0))
    proj = perspective(90.0, 1.0, 0.05, 100.0)
    v = np.array([[0, 0, -2], [1, 0, -2], [2, 0, -2],  # collinear
                  [0, 1, -3], [0, 1, -3], [1, 1, -3],  # repeated vertex
                  [np.nan, 0, -2], [1, np.inf, -2], [0, 1, -2],  # not finite
                  [0, 0, 0], [0, 0, 0], [0, 0, 0]], float)  # all at the eye
    n = np.zeros_like(v)
    idx = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11], [0, 1, 99], [-1, 0, 1]])
    r = Rasterizer(size, size, design=design)
    img = r.render(v, n, np.ones_like(v), idx, view, proj, cull_backfaces=False,
                   background=(0.2, 0.4, 0.6))
    assert (img == np.array([51, 102, 153], np.uint8)).all()
    # a closed box around the camera: every pixel shows a wall, whatever the direction
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    idx = np.array([[f[0], f[1], f[2]] for f in faces] + [[f[0], f[2], f[3]] for f in faces])
    for eye in ((0.0, 0.0, 0.0), (0.8, -0.8, 0.8)):
        for target in ((0.3, 0.2, -1.0), (0.0, -1.0, 0.01), (-1.0, 1.0, 1.0)):
            img = r.render(corners, corners, np.full_like(corners, 0.5), idx,
                           look_at(eye, np.add(eye, target)), proj, cull_backfaces=False,
                           background=(1.0, 0.0, 1.0))
            assert not np.any(np.all(img == [255, 0, 255], axis=2))


def test_orthographic_pixels(design):
    size = 64
    view = look_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0))
    proj = orthographic(2.0, 2.0, 1.0, 10.0)
    square = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, -1, 0), (1, 1, 0), (-1, 1, 0)]
    img = Rasterizer(size, size, design=design).render(*mesh(square), view, proj, **flat())
    expected = np.zeros((size, size), bool)
    expected[16:48, 16:48] = True
    assert np.array_equal(covered(img), expected)


def test_backface_culling(design):
    size = 32
    view, proj = np.eye(4), orthographic(1.0, 1.0, 0.1, 10.0)
    cw = [(-0.8, -0.8, -1.0), (0.0, 0.8, -1.0), (0.8, -0.8, -1.0)]
    r = Rasterizer(size, size, design=design)
    scene = mesh(cw, (1.0, 1.0, 1.0), normal=(0.0, 0.0, -1.0))  # normal consistent with CW
    assert not covered(r.render(*scene, view, proj, cull_backfaces=True)).any()
    img = r.render(*scene, view, proj, cull_backfaces=False, ambient=0.2, sun_intensity=0.8,
                   sun_dir=(0, 0, 1))
    # seen from its back: shaded with the flipped normal (facing the camera and the sun)
    assert tuple(img[16, 16]) == (255, 255, 255)
    ccw = mesh(cw[::-1], (1.0, 1.0, 1.0))
    assert covered(r.render(*ccw, view, proj, cull_backfaces=True)).sum() == \
        covered(img).sum()


def test_lighting_and_fog_values(design):
    size = 32
    dist = 30.0
    view = look_at((0.0, 0.0, dist), (0.0, 0.0, 0.0))
    proj = orthographic(1.0, 1.0, 1.0, 100.0)
    albedo = np.array([0.8, 0.5, 0.2])
    normal = np.array([0.0, 0.6, 0.8])
    quad = [(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, -2, 0), (2, 2, 0), (-2, 2, 0)]
    sun = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    r = Rasterizer(size, size, design=design)
    lit = r.render(*mesh(quad, albedo, normal), view, proj, sun_dir=sun, ambient=0.25,
                   sun_intensity=0.6)
    expected = np.clip(albedo * (0.25 + 0.6 * normal @ sun), 0, 1) * 255
    assert np.abs(lit[16, 16].astype(float) - expected).max() <= 1.0
    fog_color = np.array([0.6, 0.7, 0.9])
    fogged = r.render(*mesh(quad, albedo, normal), view, proj, sun_dir=sun, ambient=0.25,
                      sun_intensity=0.6, fog=(10.0, 50.0, fog_color))
    # pixel (16, 16) centre is 1/32 of the half width off the axis: distance ~ 30.0
    f = (np.hypot(dist, np.hypot(1 / 32, 1 / 32)) - 10.0) / 40.0
    expected_fog = expected * (1 - f) + fog_color * 255 * f
    assert np.abs(fogged[16, 16].astype(float) - expected_fog).max() <= 1.0


def test_perspective_correct_interpolation(design):
    """Colour varying linearly with world depth on a receding floor, checked at pixels
    against the ray-plane intersection (affine interpolation is off by far more)."""
    size = 64
    view = look_at((0.0, 1.0, 0.0), (0.0, 1.0, -1.0))
    proj = perspective(90.0, 1.0, 0.1, 100.0)
    z0, z1 = -1.0, -21.0
    v = np.array([[-5, 0, z0], [5, 0, z0], [5, 0, z1], [-5, 0, z1]], float)
    red = (v[:, 2] - z0) / (z1 - z0)
    colors = np.c_[red, np.zeros(4), np.zeros(4)]
    idx = np.array([[0, 1, 2], [0, 2, 3]])
    img = Rasterizer(size, size, design=design).render(
        v, np.tile([0, 1, 0], (4, 1)), colors, idx, view, proj, **flat())
    for row in (34, 40, 48, 60):
        ndc_y = 1 - (row + 0.5) / size * 2  # tan of the ray's angle below the view axis
        z = -1.0 / -ndc_y  # ray from y = 1 meets y = 0 at this z
        expected = (z - z0) / (z1 - z0) * 255
        assert abs(float(img[row, size // 2, 0]) - expected) <= 1.5


def test_ssaa_edges_intermediate(design):
    size = 32
    view, proj = np.eye(4), orthographic(1.0, 1.0, 0.1, 10.0)
    tri = [(-0.9, -0.7, -1.0), (0.8, -0.9, -1.0), (0.1, 0.85, -1.0)]
    plain = Rasterizer(size, size, design=design).render(*mesh(tri), view, proj, **flat())
    img = Rasterizer(size, size, ssaa=2, design=design).render(*mesh(tri), view, proj, **flat())
    assert img.shape == (size, size, 3)
    grey = img[..., 0]
    assert set(np.unique(plain[..., 0])) <= {0, 255}
    mid = (grey > 0) & (grey < 255)
    assert mid.sum() > 20  # edge pixels blend
    assert grey[14, 16] == 255 and grey[0, 0] == 0
    s = project(tri, view, proj, size, size)
    area = 0.5 * abs((s[1, 0] - s[0, 0]) * (s[2, 1] - s[0, 1])
                     - (s[2, 0] - s[0, 0]) * (s[1, 1] - s[0, 1]))
    assert abs(grey.sum() / 255.0 - area) < 0.02 * area


def test_sky_gradient(design):
    size = 32
    view = look_at((0.0, 1.0, 0.0), (0.0, 1.0, -1.0))
    proj = perspective(90.0, 1.0, 0.1, 100.0)
    empty = (np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), int))
    img = Rasterizer(size, size, design=design).render(
        *empty, view, proj, background=((0.0, 0.0, 1.0), (1.0, 1.0, 1.0)))
    assert (img[size - 1] == 255).all()  # below the horizon: horizon colour
    assert img[0, size // 2, 0] < img[size // 2 - 4, size // 2, 0]  # bluer higher up
    assert img[0, size // 2, 2] == 255


def random_scene(rng, n, ground=True):
    centres = rng.uniform([-8, 0, -30], [8, 6, -3], size=(n, 1, 3))
    v = (centres + rng.normal(scale=0.6, size=(n, 3, 3))).reshape(-1, 3)
    normals = rng.normal(size=v.shape)
    colors = rng.integers(0, 256, size=v.shape).astype(np.uint8)
    idx = np.arange(len(v)).reshape(-1, 3)
    if ground:
        g = np.array([[-500, 0, 500], [500, 0, 500], [500, 0, -500], [-500, 0, -500]], float)
        idx = np.r_[idx, [[len(v), len(v) + 1, len(v) + 2], [len(v), len(v) + 2, len(v) + 3]]]
        v = np.r_[v, g]
        normals = np.r_[normals, np.tile([0.0, 1.0, 0.0], (4, 1))]
        colors = np.r_[colors, np.full((4, 3), 90, np.uint8)]
    return v, normals, colors, idx


def test_designs_agree():
    rng = np.random.default_rng(3)
    scene = random_scene(rng, 600)
    view = look_at((0.0, 2.0, 2.0), (0.5, 1.5, -10.0))
    proj = perspective(70.0, 4 / 3, 0.1, 200.0)
    opts = dict(fog=(5.0, 60.0, (0.7, 0.8, 0.9)), background=((0.2, 0.4, 0.9), (0.8, 0.9, 1.0)),
                cull_backfaces=False)
    imgs = {d: Rasterizer(80, 60, design=d, tile_size=16).render(*scene, view, proj, **opts)
            for d in DESIGNS}
    a, b = imgs["tiled"], imgs["atomic"]
    same = np.all(a == b, axis=2)
    assert same.mean() >= 0.99
    assert same.all()  # exact edge functions and the (depth, slot) tie rule: identical
    # the atomic design's two paths (per triangle; big triangles shared out by tiles) agree
    for big_pixels in (0, 10 ** 9):
        c = Rasterizer(80, 60, design="atomic", big_pixels=big_pixels).render(
            *scene, view, proj, **opts)
        assert np.array_equal(c, b)
    # coverage IoU of the random triangles alone (no ground, black background)
    scene = random_scene(rng, 600, ground=False)
    ca, cb = (covered(Rasterizer(80, 60, design=d).render(*scene, view, proj, **flat()))
              for d in DESIGNS)
    assert (ca & cb).sum() / (ca | cb).sum() >= 0.99


def test_no_recompile_and_buffers_grow():
    rng = np.random.default_rng(5)
    r = {d: Rasterizer(40, 40, design=d) for d in DESIGNS}
    r2 = {d: Rasterizer(24, 16, ssaa=2, design=d, tile_size=8) for d in DESIGNS}

    def frame(i, n):
        scene = random_scene(rng, n)
        view = look_at((np.sin(i), 2.0 + i, 3.0), (0.0, 1.0, -10.0))
        proj = perspective(40.0 + 10 * i, 1.0, 0.1, 100.0) if i % 2 else \
            orthographic(5.0 + i, 5.0, 0.5, 80.0)
        for d in DESIGNS:
            r[d].render(*scene, view, proj, fog=(1.0, 30.0 + i, (0.5, 0.5, 0.5)),
                        cull_backfaces=bool(i % 2))
            r2[d].render(*scene, view, proj, background=((0, 0, 1), (1, 1, 1)))

    frame(0, 10)
    before = kernels_compiled()
    slots = r["tiled"].capacity["slots"]
    for i, n in enumerate((5, 700, 3000, 40), start=1):
        frame(i, n)
    assert r["tiled"].capacity["slots"] >= 2 * 3002 > slots
    assert r["atomic"].capacity["vertices"] >= 3 * 3000 + 4
    for d in DESIGNS:  # another image size and tile size: new buffers, same kernels
        Rasterizer(56, 24, design=d, tile_size=16).render(
            *random_scene(rng, 50), look_at((0, 2, 3), (0, 1, -10)),
            perspective(60.0, 56 / 24, 0.1, 100.0))
    assert kernels_compiled() == before


def test_frames_beyond_the_slot_limit_are_refused(monkeypatch):
    from tcoaster.kernels import shade

    # the host check reads the limit at run time (the kernels mask slot indices to 26 bits)
    monkeypatch.setattr(shade, "SLOT_MASK", 5000)
    r = Rasterizer(32, 32)
    view = look_at((0.0, 0.0, 0.0), (0.0, 0.0, -1.0))
    proj = perspective(60.0, 1.0, 0.1, 100.0)
    tris = [[(x, 0.0, -5.0), (x + 0.1, 0.0, -5.0), (x, 0.1, -5.0)] for x in range(3000)]
    with pytest.raises(OptionError, match="mesh: 3000 triangles exceed the rasterizer's 2500"):
        r.render(*mesh(tris), view, proj, **flat())
    # within the limit the same rasterizer still draws
    img = r.render(*mesh(tris[:100]), view, proj, **flat())
    assert img.shape == (32, 32, 3)


def simd_scene():
    rng = np.random.default_rng(11)
    scene = random_scene(rng, 900)
    view = look_at((0.3, 1.5, 2.0), (0.0, 1.2, -10.0), up=(0.2, 1.0, 0.0))  # rolled: slanted
    proj = perspective(75.0, 160 / 96, 0.1, 300.0)
    opts = dict(fog=(4.0, 70.0, (0.7, 0.8, 0.9)), background=((0.2, 0.4, 0.9), (0.8, 0.9, 1.0)),
                cull_backfaces=False)
    return scene, view, proj, opts


def test_simd_shading_matches_pixel_by_pixel(design, monkeypatch):
    """On the CPU, widths divisible by 16 are shaded 8 pixels per step with vector
    instructions (``kernel_shade_lanes``): groups showing one triangle, only sky, or several
    classes (blended lane by lane) give the pixel-by-pixel kernel's colours."""
    from tcoaster import runtime
    from tcoaster.kernels import front, shade

    if runtime.ensure_init() != "cpu":  # lane vectors are the CPU's: the other kernels run
        assert Rasterizer(160, 96, design=design)._packed_groups is None
        return
    calls = []
    for module, name in ((shade, "kernel_shade_lanes"), (front, "kernel_big_shade_lanes")):
        kernel = getattr(module, name)
        monkeypatch.setattr(module, name, lambda *a, k=kernel: (calls.append(1), k(*a))[1])
    scene, view, proj, opts = simd_scene()
    simd = Rasterizer(160, 96, design=design)
    pixelwise = Rasterizer(160, 96, design=design)
    pixelwise._packed_groups = None  # the pixel-by-pixel kernel on the same buffers
    for light in (opts, dict(opts, fog=None, background=(0.1, 0.1, 0.1)), flat()):
        a = simd.render(*scene, view, proj, **light)
        b = pixelwise.render(*scene, view, proj, **light)
        diff = np.abs(a.astype(int) - b).max(axis=2)
        assert diff.max() <= 1 and (diff == 0).mean() >= 0.999
    assert len(calls) == 3
    # groups of 8 pixels showing sky and triangles alike occur (the blending path ran)
    groups = covered(b).reshape(96, 20, 8)
    assert (groups.any(axis=2) & ~groups.all(axis=2)).sum() > 50
    # a caller's image that is not 16-byte aligned: the pixel-by-pixel kernel, same image
    buf = np.zeros(96 * 160 * 3 + 4, np.uint8)
    out = buf[4:].reshape(96, 160, 3)
    c = simd.render(*scene, view, proj, **opts, out=out)
    assert len(calls) == 3 and c is out
    assert np.abs(c.astype(int) - simd.render(*scene, view, proj, **opts)).max() <= 1


def test_loops_spread_over_any_thread_count(monkeypatch):
    """Rows and tiles are dealt out to the CPU threads in strides (Taichi splits a loop
    into one chunk per thread): the images do not depend on the thread count."""
    from tcoaster import runtime

    scene, view, proj, opts = simd_scene()
    ref = {d: Rasterizer(160, 96, design=d, tile_size=16).render(*scene, view, proj, **opts)
           for d in DESIGNS}
    for n in (1, 3, 7):
        monkeypatch.setattr(runtime, "cpu_threads", lambda n=n: n)
        for d in DESIGNS:
            img = Rasterizer(160, 96, design=d, tile_size=16).render(*scene, view, proj, **opts)
            assert np.array_equal(img, ref[d])
    assert np.array_equal(ref["atomic"], ref["tiled"])


def test_lane_vectors_restores_the_compile_option():
    from taichi.lang import impl

    from tcoaster import runtime

    runtime.ensure_init()
    before = impl.current_cfg().real_matrix_scalarize
    with runtime.lane_vectors():
        inside = impl.current_cfg().real_matrix_scalarize
    assert impl.current_cfg().real_matrix_scalarize == before
    assert inside is (False if runtime.current_arch() == "cpu" else before)


def test_outcode_rejection_keeps_triangles_around_the_view(design):
    """Triangles wholly outside one side of the view volume are skipped before projection;
    one whose corners lie outside *different* sides still covers the screen (all of it)."""
    size = 32
    view, proj = np.eye(4), perspective(60.0, 1.0, 0.5, 50.0)
    around = [(-40.0, -30.0, -5.0), (40.0, -30.0, -5.0), (0.0, 40.0, -5.0)]
    outside = [[(2.0 + x, -1.0, -2.0), (3.0 + x, -1.0, -2.0), (2.5 + x, 1.0, -2.0)]
               for x in (0.0, 5.0)]  # beyond the right edge
    outside += [[(-1.0, -1.0, -80.0), (1.0, -1.0, -80.0), (0.0, 1.0, -80.0)],  # beyond far
                [(-1.0, -1.0, 3.0), (1.0, -1.0, 3.0), (0.0, 1.0, 3.0)]]  # behind the camera
    img = Rasterizer(size, size, design=design).render(
        *mesh([around] + outside), view, proj, **flat())
    assert covered(img).all()
    img = Rasterizer(size, size, design=design).render(*mesh(outside), view, proj, **flat())
    assert not covered(img).any()
