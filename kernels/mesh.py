"""Track-mesh kernels: frames at curve parameters / arc lengths, and the frame transform.

Conventions
-----------
* One track at a time; its segments are ``ctrl[G, 4, 3]`` (float64, m) with the arc table
  ``arc[G, n_intervals + 1]`` (m from the segment start at ``t = j / n_intervals``) and the
  segment starts ``seg_start[G + 1]`` (m from the track start; the last entry is the length).
* Frames come from the TrackTable samples of that track: ``table_up[S, 3]`` and
  ``table_tangent[S, 3]`` at ``s = i_s * ds`` (the last sample exactly at the length). Points
  are exact Bézier points; the tangent is the exact curve tangent (the table's where the curve
  speed vanishes); the up vector is the table's, interpolated linearly in ``s`` and made
  orthogonal to the tangent again; ``binormal = up x tangent`` (the rider's left).
* The local (style) coordinates ``(x, y, z)`` map to ``x * binormal + y * up + z * tangent``:
  x to the rider's left, y up, z forward. This is thesis eq. 5.1 for our right-handed frame
  (the thesis negates the tangent only because DirectX is left-handed); ``[b u t]`` is a
  rotation (``b x u = t``), so normals transform with the same matrix.
* Mesh outputs (positions, normals) are float32; everything else is float64 / int32.
"""
import taichi as ti

from .arclength import func_find_segment, func_solve_t
from .bezier import func_control, func_d1, func_gl_length, func_position, vec3
from .types import f32_2d, f64_1d, f64_2d, f64_3d, i32_1d



@ti.func
def func_row(a: ti.template(), i: ti.i32) -> vec3:
    return vec3(a[i, 0], a[i, 1], a[i, 2])


@ti.func
def func_frame(ctrl: ti.template(), i_g: ti.i32, t: ti.f64, s: ti.f64, table_up: ti.template(),
               table_tangent: ti.template(), n_samples: ti.i32, ds: ti.f64):
    """Point, tangent, up and binormal at parameter ``t`` of segment ``i_g`` (arc length ``s``)."""
    p0 = func_control(ctrl, i_g, 0)
    p1 = func_control(ctrl, i_g, 1)
    p2 = func_control(ctrl, i_g, 2)
    p3 = func_control(ctrl, i_g, 3)
    x = func_position(p0, p1, p2, p3, t)
    d1 = func_d1(p0, p1, p2, p3, t)
    u = ti.min(ti.max(s / ds, 0.0), ti.cast(n_samples - 1, ti.f64))
    i0 = ti.min(ti.cast(ti.floor(u), ti.i32), n_samples - 2)
    w = u - i0
    up = (1.0 - w) * func_row(table_up, i0) + w * func_row(table_up, i0 + 1)
    tan = (1.0 - w) * func_row(table_tangent, i0) + w * func_row(table_tangent, i0 + 1)
    speed = d1.norm()
    if speed > 1e-9:
        tan = d1 / speed
    else:
        tan = tan.normalized()
    up = (up - up.dot(tan) * tan).normalized()
    return x, tan, up, up.cross(tan)


@ti.func
def func_store(out: ti.template(), i: ti.i32, v: vec3):
    for c in ti.static(range(3)):
        out[i, c] = v[c]


@ti.kernel
def kernel_frames_at_t(ctrl: f64_3d, arc: f64_2d, n_intervals: ti.i32, seg_start: f64_1d,
                       table_up: f64_2d, table_tangent: f64_2d, n_samples: ti.i32, ds: ti.f64,
                       point_segment: i32_1d, point_t: f64_1d, out_s: f64_1d,
                       out_position: f64_2d, out_tangent: f64_2d, out_up: f64_2d,
                       out_binormal: f64_2d):
    """Frames at given (segment, t) points, e.g. the seglines' constant t steps (thesis 5.5.2).

    Parameters
    ----------
    point_segment : ndarray[P] int32, segment index of each point.
    point_t : ndarray[P] float64, curve parameter in [0, 1].
    out_s : ndarray[P] float64 (out), arc length (m) from the track start (exact quadrature).
    out_position, out_tangent, out_up, out_binormal : ndarray[P, 3] float64 (out).
    """
    for i_p in range(point_t.shape[0]):
        i_g = point_segment[i_p]
        t = ti.min(ti.max(point_t[i_p], 0.0), 1.0)
        j = ti.min(ti.cast(ti.floor(t * n_intervals), ti.i32), n_intervals - 1)
        ta = ti.cast(j, ti.f64) / n_intervals
        s = seg_start[i_g] + arc[i_g, j] + func_gl_length(
            func_control(ctrl, i_g, 0), func_control(ctrl, i_g, 1), func_control(ctrl, i_g, 2),
            func_control(ctrl, i_g, 3), ta, t)
        x, tan, up, bi = func_frame(ctrl, i_g, t, s, table_up, table_tangent, n_samples, ds)
        out_s[i_p] = s
        func_store(out_position, i_p, x)
        func_store(out_tangent, i_p, tan)
        func_store(out_up, i_p, up)
        func_store(out_binormal, i_p, bi)


