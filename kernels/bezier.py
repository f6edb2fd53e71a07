"""Cubic Bézier evaluation and Gauss–Legendre quadrature helpers (``ti.func`` only).

Control points come as an ndarray ``ctrl[n_segments, 4, 3]`` (float64, metres) in Bézier order
``(start, aux_start, aux_end, end)``; ``i_g`` is a flat (global) segment index.
"""
import taichi as ti

vec3 = ti.types.vector(3, ti.f64)

# 8-point Gauss–Legendre nodes on [-1, 1] and their weights.
GL_NODES = (-0.9602898564975363, -0.7966664774136267, -0.5255324099163290, -0.1834346424956498,
            0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363)
GL_WEIGHTS = (0.1012285362903763, 0.2223810344533745, 0.3137066458778873, 0.3626837833783620,
              0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763)
# 4-point Gauss–Legendre nodes and weights, for spans a few hundred times shorter than a
# segment (between neighbouring samples), where they are as exact as the 8 points on an
# arc-table interval.
GL4_NODES = (-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526)
GL4_WEIGHTS = (0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538)


@ti.func
def func_control(ctrl: ti.template(), i_g: ti.i32, j: ti.i32) -> vec3:
    return vec3(ctrl[i_g, j, 0], ctrl[i_g, j, 1], ctrl[i_g, j, 2])


@ti.func
def func_position(p0: vec3, p1: vec3, p2: vec3, p3: vec3, t: ti.f64) -> vec3:
    u = 1.0 - t
    return u * u * u * p0 + 3.0 * u * u * t * p1 + 3.0 * u * t * t * p2 + t * t * t * p3


@ti.func
def func_d1(p0: vec3, p1: vec3, p2: vec3, p3: vec3, t: ti.f64) -> vec3:
    u = 1.0 - t
    return 3.0 * (u * u * (p1 - p0) + 2.0 * u * t * (p2 - p1) + t * t * (p3 - p2))


@ti.func
def func_d2(p0: vec3, p1: vec3, p2: vec3, p3: vec3, t: ti.f64) -> vec3:
    return 6.0 * ((1.0 - t) * (p2 - 2.0 * p1 + p0) + t * (p3 - 2.0 * p2 + p1))


@ti.func
def func_speed(p0: vec3, p1: vec3, p2: vec3, p3: vec3, t: ti.f64) -> ti.f64:
    return func_d1(p0, p1, p2, p3, t).norm()


@ti.func
def func_gl_length(p0: vec3, p1: vec3, p2: vec3, p3: vec3, ta: ti.f64, tb: ti.f64) -> ti.f64:
    """Arc length of the curve between parameters ``ta`` and ``tb`` (8-point Gauss–Legendre)."""
    half = 0.5 * (tb - ta)
    mid = 0.5 * (tb + ta)
    total = 0.0
    for q in ti.static(range(8)):
        total += GL_WEIGHTS[q] * func_speed(p0, p1, p2, p3, mid + half * GL_NODES[q])
    return total * half


@ti.func
def func_d1_coefficients(p0: vec3, p1: vec3, p2: vec3, p3: vec3):
    """Power-basis coefficients of the first derivative: ``d1(t) = (a t + b) t + c``.

    Per evaluation this form costs two multiply-adds per component instead of the Bernstein
    form's eight operations; its rounding error stays ~1e-16 of the control polygon's size.
    """
    a = 3.0 * (p3 - p0 + 3.0 * (p1 - p2))
    b = 6.0 * (p2 - 2.0 * p1 + p0)
    c = 3.0 * (p1 - p0)
    return a, b, c


@ti.func
def func_speed_power(a: vec3, b: vec3, c: vec3, t: ti.f64) -> ti.f64:
    """Curve speed ``|d1(t)|`` from the power-basis coefficients of :func:`func_d1_coefficients`."""
    return ((a * t + b) * t + c).norm()


@ti.func
def func_gl_span(a: vec3, b: vec3, c: vec3, ta: ti.f64, tb: ti.f64, nodes: ti.template(),
                 weights: ti.template()) -> ti.f64:
    """Arc length between ``ta`` and ``tb`` by the Gauss–Legendre rule ``nodes`` / ``weights``
    (on [-1, 1]) from power-basis coefficients (:func:`func_d1_coefficients`)."""
    half = 0.5 * (tb - ta)
    mid = 0.5 * (tb + ta)
    total = 0.0
    for q in ti.static(range(len(nodes))):
        total += weights[q] * func_speed_power(a, b, c, mid + half * nodes[q])
    return total * half


@ti.func
def func_gl_length_power(a: vec3, b: vec3, c: vec3, ta: ti.f64, tb: ti.f64) -> ti.f64:
    """:func:`func_gl_length` (same nodes, weights and order) from power-basis coefficients."""
    return func_gl_span(a, b, c, ta, tb, GL_NODES, GL_WEIGHTS)


@ti.func
def func_gl4_length_power(a: vec3, b: vec3, c: vec3, ta: ti.f64, tb: ti.f64) -> ti.f64:
    """Arc length between ``ta`` and ``tb`` by 4-point Gauss–Legendre, for short spans only
    (error ~ 6e-10 (tb - ta)^9 max |speed^(8)|: < 1e-15 m between samples 5 cm apart)."""
    return func_gl_span(a, b, c, ta, tb, GL4_NODES, GL4_WEIGHTS)
