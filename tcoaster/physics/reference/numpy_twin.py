"""NumPy reference of the train physics: the kernel's equations, vectorized over variants.

:func:`simulate_numpy` runs the same model as :func:`tcoaster.physics.simulate` (same tables,
same integrators, same stopping and behaviour rules, same g-forces) with one Python loop over
time steps and NumPy arrays over variants. It is the tests' oracle (agreement 1e-9) and the
benchmark's baseline. :func:`simulate_python` (:mod:`tcoaster.physics.reference.python_loop`, re-exported
here) is a plain-Python loop over one variant, the benchmark's slowest baseline.

The step (:func:`_steps`) runs the kernel's stages in the kernel's order, one function each,
named as in :mod:`tcoaster.kernels.physics` without the ``func_`` prefix (``_wait_in_station``,
``_integrate``, ``_constrain``, ``_count_step``, ``_step_gforces``, ``_end_run``), on the same
:class:`~tcoaster.physics.simulation.Run` groups the kernel reads. Unlike the kernel it keeps
no memo: it evaluates the forces afresh at every stage, which checks the kernel's reuse.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...kernels import physics as kp
from ..simulation import Results, Run, finish, setup


def _wrap(s, length, closed):
    return np.where(closed > 0.5, s - length * np.floor(s / length), s)


def _interval(sw, ds, n):
    return np.clip(np.floor(sw / ds).astype(np.int64), 0, n.astype(np.int64) - 2)


class _Model:
    """The run's tables gathered per variant (track of each variant)."""

    def __init__(self, run: Run):
        track, var = run.track, run.variants
        self.track, self.car, self.cfg = track, var.car, run.cfg
        k = var.vtrack.astype(np.int64)
        self.k = k
        self.ds = track.tk[k, 0]
        self.length = track.tk[k, 1]
        self.closed = track.tk[k, 2]
        self.n = track.tk[k, 3]
        self.ncar = var.vncar.astype(np.int64)
        self.cmax = int(self.ncar.max())
        self.vp = var.vpar
        self.mass = var.vmass
        self.dt = run.cfg[kp.CFG_DT]
        self.thesis = run.cfg[kp.CFG_FRICTION] > 0.5
        self.nseg = track.n_seg[k].astype(np.int64)
        self.seats = var.seat[:int(run.cfg[kp.CFG_NSEAT])]
        self.dkb = var.seat_dkb.reshape(track.sc.shape[:2]) if len(self.seats) else None

    def locate(self, s):
        sw = _wrap(s, self.length, self.closed)
        i = _interval(sw, self.ds, self.n)
        w = (sw - i * self.ds) / self.ds
        return sw, i, w

    def sc(self, i, w, f):
        a = self.track.sc
        return a[self.k, i, f] + w * (a[self.k, i + 1, f] - a[self.k, i, f])

    def segment(self, i, sw):
        g = self.track.samp_seg[self.k, i].astype(np.int64)
        start = self.track.seg_start
        for _ in range(start.shape[1]):
            nxt = np.minimum(g + 1, start.shape[1] - 1)
            move = (g + 1 < self.nseg) & (sw >= start[self.k, nxt])
            if not move.any():
                break
            g = np.where(move, g + 1, g)
        return g

    def back(self, c, s):
        """Car ``c``'s back point and its d/ds for a train front at ``s`` (``func_car_back``)."""
        fw = _wrap(s, self.length, self.closed)
        i = _interval(fw, self.ds, self.n)
        w = (fw - i * self.ds) / self.ds
        d0 = self.track.chain[self.k, i, c]
        d1 = self.track.chain[self.k, i + 1, c]
        return s - (d0 + w * (d1 - d0)), 1.0 - (d1 - d0) / self.ds

    def hermite_d(self, i, w):
        sc, k, ds = self.track.sc, self.k, self.ds
        y0, m0 = sc[k, i, kp.SC_Y], sc[k, i, kp.SC_TY]
        y1, m1 = sc[k, i + 1, kp.SC_Y], sc[k, i + 1, kp.SC_TY]
        return ((6 * w * w - 6 * w) * (y0 - y1) / ds + (3 * w * w - 4 * w + 1) * m0
                + (3 * w * w - 2 * w) * m1)

    def hermite(self, i, w, a, f, fd):
        ds = self.ds
        y0, m0 = a[self.k, i, f], a[self.k, i, fd]
        y1, m1 = a[self.k, i + 1, f], a[self.k, i + 1, fd]
        w2 = w * w
        w3 = w2 * w
        return ((2 * w3 - 3 * w2 + 1) * y0 + (w3 - 2 * w2 + w) * ds * m0
                + (-2 * w3 + 3 * w2) * y1 + (w3 - w2) * ds * m1)

    def eval(self, s, v, phase):
        """Same as ``func_eval``: ``(F_drive, F_resist, F_static, lift_vmin, n_station,
        back_of_last, M)``."""
        vp, track, k = self.vp, self.track, self.k
        mu, grav = vp[:, kp.VP_MU], vp[:, kp.VP_G]
        zero = np.zeros_like(s)
        f_drive, f_res, f_stat, n_station, total_m = zero.copy(), zero.copy(), zero.copy(), \
            zero.copy(), zero.copy()
        lift = np.full_like(s, -1.0)
        f, fp, b = s.copy(), np.ones_like(s), s.copy()
        for c in range(self.cmax):
            on = c < self.ncar
            bc, bp = self.back(c, s)
            b = np.where(on, bc, b)
            sig = 0.5 * (f + bc)
            sigp = 0.5 * (fp + bp)
            m = self.mass[:, c]
            total_m += np.where(on, m, 0.0)
            sw, i, w = self.locate(sig)
            dy = self.hermite_d(i, w)
            ku, kb = self.sc(i, w, kp.SC_KU), self.sc(i, w, kp.SC_KB)
            uy, by = self.sc(i, w, kp.SC_UY), self.sc(i, w, kp.SC_BY)
            nu = m * (v * v * ku + grav * uy)
            nb = m * (v * v * kb + grav * by)
            nu0 = m * grav * uy
            nb0 = m * grav * by
            roll = mu * (np.abs(nu) + np.abs(nb))
            roll0 = mu * (np.abs(nu0) + np.abs(nb0))
            if self.thesis:
                ws = self.car[c, 2]
                roll = mu * m * grav * (ws * np.abs(uy) + 0.5 * ws * np.abs(by))
                roll0 = roll
                nu, nb = nu0, nb0
            n_abs = np.sqrt(nu * nu + nb * nb)
            fd_c = -m * grav * dy
            fr_c = roll
            g = self.segment(i, sw)
            beh = track.seg_beh[k, g]
            par = track.seg_par[k, g]
            fd_c = fd_c + np.where(beh == kp.B_BOOST, par[:, 3] * vp[:, kp.VP_BOOST], 0.0)
            brake = (beh == kp.B_BRAKE) & (np.abs(v) > par[:, 1])
            fr_c = fr_c + np.where(brake, par[:, 0] * vp[:, kp.VP_BRAKE] * n_abs, 0.0)
            lift_c = np.where(beh == kp.B_LIFT, par[:, 2] * vp[:, kp.VP_LIFT], -1.0)
            st = (beh == kp.B_STATION) | (beh == kp.B_SHUTTLE)
            vmin_st = par[:, 2] * vp[:, kp.VP_LIFT]
            n_station += np.where(on & st, 1.0, 0.0)
            arr = st & (phase == kp.PH_ARRIVING) & (v > vmin_st)
            fr_c = fr_c + np.where(arr, par[:, 0] * vp[:, kp.VP_BRAKE] * n_abs, 0.0)
            dep = st & (phase == kp.PH_DEPARTING)
            fd_c = fd_c + np.where(dep & (beh == kp.B_SHUTTLE),
                                   par[:, 3] * vp[:, kp.VP_BOOST], 0.0)
            lift_c = np.where(dep & (beh == kp.B_STATION), vmin_st, lift_c)
            lift = np.where(on, np.maximum(lift, lift_c), lift)
            f_drive += np.where(on, fd_c * sigp, 0.0)
            f_res += np.where(on, fr_c * sigp, 0.0)
            f_stat += np.where(on, roll0 * sigp, 0.0)
            f = np.where(on, bc - self.car[c, 1], f)
            fp = np.where(on, bp, fp)
        f_res = f_res + 0.5 * self.cfg[kp.CFG_RHO] * vp[:, kp.VP_CDA] * v * v
        return f_drive, f_res, f_stat, lift, n_station, b, total_m

    @staticmethod
    def accel(ev, v):
        fd, fr, fs, m = ev[0], ev[1], ev[2], ev[6]
        excess = np.maximum(np.abs(fd) - fs, 0.0)
        excess = np.where(fd < 0.0, -excess, excess)
        return np.where(v > 0.0, (fd - fr) / m, np.where(v < 0.0, (fd + fr) / m, excess / m))

    def gforces(self, s, v, a_t, gst, gvalid):
        """Same as ``func_gforces`` (columns of the returned tuple likewise)."""
        vp, geo, dt = self.vp, self.track.geo, self.dt
        grav, h = vp[:, kp.VP_G], vp[:, kp.VP_H]
        diff = self.cfg[kp.CFG_GMETHOD] > 0.5
        nv = s.shape[0]
        gv_max, gv_min = np.full(nv, -1e300), np.full(nv, 1e300)
        gl_max, glo_max, neg, energy = (np.zeros(nv) for _ in range(4))
        gv0, gl0, glo0 = np.zeros(nv), np.zeros(nv), np.zeros(nv)
        valid = np.ones(nv) if not diff else np.where(gvalid >= 2, 1.0, 0.0)
        f, fp = s.copy(), np.ones_like(s)
        rows = np.arange(nv)
        for c in range(self.cmax):
            on = c < self.ncar
            bc, bp = self.back(c, s)
            sig = 0.5 * (f + bc)
            m = self.mass[:, c]
            sw, i, w = self.locate(sig)
            y = self.hermite(i, w, self.track.sc, kp.SC_Y, kp.SC_TY)
            energy += np.where(on, m * (0.5 * v * v + grav * y), 0.0)
            if not diff:
                col = {q: self.sc(i, w, q) for q in _HEARTLINE_COLUMNS}
                hf = h * self.cfg[kp.CFG_TRACE_G]  # the trace's g: track or heartline
                gvt, glt, glot = _heartline_g(col, v, a_t, grav, hf)
                gv, gl, glo = _heartline_g(col, v, a_t, grav, h)
            else:
                p_track = np.stack([self.hermite(i, w, geo, q, 3 + q) for q in range(3)], -1)
                p_up = np.stack([self.hermite(i, w, geo, 6 + q, 9 + q) for q in range(3)], -1)
                out = []
                for slot, hh in ((c, h), (kp.MAX_CARS, h * self.cfg[kp.CFG_TRACE_G])):
                    use = on if slot == c else (on & (c == 0))
                    pnt = p_track + hh[:, None] * p_up
                    vh = (pnt - gst[:, slot, 0:3]) / dt
                    acc_v = (vh - gst[:, slot, 3:6]) / dt
                    acc_v[:, 1] += grav
                    sp, ip, wp = self.locate(gst[:, slot, 6])
                    tt = self._lerp_vec(ip, wp, 3)
                    uu = self._lerp_vec(ip, wp, 6)
                    uu = uu - (uu * tt).sum(-1, keepdims=True) * tt
                    uu = uu / np.linalg.norm(uu, axis=-1, keepdims=True)
                    bv = np.cross(uu, tt)
                    ok = gvalid >= 2
                    out.append(tuple(np.where(ok, (acc_v * e).sum(-1) / grav, 0.0)
                                     for e in (uu, bv, tt)))
                    new = gst[:, slot].copy()
                    new[:, 0:3] = pnt
                    new[:, 3:6] = np.where((gvalid >= 1)[:, None], vh, gst[:, slot, 3:6])
                    new[:, 6] = sig
                    gst[rows[use], slot] = new[use]
                (gv, gl, glo), (gvt, glt, glot) = out
            take = on & (valid > 0.5)
            gv_max = np.where(take, np.maximum(gv_max, gv), gv_max)
            gv_min = np.where(take, np.minimum(gv_min, gv), gv_min)
            gl_max = np.where(take, np.maximum(gl_max, np.abs(gl)), gl_max)
            glo_max = np.where(take, np.maximum(glo_max, np.abs(glo)), glo_max)
            neg = np.where(take & (gv < 0.0), 1.0, neg)
            if c == 0:
                gv0, gl0, glo0 = gvt, glt, glot
            f = np.where(on, bc - self.car[c, 1], f)
            fp = np.where(on, bp, fp)
        return gv_max, gv_min, gl_max, glo_max, neg, energy, gv0, gl0, glo0, valid

    def seat_gforces(self, s, v, a_t):
        """Same as ``func_seat_pass``: per seat ``j`` the max and min of the three g over the
        cars ``[nv, n_seats, 6]`` (``SA_*`` order), whether some car's vertical g < 0
        ``[nv, n_seats]``, and the first car's first seat's ``(g_vert, g_lat, g_long)``."""
        vp = self.vp
        grav = vp[:, kp.VP_G]
        nv, ns = s.shape[0], len(self.seats)
        ext = np.empty((nv, ns, 6))
        ext[..., 0::2], ext[..., 1::2] = -np.inf, np.inf
        neg = np.zeros((nv, ns), dtype=bool)
        first = None
        v2 = v * v
        for c, on, i, w in self.mass_points(s):
            sc = {q: self.sc(i, w, q) for q in _SEAT_COLUMNS}
            dkb = self.seat_dkb(i, w)
            for j, (left, up) in enumerate(self.seats):
                gv, gl, glo = _seat_g(sc, dkb, v2, a_t, grav, left, up)
                for q, g in enumerate((gv, gl, glo)):
                    ext[:, j, 2 * q] = np.where(on, np.maximum(ext[:, j, 2 * q], g),
                                                ext[:, j, 2 * q])
                    ext[:, j, 2 * q + 1] = np.where(on, np.minimum(ext[:, j, 2 * q + 1], g),
                                                    ext[:, j, 2 * q + 1])
                neg[:, j] |= on & (gv < 0.0)
                if c == 0 and j == 0:
                    first = (gv, gl, glo)
        return ext, neg, first

    def mass_points(self, s):
        """For train fronts ``s``: each car's ``(c, on, i, w)`` -- its index, whether the
        variant has it, and its mass point's sample interval and weight (the kernel's
        ``func_car_mass_points``)."""
        f = s.copy()
        for c in range(self.cmax):
            on = c < self.ncar
            bc, _ = self.back(c, s)
            _, i, w = self.locate(0.5 * (f + bc))
            yield c, on, i, w
            f = np.where(on, bc - self.car[c, 1], f)

    def seat_dkb(self, i, w):
        """``kb'`` interpolated at interval ``i``, weight ``w`` (the seats' own table)."""
        d0, d1 = self.dkb[self.k, i], self.dkb[self.k, i + 1]
        return d0 + w * (d1 - d0)

    def record_row(self, s, v, a_t, g0):
        """Same as ``func_record_gforces`` but the time (column 0, set by the caller): a g
        record row ``[nv, 4 + cmax (3 + 3 n_seats)]`` (the trace's g ``g0``, then per car its
        heartline g and each seat's; NaN past a variant's last car)."""
        vp = self.vp
        grav, h = vp[:, kp.VP_G], vp[:, kp.VP_H]
        ns = len(self.seats)
        out = np.full((s.shape[0], 4 + self.cmax * 3 * (1 + ns)), np.nan)
        out[:, 1:4] = np.stack(g0, -1)
        v2 = v * v
        for c, on, i, w in self.mass_points(s):
            sc = {q: self.sc(i, w, q) for q in range(kp.NSC)}
            base = 4 + c * 3 * (1 + ns)
            cols = list(_heartline_g(sc, v, a_t, grav, h))
            if ns:
                dkb = self.seat_dkb(i, w)
                for left, up in self.seats:
                    cols += list(_seat_g(sc, dkb, v2, a_t, grav, left, up))
            out[:, base:base + len(cols)] = np.where(on[:, None], np.stack(cols, -1), np.nan)
        return out

    def _lerp_vec(self, i, w, f):
        geo = self.track.geo
        a = geo[self.k, i, f:f + 3]
        out = a + w[:, None] * (geo[self.k, i + 1, f:f + 3] - a)
        return out / np.linalg.norm(out, axis=-1, keepdims=True)



