"""Python side of the Taichi triangle rasterizer: camera matrices and :class:`Rasterizer`.

Conventions (docs/rendering.md): right-handed world, Y up; OpenGL view and clip space (the
camera looks down -z, visible clip volume ``-w <= x, y, z <= w``); matrices are row-major
``4 x 4`` float arrays acting on column vectors (``clip = proj @ view @ [x, y, z, 1]``); front
faces are counter-clockwise on screen; images are ``uint8 [H, W, 3]`` **RGB**, row 0 at the top
(use ``image[..., ::-1]`` for OpenCV's BGR).

A frame runs a few kernels of :mod:`tcoaster.kernels.raster`: transform + near-plane clip into a
slot buffer (two slots per input triangle), rasterize into a packed depth+slot visibility buffer
(design ``"atomic"``, the default: one thread per triangle with ``atomic_min``, big triangles
shared out by screen tiles; design ``"tiled"``: bin triangles into screen tiles, one thread per
tile and no atomics), then
set up per-triangle attribute planes, shade and box-filter the supersamples into the image
(written as 32-bit words when the width is a multiple of 4). Buffers are Taichi ndarrays sized by
capacity and doubled when too small: new sizes reallocate, they never recompile.
"""
from __future__ import annotations

import math
import sys
from typing import Sequence

import numpy as np

from .. import runtime
from ..errors import OptionError

#: Raster designs; the first is the default (faster in benchmarks/render.py on the CPU).
DESIGNS = ("atomic", "tiled")

