"""The whole sample table in one pass: arc-length sampling, frames and roll of every track.

Frame convention (DESIGN.md): tangent t, up u, binormal b = u x t (to the rider's left).
Positive roll turns u about t by the right-hand rule (clockwise seen from behind the train).

The roll-free frame is a recursion (each sample follows from the previous one), so
:func:`kernel_table` runs serially along each track and in parallel over tracks, and does all of
a sample's work in that one walk: the samples come in arc-length order, so the segment and the
arc-table interval only ever move forward (no search), the interval's end speeds and Hermite
slopes are computed once per interval, and the per-sample state (segment, interval, previous
point, parameter, tangent, up vector, roll cosine and sine) stays in registers; every output
is written once, and only what cannot be derived cheaply (the table derives the binormal and
the behaviour id on first read). On the CPU,
:func:`tcoaster.geometry.table.per_track_cpu_tasks` makes each track its own task for the
worker threads (Taichi's default gave one thread all of up to 512 tracks).

The parameter of a sample is solved by Newton's method on the Gauss–Legendre arc length:
8 points from the start of its arc-table interval for the first sample of an interval, else
4 points from the previous sample (a span of at most :data:`SHORT_SPAN` of the interval), so
each sample integrates over one spacing instead of up to a whole interval. The previous
sample's target arc length anchors the solve, so a solve's rounding carries to the next ones
within the interval (up to ~2e-11 m and rad against the NumPy reference on random tracks with
near-cusps; the reference solves every sample from the interval start).

Where the time goes (256 copies of the bundled ``default`` track at ds 0.05 m, ~125 ns of CPU
time per sample on the 2-core EPYC VM): the Gauss–Legendre Newton solve ~25 %, the frame
recursion ~20 %, the roll ~10 %, the stores ~10 %, the walk, first guess, point, tangent and
curvature the rest; in ``build_table`` the first touch of the freshly allocated output pages
(zeroed by the OS) adds to it.
"""
import taichi as ti

from .arclength import func_interval_data, func_interval_guess, func_newton_t
from .bezier import func_control, func_d1, func_d1_coefficients, func_d2, func_position, vec3
from .types import f64_1d, f64_2d, f64_3d, i32_1d


METHOD_DOUBLE_REFLECTION = 0
METHOD_PROJECTION = 1
#: Largest span, as a fraction of its arc-table interval, over which the parameter of a
#: sample is solved from the previous sample by 4-point Gauss–Legendre (else by 8 points
#: from the interval's start). The 4-point rule's error grows as the span's 9th power: at
#: 0.4 of an interval it reached 5e-11 m beside a near-cusp, so 1/8 leaves it ~1e-15.
SHORT_SPAN = 0.125


@ti.func
def func_orthonormal_up(u: vec3, t: vec3, fallback: vec3) -> vec3:
    """``u`` made perpendicular to the unit vector ``t`` and normalized (``fallback`` if none)."""
    w = u - u.dot(t) * t
    n = w.norm()
    out = fallback
    if n > 1e-12:
        out = w / n
    return out


@ti.func
def func_roll(base: ti.f64, added: ti.f64, rate0: ti.f64, rate1: ti.f64, length: ti.f64,
              smooth: ti.i32, frac: ti.f64) -> ti.f64:
    """Absolute roll (rad) at the fraction ``frac`` of a segment's arc length ``length`` (m).

    Linear: ``base + added * frac`` (the thesis). Smooth: the cubic Hermite from ``base`` to
    ``base + added`` with roll rates ``rate0`` and ``rate1`` (rad/m) at the ends.
    """
    angle = base + added * frac
    if smooth != 0:
        x2 = frac * frac
        x3 = x2 * frac
        angle = base + added * (3.0 * x2 - 2.0 * x3) + length * (
            rate0 * (x3 - 2.0 * x2 + frac) + rate1 * (x3 - x2))
    return angle


