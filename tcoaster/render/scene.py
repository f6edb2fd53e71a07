"""The rendered world: the track at every LOD, the ground, the sky and the train (thesis 5.5.8).

World coordinates are kept as the track file gives them (right-handed, Y up, metres); the
ground is the plane y = 0, as everywhere in tcoaster (``docs/track-format.md``), so a track is
"lifted above the ground" by its own heights and is never moved: positions in ``--dump-cameras``,
``tcoaster mesh`` and the physics trace stay comparable. The ground quad and the skybox
(:mod:`tcoaster.render.world`) are centred under the track, twice its larger horizontal
extent (thesis 5.5.8 centres the track on its ground the same way), textured as the style's
``[world]`` table says; where no skybox is drawn the sky is the style's ``sky_top`` →
``sky_horizon`` gradient.

:class:`RideScene` keeps every level's parts in one static vertex set (built once) plus a
slice for the train's cars that is overwritten every frame, and hands out per-frame index
arrays (:meth:`RideScene.indices`), so the rasterizer gets plain arrays and never recompiles.
"""
from __future__ import annotations

import numpy as np

from ..geometry.table import TrackTable
from .mesh import TrackMesh

#: Default gap (m) along the track between one car's back and the next car's front.
CAR_GAP = 0.3


class TrackPath:
    """Points and frames of track ``k`` of a table at any arc length ``s`` (m), linearly
    interpolated between samples. A closed track wraps ``s`` into ``[0, L)``; an open one
    continues straight along its end tangents beyond ``[0, L]`` (as the physics does)."""

    def __init__(self, table: TrackTable, k: int = 0) -> None:
        n = int(table.n_samples[k])
        self.s = table.distance(k)
        self.position = np.ascontiguousarray(table.position[k, :n])
        self.tangent_ = np.ascontiguousarray(table.tangent[k, :n])
        self.up_ = np.ascontiguousarray(table.up[k, :n])
        self.length = float(table.length[k])
        self.closed = bool(table.closed[k])

    def _locate(self, s):
        s = np.asarray(s, dtype=np.float64)
        if self.closed:
            s = np.mod(s, self.length)
        # np.minimum/np.maximum, not np.clip: these run per car per frame on tiny arrays,
        # where np.clip's dispatch costs more than the arithmetic
        sc = np.minimum(np.maximum(s, 0.0), self.length)
        i = np.minimum(np.maximum(np.searchsorted(self.s, sc, side="right") - 1, 0),
                       len(self.s) - 2)
        w = (sc - self.s[i]) / np.maximum(self.s[i + 1] - self.s[i], 1e-12)
        return s, sc, i, w[..., None]

    def _lerp(self, arr, i, w):
        return arr[i] * (1.0 - w) + arr[i + 1] * w

    def point(self, s) -> np.ndarray:
        """Centreline point(s) ``[..., 3]`` at ``s``."""
        s, sc, i, w = self._locate(s)
        p = self._lerp(self.position, i, w)
        if not self.closed:
            beyond = (s - sc)[..., None]
            end_t = np.where(s[..., None] < 0.0, self.tangent_[0], self.tangent_[-1])
            p = p + beyond * end_t
        return p

    def up(self, s) -> np.ndarray:
        """Unit up vector(s) ``[..., 3]`` at ``s``."""
        _, _, i, w = self._locate(s)
        u = self._lerp(self.up_, i, w)
        return u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-12)

    def tangent(self, s) -> np.ndarray:
        """Unit tangent(s) ``[..., 3]`` at ``s``."""
        _, _, i, w = self._locate(s)
        t = self._lerp(self.tangent_, i, w)
        return t / np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-12)

    def chord_back(self, s_front: float, length: float) -> float:
        """Arc length of the first point behind ``s_front`` at Euclidean distance ``length``
        (the chord method, thesis 5.6.2)."""
        if length <= 0.0:
            return float(s_front)
        pf = self.point(s_front)
        # A chord is never longer than its arc, so the point lies at least `length` behind:
        # scan [length, 4 length] in steps of length / 8, then the bracketing step in steps of
        # length / 200 (the same sample positions as one fine scan of [0, 4 length], at 1/16
        # of its cost; a track would need a radius far below validation's 3 m to cross the
        # distance twice within one coarse step).
        coarse = np.linspace(length, 4.0 * length, 25)
        d = np.linalg.norm(self.point(s_front - coarse) - pf, axis=-1)
        hit = np.flatnonzero(d >= length)
        if hit.size == 0:
            return s_front - length
        j = int(hit[0])
        if j == 0:  # straight behind: the chord equals the arc
            return float(s_front - length)
        deltas = np.linspace(coarse[j - 1], coarse[j], 26)
        d = np.linalg.norm(self.point(s_front - deltas) - pf, axis=-1)
        d[-1] = max(d[-1], length)  # the coarse scan's hit, whatever the rounding
        k = max(int(np.flatnonzero(d >= length)[0]), 1)
        d0, d1 = d[k - 1], d[k]
        f = (length - d0) / max(d1 - d0, 1e-12)
        return float(s_front - (deltas[k - 1] + f * (deltas[k] - deltas[k - 1])))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross's generic axis handling costs ~30 us a call,
    and placing a train takes several per car per frame)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def car_frames(path: TrackPath, s_front: float, n_cars: int, car_length: float,
               gap: float = CAR_GAP):
    """Front and back points of each car by the chord method: car ``c``'s back is the first
    point behind its front at Euclidean distance ``car_length``; the next car's front is
    ``gap`` metres *along the track* behind that. Returns ``(s_front[C], s_back[C],
    front[C, 3], back[C, 3])``."""
    fronts, backs = [], []
    s = float(s_front)
    for _ in range(n_cars):
        b = path.chord_back(s, car_length)
        fronts.append(s)
        backs.append(b)
        s = b - gap
    sf, sb = np.array(fronts), np.array(backs)
    return sf, sb, path.point(sf), path.point(sb)


