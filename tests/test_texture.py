"""UV-textured triangles (tcoaster.kernels.texture, tcoaster.render.texture) and the textured
world: texels at known pixels, mip choice, thread count, bundled textures, bad input."""
from __future__ import annotations

import numpy as np
import pytest

from tcoaster.errors import OptionError
from tcoaster.render.raster import DESIGNS, Rasterizer, look_at, orthographic, perspective
from tcoaster.render.texture import Texture, TextureSet, mip_chain

W, H = 64, 48          # 64: the lane-vector shading path; 60 below: the pixel-by-pixel one


@pytest.fixture(scope="module", params=DESIGNS)
def design(request):
    return request.param


def quad(corners, uv, tex=0, normal=(0.0, 0.0, 0.0), color=(1.0, 1.0, 1.0)):
    """Two triangles over 4 ``corners`` (counter-clockwise seen from the camera) with their
    ``uv``; zero normal: unlit (pixel = colour x texel, no fog)."""
    v = np.asarray(corners, np.float64)
    uvs = np.c_[np.asarray(uv, np.float64), np.full(4, float(tex))]
    return (v, np.tile(normal, (4, 1)), np.tile(color, (4, 1)),
            np.array([[0, 1, 2], [0, 2, 3]]), uvs)


def draw(rast, scene, view, proj, textures, **kw):
    v, n, c, i, uvs = scene
    return rast.render(v, n, c, i, view, proj, ambient=1.0, sun_intensity=0.0, uvs=uvs,
                       textures=textures, **kw)


def screen_camera(w, h):
    """Orthographic camera on which world (X, Y, 0) is pixel point (X, h - Y)."""
    view = look_at((w / 2, h / 2, 10.0), (w / 2, h / 2, 0.0))
    return view, orthographic(w / 2, h / 2, 1.0, 20.0)


def test_nearest_and_bilinear_texels_at_pixels(design):
    """A 4 x 4 texture stretched over the screen, 4 pixels per texel: ``nearest`` gives the
    texel whose cell holds the pixel centre, ``bilinear`` the blend of the four nearest texel
    centres (weights from the centre's position), at every pixel."""
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (4, 4, 3)).astype(np.uint8)
    for width in (W, 60):
        w, h = width, 48
        view, proj = screen_camera(w, h)
        # u = X / 16 and v = (h - Y) / 16: texel (i, j) covers pixels 4i..4i+3, 4j..4j+3
        scene = quad([(0, 0, 0), (w, 0, 0), (w, h, 0), (0, h, 0)],
                     [(0, h / 16), (w / 16, h / 16), (w / 16, 0), (0, 0)])
        ys, xs = np.mgrid[0:h, 0:w] + 0.5
        u, v = xs / 16.0, ys / 16.0
        tex = img.astype(np.float64) / 255.0
        for flt in ("nearest", "bilinear"):
            ts = TextureSet([Texture.from_image("t", img, filter=flt)])
            out = draw(Rasterizer(w, h, design=design), scene, view, proj, ts)
            if flt == "nearest":
                want = tex[np.floor(v * 4).astype(int) % 4, np.floor(u * 4).astype(int) % 4]
            else:
                x, y = u * 4 - 0.5, v * 4 - 0.5
                x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
                fx, fy = (x - x0)[..., None], (y - y0)[..., None]

                def t(a, b):
                    return tex[b % 4, a % 4]

                want = (t(x0, y0) * (1 - fx) + t(x0 + 1, y0) * fx) * (1 - fy) + \
                    (t(x0, y0 + 1) * (1 - fx) + t(x0 + 1, y0 + 1) * fx) * fy
            diff = np.abs(out.astype(int) - np.rint(want * 255).astype(int))
            assert diff.max() <= 1, (flt, width)
            if flt == "nearest":
                assert np.array_equal(out[1, 1], img[0, 0]) and np.array_equal(out[6, 9],
                                                                               img[1, 2])