@ti.func
def func_tangent_curvature(p0: vec3, p1: vec3, p2: vec3, p3: vec3, t: ti.f64):
    """Unit tangent and curvature vector dT/ds (1/m) at parameter ``t``.

    Where the speed vanishes (an aux point on its key point, cusp-free) the limit tangent is
    along the second derivative, or along the chord when that vanishes too; the curvature is
    then reported as zero.
    """
    d1 = func_d1(p0, p1, p2, p3, t)
    d2 = func_d2(p0, p1, p2, p3, t)
    speed = d1.norm()
    tan = vec3(0.0, 0.0, 0.0)
    kappa = vec3(0.0, 0.0, 0.0)
    if speed > 1e-9:
        inv = 1.0 / speed
        tan = d1 * inv
        kappa = (d2 - d2.dot(tan) * tan) * (inv * inv)
    else:
        dir_ = d2
        if dir_.norm() < 1e-12:
            dir_ = p3 - p0
        if t > 0.5:
            dir_ = -dir_ if d2.norm() >= 1e-12 else dir_
        tan = dir_.normalized()
    return tan, kappa


@ti.func
def func_next_up(u: vec3, x_prev: vec3, t_prev: vec3, x_cur: vec3, t_cur: vec3,
                 method: ti.i32) -> vec3:
    """The roll-free up vector at the next sample from the unit up vector ``u`` at the previous
    sample.

    ``method`` 0: one double-reflection step (Wang, Jüttler, Zheng, Liu 2008), both reflections
    applied at once (``u - a v1 - b v2``), so the chain from one sample's up vector to the next
    is short; reflections keep ``u`` a unit vector normal to the tangent up to rounding, which
    the projection and a first-order renormalization remove. ``method`` 1: the thesis's
    projection of the previous up vector (thesis 4.1.2, Fig 4.7). Either result is made
    orthonormal to ``t_cur``.
    """
    out = u
    if method == 0:
        v1 = x_cur - x_prev
        c1 = v1.dot(v1)
        k1 = 0.0
        if c1 > 1e-300:
            k1 = 2.0 / c1
        t_l = t_prev - (k1 * v1.dot(t_prev)) * v1  # the previous tangent, reflected
        v2 = t_cur - t_l
        c2 = v2.dot(v2)
        k2 = 0.0
        if c2 > 1e-300:
            k2 = 2.0 / c2
        a1 = k1 * v1.dot(u)
        b2 = k2 * (v2.dot(u) - a1 * v2.dot(v1))
        w = u - a1 * v1 - b2 * v2
        w = w - w.dot(t_cur) * t_cur
        n2 = w.dot(w)
        if ti.abs(n2 - 1.0) < 1e-6:
            out = w * (1.5 - 0.5 * n2)  # 1 / sqrt(n2) to O((n2 - 1)^2)
        else:
            out = func_orthonormal_up(w, t_cur, u)
    else:
        u_new = u
        b = u.cross(t_cur)
        if b.norm() > 1e-12:
            u_new = t_cur.cross(b)
        out = func_orthonormal_up(u_new, t_cur, u)
    return out


@ti.func
def func_segment(ctrl: ti.template(), arc: ti.template(), n_intervals: ti.i32,
                 seg_start: ti.template(), i_g: ti.i32):
    """The per-segment state of the walk over global segment ``i_g``: control points,
    derivative coefficients (:func:`kernels.bezier.func_d1_coefficients`), start (m), length
    (m) and its reciprocal (0 for an empty segment)."""
    p0 = func_control(ctrl, i_g, 0)
    p1 = func_control(ctrl, i_g, 1)
    p2 = func_control(ctrl, i_g, 2)
    p3 = func_control(ctrl, i_g, 3)
    a, b, c = func_d1_coefficients(p0, p1, p2, p3)
    seg_len = arc[i_g, n_intervals]
    inv_len = 0.0
    if seg_len > 0.0:
        inv_len = 1.0 / seg_len
    return p0, p1, p2, p3, a, b, c, seg_start[i_g], seg_len, inv_len


