"""Rasterizer front end: vertices to clip space, near-plane clipping, culling, projection.

Writes the clipped-triangle slot buffer described in :mod:`tcoaster.kernels.raster`.
"""
import taichi as ti

from .raster import INDEX_MASK, func_edge64, func_f
from .types import f32_2d, i32_1d, i32_2d, vf3_1d, vf4_1d, vi3_1d

@ti.func
def func_load_vertex(clip_pos: ti.template(), vi, k: ti.template()):
    """Clip position (4) of vertex ``vi`` and its barycentric weights (3, unit vector ``k``)
    on the source triangle, as a 7-vector that clipping interpolates as a whole."""
    one = func_f(1.0)
    zero = func_f(0.0)
    p = clip_pos[vi & INDEX_MASK]
    return ti.Vector([p[0], p[1], p[2], p[3],
                      one if k == 0 else zero, one if k == 1 else zero, one if k == 2 else zero],
                     dt=ti.f32)


@ti.func
def func_vec4(arr: ti.template(), i):
    return arr[i & INDEX_MASK]


@ti.func
def func_near(v):
    """Signed distance to the OpenGL near plane in clip space (inside when >= 0)."""
    return v[2] + v[3]


@ti.func
def func_cut(a, b):
    """The point where edge a -> b crosses the near plane (a inside, b outside)."""
    da = func_near(a)
    t = da / (da - func_near(b))
    return a + t * (b - a)


@ti.func
def func_store_corner(slot, k, v, sv, clipped, tri_screen: ti.template(),
                      tri_bary: ti.template()):
    for j in ti.static(range(4)):
        tri_screen[slot, 4 * k + j] = sv[j]
    if clipped:
        for j in ti.static(range(3)):
            tri_bary[slot, 3 * k + j] = v[4 + j]


@ti.func
def func_project(v, wf, hf):
    """Screen corner (x, y snapped to 1/16 px; depth 0..1; 1 / w) of a clip-space point, or
    all zeros when ``w <= 1e-12`` (not drawable)."""
    out = ti.Vector.zero(ti.f32, 4)
    if v[3] > func_f(1e-12):
        half = func_f(0.5)
        one = func_f(1.0)
        sub = func_f(16.0)  # snapping makes the float64 edge functions exact (watertight)
        iw = one / v[3]
        out = ti.Vector([ti.round((v[0] * iw + one) * half * wf * sub) / sub,
                         ti.round((one - v[1] * iw) * half * hf * sub) / sub,
                         v[2] * iw * half + half, iw], dt=ti.f32)
    return out


@ti.func
def func_emit(slot, sa, sb, sc, a, b, c, clipped, width, height, cull_backfaces,
              tri_screen: ti.template(), tri_bary: ti.template(), tri_flag: ti.template(),
              tri_bbox: ti.template()):
    """Store the triangle with screen corners ``sa, sb, sc`` (:func:`func_project`) in
    ``slot``, or mark it empty; ``a, b, c`` carry the clip weights of a clipped triangle."""
    flag = 0
    if sa[3] > 0 and sb[3] > 0 and sc[3] > 0:
        wf = ti.cast(width, ti.f32)
        hf = ti.cast(height, ti.f32)
        half = func_f(0.5)
        one = func_f(1.0)
        ax = sa[0]
        ay = sa[1]
        az = sa[2]
        bx = sb[0]
        by = sb[1]
        bz = sb[2]
        cx = sc[0]
        cy = sc[1]
        cz = sc[2]
        big = func_f(1e30)
        finite = ti.abs(ax) < big and ti.abs(bx) < big and ti.abs(cx) < big \
            and ti.abs(ay) < big and ti.abs(by) < big and ti.abs(cy) < big
        beyond_far = az > one and bz > one and cz > one
        if finite and not beyond_far:
            # the box first: most triangles of a ride lie beside the screen, and an empty box
            # skips the float64 area (every test must pass for a slot to be drawn, so the
            # order does not change which ones are)
            lo = func_f(-1.0)
            x0 = ti.cast(ti.ceil(ti.min(ti.max(ti.min(ax, bx, cx) - half, lo), wf)), ti.i32)
            x1 = ti.cast(ti.floor(ti.min(ti.max(ti.max(ax, bx, cx) - half, lo), wf)), ti.i32)
            y0 = ti.cast(ti.ceil(ti.min(ti.max(ti.min(ay, by, cy) - half, lo), hf)), ti.i32)
            y1 = ti.cast(ti.floor(ti.min(ti.max(ti.max(ay, by, cy) - half, lo), hf)), ti.i32)
            x0 = ti.max(x0, 0)
            y0 = ti.max(y0, 0)
            x1 = ti.min(x1, width - 1)
            y1 = ti.min(y1, height - 1)
            # the same exact float64 area as the raster pass sees (its sign is the orientation)
            area = 0.0
            if x0 <= x1 and y0 <= y1:
                area = func_edge64(ax, ay, bx, by, ti.cast(cx, ti.f64), ti.cast(cy, ti.f64))
            # y points down on the screen: a counter-clockwise (front) triangle has area < 0
            back = area > 0.0
            if area != 0.0 and not (cull_backfaces != 0 and back):
                flag = 1
                kb = 1
                kc = 2
                if back:
                    flag = 2
                else:
                    kb = 2  # store (a, c, b): positive screen area
                    kc = 1
                if clipped:
                    flag += 4
                func_store_corner(slot, 0, a, sa, clipped, tri_screen, tri_bary)
                func_store_corner(slot, kb, b, sb, clipped, tri_screen, tri_bary)
                func_store_corner(slot, kc, c, sc, clipped, tri_screen, tri_bary)
                tri_bbox[slot, 0] = x0
                tri_bbox[slot, 1] = y0
                tri_bbox[slot, 2] = x1
                tri_bbox[slot, 3] = y1
    tri_flag[slot] = flag


