"""The textured world around a ride (thesis 5.5.8, Fig 5.21): ground and skybox.

Both are sized by the track's level-0 bounding box, as :func:`tcoaster.render.mesh.ground_part`
sizes the ground: centred on the box in XZ, ``2 half`` across with ``half`` the larger of the
box's width and depth (at least ``MIN_GROUND_HALF``), i.e. twice the track's horizontal
extent. The skybox's four walls stand on the ground's edges, from ``y = 0`` up to the track's
highest point plus the style's ``world.sky_margin``; its ceiling closes it. The style's
``[world]`` table (docs/styles.md) names the textures:

- ground: ``world.ground_texture`` repeated every ``world.ground_tile`` metres
  (``u = x / tile``, ``v = -z / tile``), lit flat like the old one-colour ground (white tint:
  the texel is the albedo); ``"none"`` keeps the flat ``colors.ground``.
- walls: ``world.sky_texture`` once around the four walls (``u`` along the perimeter, 0..1,
  repeating; ``v`` 0 at the top, 1 at the ground), ceiling ``world.sky_top_texture`` over the
  box (``u`` along x, ``v`` along z); unlit and without fog (a zero normal, see
  :meth:`tcoaster.render.raster.Rasterizer.render`). ``"none"`` for the walls: no skybox, the
  sky gradient of :meth:`tcoaster.render.scene.RideScene.background` instead.

A camera outside the box (the orthographic views, a free camera far away) does not draw the
skybox (:meth:`World.sky_visible`).
"""
from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from .mesh import MIN_GROUND_HALF, TrackMesh
from .texture import Texture, TextureSet, read_texture_image


@dataclass(frozen=True, eq=False)
class World:
    """World geometry: ``positions``, ``normals``, ``colors`` and ``uvs`` (``[N, 3]``; uv
    ``(u, v, texture)``, texture -1 where flat) and the ``ground`` and ``sky`` triangles
    (``int32 [M, 3]``, local indices); ``textures`` (None when nothing is textured) and the
    skybox's bounds ``box_lo``, ``box_hi`` (m)."""

    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    uvs: np.ndarray
    ground: np.ndarray
    sky: np.ndarray
    textures: TextureSet | None
    box_lo: np.ndarray
    box_hi: np.ndarray

    def sky_visible(self, eye) -> bool:
        """Whether the skybox is drawn for a camera at ``eye``: it has one and ``eye`` is
        inside it."""
        if not len(self.sky):
            return False
        e = np.asarray(eye, dtype=np.float64)
        return bool(np.all(e > self.box_lo) and np.all(e < self.box_hi))


@functools.lru_cache(maxsize=16)
def _texture(path: str, mtime: float, style_file: str, key: str, filter: str,
             wrap: str) -> Texture:
    img = read_texture_image(path, style_file, key)
    return Texture.from_image(os.path.basename(path), img, filter=filter, wrap=wrap)


def load_texture(path: str, style_file: str, key: str, filter: str, wrap: str) -> Texture:
    """The texture of the PNG ``path`` (``key`` of ``style_file``, for errors), cached while
    the file is unchanged."""
    try:
        mtime = os.path.getmtime(path)
    except OSError:
        mtime = -1.0
    return _texture(str(path), mtime, str(style_file), key, filter, wrap)


def world_box(mesh: TrackMesh, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` of the skybox: the ground quad's square from ``y = 0`` to the track's top
    plus ``margin`` (m)."""
    pts = [p.positions for p in mesh.parts(0) if p.n_vertices]
    allp = np.concatenate(pts) if pts else np.zeros((1, 3), dtype=np.float32)
    lo, hi = allp.min(axis=0).astype(np.float64), allp.max(axis=0).astype(np.float64)
    cx, cz = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[2] + hi[2])
    half = max(float(max(hi[0] - lo[0], hi[2] - lo[2])), MIN_GROUND_HALF)
    top = max(float(hi[1]), 0.0) + float(margin)
    return (np.array([cx - half, 0.0, cz - half]), np.array([cx + half, max(top, 1.0),
                                                              cz + half]))


def build_world(mesh: TrackMesh) -> World:
    """The ground and skybox of ``mesh``'s style (module docstring)."""
    ws = mesh.style.world
    lo, hi = world_box(mesh, ws.sky_margin)
    (x0, _, z0), (x1, top, z1) = lo, hi
    textures: list[Texture] = []

    def add(path, key, wrap):
        if path is None:
            return -1
        textures.append(load_texture(path, ws.file or mesh.style.path, f"world.{key}",
                                     ws.filter, wrap))
        return len(textures) - 1

    pos, nrm, col, uvs, ground, sky = [], [], [], [], [], []

    def quad(corners, uv, tex, normal, color, into):
        base = len(pos)
        pos.extend(corners)
        nrm.extend([normal] * 4)
        col.extend([color] * 4)
        uvs.extend([(u, v, float(tex)) for u, v in uv])
        into.extend([(base, base + 1, base + 2), (base, base + 2, base + 3)])

    g_tex = add(ws.ground_texture, "ground_texture", "repeat")
    t = ws.ground_tile
    g_color = (1.0, 1.0, 1.0) if g_tex >= 0 else tuple(mesh.style.colors["ground"])
    # counter-clockwise seen from above (the ground_part's order)
    quad([(x0, 0, z0), (x0, 0, z1), (x1, 0, z1), (x1, 0, z0)],
         [(x0 / t, -z0 / t), (x0 / t, -z1 / t), (x1 / t, -z1 / t), (x1 / t, -z0 / t)],
         g_tex, (0.0, 1.0, 0.0), g_color, ground)
    s_tex = add(ws.sky_texture, "sky_texture", "clamp_v")
    if s_tex >= 0:
        zero, white = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
        # the walls in order around the box, counter-clockwise seen from inside
        ring = [(x0, z0), (x1, z0), (x1, z1), (x0, z1), (x0, z0)]
        for k in range(4):
            (ax, az), (bx, bz) = ring[k], ring[k + 1]
            quad([(ax, 0, az), (bx, 0, bz), (bx, top, bz), (ax, top, az)],
                 [(k / 4, 1.0), ((k + 1) / 4, 1.0), ((k + 1) / 4, 0.0), (k / 4, 0.0)],
                 s_tex, zero, white, sky)
        c_tex = add(ws.sky_top_texture, "sky_top_texture", "clamp")
        if c_tex >= 0:  # seen from below
            quad([(x0, top, z0), (x1, top, z0), (x1, top, z1), (x0, top, z1)],
                 [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], c_tex, zero, white, sky)
    f32 = np.float32
    return World(np.asarray(pos, f32), np.asarray(nrm, f32), np.asarray(col, f32),
                 np.asarray(uvs, f32), np.asarray(ground, np.int32).reshape(-1, 3),
                 np.asarray(sky, np.int32).reshape(-1, 3),
                 TextureSet(textures) if textures else None, lo, hi)