#: The interpolated per-sample scalars a seat's g needs (:func:`_seat_g`).
_HEARTLINE_COLUMNS = (kp.SC_KU, kp.SC_KB, kp.SC_UY, kp.SC_BY, kp.SC_TY, kp.SC_DDUU,
                      kp.SC_DUB, kp.SC_DDUB, kp.SC_DUT, kp.SC_DDUT)


def _heartline_g(sc, v, a_t, grav, h):
    """``(g_vert, g_lat, g_long)`` ``h`` m above the track from the interpolated scalars ``sc``
    (column -> values): ``kernels.train.func_heartline_g``'s formula,
    ``f = a_t t + v^2 (kappa + h u'') + a_t h u' - g_vec`` on (u, b, t), over ``grav``."""
    v2 = v * v
    return ((v2 * (sc[kp.SC_KU] + h * sc[kp.SC_DDUU]) + grav * sc[kp.SC_UY]) / grav,
            (a_t * h * sc[kp.SC_DUB] + v2 * (sc[kp.SC_KB] + h * sc[kp.SC_DDUB])
             + grav * sc[kp.SC_BY]) / grav,
            (a_t * (1.0 + h * sc[kp.SC_DUT]) + v2 * h * sc[kp.SC_DDUT]
             + grav * sc[kp.SC_TY]) / grav)


