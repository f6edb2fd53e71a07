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
changes). A bilinear fetch rounds its weights to multiples of 1/4096 and blends the texel
bytes in int32 (:func:`func_weights`; less than 1/1024 from the float blend, ~2x cheaper).

The pass walks a row in groups of ``LANES`` samples: a group that shows one textured slot
and picks one mip level (two, trilinear) in every lane is sampled with lane vectors
(:func:`func_texture_group`; SIMD where the kernel is compiled with
:func:`tcoaster.runtime.lane_vectors`, as the fused CPU launch is), the rest sample by sample
(:func:`func_texture_pixel`) with the same formulas.

:func:`kernel_texture` samples every textured sample of a frame into a ``[3, H, W]`` buffer
that the shading kernels read (a separate pass: the texture code is compiled once, not into
every unrolled lane of :func:`tcoaster.kernels.shade.kernel_shade_lanes`).
"""
import taichi as ti

from .raster import LANES, func_empty, func_f, func_split_count, func_split_item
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
    """Bilinear blend of the four texel centres around ``(u, v)`` in mip ``level``, as RGB
    floats 0..1: the weights rounded to multiples of 1/4096 (:func:`func_weights`) and the
    channels blended in integers (:func:`func_bilinear_lanes` does the same for lane
    vectors, with the same results)."""
    off, w, h = func_level(tex_info, base, level)
    x = u * ti.cast(w, ti.f32) - func_f(0.5)
    y = v * ti.cast(h, ti.f32) - func_f(0.5)
    fx = ti.floor(x)
    fy = ti.floor(y)
    ix = ti.cast(fx, ti.i32)
    iy = ti.cast(fy, ti.i32)
    w00, w10, w01, w11 = func_weights(ti.cast((x - fx) * func_f(4096.0) + func_f(0.5), ti.i32),
                                      ti.cast((y - fy) * func_f(4096.0) + func_f(0.5), ti.i32))
    xa = func_wrap(ix, w, wrap & 1)
    xb = func_wrap(ix + 1, w, wrap & 1)
    ra = off + func_wrap(iy, h, wrap & 2) * w
    rb = off + func_wrap(iy + 1, h, wrap & 2) * w
    t00 = texels[ra + xa]
    t10 = texels[ra + xb]
    t01 = texels[rb + xa]
    t11 = texels[rb + xb]
    k = func_f(1.0 / (255.0 * 4096.0))
    return ti.Vector([ti.cast(((t00 >> s) & 255) * w00 + ((t10 >> s) & 255) * w10
                              + ((t01 >> s) & 255) * w01 + ((t11 >> s) & 255) * w11, ti.f32) * k
                      for s in ti.static((0, 8, 16))], dt=ti.f32)


@ti.func
def func_weights(wx, wy):
    """The four bilinear weights ``(w00, w10, w01, w11)``, integers summing to 4096, of the
    fractions ``wx / 4096`` along x and ``wy / 4096`` along y (each 0..4096): ``w11 =
    round(wx wy / 4096)``, the others what remains of ``wx``, ``wy`` and 4096, all >= 0; on
    int32 scalars (:func:`func_bilinear_lanes` repeats it for lane vectors)."""
    w11 = (wx * wy + 2048) >> 12
    return 4096 - wx - wy + w11, wx - w11, wy - w11, w11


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
def func_texture_pixel(x, y, slot, tri_plane: ti.template(), texels: ti.template(),
                       tex_info: ti.template(), tex_rgb: ti.template()):
    """The texel colour of sample ``(x, y)`` of textured ``slot`` into ``tex_rgb[0:3, y, x]``
    (:func:`func_sample` at the slot's perspective-correct ``(u, v)`` and derivatives)."""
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
    col = func_sample(texels, tex_info, ti.cast(pl[26], ti.i32), u, v, dudx, dvdx, dudy, dvdy)
    for c in ti.static(range(3)):
        tex_rgb[c, y, x] = col[c]


@ti.func
def func_lanes_i32(a):
    """A lane vector of floats truncated to int32, lane by lane (Taichi 1.7 converts no whole
    vectors)."""
    return ti.Vector([ti.cast(a[j], ti.i32) for j in ti.static(range(LANES))], dt=ti.i32)


@ti.func
def func_lanes_f32(a):
    """A lane vector of int32 as float32, lane by lane."""
    return ti.Vector([ti.cast(a[j], ti.f32) for j in ti.static(range(LANES))], dt=ti.f32)


@ti.func
def func_splat(x):
    """An int32 lane vector of ``x`` in every lane (lane-vector integer operators take no
    scalar operand when Taichi compiles vectors unscalarized)."""
    return ti.Vector([ti.cast(x, ti.i32) for _ in ti.static(range(LANES))], dt=ti.i32)


@ti.func
def func_wrap_lanes(i, n, clamp):
    """:func:`func_wrap` for a lane vector ``i`` (``n``, ``clamp`` scalars)."""
    r = i & func_splat(n - 1)
    if clamp:
        zero = func_splat(0)
        top = func_splat(n - 1)
        r = ti.select(i < zero, zero, ti.select(i > top, top, i))
    return r


@ti.func
def func_bilinear_lanes(texels: ti.template(), tex_info: ti.template(), base, level, wrap, u,
                        v):
    """The RGB channels (int32 lane vectors, ``255 * 4096`` for 1) of the bilinear blend of
    :func:`func_bilinear` for ``LANES`` samples ``(u, v)`` (lane vectors) in one mip
    ``level``, with the blend weights rounded to 1/4096 (12 bits, four integers summing to
    4096: GPUs round them to 1/256) and the channels blended in integers."""
    off, w, h = func_level(tex_info, base, level)
    x = u * ti.cast(w, ti.f32) - func_f(0.5)
    y = v * ti.cast(h, ti.f32) - func_f(0.5)
    fx = ti.floor(x)
    fy = ti.floor(y)
    ix = func_lanes_i32(fx)
    iy = func_lanes_i32(fy)
    wx = func_lanes_i32((x - fx) * func_f(4096.0) + func_f(0.5))
    wy = func_lanes_i32((y - fy) * func_f(4096.0) + func_f(0.5))
    one = func_splat(1)
    xa = func_wrap_lanes(ix, w, wrap & 1)
    xb = func_wrap_lanes(ix + one, w, wrap & 1)
    ra = func_splat(off) + func_wrap_lanes(iy, h, wrap & 2) * func_splat(w)
    rb = func_splat(off) + func_wrap_lanes(iy + one, h, wrap & 2) * func_splat(w)
    w11 = (wx * wy + func_splat(2048)) >> func_splat(12)  # func_weights, splat operands
    w10 = wx - w11
    w01 = wy - w11
    w00 = func_splat(4096) - wx - wy + w11
    t00 = ti.Vector([texels[ra[j] + xa[j]] for j in ti.static(range(LANES))], dt=ti.i32)
    t10 = ti.Vector([texels[ra[j] + xb[j]] for j in ti.static(range(LANES))], dt=ti.i32)
    t01 = ti.Vector([texels[rb[j] + xa[j]] for j in ti.static(range(LANES))], dt=ti.i32)
    t11 = ti.Vector([texels[rb[j] + xb[j]] for j in ti.static(range(LANES))], dt=ti.i32)
    m = func_splat(255)
    s8 = func_splat(8)
    s16 = func_splat(16)
    r = (t00 & m) * w00 + (t10 & m) * w10 + (t01 & m) * w01 + (t11 & m) * w11
    g = ((t00 >> s8) & m) * w00 + ((t10 >> s8) & m) * w10 + ((t01 >> s8) & m) * w01 \
        + ((t11 >> s8) & m) * w11
    b = ((t00 >> s16) & m) * w00 + ((t10 >> s16) & m) * w10 + ((t01 >> s16) & m) * w01 \
        + ((t11 >> s16) & m) * w11
    return r, g, b


@ti.func
def func_mip_code(lod, mode, n):
    """:func:`func_sample`'s mip choice at ``lod`` as ``2 level + two``: the level (the lower
    one, trilinear) and whether a second level (``level + 1``) is blended in."""
    c = 0
    if mode == 3 and lod > func_f(0.5):
        c = 2 * ti.min(func_floor_i(lod + func_f(0.5)), n - 1)
    elif mode == 2 and lod > func_f(0.0):
        c = 2 * ti.min(func_floor_i(ti.min(lod, ti.cast(n - 1, ti.f32))), n - 1) + 1
    return c


@ti.func
def func_mip_frac(lod, mode, n):
    """Trilinear's weight of the second level at ``lod`` (:func:`func_sample`; 0 otherwise)."""
    f = func_f(0.0)
    if mode == 2 and lod > func_f(0.0):
        lc = ti.min(lod, ti.cast(n - 1, ti.f32))
        f = lc - ti.cast(ti.min(func_floor_i(lc), n - 1), ti.f32)
    return f


@ti.func
def func_texture_group(x0, y, slot, tri_plane: ti.template(), texels: ti.template(),
                       tex_info: ti.template(), tex_rgb: ti.template()):
    """The ``LANES`` samples from ``(x0, y)`` on, all of textured ``slot``, into ``tex_rgb``:
    ``(u, v)``, derivatives and ``lod`` as lane vectors (the values of
    :func:`func_texture_pixel`); when every lane picks the same mip level (or the same two,
    trilinear) the blend runs on lane vectors (:func:`func_bilinear_lanes`), else, and for
    ``nearest``, sample by sample (:func:`func_texture_pixel`)."""
    pl = tri_plane[slot]
    # the arithmetic of func_texture_pixel: (x + 0.5) - pl[0], x exact in float32
    dx = ti.Vector([func_f(j) for j in ti.static(range(LANES))], dt=ti.f32) \
        + ti.cast(x0, ti.f32) + func_f(0.5) - pl[0]
    dy = ti.cast(y, ti.f32) + func_f(0.5) - pl[1]
    ww = pl[2 + 3 * 9] + pl[3 + 3 * 9] * dx + pl[4 + 3 * 9] * dy
    inv = func_f(1.0) / ti.select(ww > func_f(1e-30), ww, func_f(1e-30))
    u = (pl[2 + 3 * 6] + pl[3 + 3 * 6] * dx + pl[4 + 3 * 6] * dy) * inv
    v = (pl[2 + 3 * 7] + pl[3 + 3 * 7] * dx + pl[4 + 3 * 7] * dy) * inv
    tex = ti.cast(pl[26], ti.i32)
    base = tex * TEX_STRIDE
    n = tex_info[base]
    mode = tex_info[base + 1]
    wrap = tex_info[base + 2]
    # level of every lane: 0 (one level), or l0 and the weight f of l0 + 1 (trilinear)
    level = 0
    two = 0
    uniform = 1
    f = dx * func_f(0.0)
    if mode == 0:
        uniform = 0
    elif mode >= 2 and n > 1:
        w0 = ti.cast(tex_info[base + 5], ti.f32)
        h0 = ti.cast(tex_info[base + 6], ti.f32)
        ax = (pl[21] - u * pl[30]) * inv * w0
        ay = (pl[24] - v * pl[30]) * inv * h0
        bx = (pl[22] - u * pl[31]) * inv * w0
        by = (pl[25] - v * pl[31]) * inv * h0
        ra2 = ax * ax + ay * ay
        rb2 = bx * bx + by * by
        rho2 = ti.select(ra2 > rb2, ra2, rb2)
        lod = ti.Vector([func_f(0.5) * func_log2(ti.max(rho2[j], func_f(1e-30)))
                         for j in ti.static(range(LANES))], dt=ti.f32)
        code = ti.Vector([func_mip_code(lod[j], mode, n) for j in ti.static(range(LANES))],
                         dt=ti.i32)
        f = ti.Vector([func_mip_frac(lod[j], mode, n) for j in ti.static(range(LANES))],
                      dt=ti.f32)
        for j in ti.static(range(1, LANES)):
            if code[j] != code[0]:
                uniform = 0
        level = code[0] >> 1
        two = code[0] & 1
    if uniform:
        r, g, b = func_bilinear_lanes(texels, tex_info, base, level, wrap, u, v)
        k = func_f(1.0 / (255.0 * 4096.0))
        rf = func_lanes_f32(r) * k
        gf = func_lanes_f32(g) * k
        bf = func_lanes_f32(b) * k
        if two:
            l1 = ti.min(level + 1, n - 1)
            r1, g1, b1 = func_bilinear_lanes(texels, tex_info, base, l1, wrap, u, v)
            e = func_f(1.0) - f
            rf = rf * e + func_lanes_f32(r1) * k * f
            gf = gf * e + func_lanes_f32(g1) * k * f
            bf = bf * e + func_lanes_f32(b1) * k * f
        for j in ti.static(range(LANES)):
            tex_rgb[0, y, x0 + j] = rf[j]
            tex_rgb[1, y, x0 + j] = gf[j]
            tex_rgb[2, y, x0 + j] = bf[j]
    else:
        for j in range(LANES):
            func_texture_pixel(x0 + j, y, slot, tri_plane, texels, tex_info, tex_rgb)


@ti.func
def func_texture_row(y, packed: ti.template(), tri_plane: ti.template(), tri_flag: ti.template(),
                     texels: ti.template(), tex_info: ti.template(), tex_rgb: ti.template()):
    """:func:`kernel_texture` for sample row ``y``: groups of ``LANES`` samples that show one
    textured slot by :func:`func_texture_group`, the others (and a row's last
    ``width % LANES``) sample by sample."""
    width = packed.shape[1]
    for g in range(width // LANES):
        x0 = g * LANES
        k0 = packed[y, x0]
        # one slot in the group? (a key's class bits: its slot and bit 62, which only the
        # empty key has; as in tcoaster.kernels.shade.func_shade_group)
        same = 1
        if k0 >= func_empty():
            same = 0
        slot = ti.cast(k0 & SLOT_MASK, ti.i32)
        for j in ti.static(range(1, LANES)):
            if (packed[y, x0 + j] ^ k0) & ti.i64(SLOT_MASK | (1 << 62)) != 0:
                same = 0
        if same != 0 and tri_flag[slot] & FLAG_TEXTURED != 0:
            func_texture_group(x0, y, slot, tri_plane, texels, tex_info, tex_rgb)
        else:
            for j in range(LANES):
                func_texture_one(x0 + j, y, packed, tri_plane, tri_flag, texels, tex_info,
                                 tex_rgb)
    for x in range(width // LANES * LANES, width):
        func_texture_one(x, y, packed, tri_plane, tri_flag, texels, tex_info, tex_rgb)


@ti.func
def func_texture_one(x, y, packed: ti.template(), tri_plane: ti.template(),
                     tri_flag: ti.template(), texels: ti.template(), tex_info: ti.template(),
                     tex_rgb: ti.template()):
    """Sample ``(x, y)`` of the visibility buffer ``packed``, if it shows a textured slot."""
    key = packed[y, x]
    if key < func_empty():
        slot = ti.cast(key & SLOT_MASK, ti.i32)
        if tri_flag[slot] & FLAG_TEXTURED != 0:
            func_texture_pixel(x, y, slot, tri_plane, texels, tex_info, tex_rgb)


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
