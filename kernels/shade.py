"""Rasterizer back end: shading of the visible samples, sky, supersampling resolve.

Reads the visibility buffer and slot buffer described in :mod:`tcoaster.kernels.raster`.
"""
import taichi as ti

from .raster import (INDEX_MASK, LANES, func_empty, func_f, func_split_count, func_split_item,
                     keys_2d)
from .types import (f32_1d, f32_2d, f32_3d, i32_1d, i32_2d, i64_2d, u8_3d, u32_2d, vf3_1d,
                    vi3_1d)

@ti.func
def func_sky(px, py, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon):
    """Background colour: zenith-to-horizon blend by the sine of the view ray's elevation.

    The ray direction through pixel point (px, py) is ``ray0 + px ray_dx + py ray_dy`` (affine
    in the pixel for both projections when scaled to unit depth along the view axis).
    """
    col = sky_zenith
    if any(sky_zenith != sky_horizon):
        d = ray0 + px * ray_dx + py * ray_dy
        col = sky_horizon  # at and below the horizon (no square root there)
        if d[1] > func_f(0.0):
            t = ti.min(d[1] * ti.rsqrt(ti.max(d.norm_sqr(), func_f(1e-30))), func_f(1.0))
            col = sky_horizon * (func_f(1.0) - t) + sky_zenith * t
    return col


@ti.func
def func_vec3(arr: ti.template(), i):
    return arr[i & INDEX_MASK]


#: Floats per slot of the shading-plane buffer (:func:`kernel_planes`).
PLANE_STRIDE = 32
#: Slot indices are masked where a slot's plane vector is read or written (the host keeps the
#: slot buffer below it): see :data:`tcoaster.kernels.raster.INDEX_MASK`.
SLOT_MASK = INDEX_MASK
#: One slot of it: a 32-vector, so that a pixel reads it from one base address.
plane_1d = ti.types.ndarray(dtype=ti.types.vector(PLANE_STRIDE, ti.f32), ndim=1)


#: The frame's shading constants, one float32 array (Taichi 1.7 spends ~40 us of Python per
#: vector argument at every launch, ~0.3 ms a frame for the shading pass alone): name ->
#: (offset, length). Directions in world coordinates, colours 0..1.
PARAMS = {"eye": (0, 3), "sun_dir": (3, 3), "sun_intensity": (6, 1), "ambient": (7, 1),
          "fog_start": (8, 1), "fog_scale": (9, 1), "fog_color": (10, 3), "ray0": (13, 3),
          "ray_dx": (16, 3), "ray_dy": (19, 3), "sky_zenith": (22, 3), "sky_horizon": (25, 3),
          "textured": (28, 1)}
N_PARAMS = 29
#: ``tri_flag`` bits added by :func:`kernel_planes`: a flat slot (lit once), a textured slot
#: (its colour planes hold u / w and v / w, ``tri_plane[26]`` the texture), an unlit one (a
#: textured triangle whose normal is zero: texel times colour, no light and no fog).
FLAG_FLAT, FLAG_TEXTURED, FLAG_UNLIT = 8, 16, 32


@ti.func
def func_vec3_at(params: ti.template(), k: ti.template()):
    return ti.Vector([params[k], params[k + 1], params[k + 2]], dt=ti.f32)


@ti.func
def func_params(params: ti.template()):
    """The :data:`PARAMS` of ``params`` as (eye, sun_dir, sun_intensity, ambient, fog_start,
    fog_scale, fog_color, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon)."""
    return (func_vec3_at(params, 0), func_vec3_at(params, 3), params[6], params[7], params[8],
            params[9], func_vec3_at(params, 10), func_vec3_at(params, 13),
            func_vec3_at(params, 16), func_vec3_at(params, 19), func_vec3_at(params, 22),
            func_vec3_at(params, 25))


