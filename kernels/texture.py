"""Texture sampling for the rasterizer's UV-textured triangles (docs/rendering.md, "Textures").

A frame's textures are two arrays, the same for CPU and GPU kernels:

- ``texels[T]`` i32: every mip level of every texture, one after the other, each level
  row-major with row 0 at the top of the image, one texel per word as RGB bytes
  ``r | g << 8 | b << 16`` (a third of float RGB's memory: a 256 x 256 level fits a core's
  L2 cache; the texture pass ran ~1.4x as long with float RGB texels);
- ``tex_info[n_textures * TEX_STRIDE]`` i32: per texture ``[n_levels, filter, wrap, 0]``,
  then per level ``(offset into texels, width, height)``.

Level sizes are powers of two (the host checks). Texture coordinates: texel ``(i, j)`` (column ``i``, row ``j`` from the top) of a ``w x h``
level has its centre at ``u = (i + 0.5) / w``, ``v = (j + 0.5) / h``. ``wrap`` bit 0 clamps
``u`` to the edge texels (else it repeats), bit 1 likewise ``v``. ``filter``: 0 nearest
(level 0), 1 bilinear (level 0), 2 trilinear (bilinear in the two mip levels around
``lod = log2(rho)`` and linear between them; ``rho`` is the longer of the two screen-space
derivative vectors ``(du/dx w0, dv/dx h0)``, ``(du/dy w0, dv/dy h0)`` in level-0 texels per
sample, so a texture seen at a grazing angle is blurred along its compressed axis instead of
shimmering; ``lod <= 0`` is bilinear in level 0, ``lod`` beyond the last level holds there);
3 bilinear_mipmap (bilinear in the one level nearest to ``lod``, ``round(lod)``: half the
texel reads of trilinear, equally free of shimmer, with a visible step where the level
changes).

:func:`kernel_texture` samples every textured sample of a frame into a ``[3, H, W]`` buffer
that the shading kernels read (a separate pass: the texture code is compiled once, not into
every unrolled lane of :func:`tcoaster.kernels.shade.kernel_shade_lanes`).
"""
import taichi as ti

from .raster import func_empty, func_f, func_split_count, func_split_item
from .shade import FLAG_TEXTURED, SLOT_MASK, func_plane, plane_1d
from .types import f32_3d, i32_1d, i64_2d

#: Mip levels a texture may have (a 8192-texel edge).
MAX_LEVELS = 14
#: i32 entries per texture in ``tex_info``.
TEX_STRIDE = 4 + 3 * MAX_LEVELS
#: Filters (``tex_info[.., 1]``).
FILTERS = ("nearest", "bilinear", "trilinear", "bilinear_mipmap")


@ti.func
def func_wrap(i, n, clamp):
    """Texel index ``i`` of an axis of ``n`` texels (a power of two): clamped to ``0..n-1``
    or repeated (``i & (n - 1)``, which is ``i mod n`` for negative ``i`` too, without an
    integer division)."""
    r = i & (n - 1)
    if clamp:
        r = ti.min(ti.max(i, 0), n - 1)
    return r


@ti.func
def func_floor_i(x):
    """``floor(x)`` as an i32 without a libm call (a truncating cast, one less below zero)."""
    i = ti.cast(x, ti.i32)
    if ti.cast(i, ti.f32) > x:
        i -= 1
    return i


@ti.func
def func_log2(x):
    """log2 of a positive normal float32 from its bits: the exponent plus a quadratic in the
    mantissa ``m`` (``log2(1 + m) ~ m (1.3466 - 0.3466 m)``, exact at 0, 0.5 and 1; error
    below 0.01), with no libm call."""
    bits = ti.bit_cast(x, ti.i32)
    e = ti.cast(((bits >> 23) & 255) - 127, ti.f32)
    m = ti.bit_cast((bits & 0x007FFFFF) | 0x3F800000, ti.f32) - func_f(1.0)
    return e + m * (func_f(1.3465735902799727) - func_f(0.3465735902799727) * m)


@ti.func
def func_texel(texels: ti.template(), i):
    """Texel ``i`` (from the start of ``texels``) as an RGB vector of 0..1 floats."""
    t = texels[i]
    k = func_f(1.0 / 255.0)
    return ti.Vector([ti.cast(t & 255, ti.f32) * k, ti.cast((t >> 8) & 255, ti.f32) * k,
                      ti.cast((t >> 16) & 255, ti.f32) * k], dt=ti.f32)


@ti.func
def func_level(tex_info: ti.template(), base, level):
    """``(offset, width, height)`` of mip ``level`` of the texture at ``base``."""
    return (tex_info[base + 4 + 3 * level], tex_info[base + 5 + 3 * level],
            tex_info[base + 6 + 3 * level])


@ti.func
def func_nearest(texels: ti.template(), tex_info: ti.template(), base, level, wrap, u, v):
    """The texel whose cell holds ``(u, v)`` in mip ``level``."""
    off, w, h = func_level(tex_info, base, level)
    ix = func_wrap(func_floor_i(u * ti.cast(w, ti.f32)), w, wrap & 1)
    iy = func_wrap(func_floor_i(v * ti.cast(h, ti.f32)), h, wrap & 2)
    return func_texel(texels, off + iy * w + ix)