@ti.func
def func_next_segment(seg_start: ti.template(), i_g: ti.i32, g_end: ti.i32, s: ti.f64):
    """From global segment ``i_g`` forward to the last segment before ``g_end`` that starts at
    or before ``s``; returns it and where the segment after it starts (1e300: none)."""
    g = i_g
    next_start = 0.0
    while True:
        g += 1
        next_start = 1e300
        if g + 1 < g_end:
            next_start = seg_start[g + 1]
        if next_start > s:
            break
    return g, next_start


@ti.func
def func_segment_roll(roll_before: ti.template(), seg_roll: ti.template(),
                      roll_slope: ti.template(), roll_smooth: ti.template(), i_g: ti.i32):
    """The roll law (:func:`func_roll`'s segment arguments) of segment ``i_g``, kept in
    registers while the walk stays on the segment."""
    return (roll_before[i_g], seg_roll[i_g], roll_slope[i_g, 0], roll_slope[i_g, 1],
            roll_smooth[i_g])


@ti.func
def func_turn(cos_a: ti.f64, sin_a: ti.f64, delta: ti.f64):
    """Cosine and sine of ``angle + delta`` from those of ``angle``, for ``|delta| <= 0.05``
    (Taylor series to delta^10 / delta^9: error < 1e-21)."""
    d2 = delta * delta
    sin_d = delta * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0) * (
        1.0 - d2 * (1.0 / 42.0) * (1.0 - d2 * (1.0 / 72.0)))))
    cos_d = 1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0) * (
        1.0 - d2 * (1.0 / 56.0) * (1.0 - d2 * (1.0 / 90.0)))))
    return cos_a * cos_d - sin_a * sin_d, sin_a * cos_d + cos_a * sin_d


@ti.func
def func_roll_trig(angle: ti.f64, last_angle: ti.f64, cos_a: ti.f64, sin_a: ti.f64,
                   age: ti.i32):
    """Cosine and sine of the roll ``angle`` given those of the previous sample's
    ``last_angle``: reused when the angle repeats (unrolled stretches), turned by the small
    difference otherwise (:func:`func_turn`), from ``ti.cos`` / ``ti.sin`` after 256 turns in
    a row (rounding stays < 1e-13), for a large step, or where ``age < 0`` (no previous
    value). Returns ``cos, sin, age`` (turns since the last exact evaluation)."""
    c = cos_a
    s = sin_a
    n = age
    if angle != last_angle or age < 0:
        delta = angle - last_angle
        if age >= 0 and age < 256 and ti.abs(delta) <= 0.05:
            c, s = func_turn(cos_a, sin_a, delta)
            n = age + 1
        else:
            c = ti.cos(angle)
            s = ti.sin(angle)
            n = 0
    return c, s, n


@ti.func
def func_turn_up(u: vec3, tan: vec3, cos_a: ti.f64, sin_a: ti.f64) -> vec3:
    """The unit up vector ``u`` (normal to the unit tangent ``tan``) turned about ``tan`` by the
    angle of cosine ``cos_a`` and sine ``sin_a`` (right-hand rule). The result is a unit vector
    up to rounding (turned cosines and sines drift by up to ~1e-14), which a first-order
    renormalization removes."""
    w = cos_a * u + sin_a * tan.cross(u)
    return w * (1.5 - 0.5 * w.dot(w))


@ti.func
def func_sample_t(a: vec3, b: vec3, c: vec3, ta: ti.f64, tb: ti.f64, base: ti.f64,
                  inv_width: ti.f64, slope_a: ti.f64, slope_b: ti.f64, hermite: ti.i32,
                  s_local: ti.f64, fresh: ti.i32, t_anchor: ti.f64, s_anchor: ti.f64) -> ti.f64:
    """The curve parameter at ``s_local`` (m from the segment start) in the arc-table interval
    ``[ta, tb]`` (:func:`kernels.arclength.func_interval_data`'s values): the Hermite guess,
    then Newton from the interval start (8 GL points) where the interval is ``fresh``, else
    from the previous sample's ``t_anchor`` at ``s_anchor`` (4 points, up to
    :data:`SHORT_SPAN` of the interval)."""
    t = func_interval_guess(ta, tb, base, inv_width, slope_a, slope_b, hermite, s_local)
    if fresh != 0 or s_local < s_anchor or t - t_anchor > SHORT_SPAN * (tb - ta):
        t = func_newton_t(a, b, c, ta, tb, base, t, s_local, False)
    else:
        t = func_newton_t(a, b, c, t_anchor, tb, s_anchor, ti.max(t, t_anchor), s_local, True)
    return t