_SEAT_COLUMNS = (kp.SC_KU, kp.SC_KB, kp.SC_DUB, kp.SC_DDUU, kp.SC_DDUB, kp.SC_DDUT, kp.SC_UY,
                 kp.SC_BY, kp.SC_TY)


def _seat_g(sc, dkb, v2, a_t, grav, left, up):
    """``(g_vert, g_lat, g_long)`` at the seat ``(left, up)`` from the interpolated scalars
    ``sc`` (column -> values) and ``kb'``: ``kernels.train.func_seat_gforces``'s formulas,
    ``q'' = a_t (t + up u' + left b') + v^2 (t' + up u'' + left b'')``."""
    ku, kb, tau = sc[kp.SC_KU], sc[kp.SC_KB], sc[kp.SC_DUB]
    gv = (v2 * (ku + up * sc[kp.SC_DDUU] - left * (sc[kp.SC_DDUB] + 2.0 * ku * kb))
          - a_t * left * tau + grav * sc[kp.SC_UY]) / grav
    gl = (v2 * (kb + up * sc[kp.SC_DDUB] - left * (kb * kb + tau * tau))
          + a_t * up * tau + grav * sc[kp.SC_BY]) / grav
    glo = (a_t * (1.0 - up * ku - left * kb)
           + v2 * (up * sc[kp.SC_DDUT] + left * (tau * ku - dkb)) + grav * sc[kp.SC_TY]) / grav
    return gv, gl, glo

