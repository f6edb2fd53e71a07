"""The physics kernel's per-sample tables, made from a geometry table in one launch.

``kernel_prep_rows`` is :func:`tcoaster.physics.prep.prepare`'s per-track NumPy work
(``backend="numpy"``: the reference and the NumPy twins' path) for every track at once, as
parallel loops over (track, sample) separated by the barriers between a kernel's top-level
loops: the up vector's derivative (central differences, periodic on a closed track, NumPy's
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


@ti.kernel
def kernel_prep_rows(position: f64_3d, tangent: f64_3d, up: f64_3d, curvature: f64_3d, tk: f64_2d, half: i32_1d, half_rate: i32_1d,
                     segment: i32_2d,
                     seg_start: f64_2d, seg_behavior: i32_2d, n_segments: i32_1d,
                     geo: f64_3d, rows: f64_3d, scratch: f64_3d):
    """Fill ``geo[K, S, 12]`` and ``rows[K, S, NSC_ROW]`` (:func:`tcoaster.physics.prep.prepare`
    with ``backend="kernel"``); ``scratch[K, S, 4]`` holds the intermediate roll rates.
    ``tk[k]`` = ds, length, closed, n_samples; ``half[k]`` the box half-width (samples) of the
    roll-rate smoothing of track ``k``, ``half_rate[k]`` that of the curvature rate
    (:func:`tcoaster.physics.prep.curvature_rate_width`). Rows past a track's ``n_samples`` get the segment
    lookup and zeros, as ``kernel_rows`` gives them."""
    n_k, s_max = geo.shape[0], geo.shape[1]
    # 1: d up / d s, the frame scalars, the raw roll rate
    for k, i in ti.ndrange(n_k, s_max):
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
                geo[k, i, 3 + a] = tangent[k, i, a]
                geo[k, i, 6 + a] = up[k, i, a]
                geo[k, i, 9 + a] = du
                ku += curvature[k, i, a] * up[k, i, a]
                kb += curvature[k, i, a] * b_i[a]
                tau += du * b_i[a]
            rows[k, i, SC_Y] = position[k, i, 1]
            rows[k, i, SC_TY] = tangent[k, i, 1]
            rows[k, i, SC_KU] = ku
            rows[k, i, SC_KB] = kb
            rows[k, i, SC_UY] = up[k, i, 1]
            rows[k, i, SC_BY] = b_i[1]
            scratch[k, i, _TAU] = tau
    # 2: the averaged roll rate and curvature
    for k, i in ti.ndrange(n_k, s_max):
        n = ti.cast(tk[k, 3], ti.i32)
        if i < n:
            closed = ti.cast(tk[k, 2] > 0.5, ti.i32)
            rows[k, i, SC_DUB] = func_box_at(scratch, k, i, _TAU, n, half[k], closed)
            scratch[k, i, _KU_S] = func_box_at(rows, k, i, SC_KU, n, half[k], closed)
    # 3: their derivatives
    for k, i in ti.ndrange(n_k, s_max):
        n = ti.cast(tk[k, 3], ti.i32)
        if i < n:
            ds = tk[k, 0]
            closed = ti.cast(tk[k, 2] > 0.5, ti.i32)
            scratch[k, i, _GTAU] = func_gradient_at(rows, k, i, SC_DUB, n, ds, closed)
            scratch[k, i, _GKU] = func_gradient_at(scratch, k, i, _KU_S, n, ds, closed)
    # 4: the heartline terms, the segment lookup, dy/ds
    for k, i in ti.ndrange(n_k, s_max):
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
    # 5: dy/ds coefficients of the interval starting at each sample (reads sample i + 1)
    for k, i in ti.ndrange(n_k, s_max - 1):
        d = (rows[k, i + 1, SC_Y] - rows[k, i, SC_Y]) / tk[k, 0]
        m0 = rows[k, i, SC_TY]
        m1 = rows[k, i + 1, SC_TY]
        rows[k, i, SC_DYB] = 6.0 * d - 4.0 * m0 - 2.0 * m1
        rows[k, i, SC_DYC] = 3.0 * (m0 + m1) - 6.0 * d