def test_bilinear_weights_are_rounded_to_1_4096(design):
    """The documented rule of a bilinear fetch (docs/rendering.md, "Bilinear weights in
    1/4096"): along a black-white-black... row of texels, a pixel whose sample lies at
    fraction ``fx`` between a black and a white texel centre shows ``255 wx / 4096``
    (rounded) with ``wx = round(4096 fx)``, the blend of integer weights; the float blend
    ``255 fx`` differs from it in a few per cent of the pixels. Both the 8-sample groups
    (width 64) and the single samples (a 60-wide image's last 4 columns) follow it."""
    img = np.zeros((2, 2, 3), np.uint8)
    img[:, 1] = 255                                          # texel column 1 white
    for w in (W, 60):
        h = 48
        view, proj = screen_camera(w, h)
        # u affine in the pixel point (px, py): 0.25 + px a + py b, v = 0.5 (one texel row)
        a, b = 1.0 / (0.731 * w), 1.0 / (3.17 * h)
        def u_at(px, py):
            return 0.25 + px * a + py * b
        scene = quad([(0, 0, 0), (w, 0, 0), (w, h, 0), (0, h, 0)],
                     [(u_at(0, h), 0.5), (u_at(w, h), 0.5), (u_at(w, 0), 0.5),
                      (u_at(0, 0), 0.5)])
        ts = TextureSet([Texture.from_image("bw", img, filter="bilinear")])
        out = draw(Rasterizer(w, h, design=design), scene, view, proj, ts)[..., 0].astype(int)
        ys, xs = np.mgrid[0:h, 0:w] + 0.5
        x = u_at(xs, ys) * 2 - 0.5                           # texel coordinate
        i0 = np.floor(x).astype(int)
        fx = x - i0
        wx = np.floor(4096 * fx + 0.5)
        t0, t1 = 255 * (i0 % 2), 255 * ((i0 + 1) % 2)
        exact = (t0 * (4096 - wx) + t1 * wx) / 4096          # the integer blend, in levels
        clear = np.abs(exact - np.floor(exact) - 0.5) > 0.005  # not on a rounding boundary
        want = np.floor(exact + 0.5).astype(int)
        floats = np.floor(t0 * (1 - fx) + t1 * fx + 0.5).astype(int)
        assert np.abs(out - want).max() <= 1
        assert np.mean(out[clear] == want[clear]) > 0.998, w
        assert np.mean(floats[clear] != want[clear]) > 0.004  # the rule is not the float one


def ground_view(w, h):
    view = look_at((0.0, 1.0, 0.0), (0.0, 0.75, -10.0))      # low over y = 0, looking ahead
    return view, perspective(60.0, w / h, 0.1, 500.0)


def ground_hits(view, proj, w, h, ox=0.0, oy=0.0):
    """World points on y = 0 seen through every pixel centre (NaN: sky), the centres moved
    by ``(ox, oy)`` pixels."""
    inv = np.linalg.inv(proj @ view)
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    xs, ys = xs + ox, ys + oy
    nx, ny = xs / w * 2 - 1, 1 - ys / h * 2
    pts = []
    for z in (-1.0, 1.0):
        p = np.stack([nx, ny, np.full_like(nx, z), np.ones_like(nx)], -1) @ inv.T
        pts.append(p[..., :3] / p[..., 3:])
    d = pts[1] - pts[0]
    t = -pts[0][..., 1] / d[..., 1]
    hit = pts[0] + t[..., None] * d
    hit[(t <= 0) | ~np.isfinite(t)] = np.nan
    return hit


def ground_scene(tile):
    big = 400.0
    return quad([(-big, 0, big), (big, 0, big), (big, 0, -big), (-big, 0, -big)],
                [(-big / tile, -big / tile), (big / tile, -big / tile),
                 (big / tile, big / tile), (-big / tile, big / tile)])


def test_perspective_correct_uv_on_the_ground(design):
    """A ground plane seen from 1 m up: nearest filtering gives at each pixel the texel of
    the world point under that pixel centre (u = x / tile, v = -z / tile), which an affine
    (screen-linear) interpolation would miss by many texels."""
    img = np.random.default_rng(5).integers(0, 256, (8, 8, 3)).astype(np.uint8)
    view, proj = ground_view(W, H)
    hit = ground_hits(view, proj, W, H)
    tile = 2.0
    out = draw(Rasterizer(W, H, design=design), ground_scene(tile), view, proj,
               TextureSet([Texture.from_image("t", img, filter="nearest")]))
    seen = np.isfinite(hit[..., 0]) & (np.abs(hit[..., 2]) < 60)
    u, v = hit[..., 0] / tile * 8, -hit[..., 2] / tile * 8
    # pixels whose point is a safe distance from a texel edge (float32 rounding)
    safe = seen & (np.abs(u - np.round(u)) > 0.05) & (np.abs(v - np.round(v)) > 0.05)
    assert safe.sum() > 500
    want = img[np.floor(v[safe]).astype(int) % 8, np.floor(u[safe]).astype(int) % 8]
    assert (np.abs(out[safe].astype(int) - want) <= 1).all(axis=1).mean() >= 0.995


