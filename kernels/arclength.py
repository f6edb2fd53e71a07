"""Arc-length tables and the inverse map arc length -> (segment, t) for many tracks at once.

Segments of all tracks are flattened: ``ctrl[n_segments_total, 4, 3]``; track ``i_k`` owns the
global segments ``seg_offset[i_k] .. seg_offset[i_k + 1] - 1``.
"""
import taichi as ti

from .bezier import func_control, func_d1, func_d2, func_gl_length, func_position, vec3
from .types import f64_1d, f64_2d, f64_3d, i32_1d, i32_2d



@ti.kernel
def kernel_arc_table(ctrl: f64_3d, n_segments: ti.i32, n_intervals: ti.i32, arc: f64_2d):
    """Cumulative arc length at ``t = j / n_intervals`` for every segment.

    Parameters
    ----------
    ctrl : ndarray[n_segments, 4, 3] float64, control points (m).
    arc : ndarray[n_segments, n_intervals + 1] float64 (out), metres from the segment start.
    """
    for i_g, j in ti.ndrange(n_segments, n_intervals):
        p0 = func_control(ctrl, i_g, 0)
        p1 = func_control(ctrl, i_g, 1)
        p2 = func_control(ctrl, i_g, 2)
        p3 = func_control(ctrl, i_g, 3)
        ta = ti.cast(j, ti.f64) / n_intervals
        tb = ti.cast(j + 1, ti.f64) / n_intervals
        arc[i_g, j + 1] = func_gl_length(p0, p1, p2, p3, ta, tb)
    for i_g in range(n_segments):
        arc[i_g, 0] = 0.0
        total = 0.0
        for j in range(n_intervals):
            total += arc[i_g, j + 1]
            arc[i_g, j + 1] = total


@ti.func
def func_solve_t(ctrl: ti.template(), arc: ti.template(), i_g: ti.i32, n_intervals: ti.i32,
                 s_local: ti.f64) -> ti.f64:
    """Curve parameter t where the arc length from the segment start equals ``s_local``.

    Binary search of the arc table, a cubic Hermite first guess, then Newton's method on the
    8-point Gauss–Legendre length inside that interval, safeguarded by bisection (the bracket
    always holds the root).
    """
    p0 = func_control(ctrl, i_g, 0)
    p1 = func_control(ctrl, i_g, 1)
    p2 = func_control(ctrl, i_g, 2)
    p3 = func_control(ctrl, i_g, 3)
    lo_j = 0
    hi_j = n_intervals  # arc[lo_j] <= s_local < arc[hi_j] after the search
    while hi_j - lo_j > 1:
        mid = (lo_j + hi_j) // 2
        if arc[i_g, mid] <= s_local:
            lo_j = mid
        else:
            hi_j = mid
    ta = ti.cast(lo_j, ti.f64) / n_intervals
    tb = ti.cast(lo_j + 1, ti.f64) / n_intervals
    base = arc[i_g, lo_j]
    width = arc[i_g, lo_j + 1] - base
    t = ta
    if width > 0.0:
        # first guess: cubic Hermite interpolation of t(s) with dt/ds = 1 / speed at both ends
        # (error ~ width^4), so one Newton step usually finishes the job
        u = ti.min(ti.max((s_local - base) / width, 0.0), 1.0)
        t = ta + u * (tb - ta)
        va = func_d1(p0, p1, p2, p3, ta).norm()
        vb = func_d1(p0, p1, p2, p3, tb).norm()
        if va > 1e-9 * width * n_intervals and vb > 1e-9 * width * n_intervals:
            u2 = u * u
            u3 = u2 * u
            guess = (2.0 * u3 - 3.0 * u2 + 1.0) * ta + (u3 - 2.0 * u2 + u) * width / va \
                + (3.0 * u2 - 2.0 * u3) * tb + (u3 - u2) * width / vb
            if ta <= guess and guess <= tb:
                t = guess
    lo = ta
    hi = tb
    for _ in range(60):
        f = base + func_gl_length(p0, p1, p2, p3, ta, t) - s_local
        if ti.abs(f) <= 1e-13 * ti.max(1.0, s_local):
            break
        if f > 0.0:
            hi = t
        else:
            lo = t
        speed = func_d1(p0, p1, p2, p3, t).norm()
        t_new = 0.5 * (lo + hi)
        if speed > 1e-300:
            t_newton = t - f / speed
            if lo < t_newton and t_newton < hi:
                t_new = t_newton
        if hi - lo <= 1e-16:
            break
        step = t_new - t
        t = t_new
        if ti.abs(step) < 1e-7:
            break  # quadratic convergence: the error after this step is ~step^2 < 1e-14
    return t


