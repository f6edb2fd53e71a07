"""Plain-Python loop over one variant: the benchmark's slowest baseline.

The same model as :mod:`tcoaster.kernels.physics` and :mod:`tcoaster.physics.reference.numpy_twin` (all
integrators, both friction models, every behaviour), analytic g-forces only, no trace, written
with Python floats and lists.
"""
from __future__ import annotations

import math

from ...kernels import physics as kp
from ..simulation import Results, Run, RunState, finish, setup


class _Scalar:
    """One variant's tables as Python lists, for the plain-Python loop."""

    def __init__(self, run: Run):
        track, var = run.track, run.variants
        k = int(var.vtrack[0])
        self.ds, self.length, self.closed, self.n = (float(x) for x in track.tk[k, :4])
        self.sc = track.sc[k].tolist()
        self.seg = track.samp_seg[k].tolist()
        self.chain = track.chain[k].tolist()
        self.start = track.seg_start[k].tolist()
        self.beh = track.seg_beh[k].tolist()
        self.par = track.seg_par[k].tolist()
        self.run_end = track.run_end[k].tolist()
        self.nseg = int(track.n_seg[k])
        self.car = var.car.tolist()
        self.ncar = int(var.vncar[0])
        self.vp = var.vpar[0].tolist()
        self.mass = var.vmass[0].tolist()
        self.cfg = run.cfg.tolist()

    def locate(self, s):
        sw = s - self.length * math.floor(s / self.length) if self.closed > 0.5 else s
        i = min(max(int(math.floor(sw / self.ds)), 0), int(self.n) - 2)
        return sw, i, (sw - i * self.ds) / self.ds

    def segment(self, i, sw):
        g = self.seg[i]
        while g + 1 < self.nseg and sw >= self.start[g + 1]:
            g += 1
        return g

    def cars(self, s):
        """(midpoint, d midpoint / ds, mass) of every car, and the last car's back."""
        out = []
        f, fp, b = s, 1.0, s
        _, i, w = self.locate(s)
        row0, row1 = self.chain[i], self.chain[i + 1]
        for c in range(self.ncar):
            gap = self.car[c][1]
            d0, d1 = row0[c], row1[c]
            b = s - (d0 + w * (d1 - d0))
            bp = 1.0 - (d1 - d0) / self.ds
            out.append((0.5 * (f + b), 0.5 * (fp + bp), self.mass[c], c))
            f, fp = b - gap, bp
        return out, b

    def eval(self, s, v, phase):
        vp = self.vp
        mu, grav = vp[kp.VP_MU], vp[kp.VP_G]
        fd = fr = fs = n_st = total = 0.0
        lift = -1.0
        cars, b = self.cars(s)
        for sig, sigp, m, c in cars:
            total += m
            sw, i, w = self.locate(sig)
            r0, r1 = self.sc[i], self.sc[i + 1]
            y0, m0, y1, m1 = r0[kp.SC_Y], r0[kp.SC_TY], r1[kp.SC_Y], r1[kp.SC_TY]
            dy = ((6 * w * w - 6 * w) * (y0 - y1) / self.ds + (3 * w * w - 4 * w + 1) * m0
                  + (3 * w * w - 2 * w) * m1)
            ku = r0[kp.SC_KU] + w * (r1[kp.SC_KU] - r0[kp.SC_KU])
            kb = r0[kp.SC_KB] + w * (r1[kp.SC_KB] - r0[kp.SC_KB])
            uy = r0[kp.SC_UY] + w * (r1[kp.SC_UY] - r0[kp.SC_UY])
            by = r0[kp.SC_BY] + w * (r1[kp.SC_BY] - r0[kp.SC_BY])
            nu, nb = m * (v * v * ku + grav * uy), m * (v * v * kb + grav * by)
            nu0, nb0 = m * grav * uy, m * grav * by
            roll = mu * (abs(nu) + abs(nb))
            roll0 = mu * (abs(nu0) + abs(nb0))
            if self.cfg[kp.CFG_FRICTION] > 0.5:
                ws = self.car[c][2]
                roll = mu * m * grav * (ws * abs(uy) + 0.5 * ws * abs(by))
                roll0, nu, nb = roll, nu0, nb0
            n_abs = math.sqrt(nu * nu + nb * nb)
            fd_c, fr_c = -m * grav * dy, roll
            g = self.segment(i, sw)
            beh, par = self.beh[g], self.par[g]
            if beh == kp.B_BOOST:
                fd_c += par[3] * vp[kp.VP_BOOST]
            elif beh == kp.B_BRAKE:
                if abs(v) > par[1]:
                    fr_c += par[0] * vp[kp.VP_BRAKE] * n_abs
            elif beh == kp.B_LIFT:
                lift = max(lift, par[2] * vp[kp.VP_LIFT])
            elif beh in (kp.B_STATION, kp.B_SHUTTLE):
                n_st += 1.0
                vmin_st = par[2] * vp[kp.VP_LIFT]
                if phase == kp.PH_ARRIVING and v > vmin_st:
                    fr_c += par[0] * vp[kp.VP_BRAKE] * n_abs
                if phase == kp.PH_DEPARTING:
                    if beh == kp.B_SHUTTLE:
                        fd_c += par[3] * vp[kp.VP_BOOST]
                    else:
                        lift = max(lift, vmin_st)
            fd += fd_c * sigp
            fr += fr_c * sigp
            fs += roll0 * sigp
        fr += 0.5 * self.cfg[kp.CFG_RHO] * vp[kp.VP_CDA] * v * v
        return fd, fr, fs, lift, n_st, b, total

    @staticmethod
    def accel(ev, v):
        fd, fr, fs, m = ev[0], ev[1], ev[2], ev[6]
        if v > 0.0:
            return (fd - fr) / m
        if v < 0.0:
            return (fd + fr) / m
        excess = max(abs(fd) - fs, 0.0)
        return (-excess if fd < 0.0 else excess) / m

    def gforces(self, s, v, a_t):
        grav, h = self.vp[kp.VP_G], self.vp[kp.VP_H]
        gv_max, gv_min, gl_max, glo_max, neg = -1e300, 1e300, 0.0, 0.0, 0.0
        cars, _ = self.cars(s)
        for sig, _sigp, m, _c in cars:
            _, i, w = self.locate(sig)
            r0, r1 = self.sc[i], self.sc[i + 1]

            def lerp(f):
                return r0[f] + w * (r1[f] - r0[f])

            v2 = v * v
            gv = (v2 * (lerp(kp.SC_KU) + h * lerp(kp.SC_DDUU)) + grav * lerp(kp.SC_UY)) / grav
            gl = (a_t * h * lerp(kp.SC_DUB) + v2 * (lerp(kp.SC_KB) + h * lerp(kp.SC_DDUB))
                  + grav * lerp(kp.SC_BY)) / grav
            glo = (a_t * (1.0 + h * lerp(kp.SC_DUT)) + v2 * h * lerp(kp.SC_DDUT)
                   + grav * lerp(kp.SC_TY)) / grav
            gv_max, gv_min = max(gv_max, gv), min(gv_min, gv)
            gl_max, glo_max = max(gl_max, abs(gl)), max(glo_max, abs(glo))
            if gv < 0.0:
                neg = 1.0
        return gv_max, gv_min, gl_max, glo_max, neg