Color = Sequence[float]


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection (``gluPerspective``), row-major ``[4, 4]`` float64.

    Parameters
    ----------
    fov_y_deg : float
        Vertical field of view (degrees).
    aspect : float
        Width / height of the image.
    near, far : float
        Distances (m) of the clip planes in front of the camera, ``0 < near < far``.
    """
    if not (0.0 < fov_y_deg < 180.0) or aspect <= 0.0 or not (0.0 < near < far):
        raise OptionError(f"perspective: need 0 < fov < 180, aspect > 0, 0 < near < far; found "
                          f"fov={fov_y_deg}, aspect={aspect}, near={near}, far={far}")
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic(half_width: float, half_height: float, near: float, far: float) -> np.ndarray:
    """OpenGL orthographic projection (``glOrtho(-hw, hw, -hh, hh, near, far)``), ``[4, 4]``.

    ``half_width`` and ``half_height`` are the half extents (m) of the view volume; ``near`` and
    ``far`` the distances (m) of its planes along the view direction (``near < far``).
    """
    if half_width <= 0.0 or half_height <= 0.0 or not near < far:
        raise OptionError(f"orthographic: need half extents > 0 and near < far; found "
                          f"{half_width}, {half_height}, {near}, {far}")
    m = np.eye(4)
    m[0, 0] = 1.0 / half_width
    m[1, 1] = 1.0 / half_height
    m[2, 2] = -2.0 / (far - near)
    m[2, 3] = -(far + near) / (far - near)
    return m


def look_at(eye: Sequence[float], target: Sequence[float],
            up: Sequence[float] = (0.0, 1.0, 0.0)) -> np.ndarray:
    """OpenGL view matrix (``gluLookAt``): camera at ``eye`` looking at ``target``, ``[4, 4]``.

    The camera's x axis points right, y up and it looks down its -z axis. Raises
    :class:`OptionError` when ``eye == target`` or ``up`` is parallel to the view direction.
    """
    eye = np.asarray(eye, dtype=float)
    fwd = np.asarray(target, dtype=float) - eye
    side = np.cross(fwd, np.asarray(up, dtype=float))
    nf, ns = np.linalg.norm(fwd), np.linalg.norm(side)
    if nf < 1e-12 or ns < 1e-12 * nf:
        raise OptionError("look_at: eye equals target or up is parallel to the view direction")
    fwd /= nf
    side /= ns
    cam_up = np.cross(side, fwd)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = side, cam_up, -fwd
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def _color3(value, name: str) -> np.ndarray:
    c = np.asarray(value, dtype=np.float64).reshape(-1)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise OptionError(f"{name}: expected an RGB triple, found {value!r}")
    if np.issubdtype(np.asarray(value).dtype, np.integer) and c.max() > 1.0:
        c = c / 255.0
    return c.astype(np.float32)


class Rasterizer:
    """Renders indexed triangle meshes into ``uint8 [height, width, 3]`` RGB images.

    Parameters
    ----------
    width, height : int
        Output image size (pixels).
    ssaa : int
        Supersampling factor per axis: 2 renders at ``2 width x 2 height`` and averages each
        2 x 2 block (1 = off).
    design : {"atomic", "tiled"}
        Raster design (docs/rendering.md): ``"atomic"`` (default; one thread per triangle with
        ``atomic_min``, big triangles shared out by tiles) or ``"tiled"`` (binned, one thread per
        tile, no atomics). Both give identical images; "atomic" measured ~1-2 % faster on the
        CPU and has more parallelism for a GPU.
    tile_size : int
        Screen tile edge (samples) of the tiled design and of the atomic design's big triangles.
    big_pixels : int
        Atomic design: triangles whose box covers more samples go to the tile pass.
    """

    def __init__(self, width: int, height: int, ssaa: int = 1, design: str = "atomic",
                 tile_size: int = 32, big_pixels: int = 4096) -> None:
        if design not in DESIGNS:
            raise OptionError(f"design: expected one of {', '.join(DESIGNS)}, found {design!r}")
        if int(width) < 1 or int(height) < 1:
            raise OptionError(f"image size: expected positive width and height, found "
                              f"{width}x{height}")
        if int(ssaa) not in (1, 2, 3, 4):
            raise OptionError(f"ssaa: expected 1, 2, 3 or 4, found {ssaa!r}")
        if int(tile_size) < 4:
            raise OptionError(f"tile_size: expected >= 4, found {tile_size!r}")
        self._ti = runtime.taichi()
        from ..kernels import clip, front, raster, shade

        self._clip, self._raster, self._shade, self._front = clip, raster, shade, front
        self.width, self.height, self.ssaa = int(width), int(height), int(ssaa)
        self.design, self.tile_size, self.big_pixels = design, int(tile_size), int(big_pixels)
        ti = self._ti
        sw, sh = self.width * self.ssaa, self.height * self.ssaa
        lanes = self._shade.LANES
        #: On the CPU without supersampling, the visibility buffer is a NumPy array (Taichi
        #: kernels use it in place) so that the shading pass can view it as groups of LANES
        #: keys (``kernel_shade_lanes``); elsewhere a Taichi ndarray.
        self._packed_groups = None
        if runtime.current_arch() == "cpu" and self.ssaa == 1 and sw % 16 == 0:
            self._packed = _aligned_empty((sh, sw), np.int64)
            self._packed_groups = self._packed.reshape(sh, sw // lanes, lanes)
        else:
            self._packed = ti.ndarray(ti.i64, shape=(sh, sw))
        #: A stand-in for ``_packed_groups`` where the kernels do not use it.
        self._no_groups = ti.Vector.ndarray(lanes, ti.i64, shape=(1, 1))
        self._big_count = ti.ndarray(ti.i32, shape=(1,))
        raster.kernel_clear(self._packed, self._big_count)
        self._n_tx = (sw + self.tile_size - 1) // self.tile_size
        self._n_tiles = self._n_tx * ((sh + self.tile_size - 1) // self.tile_size)
        self._tile_count = ti.ndarray(ti.i32, shape=(self._n_tiles,))
        self._tile_offset = ti.ndarray(ti.i32, shape=(self._n_tiles,))
        self._tile_cursor = ti.ndarray(ti.i32, shape=(self._n_tiles,))
        self._slot_cap = 0
        self._bin_cap = 0
        self._vertex_cap = 1024
        self._clip_pos = ti.Vector.ndarray(4, ti.f32, shape=(self._vertex_cap,))
        self._screen_pos = ti.Vector.ndarray(4, ti.f32, shape=(self._vertex_cap,))
        self._outcode = ti.ndarray(ti.i32, shape=(self._vertex_cap,))
        self._grow_slots(1024)
        self._grow_bins(4096)
        #: Stand-in ``uvs`` and textures for frames without textures, the texture pass's
        #: buffers and their stand-ins (made on first use).
        self._no_textures = None
        self._tex_rgb = None
        self._tex_dummy = None
        #: CPU lane path: run a textured frame's texture pass inside the fused big-triangle
        #: and shading launch (True) or as its own kernel between them (False).
        self.fuse_texture_pass = True
        #: Slots (2 per input triangle) and tile-bin entries of the last frame.
        self.last_stats: dict[str, int] = {}

    # -- buffers -------------------------------------------------------------------------------
    def _grow_slots(self, need: int) -> None:
        if need <= self._slot_cap:
            return
        if need > self._shade.SLOT_MASK:
            raise OptionError(f"mesh: {need // 2} triangles exceed the rasterizer's "
                              f"{self._shade.SLOT_MASK // 2} per frame; use a coarser LOD")
        cap = min(max(need, 2 * self._slot_cap), self._shade.SLOT_MASK)
        ti = self._ti
        self._tri_screen = ti.ndarray(ti.f32, shape=(cap, 12))
        self._tri_bary = ti.ndarray(ti.f32, shape=(cap, 9))
        self._tri_flag = ti.ndarray(ti.i32, shape=(cap,))
        self._tri_bbox = ti.ndarray(ti.i32, shape=(cap, 4))
        self._big_list = ti.ndarray(ti.i32, shape=(cap,))
        if self._packed_groups is not None:  # read as whole vectors: aligned NumPy memory
            self._tri_plane = _aligned_empty((cap, self._shade.PLANE_STRIDE), np.float32)
        else:
            self._tri_plane = ti.Vector.ndarray(self._shade.PLANE_STRIDE, ti.f32, shape=(cap,))
        self._slot_cap = cap

    def _grow_bins(self, need: int) -> None:
        if need <= self._bin_cap:
            return
        cap = max(need, 2 * self._bin_cap)
        self._bins = self._ti.ndarray(self._ti.i32, shape=(cap,))
        self._bin_cap = cap

    @property
    def capacity(self) -> dict[str, int]:
        """Current buffer capacities: vertices, clipped-triangle slots and tile-bin entries."""
        return {"vertices": self._vertex_cap, "slots": self._slot_cap, "bins": self._bin_cap}

    # -- frame ---------------------------------------------------------------------------------
    def render(self, vertices: np.ndarray, normals: np.ndarray, colors: np.ndarray,
               indices: np.ndarray, view: np.ndarray, proj: np.ndarray, *,
               sun_dir: Sequence[float] = (0.4, 1.0, 0.3), sun_intensity: float = 0.7,
               ambient: float = 0.3, fog: tuple[float, float, Color] | None = None,
               background: Color | tuple[Color, Color] = (0.0, 0.0, 0.0),
               cull_backfaces: bool = True, out: np.ndarray | None = None, uvs=None,
               textures=None) -> np.ndarray:
        """Draw one frame and return it as ``uint8 [height, width, 3]`` RGB.

        The steps: check and convert the inputs, grow the buffers, pack the frame's shading
        constants, run the front pass (transform, clip and visibility of
        :meth:`_front_pass`), then the back pass (big triangles and shading,
        :meth:`_back_pass`).

        Parameters
        ----------
        vertices : ndarray[N, 3]
            World positions (m); converted to float32.
        normals : ndarray[N, 3]
            Vertex normals (any length, normalized per pixel; zero gives ambient only).
        colors : ndarray[N, 3]
            RGB albedo, floats in 0..1 or uint8 0..255.
        indices : ndarray[M, 3] int
            Vertex indices of each triangle; triangles with an index outside ``0..N-1`` are
            skipped. Counter-clockwise on screen = front face.
        view, proj : ndarray[4, 4]
            Row-major OpenGL view and projection matrices (:func:`look_at`,
            :func:`perspective`, :func:`orthographic`).
        sun_dir : 3 floats
            Direction *towards* the sun (normalized here).
        sun_intensity, ambient : float
            ``colour = albedo * (ambient + sun_intensity * max(0, n . sun_dir))``, clamped to
            1. Back faces (drawn when ``cull_backfaces`` is false) use the flipped normal.
        fog : (start, end, colour) or None
            Linear distance fog: beyond ``start`` metres from the eye the colour moves towards
            ``colour``, reaching it at ``end``.
        background : colour or (zenith colour, horizon colour)
            Colour of uncovered pixels: one RGB triple, or a sky gradient blended by the
            sine of the view ray's elevation (horizon colour at and below the horizon).
        cull_backfaces : bool
            Skip triangles that are clockwise on screen.
        out : ndarray[height, width, 3] uint8, optional
            Image to write into (C-contiguous); a new one otherwise.
        uvs : ndarray[N, 3], optional
            Per vertex ``(u, v, texture)``: a triangle whose first vertex has ``texture >= 0``
            is textured by that index of ``textures`` at the perspective-correct ``(u, v)``
            (:mod:`tcoaster.render.texture`) and lit flat by its first vertex's normal and
            colour (``colour x light x texel``; a zero normal: ``colour x texel``, unlit and
            without fog); ``texture < 0`` keeps the triangle's ordinary shading.
        textures : TextureSet, optional
            The textures ``uvs`` index (required with ``uvs``).
        """
        mesh = _mesh_arrays(vertices, normals, colors, indices)
        uv_arr, tex_arrays = self._texture_arrays(uvs, textures, mesh[0].shape[0])
        view, view_proj, eye = _camera_matrices(view, proj)
        lights = _light_terms(sun_dir, fog, background)
        out = self._output_image(out)
        n_slots = 2 * mesh[3].shape[0]
        self._grow_slots(n_slots)
        self._grow_vertices(mesh[0].shape[0])
        n_threads = runtime.cpu_threads()
        values = (("eye", eye), ("sun_intensity", sun_intensity), ("ambient", ambient), *lights,
                  ("textured", 1.0 if uvs is not None else 0.0))
        params = self._shade_params(view_proj, view, values)
        n_bins = self._front_pass(mesh, uv_arr, view_proj.astype(np.float32), params,
                                  cull_backfaces, n_threads)
        self._back_pass(out, params, n_threads, tex_arrays, uvs is not None)
        self.last_stats = {"slots": n_slots, "bins": int(n_bins)}
        return out

    def _texture_arrays(self, uvs, textures, n_vertices: int):
        """The kernels' ``uvs`` and ``(texels, tex_info)`` arguments: the checked ``uvs``
        (float32 ``[N, 3]``, texture indices below ``len(textures)``) and the set's arrays,
        or stand-ins that the kernels do not read when ``uvs`` is None."""
        if uvs is None:
            if self._no_textures is None:
                from .texture import TextureSet

                ti = self._ti
                self._no_textures = (ti.Vector.ndarray(3, ti.f32, shape=(1,)),
                                     TextureSet([]).device_arrays())
            return self._no_textures
        if textures is None or not len(textures):
            raise OptionError("uvs: expected textures= with the textures they index")
        uv = np.ascontiguousarray(np.asarray(uvs), dtype=np.float32)
        if uv.shape != (n_vertices, 3):
            raise OptionError(f"uvs: expected shape ({n_vertices}, 3), found {uv.shape}")
        if n_vertices and float(uv[:, 2].max()) >= len(textures):
            raise OptionError(f"uvs: texture index {int(uv[:, 2].max())} beyond the "
                              f"{len(textures)} textures")
        return uv, textures.device_arrays()

    def _output_image(self, out: np.ndarray | None) -> np.ndarray:
        """``out`` checked (C-contiguous ``uint8 [height, width, 3]``), or a new image."""
        if out is None:
            return np.empty((self.height, self.width, 3), dtype=np.uint8)
        if out.shape != (self.height, self.width, 3) or out.dtype != np.uint8 \
                or not out.flags.c_contiguous:
            raise OptionError(f"out: expected a C-contiguous uint8 array "
                              f"{(self.height, self.width, 3)}")
        return out

    def _grow_vertices(self, need: int) -> None:
        """Grow the per-vertex buffers (clip and screen positions, outcodes) to ``need``."""
        if need <= self._vertex_cap:
            return
        if need > self._raster.INDEX_MASK:  # the kernels mask row indices
            raise OptionError(f"mesh: {need} vertices exceed the "
                              f"rasterizer's {self._raster.INDEX_MASK} per frame")
        self._vertex_cap = max(need, 2 * self._vertex_cap)
        ti = self._ti
        self._clip_pos = ti.Vector.ndarray(4, ti.f32, shape=(self._vertex_cap,))
        self._screen_pos = ti.Vector.ndarray(4, ti.f32, shape=(self._vertex_cap,))
        self._outcode = ti.ndarray(ti.i32, shape=(self._vertex_cap,))

    def _shade_params(self, view_proj: np.ndarray, view: np.ndarray,
                      values: Sequence[tuple[str, object]]) -> np.ndarray:
        """The frame's shading constants as one float32 array laid out by
        :data:`tcoaster.kernels.shade.PARAMS`: the ``(name, value)`` pairs of ``values``, plus
        the view-ray planes (``ray0``, ``ray_dx``, ``ray_dy``) of the supersampled image."""
        rays = _sample_rays(view_proj, view, self.width * self.ssaa, self.height * self.ssaa)
        params = np.zeros(self._shade.N_PARAMS, dtype=np.float32)
        for name, value in (*values, *zip(("ray0", "ray_dx", "ray_dy"), rays)):
            at, n = self._shade.PARAMS[name]
            params[at:at + n] = value
        return params

    def _front_pass(self, mesh: tuple, uvs, view_proj32: np.ndarray, params: np.ndarray,
                    cull_backfaces: bool, n_threads: int) -> int:
        """Transform, clip and rasterize ``mesh`` into the visibility buffer, and set up the
        drawn slots' attribute planes; the atomic design leaves its big triangles listed for
        :meth:`_back_pass`. Returns the tile-bin entries used (0 for the atomic design)."""
        kc, kr = self._clip, self._raster
        vertices, normals, colors, indices = mesh
        n_vertices, n_tris = vertices.shape[0], indices.shape[0]
        n_slots = 2 * n_tris
        sw, sh = self.width * self.ssaa, self.height * self.ssaa
        clip_args = (self._clip_pos, self._screen_pos, self._outcode, indices,
                     n_vertices, n_tris, sw, sh, int(bool(cull_backfaces)),
                     self._tri_screen, self._tri_bary, self._tri_flag, self._tri_bbox)
        if self.design != "tiled":
            self._front.kernel_clip_raster(*clip_args, self.big_pixels, self._packed,
                                           self._big_list, self._big_count, vertices, normals,
                                           colors, uvs, view_proj32, params, self._tri_plane)
            return 0
        kc.kernel_transform(vertices, view_proj32, n_vertices, sw, sh,
                            self._clip_pos, self._screen_pos, self._outcode)
        kc.kernel_clip(*clip_args)
        kr.kernel_bin_count(self._tri_screen, self._tri_flag, self._tri_bbox, n_slots,
                            self.tile_size, self._n_tx, self._n_tiles, self._tile_count)
        n_bins = kr.kernel_bin_offsets(self._tile_count, self._n_tiles, self._tile_offset,
                                       self._tile_cursor)
        self._grow_bins(n_bins)
        kr.kernel_bin_fill(self._tri_screen, self._tri_flag, self._tri_bbox, n_slots,
                           self.tile_size, self._n_tx, self._tile_cursor, self._bins)
        kr.kernel_raster_tiles(self._tri_screen, self._tri_bbox, self._bins,
                               self._tile_offset, self._tile_count, self.tile_size,
                               n_threads, self._packed)
        self._shade.kernel_planes(vertices, normals, colors, uvs, indices, self._tri_screen,
                                  self._tri_bary, self._tri_flag, self._tri_bbox, n_slots,
                                  params, self._tri_plane)
        return n_bins

    def _tex_buffers(self, textured: bool):
        """``(tex_rgb, tex_groups)``: the texture pass's ``[3, H, W]`` float32 sample buffer
        and its lane-vector view (:data:`tcoaster.kernels.shade.texg_3d`; aligned NumPy memory
        on the CPU lane path), made on the first textured frame; small stand-ins before."""
        if not textured:
            if self._tex_dummy is None:
                ti, lanes = self._ti, self._shade.LANES
                self._tex_dummy = (ti.ndarray(ti.f32, shape=(3, 1, 1)),
                                   ti.Vector.ndarray(lanes, ti.f32, shape=(3, 1, 1)))
            return self._tex_dummy
        if self._tex_rgb is None:
            ti, lanes = self._ti, self._shade.LANES
            sw, sh = self.width * self.ssaa, self.height * self.ssaa
            if self._packed_groups is not None:
                rgb = _aligned_empty((3, sh, sw), np.float32)
                self._tex_rgb = (rgb, rgb.reshape(3, sh, sw // lanes, lanes))
            else:
                self._tex_rgb = (ti.ndarray(ti.f32, shape=(3, sh, sw)),
                                 self._tex_buffers(False)[1])
        return self._tex_rgb

    def _back_pass(self, out: np.ndarray, params: np.ndarray, n_threads: int,
                   tex_arrays, textured: bool) -> None:
        """Rasterize the atomic design's big triangles by tiles, then shade the visibility
        buffer into ``out`` (and reset it): in one lane-vector launch where the buffers and
        ``out`` are aligned, else with the separate kernels (lanes, words or pixels); a
        ``textured`` frame runs the texture pass (:mod:`tcoaster.kernels.texture`) between.
        ``tex_arrays`` is ``(texels, tex_info)``."""
        kr = self._raster
        tex_rgb, tex_groups = self._tex_buffers(textured)
        aligned = (self._packed_groups is not None and sys.byteorder == "little"
                   and out.ctypes.data % 16 == 0)
        quads = None
        if aligned:  # the image as [H, 3 W / 16] vectors of 4 words (kernels.shade.quads_2d)
            quads = out.reshape(self.height, 3 * self.width).view(np.uint32).reshape(
                self.height, 3 * self.width // 16, 4)
        if self.design != "tiled" and aligned and self.tile_size % kr.LANES == 0 \
                and (self.fuse_texture_pass or not textured):
            with runtime.lane_vectors():  # big triangles and shading in one launch
                self._front.kernel_big_shade_lanes(
                    self._tri_screen, self._tri_bbox, self._big_list, self._big_count,
                    self.tile_size, n_threads, self._packed, self._packed_groups,
                    self._tri_plane, self._tri_flag, params, quads, *tex_arrays, tex_rgb,
                    tex_groups)
            return
        if self.design != "tiled":
            if self._packed_groups is not None and self.tile_size % kr.LANES == 0:
                with runtime.lane_vectors():
                    kr.kernel_raster_big(self._tri_screen, self._tri_bbox, self._big_list,
                                         self._big_count, self.tile_size, n_threads,
                                         self._packed, self._packed_groups, True)
            else:
                kr.kernel_raster_big(self._tri_screen, self._tri_bbox, self._big_list,
                                     self._big_count, self.tile_size, n_threads, self._packed,
                                     self._no_groups, False)
        if textured:
            from ..kernels import texture as ktex

            ktex.kernel_texture(self._packed, self._tri_plane, self._tri_flag, n_threads,
                                *tex_arrays, tex_rgb)
        if aligned:
            with runtime.lane_vectors():
                self._shade.kernel_shade_lanes(self._packed_groups, self._tri_plane,
                                               self._tri_flag, params, n_threads, quads,
                                               tex_groups)
        elif self.width % 4 == 0 and sys.byteorder == "little" and out.ctypes.data % 4 == 0:
            words = out.reshape(self.height, 3 * self.width).view(np.uint32)
            self._shade.kernel_shade_words(self._packed, self._tri_plane, self._tri_flag,
                                           self.ssaa, params, n_threads, words, tex_rgb)
        else:
            self._shade.kernel_shade(self._packed, self._tri_plane, self._tri_flag, self.ssaa,
                                     params, n_threads, out, tex_rgb)


def _mesh_arrays(vertices, normals, colors, indices) -> tuple[np.ndarray, ...]:
    """The mesh as contiguous ``(vertices, normals, colors)`` float32 ``[N, 3]`` (colours in
    0..1) and int32 ``indices [M, 3]``; OptionError for other shapes or types."""
    vertices = _as_f32(vertices, "vertices")
    normals = _as_f32(normals, "normals")
    if normals.shape != vertices.shape:
        raise OptionError(f"normals: expected shape {vertices.shape}, found {normals.shape}")
    colors_in = np.asarray(colors)
    colors = _as_f32(colors_in, "colors")
    if np.issubdtype(colors_in.dtype, np.integer):
        colors = colors * np.float32(1.0 / 255.0)
    if colors.shape != vertices.shape:
        raise OptionError(f"colors: expected shape {vertices.shape}, found {colors.shape}")
    indices = np.asarray(indices)
    if indices.ndim != 2 or indices.shape[1] != 3 or not (
            np.issubdtype(indices.dtype, np.integer) or indices.size == 0):
        raise OptionError(f"indices: expected an integer [M, 3] array, found "
                          f"{indices.dtype} {indices.shape}")
    return vertices, normals, colors, np.ascontiguousarray(indices, dtype=np.int32)


def _camera_matrices(view, proj) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(view, proj @ view, eye)`` in float64 from 4x4 ``view`` and ``proj``; the eye
    (m) is the inverse view's translation (OptionError when ``view`` is singular)."""
    view = np.asarray(view, dtype=np.float64)
    proj = np.asarray(proj, dtype=np.float64)
    if view.shape != (4, 4) or proj.shape != (4, 4):
        raise OptionError("view and proj: expected 4x4 matrices")
    view_proj = proj @ view
    try:
        eye = np.linalg.inv(view)[:3, 3]
    except np.linalg.LinAlgError:
        raise OptionError("view and proj: expected invertible matrices") from None
    return view, view_proj, eye