@ti.func
def func_bilinear(texels: ti.template(), tex_info: ti.template(), base, level, wrap, u, v):
    """Bilinear blend of the four texel centres around ``(u, v)`` in mip ``level``."""
    off, w, h = func_level(tex_info, base, level)
    x = u * ti.cast(w, ti.f32) - func_f(0.5)
    y = v * ti.cast(h, ti.f32) - func_f(0.5)
    ix = func_floor_i(x)
    iy = func_floor_i(y)
    fx = x - ti.cast(ix, ti.f32)
    fy = y - ti.cast(iy, ti.f32)
    xa = func_wrap(ix, w, wrap & 1)
    xb = func_wrap(ix + 1, w, wrap & 1)
    ra = off + func_wrap(iy, h, wrap & 2) * w
    rb = off + func_wrap(iy + 1, h, wrap & 2) * w
    c00 = func_texel(texels, ra + xa)
    c10 = func_texel(texels, ra + xb)
    c01 = func_texel(texels, rb + xa)
    c11 = func_texel(texels, rb + xb)
    top = c00 * (func_f(1.0) - fx) + c10 * fx
    bottom = c01 * (func_f(1.0) - fx) + c11 * fx
    return top * (func_f(1.0) - fy) + bottom * fy


@ti.func
def func_sample(texels: ti.template(), tex_info: ti.template(), tex, u, v, dudx, dvdx, dudy,
                dvdy):
    """Texture ``tex`` at ``(u, v)`` with its filter (module docstring); ``d*/dx``, ``d*/dy``
    are the coordinates' derivatives per sample along the image's x and y."""
    base = tex * TEX_STRIDE
    n = tex_info[base]
    mode = tex_info[base + 1]
    wrap = tex_info[base + 2]
    col = ti.Vector.zero(ti.f32, 3)
    if mode == 0:
        col = func_nearest(texels, tex_info, base, 0, wrap, u, v)
    else:
        lod = func_f(0.0)
        if mode >= 2 and n > 1:
            w0 = ti.cast(tex_info[base + 5], ti.f32)
            h0 = ti.cast(tex_info[base + 6], ti.f32)
            ax = dudx * w0
            ay = dvdx * h0
            bx = dudy * w0
            by = dvdy * h0
            rho2 = ti.max(ax * ax + ay * ay, bx * bx + by * by)
            # log2(rho) = 0.5 log2(rho^2); NaN derivatives fall through to level 0
            lod = func_f(0.5) * func_log2(ti.max(rho2, func_f(1e-30)))
        if mode == 3 and lod > func_f(0.5):
            level = ti.min(func_floor_i(lod + func_f(0.5)), n - 1)
            col = func_bilinear(texels, tex_info, base, level, wrap, u, v)
        elif mode == 2 and lod > func_f(0.0):
            lod = ti.min(lod, ti.cast(n - 1, ti.f32))
            l0 = ti.min(func_floor_i(lod), n - 1)
            f = lod - ti.cast(l0, ti.f32)
            l1 = ti.min(l0 + 1, n - 1)
            col = func_bilinear(texels, tex_info, base, l0, wrap, u, v) * (func_f(1.0) - f) \
                + func_bilinear(texels, tex_info, base, l1, wrap, u, v) * f
        else:
            col = func_bilinear(texels, tex_info, base, 0, wrap, u, v)
    return col


@ti.func
def func_texture_row(y, packed: ti.template(), tri_plane: ti.template(), tri_flag: ti.template(),
                     texels: ti.template(), tex_info: ti.template(), tex_rgb: ti.template()):
    """:func:`kernel_texture` for sample row ``y``."""
    for x in range(packed.shape[1]):
        key = packed[y, x]
        if key < func_empty():
            slot = ti.cast(key & SLOT_MASK, ti.i32)
            if tri_flag[slot] & FLAG_TEXTURED != 0:
                pl = tri_plane[slot]
                dx = ti.cast(x, ti.f32) + func_f(0.5) - pl[0]
                dy = ti.cast(y, ti.f32) + func_f(0.5) - pl[1]
                inv = func_f(1.0) / ti.max(func_plane(pl, 9, dx, dy), func_f(1e-30))
                # u = U / W: du/dx = (U_x - u W_x) / W, likewise for v and y
                u = func_plane(pl, 6, dx, dy) * inv
                v = func_plane(pl, 7, dx, dy) * inv
                dudx = (pl[21] - u * pl[30]) * inv
                dudy = (pl[22] - u * pl[31]) * inv
                dvdx = (pl[24] - v * pl[30]) * inv
                dvdy = (pl[25] - v * pl[31]) * inv
                col = func_sample(texels, tex_info, ti.cast(pl[26], ti.i32), u, v, dudx, dvdx,
                                  dudy, dvdy)
                for c in ti.static(range(3)):
                    tex_rgb[c, y, x] = col[c]


@ti.kernel
def kernel_texture(packed: i64_2d, tri_plane: plane_1d, tri_flag: i32_1d, n_threads: ti.i32,
                   texels: i32_1d, tex_info: i32_1d, tex_rgb: f32_3d):
    """The texture pass, between the raster and the shading passes: for every sample of
    ``packed`` (the visibility buffer, ``[H, W]``) that shows a textured slot
    (:data:`tcoaster.kernels.shade.FLAG_TEXTURED`), its texel colour
    (:func:`func_sample` at the perspective-correct ``(u, v)`` of the slot's planes, with
    their screen derivatives) into ``tex_rgb[0:3, y, x]``, which the shading pass multiplies
    into the slot's lit colour. Other samples are left as they are (never read)."""
    n_iter = func_split_count(packed.shape[0], n_threads)
    for it in range(n_iter):
        y = func_split_item(it, n_iter, n_threads)
        if y < packed.shape[0]:
            func_texture_row(y, packed, tri_plane, tri_flag, texels, tex_info, tex_rgb)
