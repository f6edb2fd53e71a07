"""A NumPy vectorized implementation of :func:`tcoaster.geometry.build_table`.

It is the oracle the kernel tests compare against and the baseline of
``benchmarks/geometry.py``. It follows the same numerical recipe (32 Gauss–Legendre intervals of
8 points per segment, Newton with a bisection bracket, the same frame recursions) written with
whole-array NumPy operations: vectorized over every sample for the arc-length inversion and over
every track for the serial frame recursion.
"""
from __future__ import annotations

import numpy as np

from .table import (ARC_INTERVALS, TrackTable, _as_tracks, _check_options, roll_at,
                    roll_profile, sample_counts, segment_arrays, segment_fields)

_X, _W = np.polynomial.legendre.leggauss(8)


def bezier(ctrl: np.ndarray, t: np.ndarray, order: int = 0) -> np.ndarray:
    """Position (order 0) or derivative (1, 2) of Béziers ``ctrl[..., 4, 3]`` at ``t[...]``."""
    p0, p1, p2, p3 = (ctrl[..., j, :] for j in range(4))
    t = t[..., None]
    u = 1.0 - t
    if order == 0:
        return u ** 3 * p0 + 3 * u * u * t * p1 + 3 * u * t * t * p2 + t ** 3 * p3
    if order == 1:
        return 3 * (u * u * (p1 - p0) + 2 * u * t * (p2 - p1) + t * t * (p3 - p2))
    return 6 * (u * (p2 - 2 * p1 + p0) + t * (p3 - 2 * p2 + p1))


def gl_length(ctrl: np.ndarray, ta: np.ndarray, tb: np.ndarray) -> np.ndarray:
    """8-point Gauss–Legendre arc length between ``ta`` and ``tb`` (broadcast over segments)."""
    half = 0.5 * (tb - ta)
    mid = 0.5 * (tb + ta)
    total = np.zeros(np.broadcast(ta, tb).shape)
    for x, w in zip(_X, _W):
        total += w * np.linalg.norm(bezier(ctrl, mid + half * x, 1), axis=-1)
    return total * half


def arc_table(ctrl: np.ndarray, n_intervals: int = ARC_INTERVALS) -> np.ndarray:
    """Cumulative arc length at ``t = j / n_intervals``, shape ``[n_segments, n_intervals + 1]``."""
    j = np.arange(n_intervals)
    ta = np.broadcast_to(j / n_intervals, (ctrl.shape[0], n_intervals))
    tb = np.broadcast_to((j + 1) / n_intervals, (ctrl.shape[0], n_intervals))
    pieces = gl_length(ctrl[:, None], ta, tb)
    out = np.zeros((ctrl.shape[0], n_intervals + 1))
    np.cumsum(pieces, axis=1, out=out[:, 1:])
    return out


def solve_t(ctrl: np.ndarray, arc: np.ndarray, s_local: np.ndarray) -> np.ndarray:
    """Parameter t of arc length ``s_local`` in each (per-sample) segment ``ctrl[n, 4, 3]``."""
    n_int = arc.shape[1] - 1
    j = np.clip((arc <= s_local[:, None]).sum(axis=1) - 1, 0, n_int - 1)
    rows = np.arange(len(j))
    ta = j / n_int
    tb = (j + 1) / n_int
    base = arc[rows, j]
    width = arc[rows, j + 1] - base
    frac = np.clip(np.divide(s_local - base, width, out=np.zeros_like(base), where=width > 0),
                   0.0, 1.0)
    t = ta + frac * (tb - ta)
    va = np.linalg.norm(bezier(ctrl, ta, 1), axis=-1)
    vb = np.linalg.norm(bezier(ctrl, tb, 1), axis=-1)
    floor = 1e-9 * width * n_int
    ok = (width > 0) & (va > floor) & (vb > floor)
    u = frac
    u2, u3 = u * u, u * u * u
    with np.errstate(divide="ignore", invalid="ignore"):
        guess = (2 * u3 - 3 * u2 + 1) * ta + (u3 - 2 * u2 + u) * width / va \
            + (3 * u2 - 2 * u3) * tb + (u3 - u2) * width / vb
    ok &= (ta <= guess) & (guess <= tb)
    t = np.where(ok, guess, t)
    lo, hi = ta.copy(), tb.copy()
    active = np.ones(len(t), dtype=bool)
    tol = 1e-13 * np.maximum(1.0, s_local)
    for _ in range(60):
        if not active.any():
            break
        f = base + gl_length(ctrl, ta, t) - s_local
        done = np.abs(f) <= tol
        active &= ~done
        hi = np.where(active & (f > 0), t, hi)
        lo = np.where(active & (f <= 0), t, lo)
        speed = np.linalg.norm(bezier(ctrl, t, 1), axis=-1)
        newton = t - np.divide(f, speed, out=np.zeros_like(f), where=speed > 1e-300)
        ok = (speed > 1e-300) & (lo < newton) & (newton < hi)
        t_new = np.where(ok, newton, 0.5 * (lo + hi))
        active &= (hi - lo) > 1e-16
        step = t_new - t
        t = np.where(active, t_new, t)
        active &= np.abs(step) >= 1e-7  # quadratic convergence: error after the step ~step^2
    return t


