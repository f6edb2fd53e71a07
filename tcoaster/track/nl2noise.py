"""Fit NL2 samples as noisy measurements (the ``noisy`` mode of the NL2 CSV import).

Real NoLimits 2 exports are measurements: the Front vector jitters against the position
chords by a few hundredths of a degree, the positions by about a millimetre, and the rows come
at any spacing. Fitting such rows exactly (:mod:`tcoaster.track.nl2fit`) turns the jitter into
short segments and curvature saw-teeth. This module instead (``docs/interchange.md``)

1. **estimates the noise from the data** (:func:`estimate_noise`): the median length of the
   sixth differences of positions, Fronts and Ups along the rows, which cancel any curve that
   is smooth over a few rows;
2. **fits the centreline** (:func:`fit_centreline`) as one penalized weighted least-squares
   cubic B-spline with knots uniform in arc length (:data:`KNOT_SPACING_M` apart, the same
   knots for any row spacing). Each row gives two kinds of equations: its position (weight
   ``1/sigma_p``) and "the tangent is parallel to Front", ``(I - f f^T) S'(u) = 0`` (weight
   ``1/sigma_f``), so the positions fix the tangent where their chords are better than Front
   (dense rows) and Front where they are not (sparse rows). A penalty on the coefficients'
   third differences takes out the noise; its weight grows with the rows per metre
   (:func:`_penalty`), so the fit is the same smoother of the track, which waves shorter than
   ``2 pi`` :data:`SMOOTHING_M` it removes, from rows at any spacing (a penalty chosen by
   cross-validation smooths less where there are more rows, and the ride then depends on the
   export spacing). A circuit is a periodic spline. The rows' parameters are then
   re-estimated by projecting each row onto the curve (arc length there) and the spline is
   fitted again, twice;
3. **fits the roll** (:func:`fit_roll`): the signed angle of each row's Up about the tangent,
   measured against the fitted track's rotation-minimizing frame, is fitted the same way by a
   cubic spline in arc length with a knot at every key point (plus a roll gained per lap on a
   circuit); the key points take its values and the track interpolates them with
   ``rollInterpolation smooth``.

Each knot span becomes one cubic Bézier segment (exact conversion), so the track is C2 at every
key point (G1 to rounding) and every segment is about the knot spacing long.
"""
from __future__ import annotations

import math

import numpy as np

#: Scatter (m) of positions above which a file counts as measured (noisy) data.
NOISE_FLOOR_M = 2e-5
#: Scatter (rad, about 0.001 deg) of Front or Up above which a file counts as measured data.
NOISE_FLOOR_RAD = 2e-5
#: Arc length (m) between the key points of a noisy fit (the segment length).
KNOT_SPACING_M = 1.0
#: Fewest rows for which the noise is estimated (fewer: the data count as exact).
MIN_ROWS_FOR_NOISE = 24
#: Order of the differences the noise is estimated from.
DIFF_ORDER = 6
#: The centreline fit smooths away waves shorter than about ``2 pi`` times this (m), whatever
#: the row spacing (:func:`_penalty`): long enough that 2 m rows with 0.2 deg / 1 mm noise ride
#: like 0.1 m rows (measured, docs/interchange.md).
SMOOTHING_M = 1.0
#: The same for the roll (m): a rider at the heartline feels the roll's second derivative, and
#: the track interpolates the key values by a monotone cubic, whose roll acceleration still
#: steps a little from key to key (docs/interchange.md, "Heartline lateral").
ROLL_SMOOTHING_M = 3.0
#: Order of the differences the smoothing penalties act on (3: the jerk of the curve).
PENALTY_ORDER = 3
#: Gauss-Legendre nodes per span for arc lengths.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


#: Medians of the length of a standard normal vector in 2 and 3 dimensions (Rayleigh,
#: Maxwell): ``sqrt(2 ln 2)`` and the root of ``P(3/2, x^2/2) = 1/2``.
_MEDIAN_NORM = {2: math.sqrt(2.0 * math.log(2.0)), 3: 1.5381722544550522}


def _robust_sigma(values: np.ndarray, dims: int) -> float:
    """Per-direction standard deviation of i.i.d. isotropic noise in the rows of
    ``values[N, 3]`` (isotropic in ``dims`` dimensions: 3 for points, 2 for the plane across
    a unit vector) from the median length of the rows' :data:`DIFF_ORDER`-th differences."""
    d = np.linalg.norm(np.diff(values, n=DIFF_ORDER, axis=0), axis=1)
    scale = _MEDIAN_NORM[dims] * math.sqrt(math.comb(2 * DIFF_ORDER, DIFF_ORDER))
    return float(np.median(d)) / scale


