"""Rasterizer back end: shading of the visible samples, sky, supersampling resolve.

Reads the visibility buffer and slot buffer described in :mod:`tcoaster.kernels.raster`.
"""
import taichi as ti

from .raster import f32_2d, i32_1d, i32_2d, i64_2d, u8_3d, vec3f, func_edge, func_empty, func_f

@ti.func
def func_sky(px, py, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon):
    """Background colour: zenith-to-horizon blend by the sine of the view ray's elevation.

    The ray direction through pixel point (px, py) is ``ray0 + px ray_dx + py ray_dy`` (affine
    in the pixel for both projections when scaled to unit depth along the view axis).
    """
    col = sky_zenith
    if any(sky_zenith != sky_horizon):
        d = ray0 + px * ray_dx + py * ray_dy
        t = ti.min(ti.max(d[1] * ti.rsqrt(ti.max(d.norm_sqr(), func_f(1e-30))),
                          func_f(0.0)), func_f(1.0))
        col = sky_horizon * (func_f(1.0) - t) + sky_zenith * t
    return col


@ti.func
def func_vec3(arr: ti.template(), i):
    return ti.Vector([arr[i, 0], arr[i, 1], arr[i, 2]], dt=ti.f32)


@ti.func
def func_surface(vertices: ti.template(), normals: ti.template(), colors: ti.template(),
                 indices: ti.template(), tri_screen: ti.template(), tri_bary: ti.template(), flag,
                 slot, px, py, eye, sun_dir, sun_intensity, ambient, fog_start, fog_scale,
                 fog_color):
    """Lambert + ambient + distance fog at pixel point (px, py) of triangle ``slot``, with
    perspective-correct barycentrics (screen weights divided by w, renormalized), mapped to the
    source triangle and applied to its vertices' position, normal and colour."""
    ax = tri_screen[slot, 0]
    ay = tri_screen[slot, 1]
    bx = tri_screen[slot, 4]
    by = tri_screen[slot, 5]
    cx = tri_screen[slot, 8]
    cy = tri_screen[slot, 9]
    w = ti.Vector([func_edge(bx, by, cx, cy, px, py) * tri_screen[slot, 3],
                   func_edge(cx, cy, ax, ay, px, py) * tri_screen[slot, 7],
                   func_edge(ax, ay, bx, by, px, py) * tri_screen[slot, 11]], dt=ti.f32)
    w = w * (func_f(1.0) / ti.max(w[0] + w[1] + w[2], func_f(1e-30)))
    src = w
    if flag >= 4:  # clipped: corners are blends of the source vertices
        src = ti.Vector.zero(ti.f32, 3)
        for k in ti.static(range(3)):
            src += w[k] * ti.Vector([tri_bary[slot, 3 * k], tri_bary[slot, 3 * k + 1],
                                     tri_bary[slot, 3 * k + 2]], dt=ti.f32)
    elif flag == 1:  # unclipped front face: stored as source vertices 0, 2, 1
        src = ti.Vector([w[0], w[2], w[1]], dt=ti.f32)
    i_t = slot // 2
    pos = ti.Vector.zero(ti.f32, 3)
    nrm = ti.Vector.zero(ti.f32, 3)
    alb = ti.Vector.zero(ti.f32, 3)
    for k in ti.static(range(3)):
        vi = indices[i_t, k]
        pos += src[k] * func_vec3(vertices, vi)
        nrm += src[k] * func_vec3(normals, vi)
        alb += src[k] * func_vec3(colors, vi)
    nrm = nrm * ti.rsqrt(ti.max(nrm.norm_sqr(), func_f(1e-30)))
    if flag % 4 == 2:
        nrm = -nrm
    col = alb * (ambient + sun_intensity * ti.max(nrm.dot(sun_dir), func_f(0.0)))
    if fog_scale > 0:
        f = ti.min(ti.max(((pos - eye).norm() - fog_start) * fog_scale, func_f(0.0)),
                   func_f(1.0))
        col = col * (func_f(1.0) - f) + fog_color * f
    return col