def _resist_work(ev0, s, v, s1, v1, damp, integ, dt_) -> float:
    """The work (J) of the resisting forces over one step (``func_integrate``)."""
    if integ == kp.INT_RK4:
        return ev0[1] * abs(s1 - s)
    sign = math.copysign(1.0, v) if v != 0.0 else 0.0
    f_res = max(ev0[1] * damp + sign * ev0[0] * (1.0 - damp), 0.0)
    stopped = v1 == 0.0 and v != 0.0
    return f_res * (abs(s1 - s) if stopped else 0.5 * (abs(v) + abs(v1)) * dt_)


def _refuse_unsupported(run) -> None:
    """``OptionError`` for what the plain loop does not implement: the difference g-method,
    seats, the g filter (:func:`~tcoaster.physics.reference.numpy_twin.simulate_numpy` has
    all three)."""
    from ...errors import OptionError

    if run.cfg[kp.CFG_GMETHOD] > 0.5:
        raise OptionError("simulate_python: only the analytic g-forces are implemented")
    if run.cfg[kp.CFG_NSEAT] > 0.5:
        raise OptionError("simulate_python: seats are not implemented (simulate_numpy has them)")
    if run.g_every:
        raise OptionError("simulate_python: --g-filter is not implemented (simulate_numpy has "
                          "it)")