def estimate_noise(points: np.ndarray, fronts: np.ndarray, ups: np.ndarray
                   ) -> tuple[float, float, float]:
    """Estimated scatter of the rows: ``(sigma_p, sigma_f, sigma_u)``.

    ``sigma_p`` (m) is the position noise per coordinate; ``sigma_f`` and ``sigma_u`` (rad) are
    the angular noise of Front and Up per direction across them. A sixth difference of rows
    cancels any polynomial of degree 5 and leaves ``sqrt(924)`` times the noise, so a curve
    smooth over a few rows hardly counts; the median keeps rare sharp places out. Zeros when
    there are fewer than :data:`MIN_ROWS_FOR_NOISE` rows.
    """
    if len(points) < MIN_ROWS_FOR_NOISE:
        return 0.0, 0.0, 0.0
    return (_robust_sigma(points, 3), _robust_sigma(fronts, 2), _robust_sigma(ups, 2))


def is_noisy(noise: tuple[float, float, float]) -> bool:
    """Whether the estimated noise is above the floors (:data:`NOISE_FLOOR_M`, ``_RAD``)."""
    sp, sf, su = noise
    return sp > NOISE_FLOOR_M or sf > NOISE_FLOOR_RAD or su > NOISE_FLOOR_RAD


# -- B-spline bases ---------------------------------------------------------------------------
class _Basis:
    """A cubic B-spline basis on ``n_span`` uniform spans of ``[0, length]``: clamped (open
    track, ``n_span + 3`` coefficients) or periodic (circuit, ``n_span`` coefficients)."""

    def __init__(self, length: float, n_span: int, periodic: bool) -> None:
        self.length, self.n_span, self.periodic = float(length), int(n_span), bool(periodic)
        h = self.length / self.n_span
        self.h = h
        if periodic:
            self.t = h * np.arange(-3, self.n_span + 4, dtype=np.float64)
            self.n_coef = self.n_span
        else:
            inner = h * np.arange(1, self.n_span, dtype=np.float64)
            self.t = np.concatenate([[0.0] * 4, inner, [self.length] * 4])
            self.n_coef = self.n_span + 3

    def wrap(self, u: np.ndarray) -> np.ndarray:
        """Parameters folded into ``[0, length]``."""
        if self.periodic:
            return np.mod(u, self.length)
        return np.clip(u, 0.0, self.length)

    def matrix(self, u: np.ndarray, nu: int = 0):
        """Sparse ``[len(u), n_coef]`` matrix of the basis (``nu``-th derivative) at ``u``."""
        from scipy import sparse
        from scipy.interpolate import BSpline

        u = np.minimum(self.wrap(u), self.length)
        t = self.t
        if nu == 0:
            m = BSpline.design_matrix(u, t, 3).tocoo()
        else:  # B'_j = 3 (B2_j / (t[j+3] - t[j]) - B2_{j+1} / (t[j+4] - t[j+1]))
            end = np.nextafter(t[-1], -np.inf)  # the quadratic basis is empty at the very end
            q = BSpline.design_matrix(np.minimum(u, end), t, 2).tocoo()
            gap = t[3:] - t[:-3]
            scale = np.divide(3.0, gap, out=np.zeros_like(gap), where=gap > 0)[q.col]
            n_ext = len(t) - 4
            rows = np.concatenate([q.row, q.row])
            cols = np.concatenate([q.col, q.col - 1])
            data = np.concatenate([q.data * scale, -q.data * scale])
            keep = (cols >= 0) & (cols < n_ext)
            m = sparse.coo_matrix((data[keep], (rows[keep], cols[keep])),
                                  shape=(len(u), n_ext))
        cols = m.col % self.n_coef if self.periodic else m.col
        return sparse.csr_matrix((m.data, (m.row, cols)), shape=(len(u), self.n_coef))

    def extended(self, coef: np.ndarray) -> np.ndarray:
        """Coefficients for scipy's BSpline on the full knot vector."""
        if self.periodic:
            return coef[np.arange(self.n_span + 3) % self.n_coef]
        return coef

    def spline(self, coef: np.ndarray):
        """The :class:`scipy.interpolate.BSpline` with these coefficients."""
        from scipy.interpolate import BSpline

        return BSpline(self.t, self.extended(coef), 3, extrapolate=False)

    def penalty(self):
        """The roughness operator on the coefficients: :func:`difference_operator` on a
        circuit, :func:`jerk_operator` on a clamped (open) spline."""
        if self.periodic:
            return difference_operator(self.n_coef, True)
        return jerk_operator(self.t, self.h)