@dataclass
class _Step:
    """One step's arrays over all variants: the kernel's ``Ride`` fields that the step
    changes and its ``Step`` scratch values (the stages below update them in place).

    ``active``: variants that still simulate; ``phase``: the phase at the step's start,
    ``new_phase``: the phase after it; ``waiting``: waiting in a station at the start;
    ``constrained``: a lift, station or stop set the speed; ``event``: ``END_*`` codes.
    """

    active: np.ndarray
    s: np.ndarray
    v: np.ndarray
    s_old: np.ndarray
    v_old: np.ndarray
    phase: np.ndarray
    new_phase: np.ndarray
    waiting: np.ndarray
    timer: np.ndarray
    ndisp: np.ndarray
    target: np.ndarray
    stseg: np.ndarray
    left: np.ndarray
    constrained: np.ndarray
    event: np.ndarray
    a_t: np.ndarray | None = None


def _start_step(st: np.ndarray, active: np.ndarray) -> _Step:
    """A step's arrays from the state rows ``st`` (``func_start_step``)."""
    s, v = st[:, kp.ST_S].copy(), st[:, kp.ST_V].copy()
    phase = st[:, kp.ST_PHASE].astype(np.int64)
    return _Step(active=active, s=s, v=v, s_old=s.copy(), v_old=v.copy(), phase=phase,
                 new_phase=phase, waiting=phase == kp.PH_WAITING, timer=st[:, kp.ST_TIMER],
                 ndisp=st[:, kp.ST_NDISP], target=st[:, kp.ST_TARGET],
                 stseg=st[:, kp.ST_STSEG].astype(np.int64), left=st[:, kp.ST_LEFT],
                 constrained=np.zeros(len(s), dtype=bool),
                 event=np.full(len(s), kp.END_NONE))