def simulate_python(track_or_table, train=None, params=None, variants=None, duration=None,
                    dt=None) -> Results:
    """Plain-Python loop over the time steps of one variant (the benchmark's slow baseline).

    Same model, integrators and friction models as the kernel; analytic g-forces only, no
    seats or g filter; no trace. Only the first variant of ``variants`` runs.
    """
    run = setup(track_or_table, train, params, variants, duration, dt, False,
                prep_backend="numpy")
    _refuse_unsupported(run)
    run.carry = RunState(run.carry.state[:1].copy(), run.carry.acc[:1].copy(), run.carry.gst)
    run.variants = run.variants.first(1)
    m = _Scalar(run)
    st, ac = run.carry.state[0].tolist(), run.carry.acc[0].tolist()
    cfg = m.cfg
    dt_ = cfg[kp.CFG_DT]
    integ = int(cfg[kp.CFG_INTEGRATOR])
    drag_c = dt_ * cfg[kp.CFG_RHO] * m.vp[kp.VP_CDA] * (1.0 / m.vp[kp.VP_MASS])
    s, v, phase = st[kp.ST_S], st[kp.ST_V], int(st[kp.ST_PHASE])
    timer, target, left, ndisp = st[kp.ST_TIMER], st[kp.ST_TARGET], st[kp.ST_LEFT], \
        st[kp.ST_NDISP]
    stseg, endst, endt, steps = int(st[kp.ST_STSEG]), kp.END_NONE, 0.0, 0
    while steps < run.n_total:
        v_old, s_old, constrained, event = v, s, False, kp.END_NONE
        if phase == kp.PH_WAITING:
            timer += dt_
            v, constrained = 0.0, True
            if timer >= cfg[kp.CFG_WAIT] - 1e-9 * dt_:
                phase, ndisp = kp.PH_DEPARTING, ndisp + 1.0
        else:
            ev0 = m.eval(s, v, phase)
            a0 = m.accel(ev0, v)
            damp = 1.0 / (1.0 + drag_c * abs(v))  # the linearly implicit drag
            if integ == kp.INT_RK4:
                v2 = v + 0.5 * dt_ * a0
                a2 = m.accel(m.eval(s + 0.5 * dt_ * v, v2, phase), v2)
                v3 = v + 0.5 * dt_ * a2
                a3 = m.accel(m.eval(s + 0.5 * dt_ * v2, v3, phase), v3)
                v4 = v + dt_ * a3
                a4 = m.accel(m.eval(s + dt_ * v3, v4, phase), v4)
                v1 = v + dt_ / 6.0 * (a0 + 2.0 * a2 + 2.0 * a3 + a4)
                s1 = s + dt_ / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            elif integ == kp.INT_EULER:
                v1, s1 = v + dt_ * a0 * damp, s + dt_ * v
            else:
                v1 = v + dt_ * a0 * damp
                s1 = s + dt_ * v1
            if v != 0.0 and (v1 == 0.0 or (v1 > 0.0) != (v > 0.0)):
                evs = m.eval(s1, 0.0, phase)
                if abs(evs[0]) <= evs[2]:
                    tau = min(dt_, abs(v / a0)) if a0 != 0.0 else dt_
                    s1, v1 = s + 0.5 * v * tau, 0.0
            if not abs(v1) <= kp.SPEED_LIMIT:
                event = kp.END_UNSTABLE
                s1, v1 = s, v
            else:
                ac[kp.AC_ELOST] += _resist_work(ev0, s, v, s1, v1, damp, integ, dt_)
            s, v = s1, v1
            ev1 = m.eval(s, v, phase)
            if event == kp.END_UNSTABLE:
                pass
            elif m.closed < 0.5 and (s > m.length or ev1[5] < 0.0):
                event = kp.END_RAN_OFF
            else:
                if ev1[3] >= 0.0 and v < ev1[3]:
                    v, constrained = ev1[3], True
                sw, i_f, _ = m.locate(s)
                g_f = m.segment(i_f, sw)
                front_st = m.beh[g_f] in (kp.B_STATION, kp.B_SHUTTLE) and sw >= 0.0
                if phase == kp.PH_RUNNING and front_st and v > 0.0:
                    phase, stseg, target = kp.PH_ARRIVING, g_f, s + (m.run_end[g_f] - sw)
                if phase == kp.PH_ARRIVING:
                    vmin_st = m.par[stseg][2] * m.vp[kp.VP_LIFT]
                    if v < vmin_st:
                        v, constrained = vmin_st, True
                    if s >= target or v <= 0.0:
                        if s >= target:
                            s = target
                        v, constrained, phase, timer = 0.0, True, kp.PH_WAITING, 0.0
                        if left > 0.5 and m.closed < 0.5:
                            event = kp.END_COMPLETED
                if phase == kp.PH_DEPARTING and ev1[4] == 0.0 and not front_st:
                    phase, left = kp.PH_RUNNING, 1.0
                if m.closed > 0.5 and s - st[kp.ST_SSTART] >= m.length:
                    event = kp.END_COMPLETED
                if phase in (kp.PH_RUNNING, kp.PH_DEPARTING) and v == 0.0 and v_old == 0.0 \
                        and s == s_old:
                    event = kp.END_STALLED
        steps += 1
        a_t = 0.0 if constrained else (v - v_old) / dt_
        ac[kp.AC_DIST] += abs(s - s_old)
        ac[kp.AC_VMAX] = max(ac[kp.AC_VMAX], abs(v), abs(s - s_old) * (1.0 / dt_))
        if phase == kp.PH_RUNNING:
            ac[kp.AC_VMIN] = min(ac[kp.AC_VMIN], abs(v))
            ac[kp.AC_NRUN] += 1.0
        if event != kp.END_RAN_OFF and event != kp.END_UNSTABLE:
            gf = m.gforces(s, v, a_t)
            ac[kp.AC_GVMAX] = max(ac[kp.AC_GVMAX], gf[0])
            ac[kp.AC_GVMIN] = min(ac[kp.AC_GVMIN], gf[1])
            ac[kp.AC_GLAT] = max(ac[kp.AC_GLAT], gf[2])
            ac[kp.AC_GLONG] = max(ac[kp.AC_GLONG], gf[3])
            ac[kp.AC_AIR] += gf[4] * dt_
        if event != kp.END_NONE:
            if endst == kp.END_NONE or event == kp.END_UNSTABLE:
                endst, endt = event, steps * dt_
            if cfg[kp.CFG_CONTINUE] < 0.5 or event in (kp.END_RAN_OFF, kp.END_UNSTABLE):
                break
    st[kp.ST_S], st[kp.ST_V], st[kp.ST_T], st[kp.ST_END], st[kp.ST_ENDT] = \
        s, v, steps * dt_, endst, endt
    st[kp.ST_NDISP] = ndisp
    run.carry.state[0] = st
    run.carry.acc[0] = ac
    return finish(run, None)