def _eval(basis: _Basis, coef: np.ndarray, u: np.ndarray, nu: int = 0) -> np.ndarray:
    return basis.spline(coef)(np.minimum(basis.wrap(u), basis.length), nu)


def _arc_lengths(basis: _Basis, coef: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, float]:
    """Arc length of the spline from 0 to each parameter ``u`` (Gauss-Legendre per span; on a
    circuit a parameter outside ``[0, length]`` counts whole laps) and the total length."""
    knots = basis.h * np.arange(basis.n_span + 1)
    mid = 0.5 * (knots[:-1] + knots[1:])
    x = mid[:, None] + 0.5 * basis.h * _GL_X[None]
    speed = np.linalg.norm(_eval(basis, coef, x.ravel(), 1), axis=1).reshape(x.shape)
    at_knot = np.concatenate([[0.0], np.cumsum(0.5 * basis.h * speed @ _GL_W)])
    total = float(at_knot[-1])
    laps = np.floor(u / basis.length) if basis.periodic else np.zeros_like(u)
    u = np.clip(u - laps * basis.length, 0.0, basis.length)
    span = np.minimum((u / basis.h).astype(np.int64), basis.n_span - 1)
    a = knots[span]
    x = 0.5 * (a + u)[:, None] + 0.5 * (u - a)[:, None] * _GL_X[None]
    sp = np.linalg.norm(_eval(basis, coef, x.ravel(), 1), axis=1).reshape(x.shape)
    return laps * total + at_knot[span] + 0.5 * (u - a) * (sp @ _GL_W), total


def _penalized(normal, rough, rhs: np.ndarray, lam: float,
               order: np.ndarray | None = None) -> np.ndarray:
    """Solve ``(normal + lam rough) x = rhs`` (one sparse LU factorization); ``order`` is a
    permutation of the unknowns that makes the matrix banded (to the wrap of a circuit), which
    is then factorized in that order without pivoting."""
    from scipy.sparse.linalg import splu

    matrix = (normal + lam * rough).tocsc()
    if order is None:
        return splu(matrix).solve(rhs)
    matrix = matrix[order][:, order].tocsc()
    x = splu(matrix, permc_spec="NATURAL", diag_pivot_thresh=0.0,
             options={"SymmetricMode": True}).solve(rhs[order])
    return x[np.argsort(order)]


def _penalty(n_rows: int, n_span: int, knot_spacing: float, smoothing: float,
             order: int | None = None) -> float:
    """The penalty weight (in units of one row's weight): rows per span times
    ``(smoothing / knot_spacing) ** (2 order)``. The ``order``-th difference of the
    coefficients is about ``knot_spacing ** order`` times the ``order``-th derivative and the
    rows weigh in by their number per metre, so the fit passes a wave of wavelength ``w`` by
    about ``1 / (1 + (2 pi smoothing / w) ** (2 order))`` *whatever the row spacing*: the fit
    is the same linear smoother of the rows (the same bias on the track's features) from
    0.1 m rows as from 2 m rows, and only the noise left in it shrinks with more rows."""
    order = PENALTY_ORDER if order is None else order
    return max(n_rows / n_span, 1e-3) * (smoothing / knot_spacing) ** (2 * order)


def difference_operator(n: int, periodic: bool, order: int | None = None):
    """Sparse :data:`PENALTY_ORDER`-th difference operator on ``n`` coefficients (wrapping
    on a circuit)."""
    from scipy import sparse

    k = PENALTY_ORDER if order is None else order
    stencil = np.array([(-1.0) ** (k - j) * math.comb(k, j) for j in range(k + 1)])
    rows = n if periodic else max(n - k, 0)
    r = np.repeat(np.arange(rows), k + 1)
    c = (np.arange(rows)[:, None] + np.arange(k + 1)[None]).ravel()
    if periodic:
        c = c % n
    return sparse.csr_matrix((np.tile(stencil, rows), (r, c)), shape=(rows, n))


