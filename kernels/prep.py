"""The physics kernel's per-sample tables, made from a geometry table in one launch.

``kernel_prep_rows`` is :func:`tcoaster.physics.prep.prepare`'s per-track NumPy work
(``backend="numpy"``: the reference and the NumPy twins' path) for every track at once, in
five passes (one CPU task per track running them over its samples; on GPUs parallel loops over
(track, sample) separated by the barriers between a kernel's top-level loops): the up vector's derivative (central differences, periodic on a closed track, NumPy's
second-order ends on an open one), the frame scalars, the box-averaged roll rate and its
derivatives (:func:`tcoaster.physics.prep.heartline_terms`), and the rows' segment lookup and
dy/ds coefficients (:func:`tcoaster.physics.prep.kernel_rows`). Same formulas in the same
order, so the two agree to rounding (sums of a box may be added in another order).
"""
import taichi as ti

from .train import (SC_BEH, SC_BY, SC_DDUB, SC_DDUT, SC_DDUU, SC_DUB, SC_DUT, SC_DYB,
                    SC_DYC, SC_KB, SC_KU, SC_NEXT, SC_SEG, SC_TY, SC_UY, SC_Y, vec3)
from .types import f64_2d, f64_3d, i32_1d, i32_2d

# scratch columns
_TAU, _KU_S, _GTAU, _GKU = range(4)


@ti.func
def func_wrap_index(i: ti.i32, m: ti.i32) -> ti.i32:
    """``i`` folded into ``[0, m)``: one add or subtract for the near neighbours the loops
    ask for (an integer modulo costs tens of cycles, and a box reads 2 half + 1 of them), the
    modulo only beyond."""
    j = i
    if j < 0:
        j += m
    elif j >= m:
        j -= m
    if j < 0 or j >= m:
        j = (i % m + m) % m
    return j


@ti.func
def func_gradient_at(a: ti.template(), k: ti.i32, i: ti.i32, col: ti.i32, n: ti.i32,
                     ds: ti.f64, closed: ti.i32) -> ti.f64:
    """d a[k, :, col] / d s at sample ``i`` (``_periodic_gradient``: periodic central
    differences over the ``n - 1`` distinct samples of a closed track, NumPy's
    ``gradient(edge_order=2)`` on an open one, one difference for two samples)."""
    g = 0.0
    if closed != 0 and n > 3:
        m = n - 1
        j = i
        if j == m:
            j = 0
        g = (a[k, func_wrap_index(j + 1, m), col] - a[k, func_wrap_index(j - 1, m), col]) / (
            2.0 * ds)
    elif n > 2:
        if i == 0:
            g = (-1.5 / ds) * a[k, 0, col] + (2.0 / ds) * a[k, 1, col] - (0.5 / ds) * a[k, 2, col]
        elif i == n - 1:
            g = ((0.5 / ds) * a[k, n - 3, col] - (2.0 / ds) * a[k, n - 2, col]
                 + (1.5 / ds) * a[k, n - 1, col])
        else:
            g = (a[k, i + 1, col] - a[k, i - 1, col]) / (2.0 * ds)
    else:
        g = (a[k, 1, col] - a[k, 0, col]) / ds
    return g


@ti.func
def func_box_at(a: ti.template(), k: ti.i32, i: ti.i32, col: ti.i32, n: ti.i32, half: ti.i32,
                closed: ti.i32) -> ti.f64:
    """Centred box average of ``a[k, :, col]`` over ``2 half + 1`` samples at ``i``
    (``_smooth``: periodic over the distinct samples when closed, ends repeated when open;
    the value itself when ``half < 1`` or fewer than three samples)."""
    out = a[k, i, col]
    if half >= 1 and n >= 3:
        acc = 0.0
        if closed != 0:
            m = n - 1
            j = i
            if j == m:
                j = 0
            for o in range(-half, half + 1):
                acc += a[k, func_wrap_index(j + o, m), col]
        else:
            for o in range(-half, half + 1):
                acc += a[k, ti.min(ti.max(i + o, 0), n - 1), col]
        out = acc / (2 * half + 1)
    return out


