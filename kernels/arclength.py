"""Arc-length tables and the inverse map arc length -> (segment, t) for many tracks at once.

Segments of all tracks are flattened: ``ctrl[n_segments_total, 4, 3]``; track ``i_k`` owns the
global segments ``seg_offset[i_k] .. seg_offset[i_k + 1] - 1``.
"""
import taichi as ti

from .bezier import (func_control, func_d1_coefficients, func_gl4_length_power,
                     func_gl_length_power, func_speed_power, vec3)
from .types import f64_2d, f64_3d



@ti.kernel
def kernel_arc_table(ctrl: f64_3d, n_segments: ti.i32, n_intervals: ti.i32, arc: f64_2d):
    """Cumulative arc length at ``t = j / n_intervals`` for every segment.

    Parameters
    ----------
    ctrl : ndarray[n_segments, 4, 3] float64, control points (m).
    arc : ndarray[n_segments, n_intervals + 1] float64 (out), metres from the segment start.
    """
    for i_g, j in ti.ndrange(n_segments, n_intervals):
        a, b, c = func_d1_coefficients(func_control(ctrl, i_g, 0), func_control(ctrl, i_g, 1),
                                       func_control(ctrl, i_g, 2), func_control(ctrl, i_g, 3))
        ta = ti.cast(j, ti.f64) / n_intervals
        tb = ti.cast(j + 1, ti.f64) / n_intervals
        arc[i_g, j + 1] = func_gl_length_power(a, b, c, ta, tb)
    for i_g in range(n_segments):
        arc[i_g, 0] = 0.0
        total = 0.0
        for j in range(n_intervals):
            total += arc[i_g, j + 1]
            arc[i_g, j + 1] = total


@ti.func
def func_interval_data(a: vec3, b: vec3, c: vec3, arc: ti.template(), i_g: ti.i32, j: ti.i32,
                       n_intervals: ti.i32):
    """What the inverse map needs of arc-table interval ``j`` of segment ``i_g`` (computed once
    per interval): its parameter range ``ta, tb``, its start ``base`` (m from the segment
    start), ``1 / width`` (0 for an empty interval) and the Hermite slopes ``width / speed`` at
    both ends, ``hermite = 1`` where both end speeds are usable (else the guess is linear).

    ``a, b, c`` are the segment's derivative coefficients (:func:`func_d1_coefficients`).
    """
    ta = ti.cast(j, ti.f64) / n_intervals
    tb = ti.cast(j + 1, ti.f64) / n_intervals
    base = arc[i_g, j]
    width = arc[i_g, j + 1] - base
    inv_width = 0.0
    slope_a = 0.0
    slope_b = 0.0
    hermite = 0
    if width > 0.0:
        inv_width = 1.0 / width
        va = func_speed_power(a, b, c, ta)
        vb = func_speed_power(a, b, c, tb)
        if va > 1e-9 * width * n_intervals and vb > 1e-9 * width * n_intervals:
            slope_a = width / va
            slope_b = width / vb
            hermite = 1
    return ta, tb, base, inv_width, slope_a, slope_b, hermite


@ti.func
def func_interval_guess(ta: ti.f64, tb: ti.f64, base: ti.f64, inv_width: ti.f64,
                        slope_a: ti.f64, slope_b: ti.f64, hermite: ti.i32,
                        s_local: ti.f64) -> ti.f64:
    """First guess of t in the arc-table interval ``[ta, tb]`` (:func:`func_interval_data`).

    The cubic Hermite interpolant of t(s) with dt/ds = 1 / speed at both ends (error ~ width^4,
    so one Newton step usually finishes the job); linear in s where a speed vanishes or the
    cubic leaves the interval; ``ta`` for an empty interval.
    """
    t = ta
    if inv_width > 0.0:
        u = ti.min(ti.max((s_local - base) * inv_width, 0.0), 1.0)
        t = ta + u * (tb - ta)
        if hermite != 0:
            u2 = u * u
            u3 = u2 * u
            guess = (2.0 * u3 - 3.0 * u2 + 1.0) * ta + (u3 - 2.0 * u2 + u) * slope_a \
                + (3.0 * u2 - 2.0 * u3) * tb + (u3 - u2) * slope_b
            if ta <= guess and guess <= tb:
                t = guess
    return t


@ti.func
def func_newton_t(a: vec3, b: vec3, c: vec3, ta: ti.f64, tb: ti.f64, base: ti.f64,
                  t_guess: ti.f64, s_local: ti.f64, short: ti.template()) -> ti.f64:
    """Solve ``base + GL(ta, t) = s_local`` for t in ``[ta, tb]`` from ``t_guess``: Newton's
    method on the Gauss–Legendre length from ``ta`` (8 points; 4 where ``short`` is True,
    for an anchor ``ta`` at most a few sample spacings before the root), safeguarded by
    bisection (the bracket always holds the root). ``a, b, c``: the derivative coefficients
    (:func:`func_d1_coefficients`)."""
    t = t_guess
    lo = ta
    hi = tb
    for _ in range(60):
        span = 0.0
        if ti.static(short):
            span = func_gl4_length_power(a, b, c, ta, t)
        else:
            span = func_gl_length_power(a, b, c, ta, t)
        f = base + span - s_local
        if ti.abs(f) <= 1e-13 * ti.max(1.0, s_local):
            break
        if f > 0.0:
            hi = t
        else:
            lo = t
        speed = func_speed_power(a, b, c, t)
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
def func_solve_t(ctrl: ti.template(), arc: ti.template(), i_g: ti.i32, n_intervals: ti.i32,
                 s_local: ti.f64) -> ti.f64:
    """Curve parameter t where the arc length from the segment start equals ``s_local``.

    Binary search of the arc table, a cubic Hermite first guess (:func:`func_interval_guess`),
    then safeguarded Newton (:func:`func_newton_t`). ``kernels.frames.kernel_table`` runs the
    same recipe with a forward walk over the table instead of the search.
    """
    a, b, c = func_d1_coefficients(func_control(ctrl, i_g, 0), func_control(ctrl, i_g, 1),
                                   func_control(ctrl, i_g, 2), func_control(ctrl, i_g, 3))
    lo_j = 0
    hi_j = n_intervals  # arc[lo_j] <= s_local < arc[hi_j] after the search
    while hi_j - lo_j > 1:
        mid = (lo_j + hi_j) // 2
        if arc[i_g, mid] <= s_local:
            lo_j = mid
        else:
            hi_j = mid
    ta, tb, base, inv_width, slope_a, slope_b, hermite = func_interval_data(
        a, b, c, arc, i_g, lo_j, n_intervals)
    t = func_interval_guess(ta, tb, base, inv_width, slope_a, slope_b, hermite, s_local)
    return func_newton_t(a, b, c, ta, tb, base, t, s_local, False)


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