@ti.func
def func_shade_pixel(x, y, ssaa: ti.template(), packed: ti.template(), vertices: ti.template(),
                     normals: ti.template(), colors: ti.template(), indices: ti.template(),
                     tri_screen: ti.template(), tri_bary: ti.template(), tri_flag: ti.template(),
                     eye, sun_dir, sun_intensity, ambient, fog_start, fog_scale, fog_color, ray0,
                     ray_dx, ray_dy, sky_zenith, sky_horizon, image: ti.template()):
    """Shade the ``ssaa x ssaa`` samples of output pixel (x, y) and store their mean."""
    acc = ti.Vector.zero(ti.f32, 3)
    for sy in ti.static(range(ssaa)):  # unrolled: a runtime inner loop cost ~40 % here
        for sx in ti.static(range(ssaa)):
            iy = y * ssaa + sy
            ix = x * ssaa + sx
            px = ti.cast(ix, ti.f32) + func_f(0.5)
            py = ti.cast(iy, ti.f32) + func_f(0.5)
            key = packed[iy, ix]
            packed[iy, ix] = func_empty()  # ready for the next frame
            if key >= func_empty():
                acc += func_sky(px, py, ray0, ray_dx, ray_dy, sky_zenith, sky_horizon)
            else:
                slot = ti.cast(key - ((key >> 32) << 32), ti.i32)
                acc += func_surface(vertices, normals, colors, indices, tri_screen, tri_bary,
                                    tri_flag[slot], slot, px, py, eye, sun_dir, sun_intensity,
                                    ambient, fog_start, fog_scale, fog_color)
    if ti.static(ssaa > 1):
        acc = acc * func_f(1.0 / (ssaa * ssaa))
    func_store_rgb(image, y, x, acc)


@ti.func
def func_store_rgb(image: ti.template(), y, x, col):
    for c in ti.static(range(3)):
        v = ti.min(ti.max(col[c], func_f(0.0)), func_f(1.0)) * func_f(255.0) + func_f(0.5)
        image[y, x, c] = ti.cast(ti.cast(v, ti.i32), ti.u8)


@ti.kernel
def kernel_shade(packed: i64_2d, vertices: f32_2d, normals: f32_2d, colors: f32_2d,
                 indices: i32_2d, tri_screen: f32_2d, tri_bary: f32_2d, tri_flag: i32_1d,
                 ssaa: ti.template(), eye: vec3f, sun_dir: vec3f, sun_intensity: ti.f32,
                 ambient: ti.f32,
                 fog_start: ti.f32, fog_scale: ti.f32, fog_color: vec3f, ray0: vec3f,
                 ray_dx: vec3f, ray_dy: vec3f, sky_zenith: vec3f, sky_horizon: vec3f,
                 image: u8_3d):
    """Last pass of both designs: shade the visible surface of every sample and box-filter
    ``ssaa x ssaa`` samples into one RGB pixel of ``image[H, W, 3]`` uint8 (``packed`` is
    ``[H ssaa, W ssaa]``). ``ssaa`` is a compile-time constant: one instance per factor.

    ``vertices``, ``normals``, ``colors`` (0..1) and ``indices`` are the mesh given to
    :func:`kernel_clip`. ``sun_dir`` points towards the sun (unit); colour = albedo (ambient +
    sun_intensity max(0, n . sun_dir)), then mixed towards ``fog_color`` by
    clamp((distance - fog_start) fog_scale) when ``fog_scale > 0`` (1 / (end - start)).
    Uncovered samples get :func:`func_sky` (``ray*`` in sample coordinates).
    """
    for y in range(image.shape[0]):  # rows in parallel: a 2-D ndrange costs ~2x here
        for x in range(image.shape[1]):
            func_shade_pixel(x, y, ssaa, packed, vertices, normals, colors, indices, tri_screen,
                             tri_bary, tri_flag, eye, sun_dir, sun_intensity, ambient,
                             fog_start, fog_scale, fog_color, ray0, ray_dx, ray_dy, sky_zenith,
                             sky_horizon, image)