@ti.func
def func_find_segment(seg_start: ti.template(), lo: ti.i32, hi: ti.i32, s: ti.f64) -> ti.i32:
    """Largest index ``i`` in ``[lo, hi)`` with ``seg_start[i] <= s`` (binary search; ``lo`` when
    ``s`` lies before every start)."""
    a = lo
    b = hi  # seg_start[a] <= s < seg_start[b] after the search
    while b - a > 1:
        mid = (a + b) // 2
        if seg_start[mid] <= s:
            a = mid
        else:
            b = mid
    return a


@ti.kernel
def kernel_sample(ctrl: f64_3d, arc: f64_2d, n_intervals: ti.i32, seg_offset: i32_1d,
                  seg_start: f64_1d, n_samples: i32_1d, ds: f64_1d, length: f64_1d,
                  segment: i32_2d, param_t: f64_2d, position: f64_3d, tangent: f64_3d,
                  curvature: f64_3d):
    """Sample every track at uniform arc-length spacing.

    Parameters
    ----------
    seg_start : ndarray[n_segments_total] float64, distance (m) of each segment's start from
        the start of its track.
    n_samples, ds, length : per track ``[n_tracks]``; sample ``i_s`` lies at ``i_s * ds``, the
        last one exactly at ``length``.
    segment : ndarray[n_tracks, n_samples_max] int32 (out), segment index within its track.
    param_t : ndarray[n_tracks, n_samples_max] float64 (out), curve parameter in the segment.
    position, tangent, curvature : ndarray[n_tracks, n_samples_max, 3] float64 (out):
        point (m), unit tangent, curvature vector dT/ds (1/m).
    """
    for i_k, i_s in ti.ndrange(n_samples.shape[0], segment.shape[1]):
        if i_s < n_samples[i_k]:
            s = i_s * ds[i_k]
            if i_s == n_samples[i_k] - 1:
                s = length[i_k]
            i_g = func_find_segment(seg_start, seg_offset[i_k], seg_offset[i_k + 1], s)
            seg_len = arc[i_g, n_intervals]
            s_local = ti.min(ti.max(s - seg_start[i_g], 0.0), seg_len)
            t = func_solve_t(ctrl, arc, i_g, n_intervals, s_local)
            p0 = func_control(ctrl, i_g, 0)
            p1 = func_control(ctrl, i_g, 1)
            p2 = func_control(ctrl, i_g, 2)
            p3 = func_control(ctrl, i_g, 3)
            x = func_position(p0, p1, p2, p3, t)
            d1 = func_d1(p0, p1, p2, p3, t)
            d2 = func_d2(p0, p1, p2, p3, t)
            speed = d1.norm()
            tan = vec3(0.0, 0.0, 0.0)
            kappa = vec3(0.0, 0.0, 0.0)
            if speed > 1e-9:
                tan = d1 / speed
                kappa = (d2 - d2.dot(tan) * tan) / (speed * speed)
            else:
                # Cusp-free zero speed (an aux point on its key point): the limit tangent is
                # along the second derivative, or along the chord when that vanishes too.
                dir_ = d2
                if dir_.norm() < 1e-12:
                    dir_ = p3 - p0
                if t > 0.5:
                    dir_ = -dir_ if d2.norm() >= 1e-12 else dir_
                tan = dir_.normalized()
            segment[i_k, i_s] = i_g - seg_offset[i_k]
            param_t[i_k, i_s] = t
            for c in ti.static(range(3)):
                position[i_k, i_s, c] = x[c]
                tangent[i_k, i_s, c] = tan[c]
                curvature[i_k, i_s, c] = kappa[c]