def _wait_in_station(model: _Model, step: _Step, cfg: np.ndarray) -> None:
    """Trains waiting in a station stay at rest, then depart (``func_wait_in_station``)."""
    dt, waiting = model.dt, step.waiting
    step.timer = step.timer + np.where(waiting, dt, 0.0)
    go = waiting & (step.timer >= cfg[kp.CFG_WAIT] - 1e-9 * dt)
    step.ndisp = step.ndisp + np.where(go, 1.0, 0.0)
    step.new_phase = np.where(go, kp.PH_DEPARTING, step.phase)
    step.v = np.where(waiting, 0.0, step.v)
    step.constrained |= waiting


def _damping(model: _Model, v):
    """The linearly implicit drag's factor ``1 / (1 + dt rho CdA |v| / M)``
    (``func_integrate``)."""
    drag_c = model.dt * model.cfg[kp.CFG_RHO] * model.vp[:, kp.VP_CDA] * \
        (1.0 / model.vp[:, kp.VP_MASS])
    return 1.0 / (1.0 + drag_c * np.abs(v))


def _integrator_step(model: _Model, s, v, a0, phase, integ: int):
    """``(s1, v1)`` after one step of the run's integrator (``func_integrator_step``)."""
    dt = model.dt
    if integ == kp.INT_RK4:
        v2 = v + 0.5 * dt * a0
        a2 = model.accel(model.eval(s + 0.5 * dt * v, v2, phase), v2)
        v3 = v + 0.5 * dt * a2
        a3 = model.accel(model.eval(s + 0.5 * dt * v2, v3, phase), v3)
        v4 = v + dt * a3
        a4 = model.accel(model.eval(s + dt * v3, v4, phase), v4)
        return s + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4), \
            v + dt / 6.0 * (a0 + 2.0 * a2 + 2.0 * a3 + a4)
    damp = _damping(model, v)
    if integ == kp.INT_EULER:
        return s + dt * v, v + dt * a0 * damp
    v1 = v + dt * a0 * damp
    return s + dt * v1, v1


def _stop_at_turn(model: _Model, s, v, a0, s1, v1, phase):
    """Trains whose speed would reverse stop where they turn if the holding friction can
    keep them there (``func_stop_at_turn``)."""
    flip = (v != 0.0) & ((v1 == 0.0) | ((v1 > 0.0) != (v > 0.0)))
    if flip.any():
        evs = model.eval(s1, np.zeros_like(s1), phase)
        hold = flip & (np.abs(evs[0]) <= evs[2])
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(a0 != 0.0, np.minimum(model.dt, np.abs(v / a0)), model.dt)
        s1 = np.where(hold, s + 0.5 * v * tau, s1)
        v1 = np.where(hold, 0.0, v1)
    return s1, v1


def _integrate(model: _Model, run: Run, step: _Step, integ: int) -> None:
    """Move the trains that are not waiting by one step and book the energy lost
    (``func_integrate``)."""
    s, v_old, phase = step.s, step.v_old, step.phase
    ev0 = model.eval(s, v_old, phase)
    a0 = model.accel(ev0, v_old)
    s1, v1 = _integrator_step(model, s, v_old, a0, phase, integ)
    s1, v1 = _stop_at_turn(model, s, v_old, a0, s1, v1, phase)
    damp = _damping(model, v_old)
    f_res = ev0[1] if integ == kp.INT_RK4 else \
        np.maximum(ev0[1] * damp + np.sign(v_old) * ev0[0] * (1.0 - damp), 0.0)
    path = np.abs(s1 - s)
    if integ != kp.INT_RK4:
        stop = (v1 == 0.0) & (v_old != 0.0)
        path = np.where(stop, path, 0.5 * (np.abs(v_old) + np.abs(v1)) * model.dt)
    stable = np.abs(v1) <= kp.SPEED_LIMIT
    unstable = ~step.waiting & ~stable
    step.event = np.where(unstable, kp.END_UNSTABLE, step.event)
    moving = step.active & ~step.waiting & stable
    with np.errstate(invalid="ignore", over="ignore"):
        run.carry.acc[:, kp.AC_ELOST] += np.where(moving, f_res * path, 0.0)
    step.s = np.where(step.waiting | unstable, s, s1)
    step.v = np.where(step.waiting, 0.0, np.where(unstable, v_old, v1))