@ti.func
def func_slot_planes(slot, flag, vertices: ti.template(), normals: ti.template(),
                     colors: ti.template(), uvs: ti.template(), indices: ti.template(),
                     tri_screen: ti.template(), tri_bary: ti.template(), tri_flag: ti.template(),
                     tri_bbox: ti.template(), params: ti.template(), tri_plane: ti.template()):
    """:func:`kernel_planes` for one drawn slot (``flag`` its nonzero flag)."""
    sun_dir = func_vec3_at(params, 3)
    sun_intensity = params[6]
    ambient = params[7]
    i_t = slot // 2
    vi = indices[i_t & INDEX_MASK]
    tex = -1  # the texture of a textured triangle (its first vertex's uvs[.., 2] >= 0)
    if params[28] > func_f(0.0):
        t0 = func_vec3(uvs, vi[0])[2]
        if t0 >= func_f(0.0):
            tex = ti.cast(t0, ti.i32)
    # attributes (x/w, n/w, c/w, 1/w) of the slot's three screen corners
    q = ti.Matrix.zero(ti.f32, 3, 10)
    flip = func_f(1.0)
    if flag % 4 == 2:
        flip = func_f(-1.0)
    for k in ti.static(range(3)):
        src = ti.Vector.zero(ti.f32, 3)
        if flag >= 4:  # clipped: corners are blends of the source vertices
            src = ti.Vector([tri_bary[slot, 3 * k], tri_bary[slot, 3 * k + 1],
                             tri_bary[slot, 3 * k + 2]], dt=ti.f32)
        elif flag == 1:  # unclipped front face: stored as source vertices 0, 2, 1
            src[(3 - k) % 3] = func_f(1.0)
        else:
            src[k] = func_f(1.0)
        iw = tri_screen[slot, 4 * k + 3]
        pos = ti.Vector.zero(ti.f32, 3)
        nrm = ti.Vector.zero(ti.f32, 3)
        alb = ti.Vector.zero(ti.f32, 3)
        for j in ti.static(range(3)):
            pos += src[j] * func_vec3(vertices, vi[j])
            nrm += src[j] * func_vec3(normals, vi[j])
            if tex >= 0:  # (u, v, texture): the colour planes carry u / w and v / w
                alb += src[j] * func_vec3(uvs, vi[j])
            else:
                alb += src[j] * func_vec3(colors, vi[j])
        for c in ti.static(range(3)):
            q[k, c] = pos[c] * iw
            q[k, 3 + c] = nrm[c] * iw * flip
            q[k, 6 + c] = alb[c] * iw
        q[k, 9] = iw
    ax = tri_screen[slot, 0]
    ay = tri_screen[slot, 1]
    e1x = tri_screen[slot, 4] - ax
    e1y = tri_screen[slot, 5] - ay
    e2x = tri_screen[slot, 8] - ax
    e2y = tri_screen[slot, 9] - ay
    inv_det = func_f(1.0) / (e1x * e2y - e1y * e2x)
    # origin: the first covered centre of the box, on screen (a clipped triangle's
    # corner 0 may lie far outside): values there in float64, so per pixel the plane
    # steps at most the image size
    ox = ti.cast(tri_bbox[slot, 0], ti.f32) + func_f(0.5)
    oy = ti.cast(tri_bbox[slot, 1], ti.f32) + func_f(0.5)
    rx = ti.cast(ox, ti.f64) - ti.cast(ax, ti.f64)
    ry = ti.cast(oy, ti.f64) - ti.cast(ay, ti.f64)
    pl = ti.Vector.zero(ti.f32, PLANE_STRIDE)
    pl[0] = ox
    pl[1] = oy
    for c in ti.static(range(10)):
        d1 = q[1, c] - q[0, c]
        d2 = q[2, c] - q[0, c]
        gx = (d1 * e2y - d2 * e1y) * inv_det
        gy = (d2 * e1x - d1 * e2x) * inv_det
        pl[2 + 3 * c] = ti.cast(ti.cast(q[0, c], ti.f64) + ti.cast(gx, ti.f64) * rx
                                + ti.cast(gy, ti.f64) * ry, ti.f32)
        pl[3 + 3 * c] = gx
        pl[4 + 3 * c] = gy
    # flat: one normal and one colour (e.g. the ground, boxes): light it once here; a textured
    # triangle is always lit flat, by its first vertex's normal and colour
    n0 = func_vec3(normals, vi[0])
    c0 = func_vec3(colors, vi[0])
    flat = 0
    if tex >= 0:
        flat = 1
    elif all(n0 == func_vec3(normals, vi[1])) and all(n0 == func_vec3(normals, vi[2])) \
            and all(c0 == func_vec3(colors, vi[1])) \
            and all(c0 == func_vec3(colors, vi[2])):
        flat = 1
    if flat:
        bits = FLAG_FLAT
        n2 = n0.norm_sqr()
        n0 = n0 * (flip * ti.rsqrt(ti.max(n2, func_f(1e-30))))
        lit = c0 * (ambient + sun_intensity * ti.max(n0.dot(sun_dir), func_f(0.0)))
        if tex >= 0:
            bits |= FLAG_TEXTURED
            pl[26] = ti.cast(tex, ti.f32)  # in place of the third colour plane
            if n2 == func_f(0.0):
                bits |= FLAG_UNLIT
                lit = c0
        for c in ti.static(range(3)):
            pl[11 + c] = lit[c]  # in place of the normal planes
        tri_flag[slot] = flag | bits
    tri_plane[slot & SLOT_MASK] = pl