@ti.func
def func_store(a: ti.template(), row: ti.i32, v: vec3):
    """Write ``v`` as row ``row`` of a flattened ``[n_rows * 3]`` array."""
    for c in ti.static(range(3)):
        a[3 * row + c] = v[c]


@ti.kernel
def kernel_table(ctrl: f64_3d, arc: f64_2d, n_intervals: ti.i32, seg_offset: i32_1d,
                 seg_start: f64_1d, roll_before: f64_1d, seg_roll: f64_1d,
                 roll_slope: f64_2d, roll_smooth: i32_1d, n_samples: i32_1d, ds: f64_1d,
                 length: f64_1d, up_start: f64_2d, method: ti.i32, s_max: ti.i32,
                 segment: i32_1d, param_t: f64_1d, position: f64_1d, tangent: f64_1d,
                 curvature: f64_1d, up: f64_1d, roll: f64_1d):
    """Sample every track at uniform arc length, with frames and roll (one serial walk each).

    Sample ``i_s`` of track ``i_k`` lies at ``s = i_s * ds[i_k]`` (the last one exactly at
    ``length[i_k]``); its segment is the last one starting at or before ``s``, its parameter t
    solves ``arc(t) = s - seg_start`` (the arc-table interval holding it, a cubic Hermite
    guess, safeguarded Newton: ``kernels.arclength.func_solve_t``'s recipe, from the previous
    sample where it lies within :data:`SHORT_SPAN` of the interval before). The roll-free up
    vector follows from the previous sample's (:func:`func_next_up`) and is then turned about
    the tangent by the absolute roll (:func:`func_roll`). Samples past ``n_samples[i_k]`` are
    not written.

    Parameters
    ----------
    ctrl : ndarray[n_segments_total, 4, 3] float64, control points (m), all tracks flattened.
    arc : ndarray[n_segments_total, n_intervals + 1] float64, arc table (m from the segment
        start at ``t = j / n_intervals``, ``kernels.arclength.kernel_arc_table``).
    seg_offset : ndarray[n_tracks + 1] int32, track ``i_k`` owns global segments
        ``seg_offset[i_k] .. seg_offset[i_k + 1] - 1``.
    seg_start, roll_before, seg_roll : per global segment ``[n_segments_total]``: start
        distance (m) from the track start, roll accumulated before the segment (rad), roll
        added over it (rad).
    roll_slope, roll_smooth : ``[n_segments_total, 2]`` roll rate (rad/m) at each segment's
        start and end, and ``[n_segments_total]`` int32: 1 = cubic Hermite roll with those end
        slopes (``rollInterpolation smooth``), 0 = linear in arc length
        (:func:`tcoaster.geometry.table.roll_profile`).
    n_samples, ds, length : per track ``[n_tracks]``: sample count (int32), spacing (m), arc
        length (m).
    up_start : ndarray[n_tracks, 3] float64, the up vector at the start (any length,
        projected onto the plane normal to the first tangent).
    method : 0 = double-reflection rotation-minimizing frame, 1 = the thesis's projection.
    s_max : samples per track in the outputs (``n_samples_max``).

    segment, param_t, position, tangent, curvature, up, roll : (out) the ``TrackTable``
        arrays ``segment, t, position, ...`` (shapes, dtypes and units there; the table
        derives ``binormal`` and ``behavior`` from them when they are read),
        C-contiguous and flattened (``a.reshape(-1)``, views): sample ``i_s`` of track ``i_k``
        is row ``i_k * s_max + i_s`` (2-D / 3-D indexing redoes shape arithmetic after every
        store, ~7 % of the kernel on the CPU).
    """
    for i_k in range(n_samples.shape[0]):
        g_first = seg_offset[i_k]
        g_end = seg_offset[i_k + 1]
        n = n_samples[i_k]
        step = ds[i_k]
        # segment and arc-table interval state (typed here, loaded at the first sample);
        # next_start / next_arc: where the next segment / interval starts (none: 1e300)
        i_g = g_first
        p0, p1, p2, p3, a, b, c, start, seg_len, inv_len = func_segment(
            ctrl, arc, n_intervals, seg_start, i_g)
        r_base, r_added, r_rate0, r_rate1, r_smooth = func_segment_roll(
            roll_before, seg_roll, roll_slope, roll_smooth, i_g)
        ta, tb, base, inv_width, slope_a, slope_b, hermite = func_interval_data(
            a, b, c, arc, i_g, 0, n_intervals)
        i_g, next_start, j, next_arc = g_first - 1, 0.0, 0, 0.0
        # frame and roll state
        x_prev, t_prev, u = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0)
        last_angle, cos_a, sin_a, trig_age = 0.0, 1.0, 0.0, -1
        t_anchor, s_anchor = 0.0, 0.0  # the previous sample's t and s_local (solve anchor)
        for i_s in range(n):
            s = i_s * step
            if i_s == n - 1:
                s = length[i_k]
            # forward to the last segment starting at or before s, and to the arc-table
            # interval holding s there (samples come in order: no search)
            fresh = 0
            if next_start <= s:
                i_g, next_start = func_next_segment(seg_start, i_g, g_end, s)
                p0, p1, p2, p3, a, b, c, start, seg_len, inv_len = func_segment(
                    ctrl, arc, n_intervals, seg_start, i_g)
                r_base, r_added, r_rate0, r_rate1, r_smooth = func_segment_roll(
                    roll_before, seg_roll, roll_slope, roll_smooth, i_g)
                j = 0
                next_arc = arc[i_g, 1] if n_intervals > 1 else 1e300
                fresh = 1
            s_local = ti.min(ti.max(s - start, 0.0), seg_len)
            while next_arc <= s_local:
                j += 1
                next_arc = arc[i_g, j + 1] if j + 1 < n_intervals else 1e300
                fresh = 1
            if fresh != 0:
                ta, tb, base, inv_width, slope_a, slope_b, hermite = func_interval_data(
                    a, b, c, arc, i_g, j, n_intervals)
            # the curve parameter of s, the point and the unit tangent there
            t = func_sample_t(a, b, c, ta, tb, base, inv_width, slope_a, slope_b, hermite,
                              s_local, fresh, t_anchor, s_anchor)
            t_anchor, s_anchor = t, s_local
            x = func_position(p0, p1, p2, p3, t)
            tan, kappa = func_tangent_curvature(p0, p1, p2, p3, t)
            # the roll-free up vector follows from the previous sample's
            if i_s == 0:
                u = func_orthonormal_up(vec3(up_start[i_k, 0], up_start[i_k, 1],
                                             up_start[i_k, 2]), tan, vec3(0.0, 1.0, 0.0))
            else:
                u = func_next_up(u, x_prev, t_prev, x, tan, method)
            x_prev = x
            t_prev = tan
            # absolute roll about the tangent (right-hand rule)
            frac = ti.min(ti.max((s - start) * inv_len, 0.0), 1.0)
            angle = func_roll(r_base, r_added, r_rate0, r_rate1, seg_len, r_smooth, frac)
            rolled = u
            if angle != 0.0:
                cos_a, sin_a, trig_age = func_roll_trig(angle, last_angle, cos_a, sin_a,
                                                        trig_age)
                last_angle = angle
                rolled = func_turn_up(u, tan, cos_a, sin_a)
            row = i_k * s_max + i_s
            segment[row] = i_g - g_first
            param_t[row] = t
            roll[row] = angle
            func_store(position, row, x)
            func_store(tangent, row, tan)
            func_store(curvature, row, kappa)
            func_store(up, row, rolled)