#: Vertices per block of :func:`kernel_transform`.
VERTEX_BLOCK = 64


@ti.func
def func_outcode(c) -> ti.i32:
    """Which of the six clip-space planes a clip-space point lies outside (bits 0-5: x < -w,
    x > w, y < -w, y > w, z < -w (near), z > w (far)); a triangle whose three corners share
    a bit is wholly outside the view volume. NaN coordinates set no bit."""
    return ti.cast(c[0] < -c[3], ti.i32) | (ti.cast(c[0] > c[3], ti.i32) << 1) \
        | (ti.cast(c[1] < -c[3], ti.i32) << 2) | (ti.cast(c[1] > c[3], ti.i32) << 3) \
        | (ti.cast(c[2] < -c[3], ti.i32) << 4) | (ti.cast(c[2] > c[3], ti.i32) << 5)


@ti.kernel
def kernel_transform(vertices: vf3_1d, view_proj: f32_2d, n_vertices: ti.i32, width: ti.i32,
                     height: ti.i32, clip_pos: vf4_1d, screen_pos: vf4_1d, outcode: i32_1d):
    """World -> clip space and screen once per vertex (pass 1 of a frame).

    Parameters
    ----------
    vertices : ndarray[N, 3] float32, world positions (m).
    view_proj : ndarray[4, 4] float32, row-major ``proj @ view``.
    width, height : sample grid (pixels times the supersampling factor).
    clip_pos : ndarray[cap >= N, 4] float32 (out), clip coordinates.
    screen_pos : ndarray[cap >= N, 4] float32 (out), :func:`func_project` of each vertex;
        ``[vi, 3] = -1`` for a vertex behind the near plane (:func:`kernel_clip` counts the
        corners in front from it and reads ``clip_pos`` only for triangles that need cutting).
    outcode : ndarray[cap >= N] int32 (out), :func:`func_outcode` of each vertex.
    """
    for block in range((n_vertices + VERTEX_BLOCK - 1) // VERTEX_BLOCK):
        func_transform_block(block, vertices, view_proj, n_vertices, width, height, clip_pos,
                             screen_pos, outcode)


@ti.func
def func_transform_block(block, vertices: ti.template(), view_proj: ti.template(), n_vertices,
                         width, height, clip_pos: ti.template(), screen_pos: ti.template(),
                         outcode: ti.template()):
    """:func:`kernel_transform` for the vertices of one block of :data:`VERTEX_BLOCK`: the
    matrix is read once per block (every store to an output array could alias it, so a
    per-vertex loop re-read all 16 entries for each vertex)."""
    m = ti.Matrix.zero(ti.f32, 4, 4)
    for r, s in ti.static(ti.ndrange(4, 4)):
        m[r, s] = view_proj[r, s]
    wf = ti.cast(width, ti.f32)
    hf = ti.cast(height, ti.f32)
    for vi0 in range(block * VERTEX_BLOCK, ti.min(block * VERTEX_BLOCK + VERTEX_BLOCK,
                                                  n_vertices)):
        vi = vi0 & INDEX_MASK  # see INDEX_MASK
        p = vertices[vi]
        c = m @ ti.Vector([p[0], p[1], p[2], func_f(1.0)])
        sv = func_project(c, wf, hf)
        if func_near(c) < func_f(0.0):
            sv[3] = func_f(-1.0)  # behind the near plane: kernel_clip counts it from here
        clip_pos[vi] = c
        screen_pos[vi] = sv
        outcode[vi] = func_outcode(c)


@ti.kernel
def kernel_clip(clip_pos: vf4_1d, screen_pos: vf4_1d, outcode: i32_1d, indices: vi3_1d,
                n_vertices: ti.i32, n_triangles: ti.i32, width: ti.i32, height: ti.i32,
                cull_backfaces: ti.i32, tri_screen: f32_2d, tri_bary: f32_2d, tri_flag: i32_1d,
                tri_bbox: i32_2d):
    """Near-plane clip, cull and project every triangle to the screen (pass 2 of a frame).

    Parameters
    ----------
    clip_pos, screen_pos, outcode : from :func:`kernel_transform` (a triangle whose corners
        share an outcode bit is skipped at once: most of a ride's triangles lie beside or
        behind the camera).
    indices : ndarray[M, 3] int32, vertex indices per triangle (out-of-range ones are skipped).
    tri_screen, tri_bary, tri_flag, tri_bbox : the slot buffer (out), ``cap >= 2 M``.
    """
    for i_t in range(n_triangles):
        func_clip_triangle(i_t, clip_pos, screen_pos, outcode, indices, n_vertices, width, height,
                           cull_backfaces, tri_screen, tri_bary, tri_flag, tri_bbox)


@ti.func
def func_clip_triangle(i_t, clip_pos: ti.template(), screen_pos: ti.template(),
                       outcode: ti.template(), indices: ti.template(), n_vertices, width, height,
                       cull_backfaces, tri_screen: ti.template(), tri_bary: ti.template(),
                       tri_flag: ti.template(), tri_bbox: ti.template()):
    """:func:`kernel_clip` for triangle ``i_t``: its slots ``2 i_t`` and ``2 i_t + 1``."""
    tri_flag[2 * i_t] = 0
    tri_flag[2 * i_t + 1] = 0
    tri = indices[i_t & INDEX_MASK]
    i0 = tri[0]
    i1 = tri[1]
    i2 = tri[2]
    inside = 0 <= ti.min(i0, i1, i2) and ti.max(i0, i1, i2) < n_vertices
    if inside:  # (Taichi's `and` evaluates both sides: the reads need a valid index)
        inside = (outcode[i0 & INDEX_MASK] & outcode[i1 & INDEX_MASK]
                  & outcode[i2 & INDEX_MASK]) == 0
    if inside:
        s0 = func_vec4(screen_pos, i0)
        s1 = func_vec4(screen_pos, i1)
        s2 = func_vec4(screen_pos, i2)
        zero = func_f(0.0)
        # corners in front of the near plane (kernel_transform marks the others w' = -1)
        n_in = ti.cast(s0[3] >= zero, ti.i32) + ti.cast(s1[3] >= zero, ti.i32) \
            + ti.cast(s2[3] >= zero, ti.i32)
        if n_in == 3:  # the common case: corners projected per vertex, no clip data read
            # (a triangle wholly beside the screen gets an empty box in func_emit)
            dummy = ti.Vector.zero(ti.f32, 7)
            func_emit(2 * i_t, s0, s1, s2, dummy, dummy, dummy, False, width, height,
                      cull_backfaces, tri_screen, tri_bary, tri_flag, tri_bbox)
        elif n_in > 0:
            p0 = func_load_vertex(clip_pos, i0, 0)
            p1 = func_load_vertex(clip_pos, i1, 1)
            p2 = func_load_vertex(clip_pos, i2, 2)
            # (one wholly outside a side plane was skipped by its outcodes above)
            func_clip_emit(i_t, p0, p1, p2, n_in, width, height, cull_backfaces, tri_screen,
                           tri_bary, tri_flag, tri_bbox)


@ti.func
def func_clip_emit(i_t, p0, p1, p2, n_in, width, height, cull_backfaces,
                   tri_screen: ti.template(), tri_bary: ti.template(), tri_flag: ti.template(),
                   tri_bbox: ti.template()):
    """Cut a triangle with ``n_in`` (1 or 2) corners in front of the near plane and emit the
    one or two pieces into slots ``2 i_t`` and ``2 i_t + 1``."""
    zero = func_f(0.0)
    a0 = p0  # rotated below
    a1 = p1
    a2 = p2
    q0 = a0
    q1 = a1
    q2 = a2
    q3 = a2
    n_q = 3
    if n_in > 0:  # rotate the lone inside corner to a0, or the lone outside corner to a2
        for _ in ti.static(range(2)):
            if (n_in == 1 and func_near(a0) < zero) or (n_in == 2 and func_near(a2) >= zero):
                tmp = a0
                a0 = a1
                a1 = a2
                a2 = tmp
    if n_in == 1:
        q0 = a0
        q1 = func_cut(a0, a1)
        q2 = func_cut(a0, a2)
    elif n_in == 2:
        q0 = a0
        q1 = a1
        q2 = func_cut(a1, a2)
        q3 = func_cut(a0, a2)
        n_q = 4
    wf = ti.cast(width, ti.f32)
    hf = ti.cast(height, ti.f32)
    s0 = func_project(q0, wf, hf)
    s2 = func_project(q2, wf, hf)
    func_emit(2 * i_t, s0, func_project(q1, wf, hf), s2, q0, q1, q2, True, width,
              height, cull_backfaces, tri_screen, tri_bary, tri_flag, tri_bbox)
    if n_q == 4:
        func_emit(2 * i_t + 1, s0, s2, func_project(q3, wf, hf), q0, q2, q3, True,
                  width, height, cull_backfaces, tri_screen, tri_bary, tri_flag,
                  tri_bbox)
