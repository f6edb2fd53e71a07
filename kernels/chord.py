"""Chord-method back offsets of the physics tables (thesis 5.6.2), one parallel loop.

``kernel_chord_back`` is :func:`tcoaster.physics.prep.chord_back_offsets` for every track,
car length and sample at once: for a front point at sample ``i`` it finds the first point
behind it on the cubic Hermite centreline at Euclidean distance ``car_length``, by the same
safeguarded Newton iteration as the NumPy function (the reference: the NumPy twins' path and
the test oracle), so the two agree to rounding.
"""
import taichi as ti

from .types import f64_1d, f64_2d, f64_3d


@ti.func
def func_hermite_point(geo: ti.template(), k: ti.i32, n: ti.i32, ds: ti.f64, length: ti.f64,
                       closed: ti.i32, s: ti.f64):
    """Centreline point (m) of track ``k`` at arc length ``s`` and its derivative d/ds: the
    cubic Hermite of the sampled positions and tangents (``geo[k, i, 0:6]``); outside
    ``[0, length]`` an open track continues straight along its end tangents."""
    sw = s
    if closed != 0:
        sw = s - length * ti.floor(s / length)
    else:
        sw = ti.min(ti.max(s, 0.0), length)
    i = ti.min(ti.max(ti.cast(ti.floor(sw / ds), ti.i32), 0), n - 2)
    w = (sw - i * ds) / ds
    w2 = w * w
    w3 = w2 * w
    h00 = 2.0 * w3 - 3.0 * w2 + 1.0
    h10 = (w3 - 2.0 * w2 + w) * ds
    h01 = -2.0 * w3 + 3.0 * w2
    h11 = (w3 - w2) * ds
    # d/ds of the basis (d w / d s = 1 / ds)
    d00 = (6.0 * w2 - 6.0 * w) / ds
    d10 = 3.0 * w2 - 4.0 * w + 1.0
    d01 = (-6.0 * w2 + 6.0 * w) / ds
    d11 = 3.0 * w2 - 2.0 * w
    p = ti.math.vec3(0.0, 0.0, 0.0)
    dp = ti.math.vec3(0.0, 0.0, 0.0)
    for a in ti.static(range(3)):
        p0 = geo[k, i, a]
        m0 = geo[k, i, 3 + a]
        p1 = geo[k, i + 1, a]
        m1 = geo[k, i + 1, 3 + a]
        p[a] = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
        dp[a] = d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1
    if closed == 0:
        if s < 0.0:
            for a in ti.static(range(3)):
                p[a] = geo[k, 0, a] + geo[k, 0, 3 + a] * s
                dp[a] = geo[k, 0, 3 + a]
        elif s > length:
            for a in ti.static(range(3)):
                p[a] = geo[k, n - 1, a] + geo[k, n - 1, 3 + a] * (s - length)
                dp[a] = geo[k, n - 1, 3 + a]
    return p, dp


@ti.kernel
def kernel_chord_back(geo: f64_3d, tk: f64_2d, car_lengths: f64_1d, max_iterations: ti.i32,
                      back: f64_3d):
    """``back[k, j, i]``: arc distance (m) behind the front point at sample ``i`` of track
    ``k`` to the point at chord ``car_lengths[j]`` (``tk[k]`` = ds, length, closed,
    n_samples as in :func:`tcoaster.physics.prep.prepare`); samples past ``n_samples`` are
    left as they are.

    The iteration of :func:`tcoaster.physics.prep.chord_back_offsets`: safeguarded Newton
    on ``f(x) = |P(s - x) - P(s)| - L`` from ``x = L``, bisection or a quarter-car step where
    a Newton step would leave the bracket, stopping when a step is below ``1e-12 L``;
    ``L`` exactly where the chord at ``x = L`` is within 1e-12 m of ``L``.
    """
    for k, j, i in ti.ndrange(back.shape[0], back.shape[1], back.shape[2]):
        n = ti.cast(tk[k, 3], ti.i32)
        if i < n:
            ds = tk[k, 0]
            length = tk[k, 1]
            closed = ti.cast(tk[k, 2] > 0.5, ti.i32)
            cl = car_lengths[j]
            s_f = i * ds
            if i == n - 1:
                s_f = length
            p_f, _d = func_hermite_point(geo, k, n, ds, length, closed, s_f)
            x = cl
            lo = 0.0
            hi = -1.0  # no point at chord >= cl known yet
            for it in range(max_iterations):
                q, dq = func_hermite_point(geo, k, n, ds, length, closed, s_f - x)
                d = q - p_f
                r = d.norm()
                f = r - cl
                if f >= 0.0:
                    if hi < 0.0 or x < hi:
                        hi = x
                elif x > lo:
                    lo = x
                fp = 0.0
                if r > 0.0:
                    fp = -d.dot(dq) / r
                xn = x
                newton = False
                if fp > 1e-3:
                    xn = x - f / fp
                    newton = xn > lo and (hi < 0.0 or xn < hi)
                if not newton:
                    if hi >= 0.0:
                        xn = 0.5 * (lo + hi)
                    else:
                        xn = x + 0.25 * cl
                done = ti.abs(xn - x) <= 1e-12 * cl
                if it == 0 and f >= -1e-12:  # a straight car length: the chord is the arc
                    xn = x
                    done = True
                x = xn
                if done:
                    break
            back[k, j, i] = x


@ti.kernel
def kernel_train_chain(back: f64_3d, tk: f64_2d, car: f64_2d, n_cars: ti.i32, chain: f64_3d):
    """``chain[k, i, c]``: arc distance (m) from the train's front at sample ``i`` of track
    ``k`` back to car ``c``'s back point, from the chord back offsets ``back[k, j, i]`` of
    length-table entry ``j = car[c, 0]`` and the gaps ``car[c, 1]`` (m) after each car:
    :func:`tcoaster.physics.prep.train_back_table`'s recipe, the same operations in the same
    order, for every track and sample at once. Samples past ``n_samples`` are left as they
    are."""
    for k, i in ti.ndrange(chain.shape[0], chain.shape[1]):
        n = ti.cast(tk[k, 3], ti.i32)
        if i < n:
            ds = tk[k, 0]
            length = tk[k, 1]
            closed = tk[k, 2] > 0.5
            inv_ds = tk[k, 4]
            inv_length = tk[k, 5]
            s = i * ds
            f = s
            for c in range(n_cars):
                li = ti.cast(car[c, 0], ti.i32)
                fw = f
                if closed:
                    fw = f - length * ti.floor(f * inv_length)
                j = ti.min(ti.max(ti.cast(ti.floor(fw * inv_ds), ti.i32), 0), n - 2)
                w = (fw - j * ds) * inv_ds
                d0 = back[k, li, j]
                d1 = back[k, li, j + 1]
                b = f - (d0 + w * (d1 - d0))
                chain[k, i, c] = s - b
                f = b - car[c, 1]