def test_mip_level_choice_on_a_grazing_plane():
    """Trilinear filtering picks lod = log2(rho), rho the longer screen derivative of
    (u, v) in level-0 texels: with level k coloured red = k / 8, the red channel reads the
    lod the kernel used, which matches the lod of the NumPy ray-plane intersections;
    ``bilinear_mipmap`` reads level round(lod)."""
    n = 9
    levels = [np.tile([k / (n - 1), 0.0, 1.0 - k / (n - 1)], (256 >> k, 256 >> k, 1))
              for k in range(n)]
    ts = TextureSet([Texture.from_levels("lod", levels)])
    view, proj = ground_view(W, H)
    tile = 32.0
    out = draw(Rasterizer(W, H), ground_scene(tile), view, proj, ts)
    # derivatives of (u, v) in level-0 texels per pixel, by central differences of +-1/64 px
    e = 1.0 / 64.0
    d = [(ground_hits(view, proj, W, H, e * a, e * b)[..., [0, 2]]
          - ground_hits(view, proj, W, H, -e * a, -e * b)[..., [0, 2]]) / (2 * e) / tile * 256
         for a, b in ((1, 0), (0, 1))]
    rho = np.sqrt(np.maximum((d[0] ** 2).sum(-1), (d[1] ** 2).sum(-1)))
    raw = np.log2(rho)
    lod = np.clip(raw, 0, n - 1)
    inner = np.isfinite(raw)
    ok = inner & (raw < 7.5)
    measured = out[..., 0].astype(float) / 255 * (n - 1)
    assert ok.sum() > 800
    assert np.abs(measured[ok] - lod[ok]).max() < 0.08
    # the near rows use level 0, some pixels blend two levels, the grazing ones coarse levels
    assert (lod[ok] == 0).sum() > 200
    assert ((lod[ok] > 0.2) & (np.abs(lod[ok] - np.round(lod[ok])) > 0.2)).sum() > 200
    grazing = inner & (raw > 9)
    assert grazing.sum() > 50 and measured[grazing].min() > 7
    # bilinear_mipmap: the one level nearest to lod, round(lod)
    ts_m = TextureSet([Texture.from_levels("lod", levels, filter="bilinear_mipmap")])
    near = draw(Rasterizer(W, H), ground_scene(tile), view, proj, ts_m)[..., 0] / 255 * (n - 1)
    clear = ok & (np.abs(lod - np.floor(lod) - 0.5) > 0.1)     # away from a level change
    assert clear.sum() > 500
    assert np.abs(near[clear] - np.round(lod[clear])).max() < 0.02


def test_no_shimmer_at_grazing_angles():
    """A one-texel checkerboard on the ground: far rows (many texels per pixel) alias into
    noise with bilinear filtering but are the checker's mean grey with mipmaps."""
    check = (np.indices((64, 64)).sum(axis=0) % 2 * 255).astype(np.uint8)
    img = np.repeat(check[..., None], 3, axis=2)
    view, proj = ground_view(W, H)
    hit = ground_hits(view, proj, W, H)
    far = np.isfinite(hit[..., 2]) & (hit[..., 2] < -20) & (hit[..., 2] > -150)
    scene = ground_scene(4.0)
    imgs = {f: draw(Rasterizer(W, H), scene, view, proj,
                    TextureSet([Texture.from_image("c", img, filter=f)]))[..., 0]
            for f in ("bilinear", "trilinear")}
    assert far.sum() > 100
    assert np.abs(imgs["trilinear"][far].astype(int) - 128).max() <= 2
    assert imgs["bilinear"][far].std() > 40