def jerk_operator(t: np.ndarray, scale: float):
    """Sparse operator from the coefficients of a cubic spline on the knot vector ``t`` to
    ``scale ** 3`` times its (constant) third derivative on every knot span of positive
    length. On uniform knots ``scale`` apart it is the third difference of the coefficients;
    at the clamped ends of an open track it is the curve's true jerk, where third differences
    of the coefficients (whose Greville abscissae bunch there) would bend the ends."""
    from scipy import sparse

    ops = None
    for k in (3, 2, 1):  # the derivative's coefficients: k (c[i+1] - c[i]) / (t[i+k+1] - t[i+1])
        n = len(t) - 2 * (3 - k) - k - 1
        knots = t[3 - k:len(t) - (3 - k)]
        gap = knots[k + 1:n + k] - knots[1:n]
        scale_i = np.divide(k, gap, out=np.zeros_like(gap), where=gap > 0)
        rows = np.arange(n - 1)
        d = sparse.csr_matrix((np.concatenate([-scale_i, scale_i]),
                               (np.concatenate([rows, rows]), np.concatenate([rows, rows + 1]))),
                              shape=(n - 1, n))
        ops = d if ops is None else d @ ops
    spans = np.diff(t[3:len(t) - 3]) > 0
    return (scale ** 3) * ops.tocsr()[np.flatnonzero(spans)]


def _solve_positions(basis: _Basis, u: np.ndarray, points: np.ndarray, fronts: np.ndarray,
                     w_p: float, w_f: float) -> np.ndarray:
    """Weighted penalized least squares for the ``[n_coef, 3]`` coefficients (module
    docstring), the penalty :func:`_penalty` with :data:`SMOOTHING_M`."""
    from scipy import sparse

    b0 = basis.matrix(u)
    b1 = basis.matrix(u, 1)
    n = basis.n_coef
    gram = (w_p * w_p) * (b0.T @ b0)
    d = basis.penalty()
    rough = sparse.block_diag([(w_p * w_p) * (d.T @ d)] * 3, format="csc")
    blocks = [[None] * 3 for _ in range(3)]
    for a in range(3):
        for b in range(3):
            proj = (1.0 if a == b else 0.0) - fronts[:, a] * fronts[:, b]
            block = (w_f * w_f) * (b1.T @ sparse.diags(proj) @ b1)
            blocks[a][b] = block + gram if a == b else block
    normal = sparse.bmat(blocks, format="csc")
    rhs = (w_p * w_p) * np.concatenate([b0.T @ points[:, a] for a in range(3)])
    interleaved = (np.arange(3)[None] * n + np.arange(n)[:, None]).ravel()
    x = _penalized(normal, rough, rhs, _penalty(len(u), basis.n_span, basis.h, SMOOTHING_M),
                   interleaved)
    return np.stack([x[a * n:(a + 1) * n] for a in range(3)], axis=1)