@ti.kernel
def kernel_planes(vertices: vf3_1d, normals: vf3_1d, colors: vf3_1d, uvs: vf3_1d,
                  indices: vi3_1d, tri_screen: f32_2d, tri_bary: f32_2d, tri_flag: i32_1d,
                  tri_bbox: i32_2d, n_slots: ti.i32, params: f32_1d, tri_plane: plane_1d):
    """Per drawn slot, the screen-space planes the shading pass interpolates (pass after
    raster): ``tri_plane[slot, 0:2]`` the origin (the box's first pixel centre), then for
    ``1 / w`` and ``attribute / w`` of position, normal (flipped for back faces) and colour,
    10 planes of 3 floats ``(value at the origin, d/dx, d/dy)``; a flat slot (flag + 8) holds
    its lit colour in ``[11:14]`` instead of the normal planes; a textured slot (flag + 16,
    always flat; ``uvs`` read only when ``params`` has ``textured`` set) holds the planes of
    ``u / w`` and ``v / w`` in place of the first two colour planes and its texture in
    ``[26]``. Perspective-correct value at a point = plane(attribute / w) / plane(1 / w), as
    the screen weights divided by w and renormalized."""
    for slot in range(n_slots):
        flag = tri_flag[slot]
        if flag != 0:
            func_slot_planes(slot, flag, vertices, normals, colors, uvs, indices, tri_screen,
                             tri_bary, tri_flag, tri_bbox, params, tri_plane)


@ti.func
def func_plane(pl, c: ti.template(), dx, dy):
    return pl[2 + 3 * c] + pl[3 + 3 * c] * dx + pl[4 + 3 * c] * dy


@ti.func
def func_surface(tri_plane: ti.template(), slot, flag, px, py, eye, sun_dir, sun_intensity,
                 ambient, fog_start, fog_scale, fog_color, tex_rgb: ti.template()):
    """Lambert + ambient + distance fog at pixel point (px, py) of triangle ``slot`` (its
    ``flag``), from its perspective-correct position, normal and colour
    (:func:`kernel_planes`; a flat slot brings its lit colour, a textured one multiplies it
    by the sample's texel colour in ``tex_rgb[3, H, W]``, written by
    :func:`tcoaster.kernels.texture.kernel_texture`; an unlit one has no fog)."""
    pl = tri_plane[slot]
    dx = px - pl[0]
    dy = py - pl[1]
    inv = func_f(1.0) / ti.max(func_plane(pl, 9, dx, dy), func_f(1e-30))
    pos = ti.Vector([func_plane(pl, c, dx, dy) for c in ti.static(range(3))])
    col = ti.Vector([pl[11], pl[12], pl[13]])  # flat slot: lit colour from kernel_planes
    if flag & FLAG_TEXTURED != 0:  # (px, py) is a sample centre: truncation gives its index
        ix = ti.cast(px, ti.i32)
        iy = ti.cast(py, ti.i32)
        col = col * ti.Vector([tex_rgb[c, iy, ix] for c in ti.static(range(3))], dt=ti.f32)
    if flag & 8 == 0:
        nrm = ti.Vector([func_plane(pl, c, dx, dy) for c in ti.static(range(3, 6))])
        alb = ti.Vector([func_plane(pl, c, dx, dy) for c in ti.static(range(6, 9))])
        # the normal's 1 / w cancels in the normalization
        nrm = nrm * ti.rsqrt(ti.max(nrm.norm_sqr(), func_f(1e-30)))
        col = alb * inv * (ambient + sun_intensity * ti.max(nrm.dot(sun_dir), func_f(0.0)))
    if fog_scale > 0 and flag & FLAG_UNLIT == 0:
        # distance = |pos / w' - eye| = |pos - eye w'| / w' with w' = plane(1 / w); ti.sqrt of
        # norm_sqr (Vector.norm() adds an f64 epsilon, which made this f64 code), and only
        # beyond fog_start
        w = func_plane(pl, 9, dx, dy)
        d2 = (pos - eye * w).norm_sqr() * (inv * inv)
        if d2 > fog_start * fog_start or fog_start < func_f(0.0):  # else no fog here
            f = ti.min(ti.max((ti.sqrt(d2) - fog_start) * fog_scale, func_f(0.0)),
                       func_f(1.0))
            col = col * (func_f(1.0) - f) + fog_color * f
    return col