def test_textured_images_independent_of_threads_and_designs(monkeypatch):
    from tcoaster import runtime

    img = np.random.default_rng(8).integers(0, 256, (32, 32, 3)).astype(np.uint8)
    ts = TextureSet([Texture.from_image("t", img)])
    view, proj = ground_view(W, H)
    scene = ground_scene(3.0)
    ref = draw(Rasterizer(W, H), scene, view, proj, ts, fog=(5.0, 40.0, (0.8, 0.8, 0.9)))
    for n in (1, 3):
        monkeypatch.setattr(runtime, "cpu_threads", lambda n=n: n)
        for d in DESIGNS:
            out = draw(Rasterizer(W, H, design=d, tile_size=16), scene, view, proj, ts,
                       fog=(5.0, 40.0, (0.8, 0.8, 0.9)))
            assert np.array_equal(out, ref)


def test_lit_textured_triangle_and_mixed_mesh(design):
    """A lit textured quad is colour x light x texel (flat, by its first vertex), and an
    untextured triangle in the same mesh (texture -1) keeps its own shading."""
    w, h = W, H
    view, proj = screen_camera(w, h)
    img = np.full((2, 2, 3), 200, np.uint8)
    v, n, c, i, uvs = quad([(0, 0, 0), (w / 2, 0, 0), (w / 2, h, 0), (0, h, 0)],
                           [(0, 1), (1, 1), (1, 0), (0, 0)], normal=(0.0, 0.0, 1.0),
                           color=(0.5, 1.0, 1.0))
    v2 = np.array([(w / 2, 0, 0), (w, 0, 0), (w, h, 0)], float)
    verts = np.r_[v, v2]
    norms = np.r_[n, np.tile((0.0, 0.0, 1.0), (3, 1))]
    cols = np.r_[c, np.tile((0.2, 0.4, 0.6), (3, 1))]
    ids = np.r_[i, [[4, 5, 6]]]
    uv = np.r_[uvs, np.tile((0.0, 0.0, -1.0), (3, 1))]
    out = Rasterizer(w, h, design=design).render(
        verts, norms, cols, ids, view, proj, sun_dir=(0, 0, 1), sun_intensity=0.5,
        ambient=0.25, uvs=uv, textures=TextureSet([Texture.from_image("g", img)]))
    light = 0.75
    assert np.abs(out[h // 2, 4].astype(int) - np.rint(np.array([0.5, 1, 1]) * light * 200
                                                         ).astype(int)).max() <= 1
    assert np.abs(out[h - 3, w - 3].astype(int) - np.rint(np.array([0.2, 0.4, 0.6]) * light
                                                           * 255).astype(int)).max() <= 1


def test_mip_chain_and_bad_textures():
    img = np.arange(4 * 2 * 3, dtype=np.float32).reshape(4, 2, 3)
    levels = mip_chain(img)
    assert [lv.shape[:2] for lv in levels] == [(4, 2), (2, 1), (1, 1)]
    assert np.allclose(levels[1][0, 0], img[:2].mean(axis=(0, 1)))
    assert np.allclose(levels[2][0, 0], img.mean(axis=(0, 1)))
    with pytest.raises(OptionError, match="power-of-two"):
        Texture.from_image("x", np.zeros((3, 4, 3), np.uint8))
    with pytest.raises(OptionError, match="filter"):
        Texture.from_image("x", np.zeros((4, 4, 3), np.uint8), filter="cubic")
    r = Rasterizer(16, 16)
    v, n, c, i, uvs = quad([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],
                           [(0, 0), (1, 0), (1, 1), (0, 1)], tex=2)
    view, proj = screen_camera(1, 1)
    with pytest.raises(OptionError, match="texture index 2"):
        r.render(v, n, c, i, view, proj, uvs=uvs,
                 textures=TextureSet([Texture.from_image("t", np.zeros((2, 2, 3), np.uint8))]))
    with pytest.raises(OptionError, match="textures="):
        r.render(v, n, c, i, view, proj, uvs=uvs)