def _station(model: _Model, step: _Step, norm: np.ndarray, ev1) -> None:
    """Arriving, carried, stopping and departing trains (``func_station``); ``norm``: the
    variants that neither wait nor ran off."""
    s, closed, track, k = step.s, model.closed, model.track, model.k
    sw, i_f, _ = model.locate(s)
    g_f = model.segment(i_f, sw)
    b_f = track.seg_beh[k, g_f]
    front_st = ((b_f == kp.B_STATION) | (b_f == kp.B_SHUTTLE)) & (sw >= 0.0)
    arrive = norm & (step.phase == kp.PH_RUNNING) & front_st & (step.v > 0.0)
    step.new_phase = np.where(arrive, kp.PH_ARRIVING, step.new_phase)
    step.stseg = np.where(arrive, g_f, step.stseg)
    step.target = np.where(arrive, s + (track.run_end[k, g_f] - sw), step.target)
    arr = norm & (step.new_phase == kp.PH_ARRIVING)
    vmin_st = track.seg_par[k, step.stseg, 2] * model.vp[:, kp.VP_LIFT]
    carry = arr & (step.v < vmin_st)
    step.v = np.where(carry, vmin_st, step.v)
    step.constrained |= carry
    stop = arr & ((s >= step.target) | (step.v <= 0.0))
    step.s = np.where(stop & (s >= step.target), step.target, s)
    step.v = np.where(stop, 0.0, step.v)
    step.constrained |= stop
    step.new_phase = np.where(stop, kp.PH_WAITING, step.new_phase)
    step.timer = np.where(stop, 0.0, step.timer)
    step.event = np.where(stop & (step.left > 0.5) & (closed < 0.5), kp.END_COMPLETED,
                          step.event)
    dep = norm & (step.new_phase == kp.PH_DEPARTING) & (ev1[4] == 0.0) & ~front_st
    step.new_phase = np.where(dep, kp.PH_RUNNING, step.new_phase)
    step.left = np.where(dep, 1.0, step.left)


def _constrain(model: _Model, step: _Step, st: np.ndarray) -> None:
    """Forces at the new state, then the end checks and the speed constraints: running off
    an open track, lifts, stations, a completed lap, a stall (``func_constrain``)."""
    ev1 = model.eval(step.s, step.v, step.phase)
    closed, length = model.closed, model.length
    unstable = step.event == kp.END_UNSTABLE
    off = ~step.waiting & ~unstable & (closed < 0.5) & ((step.s > length) | (ev1[5] < 0.0))
    step.event = np.where(off, kp.END_RAN_OFF, step.event)
    norm = ~step.waiting & ~off & ~unstable
    lift = norm & (ev1[3] >= 0.0) & (step.v < ev1[3])
    step.v = np.where(lift, ev1[3], step.v)
    step.constrained |= lift
    _station(model, step, norm, ev1)
    lap = norm & (closed > 0.5) & (step.s - st[:, kp.ST_SSTART] >= length)
    step.event = np.where(lap, kp.END_COMPLETED, step.event)
    running = (step.new_phase == kp.PH_RUNNING) | (step.new_phase == kp.PH_DEPARTING)
    stall = norm & running & (step.v == 0.0) & (step.v_old == 0.0) & (step.s == step.s_old)
    step.event = np.where(stall, kp.END_STALLED, step.event)


def _count_step(model: _Model, run: Run, step: _Step) -> None:
    """The step's tangential acceleration, distance and speed extremes (``func_count_step``)."""
    ac, a = run.carry.acc, step.active
    step.a_t = np.where(step.constrained, 0.0, (step.v - step.v_old) / model.dt)
    ds = np.abs(step.s - step.s_old)
    ac[:, kp.AC_DIST] += np.where(a, ds, 0.0)
    speed = np.maximum(np.abs(step.v), ds * (1.0 / model.dt))  # and the step's mean speed
    ac[:, kp.AC_VMAX] = np.where(a, np.maximum(ac[:, kp.AC_VMAX], speed), ac[:, kp.AC_VMAX])
    run_ok = a & (step.new_phase == kp.PH_RUNNING)
    ac[:, kp.AC_VMIN] = np.where(run_ok, np.minimum(ac[:, kp.AC_VMIN], np.abs(step.v)),
                                 ac[:, kp.AC_VMIN])
    ac[:, kp.AC_NRUN] += np.where(run_ok, 1.0, 0.0)