@ti.func
def func_pass_frame(position: ti.template(), tangent: ti.template(), up: ti.template(),
                    curvature: ti.template(), tk: ti.template(), geo: ti.template(),
                    rows: ti.template(), scratch: ti.template(), k: ti.i32, i: ti.i32):
    """Pass 1 at sample ``i`` of track ``k``: d up / d s, the frame scalars, the raw roll rate."""
    n = ti.cast(tk[k, 3], ti.i32)
    if i < n:
        ds = tk[k, 0]
        closed = ti.cast(tk[k, 2] > 0.5, ti.i32)
        ku = 0.0
        kb = 0.0
        tau = 0.0
        t_i = vec3(tangent[k, i, 0], tangent[k, i, 1], tangent[k, i, 2])
        u_i = vec3(up[k, i, 0], up[k, i, 1], up[k, i, 2])
        b_i = u_i.cross(t_i)  # the binormal, as TrackTable.binormal derives it
        for a in ti.static(range(3)):
            du = func_gradient_at(up, k, i, a, n, ds, closed)
            geo[k, i, a] = position[k, i, a]
            geo[k, i, 3 + a] = t_i[a]
            geo[k, i, 6 + a] = u_i[a]
            geo[k, i, 9 + a] = du
            ku += curvature[k, i, a] * u_i[a]
            kb += curvature[k, i, a] * b_i[a]
            tau += du * b_i[a]
        rows[k, i, SC_Y] = position[k, i, 1]
        rows[k, i, SC_TY] = t_i[1]
        rows[k, i, SC_KU] = ku
        rows[k, i, SC_KB] = kb
        rows[k, i, SC_UY] = u_i[1]
        rows[k, i, SC_BY] = b_i[1]
        scratch[k, i, _TAU] = tau


@ti.func
def func_pass_box(tk: ti.template(), half: ti.template(), rows: ti.template(),
                  scratch: ti.template(), k: ti.i32, i: ti.i32):
    """Pass 2: the box-averaged roll rate and curvature."""
    n = ti.cast(tk[k, 3], ti.i32)
    if i < n:
        closed = ti.cast(tk[k, 2] > 0.5, ti.i32)
        rows[k, i, SC_DUB] = func_box_at(scratch, k, i, _TAU, n, half[k], closed)
        scratch[k, i, _KU_S] = func_box_at(rows, k, i, SC_KU, n, half[k], closed)


@ti.func
def func_pass_rates(tk: ti.template(), rows: ti.template(), scratch: ti.template(), k: ti.i32,
                    i: ti.i32):
    """Pass 3: the derivatives of the averaged roll rate and curvature."""
    n = ti.cast(tk[k, 3], ti.i32)
    if i < n:
        ds = tk[k, 0]
        closed = ti.cast(tk[k, 2] > 0.5, ti.i32)
        scratch[k, i, _GTAU] = func_gradient_at(rows, k, i, SC_DUB, n, ds, closed)
        scratch[k, i, _GKU] = func_gradient_at(scratch, k, i, _KU_S, n, ds, closed)


@ti.func
def func_pass_terms(tk: ti.template(), half: ti.template(), half_rate: ti.template(),
                    segment: ti.template(), seg_start: ti.template(),
                    seg_behavior: ti.template(), n_segments: ti.template(), rows: ti.template(),
                    scratch: ti.template(), k: ti.i32, i: ti.i32):
    """Pass 4: the heartline terms (live samples), the segment lookup (every row)."""
    n = ti.cast(tk[k, 3], ti.i32)
    if i < n:
        closed = ti.cast(tk[k, 2] > 0.5, ti.i32)
        ku = rows[k, i, SC_KU]
        kb = rows[k, i, SC_KB]
        tau_s = rows[k, i, SC_DUB]
        dtau = func_box_at(scratch, k, i, _GTAU, n, half[k], closed)
        dku = func_box_at(scratch, k, i, _GKU, n, half_rate[k], closed)
        rows[k, i, SC_DUT] = -ku
        rows[k, i, SC_DDUT] = -dku - tau_s * kb
        rows[k, i, SC_DDUU] = -(ku * ku + tau_s * tau_s)
        rows[k, i, SC_DDUB] = dtau - ku * kb
    g = segment[k, i]
    ng = n_segments[k]
    rows[k, i, SC_SEG] = g
    nxt = ti.min(g + 1, seg_start.shape[1] - 1)
    rows[k, i, SC_NEXT] = ti.math.inf
    if g + 1 < ng:
        rows[k, i, SC_NEXT] = seg_start[k, nxt]
    rows[k, i, SC_BEH] = seg_behavior[k, ti.min(g, ng - 1)]


