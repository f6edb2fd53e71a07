"""Rasterizer back end: shading of the visible samples, sky, supersampling resolve.

Reads the visibility buffer and slot buffer described in :mod:`tcoaster.kernels.raster`.
"""
import taichi as ti

from .raster import INDEX_MASK, func_empty, func_f, vec3f
from .types import f32_2d, i32_1d, i32_2d, i64_2d, u8_3d, u32_2d, vf3_1d, vi3_1d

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


@ti.kernel
def kernel_planes(vertices: vf3_1d, normals: vf3_1d, colors: vf3_1d, indices: vi3_1d,
                  tri_screen: f32_2d, tri_bary: f32_2d, tri_flag: i32_1d, tri_bbox: i32_2d,
                  n_slots: ti.i32, sun_dir: vec3f, sun_intensity: ti.f32, ambient: ti.f32,
                  tri_plane: plane_1d):
    """Per drawn slot, the screen-space planes the shading pass interpolates (pass after
    raster): ``tri_plane[slot, 0:2]`` the origin (the box's first pixel centre), then for
    ``1 / w`` and ``attribute / w`` of position, normal (flipped for back faces) and colour,
    10 planes of 3 floats ``(value at the origin, d/dx, d/dy)``; a flat slot (flag + 8) holds
    its lit colour in ``[11:14]`` instead of the normal planes. Perspective-correct value at a
    point = plane(attribute / w) / plane(1 / w), as the screen weights divided by w and
    renormalized."""
    for slot in range(n_slots):
        flag = tri_flag[slot]
        if flag != 0:
            i_t = slot // 2
            vi = indices[i_t & INDEX_MASK]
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
            # flat: one normal and one colour (e.g. the ground, boxes): light it once here
            n0 = func_vec3(normals, vi[0])
            c0 = func_vec3(colors, vi[0])
            if all(n0 == func_vec3(normals, vi[1])) and all(n0 == func_vec3(normals, vi[2])) \
                    and all(c0 == func_vec3(colors, vi[1])) \
                    and all(c0 == func_vec3(colors, vi[2])):
                n0 = n0 * (flip * ti.rsqrt(ti.max(n0.norm_sqr(), func_f(1e-30))))
                lit = c0 * (ambient + sun_intensity * ti.max(n0.dot(sun_dir), func_f(0.0)))
                for c in ti.static(range(3)):
                    pl[11 + c] = lit[c]  # in place of the normal planes
                tri_flag[slot] = flag | 8
            tri_plane[slot & SLOT_MASK] = pl


@ti.func
def func_plane(pl, c: ti.template(), dx, dy):
    return pl[2 + 3 * c] + pl[3 + 3 * c] * dx + pl[4 + 3 * c] * dy


@ti.func
def func_surface(tri_plane: ti.template(), slot, flag, px, py, eye, sun_dir, sun_intensity,
                 ambient, fog_start, fog_scale, fog_color):
    """Lambert + ambient + distance fog at pixel point (px, py) of triangle ``slot`` (its
    ``flag``), from its perspective-correct position, normal and colour
    (:func:`kernel_planes`; a flat slot brings its lit colour)."""
    pl = tri_plane[slot]
    dx = px - pl[0]
    dy = py - pl[1]
    inv = func_f(1.0) / ti.max(func_plane(pl, 9, dx, dy), func_f(1e-30))
    pos = ti.Vector([func_plane(pl, c, dx, dy) for c in ti.static(range(3))])
    col = ti.Vector([pl[11], pl[12], pl[13]])  # flat slot: lit colour from kernel_planes
    if flag & 8 == 0:
        nrm = ti.Vector([func_plane(pl, c, dx, dy) for c in ti.static(range(3, 6))])
        alb = ti.Vector([func_plane(pl, c, dx, dy) for c in ti.static(range(6, 9))])
        # the normal's 1 / w cancels in the normalization
        nrm = nrm * ti.rsqrt(ti.max(nrm.norm_sqr(), func_f(1e-30)))
        col = alb * inv * (ambient + sun_intensity * ti.max(nrm.dot(sun_dir), func_f(0.0)))
    if fog_scale > 0:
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
                     fog_scale, fog_color, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon):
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
                                    sun_intensity, ambient, fog_start, fog_scale, fog_color)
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
                 eye: vec3f, sun_dir: vec3f, sun_intensity: ti.f32, ambient: ti.f32,
                 fog_start: ti.f32, fog_scale: ti.f32, fog_color: vec3f, ray0: vec3f,
                 ray_dx: vec3f, ray_dy: vec3f, sky_zenith: vec3f, sky_horizon: vec3f,
                 image: u8_3d):
    """Last pass of both designs: shade the visible surface of every sample and box-filter
    ``ssaa x ssaa`` samples into one RGB pixel of ``image[H, W, 3]`` uint8 (``packed`` is
    ``[H ssaa, W ssaa]``). ``ssaa`` is a compile-time constant: one instance per factor.

    ``tri_plane`` and ``tri_flag`` are the slots' attribute planes and flags after
    :func:`kernel_planes`. ``sun_dir`` points towards the sun (unit); colour = albedo (ambient
    + sun_intensity max(0, n . sun_dir)), then mixed towards ``fog_color`` by
    clamp((distance - fog_start) fog_scale) when ``fog_scale > 0`` (1 / (end - start)).
    Uncovered samples get :func:`func_sky` (``ray*`` in sample coordinates).
    """
    for y in range(image.shape[0]):  # rows in parallel: a 2-D ndrange costs ~2x here
        for x in range(image.shape[1]):
            col = func_pixel_color(x, y, ssaa, packed, tri_plane, tri_flag, eye, sun_dir,
                                   sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0,
                                   ray_dx, ray_dy, sky_zenith, sky_horizon)
            func_reset_pixel(x, y, ssaa, packed)
            func_store_rgb(image, y, x, col)


@ti.kernel
def kernel_shade_words(packed: i64_2d, tri_plane: plane_1d, tri_flag: i32_1d,
                       ssaa: ti.template(), eye: vec3f, sun_dir: vec3f, sun_intensity: ti.f32,
                       ambient: ti.f32, fog_start: ti.f32, fog_scale: ti.f32,
                       fog_color: vec3f, ray0: vec3f, ray_dx: vec3f, ray_dy: vec3f,
                       sky_zenith: vec3f, sky_horizon: vec3f, image: u32_2d):
    """:func:`kernel_shade` for widths divisible by 4, writing the same bytes as 32-bit words:
    ``image`` is the ``[H, W, 3]`` uint8 image viewed as ``[H, 3 W / 4]`` uint32 (little
    endian), and each thread step stores 4 pixels as 3 words (in a micro-benchmark the byte
    stores took ~1.7x as long)."""
    for y in range(image.shape[0]):
        for x4 in range(image.shape[1] // 3):
            w0 = ti.u32(0)
            w1 = ti.u32(0)
            w2 = ti.u32(0)
            for j in ti.static(range(4)):
                col = func_pixel_color(
                    4 * x4 + j, y, ssaa, packed, tri_plane, tri_flag, eye, sun_dir,
                    sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0, ray_dx,
                    ray_dy, sky_zenith, sky_horizon)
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