def _orthonormal(u: np.ndarray, t: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    w = u - np.sum(u * t, axis=-1, keepdims=True) * t
    n = np.linalg.norm(w, axis=-1, keepdims=True)
    return np.where(n > 1e-12, w / np.where(n > 1e-12, n, 1.0), fallback)


def reference_frames(position: np.ndarray, tangent: np.ndarray, n_samples: np.ndarray,
                     up_start: np.ndarray, method: str) -> np.ndarray:
    """Roll-free up vectors ``[K, S, 3]``: serial over samples, vectorized over tracks."""
    k_count, s_max, _ = position.shape
    out = np.zeros_like(position)
    u = _orthonormal(up_start, tangent[:, 0], np.array([0.0, 1.0, 0.0]))
    out[:, 0] = u
    for i in range(1, s_max):
        live = (i < n_samples)[:, None]
        t_prev, t_cur = tangent[:, i - 1], tangent[:, i]
        if method == "rmf":
            v1 = position[:, i] - position[:, i - 1]
            c1 = np.sum(v1 * v1, axis=-1, keepdims=True)
            c1s = np.where(c1 > 1e-300, c1, 1.0)
            r_l = np.where(c1 > 1e-300, u - (2 / c1s) * np.sum(v1 * u, -1, keepdims=True) * v1, u)
            t_l = np.where(c1 > 1e-300,
                           t_prev - (2 / c1s) * np.sum(v1 * t_prev, -1, keepdims=True) * v1,
                           t_prev)
            v2 = t_cur - t_l
            c2 = np.sum(v2 * v2, axis=-1, keepdims=True)
            c2s = np.where(c2 > 1e-300, c2, 1.0)
            u_new = np.where(c2 > 1e-300,
                             r_l - (2 / c2s) * np.sum(v2 * r_l, -1, keepdims=True) * v2, r_l)
        else:
            b = np.cross(u, t_cur)
            u_new = np.where(np.linalg.norm(b, axis=-1, keepdims=True) > 1e-12,
                             np.cross(t_cur, b), u)
        u = np.where(live, _orthonormal(u_new, t_cur, u), u)
        out[:, i] = np.where(live, u, 0.0)
    return out


def build_table_numpy(tracks, ds: float = 0.05, *, frame_method: str = "rmf") -> TrackTable:
    """Same contract and result as :func:`tcoaster.geometry.build_table`, in NumPy."""
    batch = _as_tracks(tracks)
    _check_options(ds, frame_method)
    seg = segment_arrays(batch)
    ctrl, offset = seg["ctrl"], seg["seg_offset"]
    arc_flat = arc_table(ctrl)
    seg_len = arc_flat[:, -1]
    k_count = len(batch)
    starts = np.zeros(len(ctrl))
    length = np.zeros(k_count)
    for k in range(k_count):
        a, b = offset[k], offset[k + 1]
        cs = np.cumsum(seg_len[a:b])
        starts[a + 1:b] = cs[:-1]
        length[k] = cs[-1]
    profile = roll_profile(batch, offset, seg_len, seg["roll_rad"])
    n_samples = sample_counts(length, float(ds)).astype(np.int32)
    ds_k = length / (n_samples - 1)
    s_max = int(n_samples.max())

    kk, ii = np.nonzero(np.arange(s_max)[None, :] < n_samples[:, None])
    s = ii * ds_k[kk]
    last = ii == n_samples[kk] - 1
    s[last] = length[kk[last]]
    g = np.empty(len(s), dtype=np.int64)
    for k in range(k_count):
        sel = kk == k
        a, b = offset[k], offset[k + 1]
        g[sel] = a + np.clip(np.searchsorted(starts[a:b], s[sel], side="right") - 1, 0, b - a - 1)
    s_local = np.clip(s - starts[g], 0.0, seg_len[g])
    t = solve_t(ctrl[g], arc_flat[g], s_local)
    d1 = bezier(ctrl[g], t, 1)
    d2 = bezier(ctrl[g], t, 2)
    speed = np.linalg.norm(d1, axis=-1, keepdims=True)
    ok = speed > 1e-9
    tan = np.where(ok, d1 / np.where(ok, speed, 1.0), 0.0)
    kappa = np.where(ok, (d2 - np.sum(d2 * tan, -1, keepdims=True) * tan)
                     / np.where(ok, speed, 1.0) ** 2, 0.0)
    if not ok.all():  # aux point on its key point: tangent along the second derivative
        bad = ~ok[:, 0]
        dir_ = d2[bad]
        flip = (t[bad] > 0.5)[:, None]
        tan[bad] = np.where(flip, -dir_, dir_) / np.linalg.norm(dir_, axis=-1, keepdims=True)

    def grid(values, fill=0.0, dtype=np.float64):
        out = np.full((k_count, s_max) + values.shape[1:], fill, dtype=dtype)
        out[kk, ii] = values
        return out

    position = grid(bezier(ctrl[g], t, 0))
    tangent = grid(tan)
    ref_up = reference_frames(position, tangent, n_samples, seg["up_start"], frame_method)
    frac = np.clip(np.divide(s - starts[g], seg_len[g], out=np.zeros_like(s),
                             where=seg_len[g] > 0), 0.0, 1.0)
    angle = roll_at(profile, seg["roll_rad"], seg_len, g, frac)
    r = ref_up[kk, ii]
    tn = tangent[kk, ii]
    u = np.cos(angle)[:, None] * r + np.sin(angle)[:, None] * np.cross(tn, r)
    u = _orthonormal(u, tn, r)
    full = segment_fields(batch, frame_method, ds_k, n_samples, length, offset, starts, seg,
                            arc_flat)
    return TrackTable(**{**full, "position": position, "tangent": tangent, "up": grid(u),
                         "curvature": grid(kappa), "roll": grid(angle),
                         "segment": grid(g - offset[kk], 0, np.int32), "t": grid(t)})