def _step_gforces(model: _Model, run: Run, step: _Step) -> None:
    """The step's g-forces and energy folded into the totals and the state
    (``func_step_gforces``); variants that ran off keep their velocity-difference memory."""
    st, ac, gst, dt = run.carry.state, run.carry.acc, run.carry.gst, model.dt
    gst_before = gst.copy()
    gf = model.gforces(step.s, step.v, step.a_t, gst, st[:, kp.ST_GVALID])
    gact = step.active & (step.event != kp.END_RAN_OFF) & (step.event != kp.END_UNSTABLE)
    if gst.shape[0] == len(step.s):
        gst[~gact] = gst_before[~gact]
    ok = gact & (gf[9] > 0.5)
    ac[:, kp.AC_GVMAX] = np.where(ok, np.maximum(ac[:, kp.AC_GVMAX], gf[0]),
                                  ac[:, kp.AC_GVMAX])
    ac[:, kp.AC_GVMIN] = np.where(ok, np.minimum(ac[:, kp.AC_GVMIN], gf[1]),
                                  ac[:, kp.AC_GVMIN])
    ac[:, kp.AC_GLAT] = np.where(ok, np.maximum(ac[:, kp.AC_GLAT], gf[2]), ac[:, kp.AC_GLAT])
    ac[:, kp.AC_GLONG] = np.where(ok, np.maximum(ac[:, kp.AC_GLONG], gf[3]),
                                  ac[:, kp.AC_GLONG])
    ac[:, kp.AC_AIR] += np.where(ok, gf[4] * dt, 0.0)
    for col, j in ((kp.ST_GV0, 6), (kp.ST_GL0, 7), (kp.ST_GLO0, 8)):
        st[:, col] = np.where(ok, gf[j], st[:, col])
    if len(model.seats):
        ext, neg, first = model.seat_gforces(step.s, step.v, step.a_t)
        sa = run.carry.sacc
        sa[..., 0:6:2] = np.where(ok[:, None, None], np.maximum(sa[..., 0:6:2], ext[..., 0::2]),
                                  sa[..., 0:6:2])
        sa[..., 1:6:2] = np.where(ok[:, None, None], np.minimum(sa[..., 1:6:2], ext[..., 1::2]),
                                  sa[..., 1:6:2])
        sa[..., kp.SA_AIR] += np.where(ok[:, None] & neg, dt, 0.0)
        if run.cfg[kp.CFG_TRACE_SEAT] > 0.5:
            for col, g in zip((kp.ST_GV0, kp.ST_GL0, kp.ST_GLO0), first):
                st[:, col] = np.where(ok, g, st[:, col])
    st[:, kp.ST_E] = np.where(gact, gf[5], st[:, kp.ST_E])


def _end_run(model: _Model, run: Run, step: _Step, steps: np.ndarray) -> None:
    """First end states and their times; stop the variants whose run ended
    (``func_end_run``)."""
    st, cfg, a, event = run.carry.state, run.cfg, step.active, step.event
    endst = st[:, kp.ST_END]
    first = a & (event != kp.END_NONE) & ((endst == kp.END_NONE) |
                                          (event == kp.END_UNSTABLE))
    st[:, kp.ST_ENDT] = np.where(first, steps * model.dt, st[:, kp.ST_ENDT])
    st[:, kp.ST_END] = np.where(first, event, endst)
    stop_run = a & (event != kp.END_NONE) & ((cfg[kp.CFG_CONTINUE] < 0.5) |
                                             (event == kp.END_RAN_OFF) |
                                             (event == kp.END_UNSTABLE))
    st[:, kp.ST_DONE] = np.where(stop_run, 1.0, st[:, kp.ST_DONE])


def _store(model: _Model, run: Run, step: _Step, steps: np.ndarray) -> None:
    """Write the active variants' new state back (``func_store_ride``)."""
    st = run.carry.state
    upd = {kp.ST_S: step.s, kp.ST_V: step.v, kp.ST_PHASE: step.new_phase,
           kp.ST_TIMER: step.timer, kp.ST_TARGET: step.target, kp.ST_LEFT: step.left,
           kp.ST_NDISP: step.ndisp, kp.ST_STSEG: step.stseg, kp.ST_STEPS: steps,
           kp.ST_A: step.a_t, kp.ST_GVALID: np.minimum(st[:, kp.ST_GVALID] + 1, 2)}
    for col, val in upd.items():
        st[:, col] = np.where(step.active, val, st[:, col])
    st[:, kp.ST_T] = st[:, kp.ST_STEPS] * model.dt