@ti.func
def func_pass_dy(tk: ti.template(), rows: ti.template(), k: ti.i32, i: ti.i32):
    """Pass 5: dy/ds coefficients of the interval starting at sample ``i`` (reads ``i + 1``)."""
    d = (rows[k, i + 1, SC_Y] - rows[k, i, SC_Y]) / tk[k, 0]
    m0 = rows[k, i, SC_TY]
    m1 = rows[k, i + 1, SC_TY]
    rows[k, i, SC_DYB] = 6.0 * d - 4.0 * m0 - 2.0 * m1
    rows[k, i, SC_DYC] = 3.0 * (m0 + m1) - 6.0 * d


def _on_cpu() -> bool:
    """True when the kernels compile for the CPU (read while a kernel compiles)."""
    from taichi.lang import impl

    return impl.current_cfg().arch in (ti.x64, ti.arm64)


@ti.kernel
def kernel_prep_rows(position: f64_3d, tangent: f64_3d, up: f64_3d, curvature: f64_3d,
                     tk: f64_2d, half: i32_1d, half_rate: i32_1d, segment: i32_2d,
                     seg_start: f64_2d, seg_behavior: i32_2d, n_segments: i32_1d,
                     geo: f64_3d, rows: f64_3d, scratch: f64_3d):
    """Fill ``geo[K, S, 12]`` and ``rows[K, S, NSC_ROW]`` (:func:`tcoaster.physics.prep.prepare`
    with ``backend="kernel"``); ``scratch[K, S, 4]`` holds the intermediate roll rates.
    ``tk[k]`` = ds, length, closed, n_samples; ``half[k]`` the box half-width (samples) of the
    roll-rate smoothing of track ``k``, ``half_rate[k]`` that of the curvature rate
    (:func:`tcoaster.physics.prep.curvature_rate_width`). Rows past a track's ``n_samples`` get
    the segment lookup and zeros, as ``kernel_rows`` gives them.

    Five passes, each reading what the one before wrote at neighbouring samples. On the CPU
    each track is one task (call it first inside
    :func:`tcoaster.geometry.table.per_track_cpu_tasks`) that runs the five passes over its
    own samples, so a pass reads the last one's output from cache (a track's arrays are
    ~4 MB); measured on the 2-core EPYC VM at 256 copies of ``default`` (outputs reused),
    the flat layout (each pass over all tracks, ~1 GB) took 0.32 s, this one 0.25 s. On GPUs
    every pass is a parallel loop over (track, sample), separated by the barriers between
    top-level loops.
    """
    n_k, s_max = geo.shape[0], geo.shape[1]
    if ti.static(_on_cpu()):
        for k in range(n_k):
            for i in range(s_max):
                func_pass_frame(position, tangent, up, curvature, tk, geo, rows, scratch, k, i)
            for i in range(s_max):
                func_pass_box(tk, half, rows, scratch, k, i)
            for i in range(s_max):
                func_pass_rates(tk, rows, scratch, k, i)
            for i in range(s_max):
                func_pass_terms(tk, half, half_rate, segment, seg_start, seg_behavior,
                                n_segments, rows, scratch, k, i)
            for i in range(s_max - 1):
                func_pass_dy(tk, rows, k, i)
    else:
        for k, i in ti.ndrange(n_k, s_max):
            func_pass_frame(position, tangent, up, curvature, tk, geo, rows, scratch, k, i)
        for k, i in ti.ndrange(n_k, s_max):
            func_pass_box(tk, half, rows, scratch, k, i)
        for k, i in ti.ndrange(n_k, s_max):
            func_pass_rates(tk, rows, scratch, k, i)
        for k, i in ti.ndrange(n_k, s_max):
            func_pass_terms(tk, half, half_rate, segment, seg_start, seg_behavior, n_segments,
                            rows, scratch, k, i)
        for k, i in ti.ndrange(n_k, s_max - 1):
            func_pass_dy(tk, rows, k, i)