def place_car(car_vertices: np.ndarray, car_normals: np.ndarray, car_front: float,
              front: np.ndarray, back: np.ndarray, up: np.ndarray):
    """World vertices and normals of one car whose local front edge (``z = car_front``) sits
    at ``front`` and whose local ``+z`` points from ``back`` to ``front``; ``up`` (the track's
    up vector at the car's middle) is made orthogonal to that axis (local x = up x tangent)."""
    t = front - back
    t = t / max(float(np.linalg.norm(t)), 1e-12)
    u = up - float(up @ t) * t
    nu = float(np.linalg.norm(u))
    if nu < 1e-9:  # up along the chord: pick anything orthogonal
        u = _cross(t, np.array([1.0, 0.0, 0.0])) if abs(t[0]) < 0.9 else \
            _cross(t, np.array([0.0, 1.0, 0.0]))
        nu = float(np.linalg.norm(u))
    u = u / nu
    b = _cross(u, t)
    rot = np.stack([b, u, t], axis=1)                       # columns: local x, y, z
    origin = front - car_front * t
    return car_vertices @ rot.T + origin, car_normals @ rot.T


class RideScene:
    """Everything drawn in a ride: all LOD levels of the track, the ground and the train.

    Parameters
    ----------
    mesh : TrackMesh
        The track at every level (:func:`tcoaster.render.mesh.build_track_mesh`).
    path : TrackPath
        The same track's centreline, for placing the cars.
    world : bool
        Draw the ground quad (the sky is the renderer's background, see :meth:`background`).
    n_cars : int
        Cars of the train (0: no train).
    car_gap : float
        Gap (m) along the track between cars.
    """

    def __init__(self, mesh: TrackMesh, path: TrackPath, *, world: bool = True,
                 n_cars: int = 0, car_gap: float = CAR_GAP) -> None:
        self.mesh, self.path, self.style = mesh, path, mesh.style
        self.world, self.n_cars, self.car_gap = bool(world), int(n_cars), float(car_gap)
        car = self.style.car
        self.car_length = car.length
        pos, nrm, col, tris = [], [], [], []
        #: (level, part) -> first triangle of that part in the static index array
        self._tri_start: dict[tuple[int, int], int] = {}
        v0 = t0 = 0
        for level in range(mesh.n_levels):
            for j, part in enumerate(mesh.parts(level)):
                self._tri_start[(level, j)] = t0
                pos.append(part.positions)
                nrm.append(part.normals)
                col.append(part.colors)
                tris.append(part.triangles + v0)
                v0 += part.n_vertices
                t0 += part.n_triangles
        self._ground_tris = np.zeros((0, 3), dtype=np.int32)
        self._sky_tris = np.zeros((0, 3), dtype=np.int32)
        #: The world (:class:`tcoaster.render.world.World`), None without it.
        self.world_geometry = None
        uv_chunks = [np.tile(np.float32([0.0, 0.0, -1.0]), (v0, 1))]
        if world:
            from .world import build_world

            w = build_world(mesh)
            self.world_geometry = w
            pos.append(w.positions)
            nrm.append(w.normals)
            col.append(w.colors)
            uv_chunks.append(w.uvs)
            self._ground_tris = (w.ground + v0).astype(np.int32)
            self._sky_tris = (w.sky + v0).astype(np.int32)
            v0 += len(w.positions)
        #: The textures of the world (None: nothing textured, the rasterizer needs no uvs).
        self.textures = self.world_geometry.textures if self.world_geometry else None
        self._car_v0 = v0
        nv_car = len(car.vertices)
        self._car_local = (np.asarray(car.vertices, np.float64), np.asarray(car.normals,
                                                                             np.float64))
        car_color = np.asarray(car.color, np.float32)
        car_tris = []
        for c in range(self.n_cars):
            pos.append(np.zeros((nv_car, 3), np.float32))
            nrm.append(np.zeros((nv_car, 3), np.float32))
            col.append(np.tile(car_color, (nv_car, 1)))
            car_tris.append(np.asarray(car.triangles) + v0)
            v0 += nv_car
        self._car_tris = [t.astype(np.int32) for t in car_tris]
        self.vertices = np.ascontiguousarray(np.concatenate(pos).astype(np.float32))
        self.normals = np.ascontiguousarray(np.concatenate(nrm).astype(np.float32))
        self.colors = np.ascontiguousarray(np.concatenate(col).astype(np.float32))
        uv_chunks.append(np.tile(np.float32([0.0, 0.0, -1.0]), (v0 - self._car_v0, 1)))
        #: Per vertex ``(u, v, texture)`` (texture -1: untextured), for the rasterizer.
        self.uvs = np.ascontiguousarray(np.concatenate(uv_chunks).astype(np.float32))
        self._static_tris = np.concatenate(tris).astype(np.int32) if tris else \
            np.zeros((0, 3), np.int32)
        lo, hi = self.track_bounds()
        self.center = 0.5 * (lo + hi)
        self.extent = float(np.linalg.norm(hi - lo))
        #: Per car ``(s_front, s_back)`` of the last :meth:`place_train` call.
        self.car_s = np.zeros((self.n_cars, 2))
        self._cars_visible = np.ones(self.n_cars, dtype=bool)

    # -- bounds, sky -----------------------------------------------------------------------------
    def track_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (m) of the level-0 track geometry (ground not included)."""
        pts = [p.positions for p in self.mesh.parts(0) if p.n_vertices]
        allp = np.concatenate(pts) if pts else self.path.position.astype(np.float32)
        return allp.min(axis=0).astype(np.float64), allp.max(axis=0).astype(np.float64)

    def background(self):
        """The renderer's background: the style's sky gradient ``(zenith, horizon)``, or
        black without the world."""
        if not self.world:
            return (0.0, 0.0, 0.0)
        c = self.style.colors
        return (c["sky_top"], c["sky_horizon"])

    def fog(self):
        """Linear distance fog toward the sky's horizon colour, scaled to the track's size;
        None without the world."""
        if not self.world:
            return None
        start = max(150.0, 0.6 * self.extent)
        return (start, max(start + 100.0, 2.5 * self.extent), self.style.colors["sky_horizon"])

    # -- train -----------------------------------------------------------------------------------
    def place_train(self, s_front: float, hide_first_car_if_inside=None) -> None:
        """Move the cars so that the first car's front is at arc length ``s_front`` (m).

        ``hide_first_car_if_inside``: an eye position (m); the first car is not drawn when the
        eye lies inside its bounding box (the on-ride camera would look out of its mesh).
        """
        if not self.n_cars:
            return
        sf, sb, front, back = car_frames(self.path, s_front, self.n_cars, self.car_length,
                                         self.car_gap)
        self.car_s = np.stack([sf, sb], axis=1)
        lv, ln = self._car_local
        car = self.style.car
        nv = len(lv)
        ups = self.path.up(0.5 * (sf + sb))
        for c in range(self.n_cars):
            v, n = place_car(lv, ln, car.front, front[c], back[c], ups[c])
            a = self._car_v0 + c * nv
            self.vertices[a:a + nv] = v
            self.normals[a:a + nv] = n
        self._cars_visible[:] = True
        if hide_first_car_if_inside is not None:
            eye = np.asarray(hide_first_car_if_inside, dtype=np.float64)
            t = front[0] - back[0]
            t /= max(float(np.linalg.norm(t)), 1e-12)
            u = ups[0] - float(ups[0] @ t) * t
            u /= max(float(np.linalg.norm(u)), 1e-12)
            b = _cross(u, t)
            rot = np.stack([b, u, t], axis=1)
            local = (eye - (front[0] - car.front * t)) @ rot
            lo, hi = lv.min(axis=0), lv.max(axis=0)
            if np.all(local >= lo - 1e-6) and np.all(local <= hi + 1e-6):
                self._cars_visible[0] = False

    # -- indices ---------------------------------------------------------------------------------
    def indices(self, selection=None, level: int | None = None, eye=None) -> np.ndarray:
        """The triangles to draw this frame, ``int32 [M, 3]``: either a whole ``level`` or
        the ranges of a :class:`~tcoaster.render.lod.LodSelection`, then the ground, the
        skybox (when the camera's ``eye`` is given and inside it) and the cars."""
        chunks = []
        if selection is not None:
            for lv in range(self.mesh.n_levels):
                for j, ranges in enumerate((selection.rail_ranges[lv],
                                            selection.sleeper_ranges[lv],
                                            selection.support_ranges[lv])):
                    base = self._tri_start[(lv, j)]
                    for first, count in ranges:
                        a = base + int(first)
                        chunks.append(self._static_tris[a:a + int(count)])
        else:
            lv = 0 if level is None else int(level)
            for j, part in enumerate(self.mesh.parts(lv)):
                a = self._tri_start[(lv, j)]
                chunks.append(self._static_tris[a:a + part.n_triangles])
        chunks.append(self._ground_tris)
        if eye is not None and self.world_geometry is not None \
                and self.world_geometry.sky_visible(eye):
            chunks.append(self._sky_tris)
        for c, tris in enumerate(self._car_tris):
            if self._cars_visible[c]:
                chunks.append(tris)
        return np.ascontiguousarray(np.concatenate(chunks)) if chunks else \
            np.zeros((0, 3), np.int32)