def _light_terms(sun_dir, fog, background) -> tuple[tuple[str, object], ...]:
    """The sun, fog and sky entries of the shading constants as ``(name, value)`` pairs
    (:data:`kernels.shade.PARAMS` names): the unit ``sun_dir``, ``fog_start`` (m),
    ``fog_scale`` (1 / m; 0 without fog), ``fog_color``, ``sky_zenith`` and ``sky_horizon``
    (both the plain background's colour)."""
    sun = np.asarray(sun_dir, dtype=np.float64).reshape(3)
    sun = sun / max(float(np.linalg.norm(sun)), 1e-30)
    if fog is None:
        fog_start, fog_scale, fog_color = 0.0, 0.0, np.zeros(3, np.float32)
    else:
        fog_start, fog_end = float(fog[0]), float(fog[1])
        fog_color = _color3(fog[2], "fog colour")
        if not fog_end > fog_start:
            raise OptionError(f"fog: expected start < end, found {fog_start}, {fog_end}")
        fog_scale = 1.0 / (fog_end - fog_start)
    bg = np.asarray(background, dtype=object)
    if bg.shape == (2, 3):
        zenith, horizon = _color3(background[0], "sky zenith"), \
            _color3(background[1], "sky horizon")
    else:
        zenith = horizon = _color3(background, "background")
    return (("sun_dir", sun), ("fog_start", fog_start), ("fog_scale", fog_scale),
            ("fog_color", fog_color), ("sky_zenith", zenith), ("sky_horizon", horizon))