def _project(basis: _Basis, coef: np.ndarray, u: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Parameters of the points nearest each row near its current parameter (Newton)."""
    for _ in range(4):
        d = _eval(basis, coef, u) - points
        d1 = _eval(basis, coef, u, 1)
        d2 = _eval(basis, coef, u, 2)
        num = np.sum(d * d1, axis=1)
        den = np.sum(d1 * d1, axis=1) + np.sum(d * d2, axis=1)
        step = np.divide(num, den, out=np.zeros_like(num), where=den > 1e-12)
        u = u - np.clip(step, -0.5 * basis.h, 0.5 * basis.h)
        if not basis.periodic:
            u = np.clip(u, 0.0, basis.length)
    return u


def n_spans(length: float, knot_spacing: float, periodic: bool) -> int:
    """Number of knot spans (segments) for a curve of ``length`` m."""
    return max(4 if periodic else 1, int(round(length / knot_spacing)))


def fit_centreline(points: np.ndarray, fronts: np.ndarray, periodic: bool,
                   noise: tuple[float, float, float], knot_spacing: float = KNOT_SPACING_M):
    """Fit the centreline spline to rows (step 2 of the module docstring).

    Parameters
    ----------
    points, fronts : ndarray[N, 3]
        Rows (for a circuit without the repeated last row) and unit Fronts.
    periodic : bool
        A circuit (the curve closes from the last row back to the first).
    noise : tuple
        :func:`estimate_noise`'s ``(sigma_p, sigma_f, sigma_u)``.
    knot_spacing : float
        Arc length (m) between knots.

    Returns
    -------
    basis, coef, u
        The :class:`_Basis`, coefficients ``[n_coef, 3]`` and the rows' parameters (arc
        length along the fitted curve, m).
    """
    sigma_p = max(noise[0], NOISE_FLOOR_M)
    sigma_f = max(noise[1], NOISE_FLOOR_RAD)
    chord = np.linalg.norm(np.diff(points, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(chord)])
    length = float(u[-1]) + (float(np.linalg.norm(points[0] - points[-1])) if periodic else 0.0)
    basis = coef = None
    for rnd in range(3):
        basis = _Basis(length, n_spans(length, knot_spacing, periodic), periodic)
        coef = _solve_positions(basis, u, points, fronts, 1.0 / sigma_p, 1.0 / sigma_f)
        if rnd == 2:
            break
        u = _project(basis, coef, u, points)
        # the new parameter is the arc length at the projection
        u, total = _arc_lengths(basis, coef, u)
        if not basis.periodic:
            u[0], u[-1] = 0.0, total
        length = total
    return basis, coef, u


def bezier_segments(basis: _Basis, coef: np.ndarray) -> np.ndarray:
    """One cubic Bézier per knot span, ``[n_span, 4, 3]`` (the exact Hermite form); joints
    are bit-identical and the handles at a joint collinear."""
    knots = basis.h * np.arange(basis.n_span + 1)
    p = _eval(basis, coef, knots)
    d = _eval(basis, coef, knots, 1)
    if basis.periodic:
        p[-1], d[-1] = p[0], d[0]
    h = basis.h / 3.0
    return np.stack([p[:-1], p[:-1] + h * d[:-1], p[1:] - h * d[1:], p[1:]], axis=1)


def fit_roll(s: np.ndarray, theta: np.ndarray, knots_s: np.ndarray, periodic: bool,
             lap_roll: float = 0.0):
    """The smoothed absolute roll (rad), a function of arc length, from the measured roll
    ``theta`` at arc lengths ``s``; ``knots_s`` are the key points' arc lengths (first 0, last
    the track's length). The import samples it at the key points.

    A penalized least-squares cubic spline in arc length with a knot at every key point
    (clamped; on a circuit periodic on top of ``lap_roll * s / L``, the roll a lap must gain
    for the frame to close exactly, so no up vector steps where the circuit closes);
    the penalty on third differences is :func:`_penalty` with :data:`ROLL_SMOOTHING_M`,
    the same smoother at any row spacing.
    """
    from scipy import sparse
    from scipy.interpolate import BSpline

    length = float(knots_s[-1])
    n_span = len(knots_s) - 1
    if periodic:
        t = np.concatenate([knots_s[-4:-1] - length, knots_s, knots_s[1:4] + length])
        n_coef = n_span
    else:
        t = np.concatenate([[0.0] * 3, knots_s, [length] * 3])
        n_coef = n_span + 3
    x = np.clip(s, 0.0, length)
    m = BSpline.design_matrix(np.minimum(x, length), t, 3).tocoo()
    cols = m.col % n_coef if periodic else m.col
    design = sparse.csr_matrix((m.data, (m.row, cols)), shape=(len(x), n_coef))
    pen = difference_operator(n_coef, True) if periodic else \
        jerk_operator(t, length / n_span)
    trend = lap_roll * x / length if periodic else np.zeros_like(x)
    theta = theta - trend
    gram = (design.T @ design).tocsc()
    rough = (pen.T @ pen).tocsc()
    coef = _penalized(gram, rough, design.T @ theta,
                      _penalty(len(x), n_span, length / n_span, ROLL_SMOOTHING_M))
    spline = BSpline(t, coef[np.arange(n_span + 3) % n_coef] if periodic else coef, 3,
                     extrapolate=False)

    def smooth(at):
        return spline(np.clip(at, 0.0, length)) + (lap_roll * at / length if periodic else 0.0)

    return smooth


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _reference_up(table, s: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """The zero-roll table's up carried from the nearest sample to ``tangent`` at arc lengths
    ``s`` by the smallest rotation."""
    n = int(table.n_samples[0])
    idx = np.clip(np.rint(s / float(table.ds[0])).astype(int), 0, n - 1)
    t_a, r_a = table.tangent[0, idx], table.up[0, idx]
    denom = np.maximum(1.0 + np.sum(t_a * tangent, axis=1), 1e-12)
    r = r_a - (np.sum(r_a * tangent, axis=1) / denom)[:, None] * (t_a + tangent)
    r -= np.sum(r * tangent, axis=1)[:, None] * tangent
    return _unit(r)


def _signed(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sum(np.cross(a, b) * axis, axis=1), np.sum(a * b, axis=1))


def fit_noisy(points: np.ndarray, fronts: np.ndarray, ups: np.ndarray, closing: str,
              noise: tuple[float, float, float], knot_spacing: float, name: str,
              style: str, roll_ds: float = 0.1, max_roll_samples: int = 200_000) -> dict:
    """The whole noisy fit (module docstring): returns ``track`` and, per row, the distance
    to the curve (m), the angle between Front and the curve's tangent and the roll residual
    (rad).

    ``closing`` is :func:`tcoaster.track.nl2fit.detect_closed`'s answer (after any override):
    ``"repeat"`` (the last row repeats the first; it is left out of the position fit),
    ``"gap"`` (a periodic spline bridges the ends) or ``"open"``. (:mod:`~tcoaster.track.nl2fit`
    passes ``"repeat"`` for every circuit: it closes a gap with a copy of the first row.)
    """
    from ..geometry.table import build_table, roll_at, roll_profile
    from .model import Segment, Track

    periodic = closing != "open"
    n_pos = len(points) - 1 if closing == "repeat" else len(points)
    basis, coef, u = fit_centreline(points[:n_pos], fronts[:n_pos], periodic, noise,
                                    knot_spacing)
    ctrl = np.round(bezier_segments(basis, coef), 9)
    segs = [Segment(tuple(c[0]), tuple(c[1]), tuple(c[2]), tuple(c[3])) for c in ctrl]
    flat = Track(name, tuple(segs), closed=periodic, up_vector=tuple(float(x) for x in ups[0]),
                 style=style, roll_interpolation="smooth")
    table = build_table(flat, ds=max(roll_ds, basis.length / max_roll_samples))
    length = float(table.length[0])
    s = u.copy()
    if closing == "repeat":
        s = np.concatenate([s, [length]])
    s = s * (length / basis.length)  # the table's arc length (agrees to ~1e-9)
    tangent = _unit(_eval(basis, coef, u, 1))
    if closing == "repeat":
        tangent = np.vstack([tangent, tangent[:1]])
    ref = _reference_up(table, s, tangent)
    want = _unit(ups - np.sum(ups * tangent, axis=1)[:, None] * tangent)
    theta = np.unwrap(_signed(ref, want, tangent))
    n_seg = len(segs)
    knots_s = np.concatenate([table.seg_start[0, :n_seg], [length]])
    lap_roll = 0.0
    if periodic:  # the roll that closes the frame exactly, the number of turns from the rows
        n_t = int(table.n_samples[0])
        gap = float(_signed(table.up[0, n_t - 1:n_t], table.up[0, :1], table.tangent[0, :1])[0])
        lap_roll = gap + 2.0 * math.pi * round((theta[-1] - theta[0] - gap) / (2.0 * math.pi))
    smooth = fit_roll(s, theta, knots_s, periodic, lap_roll)
    values = smooth(knots_s)
    if periodic:
        values[-1] = values[0] + lap_roll
    start_up = table.up[0, 0]
    t0 = table.tangent[0, 0]
    up0 = math.cos(values[0]) * start_up + math.sin(values[0]) * np.cross(t0, start_up)
    rolls = np.degrees(np.diff(values))
    segs = [seg.replace(roll_deg=round(float(r), 9) + 0.0) for seg, r in zip(segs, rolls)]
    track = flat.replace(segments=tuple(segs), up_vector=tuple(float(x) for x in up0))
    # residuals against the rows
    seg_len = np.diff(knots_s)
    profile = roll_profile([track], np.array([0, n_seg]), seg_len, np.radians(rolls))
    g = np.clip(np.searchsorted(knots_s, s, side="right") - 1, 0, n_seg - 1)
    frac = np.clip((s - knots_s[g]) / seg_len[g], 0.0, 1.0)
    rebuilt = values[0] + roll_at(profile, np.radians(rolls), seg_len, g, frac)
    dist = np.linalg.norm(_eval(basis, coef, u) - points[:n_pos], axis=1)
    front_cos = np.clip(np.sum(tangent * fronts, axis=1), -1.0, 1.0)
    return {"track": track, "distance": dist, "front": np.arccos(front_cos),
            "roll": theta - rebuilt}