# -- the world ---------------------------------------------------------------------------------
def test_bundled_textures_are_the_script_output():
    """The shipped PNGs are what ``python -m tcoaster.styles.textures`` writes (procedural,
    fixed seeds), and they tile: power-of-two sides."""
    import cv2

    from tcoaster.styles.textures import BUNDLED, bundled_texture, make_texture

    for name, (w, h, _) in BUNDLED.items():
        shipped = cv2.imread(str(bundled_texture(name)))[..., ::-1]
        made = make_texture(name)
        assert shipped.shape == made.shape == (h, w, 3)
        assert np.abs(shipped.astype(int) - made).max() <= 1
    assert np.array_equal(make_texture("grass"), make_texture("grass"))


def test_world_keeps_the_track_and_no_world_stays_black():
    """The textured world changes only the world's pixels: every pixel the track or train
    covers (the non-black pixels of ``world=False``) is the same as with a flat world
    (``"none"`` textures), the others differ for the most part; ``world=False`` has a black
    background. The skybox is 2x the track's extent and reaches its top plus the margin."""
    import dataclasses

    from tcoaster.render import render_stills
    from tcoaster.render.world import world_box
    from tcoaster.styles import resolve_style

    sty = resolve_style("default")
    flat = dataclasses.replace(sty, world=dataclasses.replace(
        sty.world, ground_texture=None, sky_texture=None, sky_top_texture=None))
    size = (160, 96)
    tex, plain = (render_stills("default", [45.0], size=size, style=s)[0] for s in (sty, flat))
    bare = render_stills("default", [45.0], size=size, style=sty, world=False)[0]
    track = bare.any(axis=2)
    assert 0.02 < track.mean() < 0.6
    assert np.array_equal(tex[track], plain[track])
    assert (tex[~track] != plain[~track]).any(axis=1).mean() > 0.8
    assert not bare[~track].any()
    from tcoaster.geometry.table import build_table
    from tcoaster.render.mesh import build_track_mesh
    from tcoaster.render.ride import _load_track

    mesh = build_track_mesh(build_table(_load_track("default"), ds=0.5), sty)
    pts = np.concatenate([p.positions for p in mesh.parts(0)])
    lo, hi = world_box(mesh, sty.world.sky_margin)
    span = pts.max(axis=0) - pts.min(axis=0)
    assert hi[0] - lo[0] == pytest.approx(2 * max(span[0], span[2]), rel=1e-6)
    assert hi[1] == pytest.approx(pts[:, 1].max() + 30.0, rel=1e-6) and lo[1] == 0.0


def _style_with_world(tmp_path, world: str) -> str:
    from tcoaster.resources import bundled_styles

    text = bundled_styles()["default"].read_text()
    text = text[:text.index("[world]")] + "[world]\n" + world
    path = tmp_path / "s.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("world, key, found", [
    ('ground_texture = "marble"\n', "world.ground_texture", "'marble'"),
    ('sky_texture = "clouds.png"\n', "world.sky_texture", "'clouds.png'"),
    ('filter = "cubic"\n', "world.filter", "'cubic'"),
    ('ground_tile = 0\n', "world.ground_tile", "0"),
])
def test_bad_world_in_style(tmp_path, world, key, found):
    from tcoaster.styles import StyleError, load_style

    path = _style_with_world(tmp_path, world)
    with pytest.raises(StyleError) as err:
        load_style(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: {key}: expected") and found in msg and "\n" not in msg


def test_corrupt_texture_file_is_one_line_exit_2(tmp_path, capsys):
    """A texture file that is not a PNG (or not power-of-two): ``tcoaster render`` prints
    one line naming the style file, the key and the texture file, and exits 2."""
    from tcoaster.cli.main import main

    (tmp_path / "bad.png").write_bytes(b"not a png at all")
    import cv2

    cv2.imwrite(str(tmp_path / "odd.png"), np.zeros((30, 30, 3), np.uint8))
    for png, why in (("bad.png", "corrupt"), ("odd.png", "30x30")):
        style = _style_with_world(tmp_path, f'ground_texture = "{png}"\n')
        code = main(["render", "straight", "-o", str(tmp_path / "x.png"), "--size", "32x16",
                     "--style", style, "-q"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1
        assert style in err[0] and "world.ground_texture" in err[0] and png in err[0] \
            and why in err[0]
        assert not (tmp_path / "x.png").exists()