def _aligned_empty(shape: tuple[int, ...], dtype, align: int = 128) -> np.ndarray:
    """An uninitialized C-contiguous array whose data starts at a multiple of ``align``
    bytes (the lane-vector kernels load and store it with aligned vector instructions)."""
    n = int(np.prod(shape))
    size = np.dtype(dtype).itemsize
    buf = np.empty(n + align // size, dtype=dtype)
    off = (-buf.ctypes.data % align) // size
    return buf[off:off + n].reshape(shape)


def _sample_rays(view_proj: np.ndarray, view: np.ndarray, width: int, height: int):
    """World view-ray direction at sample point (px, py) as ``r0 + px dx + py dy`` (float32).

    Unprojected near-to-far directions are scaled to unit length along the view axis, which
    makes them affine in (px, py) for perspective and orthographic projections alike.
    """
    inv = np.linalg.inv(view_proj)
    forward = -view[2, :3] / max(float(np.linalg.norm(view[2, :3])), 1e-30)

    def ray(px: float, py: float) -> np.ndarray:
        nx, ny = px / width * 2.0 - 1.0, 1.0 - py / height * 2.0
        near, far = inv @ [nx, ny, -1.0, 1.0], inv @ [nx, ny, 1.0, 1.0]
        d = far[:3] / far[3] - near[:3] / near[3]
        return d / d.dot(forward)

    r0 = ray(0.0, 0.0)
    return (r0.astype(np.float32), (ray(1.0, 0.0) - r0).astype(np.float32),
            (ray(0.0, 1.0) - r0).astype(np.float32))


def _as_f32(a, name: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 2 or a.shape[1] != 3:
        raise OptionError(f"{name}: expected an [N, 3] array, found shape {a.shape}")
    return np.ascontiguousarray(a, dtype=np.float32)


def kernels_compiled() -> int:
    """How many kernel instances the rasterizer has compiled so far (for recompile tests)."""
    from ..kernels import clip, front, raster, shade, texture

    return sum(len(getattr(m, name)._primal.compiled_kernels)
               for m in (clip, raster, shade, front, texture) for name in dir(m)
               if name.startswith("kernel_"))