@ti.func
def func_pixel_color(x, y, ssaa: ti.template(), packed: ti.template(), tri_plane: ti.template(),
                     tri_flag: ti.template(), eye, sun_dir, sun_intensity, ambient, fog_start,
                     fog_scale, fog_color, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon,
                     tex_rgb: ti.template()):
    """The mean colour of the ``ssaa x ssaa`` samples of output pixel (x, y) (reads only:
    :func:`func_reset_pixel` empties them afterwards)."""
    acc = ti.Vector.zero(ti.f32, 3)
    for sy in ti.static(range(ssaa)):  # unrolled: a runtime inner loop cost ~40 % here
        for sx in ti.static(range(ssaa)):
            iy = y * ssaa + sy
            ix = x * ssaa + sx
            px = ti.cast(ix, ti.f32) + func_f(0.5)
            py = ti.cast(iy, ti.f32) + func_f(0.5)
            key = packed[iy, ix]
            if key >= func_empty():
                acc += func_sky(px, py, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon)
            else:
                slot = ti.cast(key & SLOT_MASK, ti.i32)  # the low word; see SLOT_MASK
                acc += func_surface(tri_plane, slot, tri_flag[slot], px, py, eye, sun_dir,
                                    sun_intensity, ambient, fog_start, fog_scale, fog_color,
                                    tex_rgb)
    if ti.static(ssaa > 1):
        acc = acc * func_f(1.0 / (ssaa * ssaa))
    return acc


@ti.func
def func_reset_pixel(x, y, ssaa: ti.template(), packed: ti.template()):
    """Empty the samples of output pixel (x, y) for the next frame."""
    for sy in ti.static(range(ssaa)):
        for sx in ti.static(range(ssaa)):
            packed[y * ssaa + sy, x * ssaa + sx] = func_empty()


@ti.func
def func_byte(v) -> ti.u32:
    """A 0..1 colour channel as a byte 0..255 (rounded, clamped)."""
    return ti.cast(ti.cast(ti.min(ti.max(v, func_f(0.0)), func_f(1.0)) * func_f(255.0)
                           + func_f(0.5), ti.i32), ti.u32)


@ti.func
def func_store_rgb(image: ti.template(), y, x, col):
    for c in ti.static(range(3)):
        image[y, x, c] = ti.cast(func_byte(col[c]), ti.u8)