def _record_row(model: _Model, run: Run, step: _Step, active: np.ndarray):
    """The g record row of every active variant whose step count is a multiple of the record
    interval, that ended in this step or reached the run's last step (not after running
    off or an unstable step), NaN elsewhere (``func_record_gforces``), and its row index
    ``ceil(steps / g_every) - 1`` (-1: none)."""
    st, k = run.carry.state, run.g_every
    steps = st[:, kp.ST_STEPS]
    write = active & (step.event != kp.END_RAN_OFF) & (step.event != kp.END_UNSTABLE) & \
        ((steps % k == 0) | (st[:, kp.ST_DONE] > 0.5) | (steps == run.n_total))
    g0 = (st[:, kp.ST_GV0], st[:, kp.ST_GL0], st[:, kp.ST_GLO0])
    row = model.record_row(st[:, kp.ST_S], st[:, kp.ST_V], st[:, kp.ST_A], g0)
    row[:, 0] = steps * model.dt
    row[~write] = np.nan
    n_steps = steps.astype(np.int64)
    return np.where(write, (n_steps + k - 1) // k - 1, -1), row


def _steps(model: _Model, run: Run, n_steps: int, trace_rows: list | None,
           record_rows: list | None = None) -> None:
    """Advance every variant of ``run`` by ``n_steps``: ``kernel_simulate``'s stages, each
    over all variants at once (inactive variants keep their values)."""
    st = run.carry.state
    integ = int(run.cfg[kp.CFG_INTEGRATOR])
    for _ in range(n_steps):
        active = (st[:, kp.ST_DONE] < 0.5) & (st[:, kp.ST_STEPS] < run.n_total)
        if not active.any():
            return
        step = _start_step(st, active)
        _wait_in_station(model, step, run.cfg)
        _integrate(model, run, step, integ)
        _constrain(model, step, st)
        steps = st[:, kp.ST_STEPS] + 1.0
        _count_step(model, run, step)
        _step_gforces(model, run, step)
        _end_run(model, run, step, steps)
        _store(model, run, step, steps)
        if record_rows is not None:
            record_rows.append(_record_row(model, run, step, active))
        if trace_rows is not None and run.every:
            trace_rows.append(_trace_row(model, run, active))


def _trace_row(model: _Model, run: Run, active: np.ndarray) -> np.ndarray:
    """The trace row of every active variant whose step count is a multiple of the trace
    interval, that ended in this step or reached the run's last step, NaN elsewhere
    (``func_write_trace_row``), and its row index ``ceil(steps / every) - 1`` (-1: none)."""
    st = run.carry.state
    steps = st[:, kp.ST_STEPS]
    last = steps == run.n_total
    write = active & ((steps % run.every == 0) | (st[:, kp.ST_DONE] > 0.5) | last)
    row = np.full((len(steps), kp.NTR), np.nan)
    s, v = st[:, kp.ST_S], st[:, kp.ST_V]
    sw, i, w = model.locate(s)
    g = model.segment(i, sw)
    pos = np.stack([model.hermite(i, w, model.track.geo, q, 3 + q) for q in range(3)], -1)
    ended = np.where(st[:, kp.ST_END] == kp.END_NONE, kp.END_TIMEOUT, st[:, kp.ST_END])
    code = np.where(st[:, kp.ST_DONE] > 0.5, 3.0 + st[:, kp.ST_END],
                    np.where(last, 3.0 + ended,
                             np.where(st[:, kp.ST_PHASE] == kp.PH_WAITING, 2.0,
                                      np.where(v == 0.0, 1.0, 0.0))))
    cols = [steps * model.dt, sw, v, st[:, kp.ST_A], pos[:, 0], pos[:, 1], pos[:, 2],
            st[:, kp.ST_GV0], st[:, kp.ST_GL0], st[:, kp.ST_GLO0], st[:, kp.ST_E], g,
            model.track.seg_beh[model.k, g], code]
    row[write] = np.stack(cols, -1)[write]
    n_steps = steps.astype(np.int64)
    slot = np.where(write, (n_steps + run.every - 1) // run.every - 1, -1)
    return slot, row


def simulate_numpy(track_or_table, train=None, params=None, variants=None, duration=None,
                   dt=None, trace: bool = False) -> Results:
    """The NumPy reference of :func:`tcoaster.physics.simulate` (same arguments and results).

    The trace, when asked, has one row per step that is a multiple of the trace interval.
    """
    run = setup(track_or_table, train, params, variants, duration, dt, trace,
                prep_backend="numpy")
    model = _Model(run)
    rows: list | None = [] if trace else None
    records: list | None = [] if run.g_every else None
    done = 0
    while done < run.n_total:
        n = min(run.chunk, run.n_total - done)
        _steps(model, run, n, rows, records)
        done += n
        if (run.carry.state[:, kp.ST_DONE] > 0.5).all():
            break
    res = finish(run, _gather(rows, run.variants.n_variants, kp.NTR) if trace else None)
    if records:  # the g record, filtered as the kernel's (tcoaster.physics.gfilter)
        from ..gfilter import filter_results

        rec = _gather(records, run.variants.n_variants, records[0][1].shape[1])
        filter_results(res, rec, run.variants.vncar, len(model.seats), run.g_every,
                       float(model.dt), float(run.g_filter_hz))
    return res


def _gather(rows: list, n_variants: int, width: int) -> np.ndarray:
    """``[n_variants, n_rows, width]`` from the steps' ``(slot, row)`` pairs (row
    ``ceil(steps / every) - 1``, as the kernel's; NaN where none was written)."""
    n_rows = int(max((slot.max() for slot, _ in rows), default=-1)) + 1
    out = np.full((n_variants, n_rows, width), np.nan)
    for slot, r in rows:
        ok = slot >= 0
        out[np.nonzero(ok)[0], slot[ok]] = r[ok]
    return out