@ti.kernel
def kernel_frames_at_s(ctrl: f64_3d, arc: f64_2d, n_intervals: ti.i32, seg_start: f64_1d,
                       table_up: f64_2d, table_tangent: f64_2d, n_samples: ti.i32, ds: ti.f64,
                       point_s: f64_1d, out_segment: i32_1d, out_t: f64_1d,
                       out_position: f64_2d, out_tangent: f64_2d, out_up: f64_2d,
                       out_binormal: f64_2d):
    """Frames at given arc lengths along the whole spline, e.g. sleepers (thesis 5.5.3).

    Parameters
    ----------
    point_s : ndarray[P] float64, metres from the track start, clamped to [0, length].
    out_segment : ndarray[P] int32 (out); out_t : ndarray[P] float64 (out), curve parameter.
    out_position, out_tangent, out_up, out_binormal : ndarray[P, 3] float64 (out).
    """
    n_seg = seg_start.shape[0] - 1
    for i_p in range(point_s.shape[0]):
        s = ti.min(ti.max(point_s[i_p], 0.0), seg_start[n_seg])
        i_g = func_find_segment(seg_start, 0, n_seg, s)
        s_local = ti.min(ti.max(s - seg_start[i_g], 0.0), arc[i_g, n_intervals])
        t = func_solve_t(ctrl, arc, i_g, n_intervals, s_local)
        x, tan, up, bi = func_frame(ctrl, i_g, t, s, table_up, table_tangent, n_samples, ds)
        out_segment[i_p] = i_g
        out_t[i_p] = t
        func_store(out_position, i_p, x)
        func_store(out_tangent, i_p, tan)
        func_store(out_up, i_p, up)
        func_store(out_binormal, i_p, bi)


@ti.kernel
def kernel_place(frame_position: f64_2d, frame_binormal: f64_2d, frame_up: f64_2d,
                 frame_tangent: f64_2d, local_position: f64_2d, local_normal: f64_2d,
                 vertex_frame: i32_1d, vertex_local: i32_1d, out_position: f32_2d,
                 out_normal: f32_2d):
    """Transform local style vertices into the track frames (thesis eq. 5.1, right-handed).

    Vertex ``i_v`` is local vertex ``vertex_local[i_v]`` placed in frame ``vertex_frame[i_v]``:
    ``p + x * binormal + y * up + z * tangent``; its normal rotates the same way. A rail
    profile point is a local vertex with ``z = 0``.

    Parameters
    ----------
    frame_* : ndarray[F, 3] float64, frame origins and axes.
    local_position, local_normal : ndarray[L, 3] float64, style coordinates (m) and normals.
    vertex_frame, vertex_local : ndarray[V] int32.
    out_position, out_normal : ndarray[V, 3] float32 (out), world metres and unit normals.
    """
    for i_v in range(vertex_frame.shape[0]):
        f = vertex_frame[i_v]
        q = vertex_local[i_v]
        b = func_row(frame_binormal, f)
        u = func_row(frame_up, f)
        t = func_row(frame_tangent, f)
        p = func_row(frame_position, f) + local_position[q, 0] * b + local_position[q, 1] * u \
            + local_position[q, 2] * t
        n = local_normal[q, 0] * b + local_normal[q, 1] * u + local_normal[q, 2] * t
        for c in ti.static(range(3)):
            out_position[i_v, c] = ti.cast(p[c], ti.f32)
            out_normal[i_v, c] = ti.cast(n[c], ti.f32)