@ti.kernel
def kernel_shade(packed: i64_2d, tri_plane: plane_1d, tri_flag: i32_1d, ssaa: ti.template(),
                 params: f32_1d, n_threads: ti.i32, image: u8_3d, tex_rgb: f32_3d):
    """Last pass of both designs: shade the visible surface of every sample and box-filter
    ``ssaa x ssaa`` samples into one RGB pixel of ``image[H, W, 3]`` uint8 (``packed`` is
    ``[H ssaa, W ssaa]``). ``ssaa`` is a compile-time constant: one instance per factor.

    ``tri_plane`` and ``tri_flag`` are the slots' attribute planes and flags after
    :func:`kernel_planes`; ``params`` holds the frame's shading constants (:data:`PARAMS`).
    ``sun_dir`` points towards the sun (unit); colour = albedo (ambient
    + sun_intensity max(0, n . sun_dir)), then mixed towards ``fog_color`` by
    clamp((distance - fog_start) fog_scale) when ``fog_scale > 0`` (1 / (end - start)).
    Uncovered samples get :func:`func_sky` (``ray*`` in sample coordinates). ``tex_rgb`` holds
    the textured samples' texel colours (:func:`tcoaster.kernels.texture.kernel_texture`).
    """
    # rows in parallel (a 2-D ndrange cost ~2x here), spread over the CPU threads
    # (:data:`tcoaster.kernels.raster.SPLIT_MIN`)
    n_iter = func_split_count(image.shape[0], n_threads)
    for it in range(n_iter):
        y = func_split_item(it, n_iter, n_threads)
        if y >= image.shape[0]:
            continue
        eye, sun_dir, sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0, ray_dx, \
            ray_dy, sky_zenith, sky_horizon = func_params(params)
        for x in range(image.shape[1]):
            col = func_pixel_color(x, y, ssaa, packed, tri_plane, tri_flag, eye, sun_dir,
                                   sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0,
                                   ray_dx, ray_dy, sky_zenith, sky_horizon, tex_rgb)
            func_reset_pixel(x, y, ssaa, packed)
            func_store_rgb(image, y, x, col)


@ti.kernel
def kernel_shade_words(packed: i64_2d, tri_plane: plane_1d, tri_flag: i32_1d,
                       ssaa: ti.template(), params: f32_1d, n_threads: ti.i32,
                       image: u32_2d, tex_rgb: f32_3d):
    """:func:`kernel_shade` for widths divisible by 4, writing the same bytes as 32-bit words:
    ``image`` is the ``[H, W, 3]`` uint8 image viewed as ``[H, 3 W / 4]`` uint32 (little
    endian), and each thread step stores 4 pixels as 3 words (in a micro-benchmark the byte
    stores took ~1.7x as long)."""
    n_iter = func_split_count(image.shape[0], n_threads)
    for it in range(n_iter):
        y = func_split_item(it, n_iter, n_threads)
        if y >= image.shape[0]:
            continue
        eye, sun_dir, sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0, ray_dx, \
            ray_dy, sky_zenith, sky_horizon = func_params(params)
        for x4 in range(image.shape[1] // 3):
            w0 = ti.u32(0)
            w1 = ti.u32(0)
            w2 = ti.u32(0)
            for j in ti.static(range(4)):
                col = func_pixel_color(
                    4 * x4 + j, y, ssaa, packed, tri_plane, tri_flag, eye, sun_dir,
                    sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0, ray_dx,
                    ray_dy, sky_zenith, sky_horizon, tex_rgb)
                for c in ti.static(range(3)):
                    b = ti.static(3 * j + c)  # byte index in the 12-byte group
                    v = func_byte(col[c])
                    if ti.static(b < 4):
                        w0 |= v << ti.static(8 * b)
                    elif ti.static(b < 8):
                        w1 |= v << ti.static(8 * (b - 4))
                    else:
                        w2 |= v << ti.static(8 * (b - 8))
            for j in ti.static(range(4)):
                func_reset_pixel(4 * x4 + j, y, ssaa, packed)
            image[y, 3 * x4] = w0
            image[y, 3 * x4 + 1] = w1
            image[y, 3 * x4 + 2] = w2


#: Pixels per step of :func:`kernel_shade_lanes` (one AVX register of float32): the raster
#: module's ``LANES``, so both view the visibility buffer as the same key vectors.


@ti.func
def func_lane_offsets(ssaa: ti.template()):
    """Sample x offsets (+ 0.5) of the ``LANES`` output pixels of a group, as a vector."""
    return ti.Vector([func_f(j * ssaa + 0.5) for j in ti.static(range(LANES))], dt=ti.f32)


@ti.func
def func_max_lanes(a, b):
    """``ti.max(a, b)`` for lane vectors ``a`` with ``b`` not NaN, as one compare and blend
    (``ti.max`` adds NaN handling, two more instructions; a NaN in ``a`` gives ``b`` in both)."""
    return ti.select(a > b, a, b)


@ti.func
def func_min_lanes(a, b):
    """``ti.min(a, b)`` likewise (:func:`func_max_lanes`)."""
    return ti.select(a < b, a, b)


@ti.func
def func_rsqrt_lanes(x):
    """``ti.rsqrt(ti.max(x, 1e-30))`` of a lane vector, written as the division that
    ``ti.rsqrt`` compiles to (Taichi 1.7 cannot build its constant for a vector)."""
    return func_f(1.0) / ti.sqrt(func_max_lanes(x, func_f(1e-30)))


@ti.func
def func_plane_lanes(pl, c: ti.template(), dx, dy):
    """:func:`func_plane` with ``dx`` a vector of lanes (``dy`` a scalar)."""
    return pl[2 + 3 * c] + pl[3 + 3 * c] * dx + pl[4 + 3 * c] * dy


@ti.func
def func_sky_lanes(px, py, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon):
    """:func:`func_sky` for a vector of lanes ``px`` (one row ``py``): the three channels as
    lane vectors (the same arithmetic, so the same values)."""
    one = ti.Vector([func_f(1.0) for _ in ti.static(range(LANES))], dt=ti.f32)
    t = one * func_f(0.0)
    # (element by element: any() and all() of vectors are wrong under lane_vectors)
    if sky_zenith[0] != sky_horizon[0] or sky_zenith[1] != sky_horizon[1] \
            or sky_zenith[2] != sky_horizon[2]:
        d0 = ray0[0] + px * ray_dx[0] + py * ray_dy[0]
        d1 = ray0[1] + px * ray_dx[1] + py * ray_dy[1]
        d2 = ray0[2] + px * ray_dx[2] + py * ray_dy[2]
        n2 = d0 * d0 + d1 * d1 + d2 * d2
        up = func_min_lanes(d1 * func_rsqrt_lanes(n2), func_f(1.0))
        t = ti.select(d1 > func_f(0.0), up, t)
    u = one - t
    return (sky_horizon[0] * u + sky_zenith[0] * t, sky_horizon[1] * u + sky_zenith[1] * t,
            sky_horizon[2] * u + sky_zenith[2] * t)


@ti.func
def func_surface_lanes(tri_plane: ti.template(), slot, flag, px, py, eye, sun_dir,
                       sun_intensity, ambient, fog_start, fog_scale, fog_color,
                       tex_groups: ti.template(), gy, gx):
    """:func:`func_surface` for ``LANES`` samples of one slot (``px`` a vector, one row):
    the three channels as lane vectors (a textured slot's texels are lane group ``(gy, gx)``
    of ``tex_groups``, :data:`texg_3d`)."""
    pl = tri_plane[slot]
    dx = px - pl[0]
    dy = py - pl[1]
    w = func_plane_lanes(pl, 9, dx, dy)
    inv = func_f(1.0) / func_max_lanes(w, func_f(1e-30))
    zero = dx * func_f(0.0)
    r = zero + pl[11]
    g = zero + pl[12]
    b = zero + pl[13]
    if flag & FLAG_TEXTURED != 0:
        r = r * tex_groups[0, gy, gx]
        g = g * tex_groups[1, gy, gx]
        b = b * tex_groups[2, gy, gx]
    elif flag & 8 == 0:
        nx = func_plane_lanes(pl, 3, dx, dy)
        ny = func_plane_lanes(pl, 4, dx, dy)
        nz = func_plane_lanes(pl, 5, dx, dy)
        rs = func_rsqrt_lanes(nx * nx + ny * ny + nz * nz)
        nx = nx * rs
        ny = ny * rs
        nz = nz * rs
        light = ambient + sun_intensity * func_max_lanes(nx * sun_dir[0] + ny * sun_dir[1]
                                                         + nz * sun_dir[2], func_f(0.0))
        r = func_plane_lanes(pl, 6, dx, dy) * inv * light
        g = func_plane_lanes(pl, 7, dx, dy) * inv * light
        b = func_plane_lanes(pl, 8, dx, dy) * inv * light
    if fog_scale > 0 and flag & FLAG_UNLIT == 0:
        qx = func_plane_lanes(pl, 0, dx, dy) - eye[0] * w
        qy = func_plane_lanes(pl, 1, dx, dy) - eye[1] * w
        qz = func_plane_lanes(pl, 2, dx, dy) - eye[2] * w
        d2 = (qx * qx + qy * qy + qz * qz) * (inv * inv)
        f = func_min_lanes(func_max_lanes((ti.sqrt(d2) - fog_start) * fog_scale, func_f(0.0)),
                           func_f(1.0))
        if fog_start >= func_f(0.0):
            f = ti.select(d2 > fog_start * fog_start, f, zero)
        u = func_f(1.0) - f
        r = r * u + fog_color[0] * f
        g = g * u + fog_color[1] * f
        b = b * u + fog_color[2] * f
    return r, g, b


@ti.func
def func_class(key) -> ti.i32:
    """A sample's class for :func:`kernel_shade_lanes`: its slot, or -1 for the sky."""
    c = -1
    if key < func_empty():
        c = ti.cast(key & SLOT_MASK, ti.i32)
    return c


#: The image as ``[H, 3 W / 16]`` vectors of 4 uint32 words (the same memory as ``[H, W, 3]``
#: uint8; the visibility buffer is ``raster.keys_2d``): :func:`kernel_shade_lanes` loads and
#: stores whole vectors. Taichi 1.7 emits aligned vector instructions for them, so the host
#: must align the arrays to the vector size (64 and 16 bytes; a plane row to 128).
quads_2d = ti.types.ndarray(dtype=ti.types.vector(4, ti.u32), ndim=2)
#: The textured samples' texel colours ``[3, H, W]`` float32 viewed as ``[3, H, W / LANES]``
#: lane vectors (aligned like the visibility buffer).
texg_3d = ti.types.ndarray(dtype=ti.types.vector(LANES, ti.f32), ndim=3)


@ti.func
def func_pack_lanes(r, g, b):
    """``LANES`` pixels (lane vectors of 0..1 channels) as their 24-bit RGB integers (the
    bytes of :func:`func_byte`, summed in float32, which is exact, so that one float-to-int
    conversion per pixel remains: Taichi 1.7 cannot convert whole vectors)."""
    lo = func_f(0.0)
    hi = func_f(1.0)
    k255 = func_f(255.0)
    half = func_f(0.5)
    rgb = ti.floor(func_min_lanes(func_max_lanes(r, lo), hi) * k255 + half) \
        + ti.floor(func_min_lanes(func_max_lanes(g, lo), hi) * k255 + half) * func_f(256.0) \
        + ti.floor(func_min_lanes(func_max_lanes(b, lo), hi) * k255 + half) * func_f(65536.0)
    return ti.Vector([ti.cast(ti.cast(rgb[j], ti.i32), ti.u32) for j in ti.static(range(LANES))],
                     dt=ti.u32)


@ti.func
def func_shade_group(keys, y, x0, tri_plane: ti.template(), tri_flag: ti.template(), eye,
                     sun_dir, sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0,
                     ray_dx, ray_dy, sky_zenith, sky_horizon, tex_groups: ti.template()):
    """The 24-bit RGB integers of the ``LANES`` pixels from (x0, y) on, whose keys are
    ``keys``: each distinct class among them (the sky, or one slot) is shaded once for all
    lanes and kept where the lane has that class."""
    py = ti.cast(y, ti.f32) + func_f(0.5)
    px = func_lane_offsets(1) + ti.cast(x0, ti.f32)
    r = px * func_f(0.0)
    g = r
    b = r
    # one class in the group (most groups)? A key's class bits are its slot and bit 62, which
    # only the empty key has (depths <= 1.0 have bits below 0x3F800000 << 32)
    k0 = keys[0]
    diff = (keys ^ k0) & ti.Vector([ti.i64(SLOT_MASK | (1 << 62)) for _ in ti.static(range(LANES))],
                                   dt=ti.i64)
    mixed = diff[1]
    for j in ti.static(range(2, LANES)):
        mixed |= diff[j]
    if mixed == 0:  # no blending
        if k0 >= func_empty():
            r, g, b = func_sky_lanes(px, py, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon)
        else:
            c = ti.cast(k0 & SLOT_MASK, ti.i32)
            r, g, b = func_surface_lanes(tri_plane, c, tri_flag[c], px, py, eye, sun_dir,
                                         sun_intensity, ambient, fog_start, fog_scale,
                                         fog_color, tex_groups, y, x0 // LANES)
    else:
        cls = ti.Vector([func_class(keys[j]) for j in ti.static(range(LANES))], dt=ti.i32)
        rem = (1 << LANES) - 1  # lanes still to shade
        while rem != 0:
            c = 0
            for j in ti.static(range(LANES - 1, -1, -1)):  # the lowest such lane's class
                if (rem >> j) & 1:
                    c = cls[j]
            for j in ti.static(range(LANES)):
                if cls[j] == c:
                    rem &= ~(1 << j)
            cr = r
            cg = g
            cb = b
            if c < 0:
                cr, cg, cb = func_sky_lanes(px, py, ray0, ray_dx, ray_dy, sky_zenith,
                                            sky_horizon)
            else:
                cr, cg, cb = func_surface_lanes(tri_plane, c, tri_flag[c], px, py, eye, sun_dir,
                                                sun_intensity, ambient, fog_start, fog_scale,
                                                fog_color, tex_groups, y, x0 // LANES)
            mine = cls == c
            r = ti.select(mine, cr, r)
            g = ti.select(mine, cg, g)
            b = ti.select(mine, cb, b)
    return func_pack_lanes(r, g, b)


@ti.kernel
def kernel_shade_lanes(packed: keys_2d, tri_plane: plane_1d, tri_flag: i32_1d,
                       params: f32_1d, n_threads: ti.i32, image: quads_2d,
                       tex_groups: texg_3d):
    """:func:`kernel_shade` without supersampling for widths divisible by 16, ``LANES``
    pixels at a time with lane vectors (SIMD on the CPU:
    :func:`tcoaster.runtime.lane_vectors`); ``packed`` and ``image`` are viewed as vectors
    (:data:`keys_2d`, :data:`quads_2d`), two groups of ``LANES`` pixels (48 bytes, 3 words of
    4) per step.

    A group that shows one surface or only sky (~93 % of an on-ride frame) is shaded in one
    pass, others once per class (:func:`func_shade_group`). The values per sample are those of
    :func:`func_sky` / :func:`func_surface`."""
    n_iter = func_split_count(image.shape[0], n_threads)  # rows spread over the threads
    for it in range(n_iter):
        y = func_split_item(it, n_iter, n_threads)
        if y < image.shape[0]:
            func_shade_row_lanes(y, packed, tri_plane, tri_flag, params, image, tex_groups)


@ti.func
def func_shade_row_lanes(y, packed: ti.template(), tri_plane: ti.template(),
                         tri_flag: ti.template(), params: ti.template(), image: ti.template(),
                         tex_groups: ti.template()):
    """:func:`kernel_shade_lanes` for image row ``y``."""
    eye, sun_dir, sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0, ray_dx, \
        ray_dy, sky_zenith, sky_horizon = func_params(params)
    for q in range(image.shape[1] // 3):
        px0 = func_shade_group(packed[y, 2 * q], y, 2 * q * LANES, tri_plane, tri_flag, eye,
                               sun_dir, sun_intensity, ambient, fog_start, fog_scale,
                               fog_color, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon,
                               tex_groups)
        px1 = func_shade_group(packed[y, 2 * q + 1], y, (2 * q + 1) * LANES, tri_plane,
                               tri_flag, eye, sun_dir, sun_intensity, ambient, fog_start,
                               fog_scale, fog_color, ray0, ray_dx, ray_dy, sky_zenith,
                               sky_horizon, tex_groups)
        empty = ti.Vector([func_empty() for _ in ti.static(range(LANES))], dt=ti.i64)
        packed[y, 2 * q] = empty
        packed[y, 2 * q + 1] = empty
        # 16 pixels' 24 bits each, little endian, as 3 vectors of 4 words
        for k in ti.static(range(3)):
            quad = ti.Vector.zero(ti.u32, 4)
            for m in ti.static(range(4)):
                word = ti.u32(0)
                for j in ti.static(range(2 * LANES)):
                    shift = ti.static(24 * j - 32 * (4 * k + m))
                    if ti.static(-24 < shift < 32):  # pixel j has bits in this word
                        v = ti.u32(0)
                        if ti.static(j < LANES):
                            v = px0[j]
                        else:
                            v = px1[j - LANES]
                        if ti.static(shift >= 0):
                            word |= v << ti.static(shift)
                        else:
                            word |= v >> ti.static(-shift)
                quad[m] = word
            image[y, 3 * q + k] = quad
