"""``ti.func`` building blocks of the train physics (see :mod:`tcoaster.kernels.physics`).

Layouts, indices and codes shared by the kernel, :mod:`tcoaster.physics` and the NumPy oracle
live here too (``SC_*``, ``VP_*``, ``CFG_*``, ``ST_*``, ``AC_*``, ``TR_*``, ``B_*``, ``PH_*``,
``END_*``), and the groups the kernel hands to its ``ti.func`` stages: :class:`TrackTables`
and :class:`VariantTables` (its ndarray arguments by name) and the local structs
:data:`TrackNumbers`, :data:`TrainForces`, :data:`CarForce`, :data:`GExtremes`.
"""
from typing import NamedTuple

import taichi as ti

from .types import f64_1d, f64_2d, f64_3d, i32_1d, i32_2d, vms_1d, vsc_1d, vtk_1d, vvp_1d

vec3 = ti.types.vector(3, ti.f64)
vec8 = ti.types.vector(8, ti.f64)
vec10 = ti.types.vector(10, ti.f64)
vec18 = ti.types.vector(18, ti.f64)
vec16 = ti.types.vector(16, ti.f64)

MAX_CARS = 16
# per-sample scalars
SC_Y, SC_TY, SC_KU, SC_KB, SC_UY, SC_BY, SC_DUT, SC_DUB, SC_DDUT, SC_DDUU, SC_DDUB = range(11)
NSC = 11
# The kernel's rows append what a car needs beyond the scalars (physics_prep.kernel_rows): the
# sample's segment, where the next segment starts (m), the segment's behaviour code, and the
# coefficients of dy/ds = TY + w (DYB + w DYC) over the interval starting at the sample
# (the derivative of the cubic Hermite through Y, TY at both ends, in powers of w)
SC_SEG, SC_NEXT, SC_BEH, SC_DYB, SC_DYC = range(NSC, NSC + 5)
NSC_ROW = NSC + 5
assert vsc_1d.dtype.n == NSC_ROW, "kernels/types.py: vsc_1d must hold NSC_ROW values per row"
# Row indices of the flattened tables are masked to 26 bits (func_row). Taichi computes ndarray
# addresses in 32-bit arithmetic without overflow flags, so LLVM must sign-extend every
# `row * width + field` separately (three instructions per load); with the mask LLVM knows the
# sum cannot overflow, computes `row * width` once in 64 bits and folds each field into the load.
ROW_BITS = 26
ROW_MASK = (1 << ROW_BITS) - 1
# behaviours (tcoaster.track.BEHAVIORS)
B_TRACK, B_LIFT, B_BRAKE, B_BOOST, B_STATION, B_SHUTTLE = range(6)
# per-variant parameters
VP_MU, VP_CDA, VP_G, VP_V0, VP_S0, VP_BOOST, VP_BRAKE, VP_LIFT, VP_H, VP_MASS = range(10)
NVP = 10
assert vvp_1d.dtype.n == NVP and vms_1d.dtype.n == MAX_CARS and vtk_1d.dtype.n == 6
# run configuration
# CFG_TRACE_G: the factor on the heartline height of the trace's g columns (0: at the track or
# at a seat, 1: at the heartline); CFG_NSEAT: seats per car (0: none, no seat work at all);
# CFG_TRACE_SEAT: 1 if the trace's g columns are the first car's first seat
(CFG_DT, CFG_RHO, CFG_WAIT, CFG_INTEGRATOR, CFG_FRICTION, CFG_GMETHOD, CFG_CONTINUE,
 CFG_TRACE_G, CFG_NSEAT, CFG_TRACE_SEAT) = range(10)
NCFG = 10
#: Most seats per car (``SimParams.seats``).
MAX_SEATS = 16
# per-seat accumulators sacc[V, n_seats, NSA]: max and min vertical, lateral and longitudinal g
# over all cars at the seat, airtime (s, some car's vertical g < 0 there)
SA_GV_MAX, SA_GV_MIN, SA_GL_MAX, SA_GL_MIN, SA_GLO_MAX, SA_GLO_MIN, SA_AIR = range(7)
NSA = 7
INT_SEMI, INT_RK4, INT_EULER = 0, 1, 2
# state
(ST_S, ST_V, ST_T, ST_PHASE, ST_TIMER, ST_TARGET, ST_LEFT, ST_NDISP, ST_SSTART, ST_END,
 ST_ENDT, ST_DONE, ST_GVALID, ST_STSEG, ST_A, ST_GV0, ST_GL0, ST_GLO0, ST_E, ST_STEPS) = range(20)
NST = 20
PH_RUNNING, PH_ARRIVING, PH_WAITING, PH_DEPARTING = range(4)
END_NONE, END_COMPLETED, END_STALLED, END_RAN_OFF, END_TIMEOUT, END_UNSTABLE = range(6)
#: Speed (m/s) beyond which a state counts as exploded: the integrator is unstable at this
#: step size (the variant ends as ``unstable``); ~3 times the speed of sound, far above any ride.
SPEED_LIMIT = 1000.0
# accumulators
(AC_DIST, AC_VMAX, AC_VMIN, AC_GVMAX, AC_GVMIN, AC_GLAT, AC_GLONG, AC_AIR, AC_ELOST,
 AC_NRUN) = range(10)
NACC = 10
# trace columns (state code: 0 moving, 1 stopped, 2 waiting, 3 + end state)
(TR_T, TR_S, TR_V, TR_A, TR_X, TR_Y, TR_Z, TR_GV, TR_GL, TR_GLONG, TR_E, TR_SEG, TR_BEH,
 TR_STATE) = range(14)
NTR = 14


class TrackTables(NamedTuple):
    """The physics kernel's read-only track arguments as one ``ti.template()`` for its funcs.

    Inside the kernel each field is the ndarray argument of the same name (layouts, shapes
    and units in :mod:`tcoaster.kernels.physics`; the host side is
    :class:`tcoaster.physics.prep.TrackArrays`). A compile-time grouping only: the kernel
    builds it with ``ti.static``, so it costs no instruction.
    """

    geo: object  # [K, S, 12]: position, tangent, up, d up / ds
    sc: object  # [K * S] rows of NSC_ROW per-sample scalars (func_row)
    samp_seg: object  # [K, S] int32: segment of each sample
    chain: object  # [K, S, n_cars]: train front -> car back (m)
    tk: object  # [K] rows of 6: ds, length, closed, n_samples, 1 / ds, 1 / length
    seg_start: object  # [K, G + 1] (m)
    seg_beh: object  # [K, G] int32: behaviour codes B_*
    seg_par: object  # [K, G, 4]: behaviour parameters
    run_end: object  # [K, G]: end of the station run holding the segment (m)
    n_seg: object  # [K] int32


class VariantTables(NamedTuple):
    """The physics kernel's train and per-variant arguments as one ``ti.template()`` (host side:
    :class:`tcoaster.physics.simulation.VariantArrays`)."""

    car: object  # [MAX_CARS, 4]: length-table index, gap after the car (m), wheel sets, unused
    vtrack: object  # [V] int32: track of each variant
    vncar: object  # [V] int32: cars of each variant
    vpar: object  # [V] rows of NVP: parameters VP_*
    vmass: object  # [V] rows of MAX_CARS: car masses (kg)
    seat: object  # [max(n_seats, 1), 2]: each seat's (left, up) offset from the track (m)
    seat_dkb: object  # [K * S] (func_row) with seats, else [1]: d kb / ds per sample (1/m^2)


#: Track ``k``'s numbers (``tk[k]``) by name: sample spacing (m), length (m), closed (0/1),
#: sample count, their inverses.
TrackNumbers = ti.types.struct(ds=ti.f64, length=ti.f64, closed=ti.f64, n=ti.f64,
                               inv_ds=ti.f64, inv_length=ti.f64)
#: :func:`func_eval`'s sums over the cars: drive, resisting, holding and gravity forces (N,
#: each car's weighted by its d sigma / ds), the largest lift speed (m/s, -1: none), the number
#: of cars in a station and the train's mass (kg).
TrainForces = ti.types.struct(drive=ti.f64, resist=ti.f64, static=ti.f64, gravity=ti.f64,
                              lift_vmin=ti.f64, n_station=ti.f64, mass=ti.f64)
#: One car's forward and resisting force (N) before its d sigma / ds weight.
CarForce = ti.types.struct(drive=ti.f64, resist=ti.f64)
#: Heartline g extremes over the cars (g): max and min vertical, max |lateral|,
#: max |longitudinal|, 1 if some car's vertical g < 0.
GExtremes = ti.types.struct(v_max=ti.f64, v_min=ti.f64, lat_max=ti.f64, long_max=ti.f64,
                            negative=ti.f64)


@ti.func
def func_wrap(s: ti.f64, length: ti.f64, inv_length: ti.f64, closed: ti.f64) -> ti.f64:
    """Arc length folded into ``[0, length)`` on a closed track; unchanged on an open one."""
    out = s
    if closed > 0.5:
        out = s - length * ti.floor(s * inv_length)
    return out


@ti.func
def func_interval(sw: ti.f64, inv_ds: ti.f64, n: ti.f64) -> ti.i32:
    """Index ``i`` of the sample interval ``[i, i + 1]`` holding ``sw`` (clamped)."""
    # truncation equals floor here: negative arguments are clamped to interval 0 anyway
    i = ti.cast(ti.min(ti.max(sw * inv_ds, 0.0), n - 2.0), ti.i32)
    return i


@ti.func
def func_segment(samp_seg: ti.template(), seg_start: ti.template(), n_seg: ti.template(),
                 k: ti.i32, i: ti.i32, sw: ti.f64) -> ti.i32:
    """Segment holding arc length ``sw`` (exact: the sample's segment, moved forward)."""
    g = samp_seg[k, i]
    while g + 1 < n_seg[k] and sw >= seg_start[k, g + 1]:
        g += 1
    return g


@ti.func
def func_row(k: ti.i32, n_rows: ti.i32, i: ti.i32) -> ti.i32:
    """Row of sample ``i`` of track ``k`` in a flattened ``[K * n_rows]`` table (see
    :data:`ROW_MASK`; the host checks ``K * n_rows`` fits)."""
    return (k * n_rows + i) & ROW_MASK


@ti.func
def func_lerp(a: ti.template(), k: ti.i32, i: ti.i32, w: ti.f64, f: ti.i32) -> ti.f64:
    return a[k, i, f] + w * (a[k, i + 1, f] - a[k, i, f])


@ti.func
def func_hermite(y0: ti.f64, m0: ti.f64, y1: ti.f64, m1: ti.f64, w: ti.f64,
                 ds: ti.f64) -> ti.f64:
    """Value of the cubic Hermite through (y0, slope m0) and (y1, slope m1)."""
    w2 = w * w
    w3 = w2 * w
    return ((2.0 * w3 - 3.0 * w2 + 1.0) * y0 + (w3 - 2.0 * w2 + w) * ds * m0
            + (-2.0 * w3 + 3.0 * w2) * y1 + (w3 - w2) * ds * m1)


@ti.func
def func_hermite_vec(geo: ti.template(), k: ti.i32, i: ti.i32, w: ti.f64, ds: ti.f64,
                     f: ti.i32, fd: ti.i32) -> vec3:
    """Hermite of the vector at columns ``f:f+3`` with derivative columns ``fd:fd+3``."""
    out = vec3(0.0, 0.0, 0.0)
    for c in ti.static(range(3)):
        out[c] = func_hermite(geo[k, i, f + c], geo[k, i, fd + c], geo[k, i + 1, f + c],
                              geo[k, i + 1, fd + c], w, ds)
    return out


@ti.func
def func_lerp_vec(geo: ti.template(), k: ti.i32, i: ti.i32, w: ti.f64, f: ti.i32) -> vec3:
    out = vec3(0.0, 0.0, 0.0)
    for c in ti.static(range(3)):
        out[c] = geo[k, i, f + c] + w * (geo[k, i + 1, f + c] - geo[k, i, f + c])
    return out.normalized()


@ti.func
def func_car_back(chain: ti.template(), k: ti.i32, c: ti.i32, s: ti.f64, i0: ti.i32, w0: ti.f64,
                  inv_ds: ti.f64) -> vec3:
    """Back point of car ``c`` for a train whose front is at ``s`` (interval ``i0``, weight
    ``w0`` of the folded ``s``): returns ``(b, db/ds, 0)``.

    ``chain[k, i, c]`` is the arc distance from the train's front at sample ``i`` to car
    ``c``'s back (the chord chain, :func:`tcoaster.physics.prep.train_back_table`); the lookups
    of all cars share the front's interval, so they do not wait on each other.
    """
    d0 = chain[k, i0, c]
    d1 = chain[k, i0 + 1, c]
    return vec3(s - (d0 + w0 * (d1 - d0)), 1.0 - (d1 - d0) * inv_ds, 0.0)


@ti.func
def func_track_numbers(track: ti.template(), k: ti.i32) -> TrackNumbers:
    """Track ``k``'s row of ``tk`` by name."""
    return TrackNumbers(ds=track.tk[k][0], length=track.tk[k][1], closed=track.tk[k][2],
                        n=track.tk[k][3], inv_ds=track.tk[k][4], inv_length=track.tk[k][5])


@ti.func
def func_car_points(s0: ti.f64, i0: ti.i32, w0: ti.f64, ncar: ti.i32, k: ti.i32,
                    tn: ti.template(), track: ti.template(), train: ti.template(),
                    interval: ti.template(), weight: ti.template(), dsigma: ti.template(),
                    arc: ti.template()) -> ti.f64:
    """Every car's mass point for a train whose folded front is at ``s0`` (interval ``i0``,
    weight ``w0``): fills ``interval``, ``weight`` (its sample interval and the weight in it),
    ``dsigma`` (d sigma / ds) and ``arc`` (its folded arc length, m), and returns the distance
    (m) from the train's front to the last car's back.

    A first pass of its own, so that the force pass's table loads do not wait on one car's
    address chain after another. Distances are measured back from the train's front and
    subtracted from the folded front, so a closed track needs one conditional wrap instead of
    a floor per car.
    """
    e_f = 0.0  # train front -> this car's front (m)
    e_b = 0.0  # train front -> this car's back (m)
    fp = 1.0
    for c in range(ncar):
        d0 = track.chain[k, i0, c]
        dd = track.chain[k, i0 + 1, c] - d0
        e_b = d0 + w0 * dd
        bp = 1.0 - dd * tn.inv_ds
        dsigma[c] = 0.5 * (fp + bp)
        sw = s0 - 0.5 * (e_f + e_b)
        if tn.closed > 0.5 and sw < 0.0:
            sw += tn.length
        u = sw * tn.inv_ds
        i = ti.cast(ti.min(ti.max(u, 0.0), tn.n - 2.0), ti.i32)
        interval[c] = i
        arc[c] = sw
        weight[c] = u - i
        e_f = e_b + train.car[c, 1]
        fp = bp
    return e_b


@ti.func
def func_behaviour_forces(r0: ti.template(), sw: ti.f64, i: ti.i32, v: ti.f64, phase: ti.i32,
                          nu: ti.f64, nb: ti.f64, i_v: ti.i32, k: ti.i32, track: ti.template(),
                          train: ti.template(), car_force: ti.template(),
                          forces: ti.template()):
    """What the segment under a car's mass point (arc length ``sw``, sample row ``r0``) adds:
    a boost's drive, a brake's or an arriving station's friction (on the normal force
    ``(nu, nb)``, N), a lift's or a departing station's speed, a station's car count.

    ``car_force`` is the car's :data:`CarForce` (changed in place); the lift speed and the
    station count go to the train's :data:`TrainForces` ``forces``. The segment comes from the
    row; the search runs only past the next segment's start.
    """
    g = ti.cast(r0[SC_SEG], ti.i32)
    beh = ti.cast(r0[SC_BEH], ti.i32)
    if sw >= r0[SC_NEXT]:
        g = func_segment(track.samp_seg, track.seg_start, track.n_seg, k, i, sw)
        beh = track.seg_beh[k, g]
    if beh == B_BOOST:
        car_force.drive += track.seg_par[k, g, 3] * train.vpar[i_v][VP_BOOST]
    elif beh == B_BRAKE:
        if ti.abs(v) > track.seg_par[k, g, 1]:
            car_force.resist += track.seg_par[k, g, 0] * train.vpar[i_v][VP_BRAKE] * \
                ti.sqrt(nu * nu + nb * nb)
    elif beh == B_LIFT:
        forces.lift_vmin = ti.max(forces.lift_vmin,
                                  track.seg_par[k, g, 2] * train.vpar[i_v][VP_LIFT])
    elif beh == B_STATION or beh == B_SHUTTLE:
        forces.n_station += 1.0
        vmin_st = track.seg_par[k, g, 2] * train.vpar[i_v][VP_LIFT]
        if phase == PH_ARRIVING and v > vmin_st:
            car_force.resist += track.seg_par[k, g, 0] * train.vpar[i_v][VP_BRAKE] * \
                ti.sqrt(nu * nu + nb * nb)
        if phase == PH_DEPARTING:
            if beh == B_SHUTTLE:
                car_force.drive += track.seg_par[k, g, 3] * train.vpar[i_v][VP_BOOST]
            else:
                forces.lift_vmin = ti.max(forces.lift_vmin, vmin_st)


@ti.func
def func_heartline_g(v: ti.f64, a_t: ti.f64, h: ti.f64, gravity: ti.f64, inv_g: ti.f64,
                     lv: ti.template()) -> vec3:
    """``(g_vert, g_lat, g_long)`` ``h`` m above the track from a car's interpolated scalars
    ``lv``: ``f = a_t t + v^2 (kappa + h u'') + a_t h u' - g_vec`` projected on (u, b, t),
    divided by ``gravity`` (``inv_g = 1 / gravity``)."""
    v2 = v * v
    return vec3((v2 * (lv[SC_KU] + h * lv[SC_DDUU]) + gravity * lv[SC_UY]) * inv_g,
                (a_t * h * lv[SC_DUB] + v2 * (lv[SC_KB] + h * lv[SC_DDUB])
                 + gravity * lv[SC_BY]) * inv_g,
                (a_t * (1.0 + h * lv[SC_DUT]) + v2 * h * lv[SC_DDUT]
                 + gravity * lv[SC_TY]) * inv_g)


@ti.func
def func_car_mass_points(s: ti.f64, i_v: ti.i32, k: ti.i32, track: ti.template(),
                         train: ti.template()):
    """Each car's sample interval and weight at its mass point for a train whose front is
    at ``s`` (:func:`func_car_points`, as :func:`func_eval` places the cars): returns
    ``(interval, weight)``, vectors of ``MAX_CARS``."""
    tn = func_track_numbers(track, k)
    s0 = func_wrap(s, tn.length, tn.inv_length, tn.closed)
    i0 = func_interval(s0, tn.inv_ds, tn.n)
    w0 = (s0 - i0 * tn.ds) * tn.inv_ds
    ci = ti.Vector([0] * MAX_CARS, ti.i32)
    cw = vec16(0.0)
    csp = vec16(0.0)
    csw = vec16(0.0)
    func_car_points(s0, i0, w0, train.vncar[i_v], k, tn, track, train, ci, cw, csp, csw)
    return ci, cw


@ti.func
def func_car_gforces(v: ti.f64, a_t: ti.f64, h: ti.f64, gravity: ti.f64, inv_g: ti.f64,
                     lv: ti.template(), extremes: ti.template()):
    """One car's analytic g-forces at the heartline ``h`` (m) from its interpolated scalars
    ``lv``, folded into the train's :data:`GExtremes` ``extremes``.

    ``f = a_t t + v^2 (kappa + h u'') + a_t h u' - g_vec`` projected on (u, b, t).
    """
    g = func_heartline_g(v, a_t, h, gravity, inv_g, lv)
    gv = g[0]
    gl = g[1]
    glo = g[2]
    # comparisons, not ti.max/ti.min: those keep NaN semantics (three instructions each on
    # x86); the values are never NaN here
    extremes.v_max = gv if gv > extremes.v_max else extremes.v_max
    extremes.v_min = gv if gv < extremes.v_min else extremes.v_min
    agl = ti.abs(gl)
    aglo = ti.abs(glo)
    extremes.lat_max = agl if agl > extremes.lat_max else extremes.lat_max
    extremes.long_max = aglo if aglo > extremes.long_max else extremes.long_max
    if gv < 0.0:
        extremes.negative = 1.0


@ti.func
def func_front_gforces(v: ti.f64, a_t: ti.f64, h: ti.f64, gravity: ti.f64, inv_g: ti.f64,
                       row: ti.i32, w: ti.f64, track: ti.template()) -> vec3:
    """The first car's ``(g_vert, g_lat, g_long)`` ``h`` m above the track (the trace's g:
    0 at the track, the heartline with ``CFG_TRACE_G``), from its row ``row`` and weight ``w``
    (read again once per pass instead of a select per car in the force loop; the same
    interpolation and formula as :func:`func_car_gforces`; at ``h = 0`` without the h terms,
    which would add exact zeros)."""
    r0 = track.sc[row]
    lv = r0 + w * (track.sc[row + 1] - r0)
    v2 = v * v
    g = vec3((v2 * lv[SC_KU] + gravity * lv[SC_UY]) * inv_g,
             (v2 * lv[SC_KB] + gravity * lv[SC_BY]) * inv_g,
             (a_t + gravity * lv[SC_TY]) * inv_g)
    if h != 0.0:  # a branch, so that the track's g (the default) loads only its five scalars
        g = func_heartline_g(v, a_t, h, gravity, inv_g, lv)
    return g


@ti.func
def func_seat_gforces(v: ti.f64, a_t: ti.f64, left: ti.f64, up: ti.f64, gravity: ti.f64,
                      inv_g: ti.f64, lv: ti.template(), dkb: ti.f64) -> vec3:
    """``(g_vert, g_lat, g_long)`` at the seat ``q = p + up u + left b`` (m) from a car's
    interpolated scalars ``lv`` and ``kb' = dkb`` (1/m^2, interpolated ``seat_dkb``).

    ``q'' = a_t (t + up u' + left b') + v^2 (t' + up u'' + left b'')`` with the frame
    equations (``docs/physics.md``, "Seats"): ``b'.t = -kb``, ``b'.u = -tau``,
    ``b''.t = -kb' + tau ku``, ``b''.u = -kb ku - tau' = -u''.b - 2 ku kb``,
    ``b''.b = -(kb^2 + tau^2)``; the ``u`` terms are the heartline's.
    """
    v2 = v * v
    ku = lv[SC_KU]
    kb = lv[SC_KB]
    tau = lv[SC_DUB]
    gv = (v2 * (ku + up * lv[SC_DDUU] - left * (lv[SC_DDUB] + 2.0 * ku * kb))
          - a_t * left * tau + gravity * lv[SC_UY]) * inv_g
    gl = (v2 * (kb + up * lv[SC_DDUB] - left * (kb * kb + tau * tau))
          + a_t * up * tau + gravity * lv[SC_BY]) * inv_g
    glo = (a_t * (1.0 - up * ku - left * kb)
           + v2 * (up * lv[SC_DDUT] + left * (tau * ku - dkb))
           + gravity * lv[SC_TY]) * inv_g
    return vec3(gv, gl, glo)


@ti.func
def func_seat_pass(s: ti.f64, v: ti.f64, a_t: ti.f64, dt: ti.f64, i_v: ti.i32, k: ti.i32,
                   track: ti.template(), train: ti.template(), cfg: ti.template(),
                   sacc: ti.template()) -> vec3:
    """g at every seat of every car of the train at ``(s, v)`` with tangential acceleration
    ``a_t``, folded into the seat accumulators ``sacc[i_v]`` (``SA_*``; airtime adds ``dt``
    for each seat where some car's vertical g < 0); returns the first car's first seat's
    g. A pass of its own over the cars (the same mass points and interpolation as
    :func:`func_eval`), run once per step and only with seats, so the step without seats does
    no seat work."""
    gravity = train.vpar[i_v][VP_G]
    inv_g = 1.0 / gravity
    ncar = train.vncar[i_v]
    ci, cw = func_car_mass_points(s, i_v, k, track, train)
    n_rows = track.samp_seg.shape[1]
    n_seat = ti.cast(cfg[CFG_NSEAT], ti.i32)
    negative = vec16(0.0)
    first = vec3(0.0, 0.0, 0.0)
    for c in range(ncar):
        row = func_row(k, n_rows, ci[c])
        r0 = track.sc[row]
        w = cw[c]
        lv = r0 + w * (track.sc[row + 1] - r0)
        dkb = train.seat_dkb[row] + w * (train.seat_dkb[row + 1] - train.seat_dkb[row])
        for j in range(n_seat):
            g = func_seat_gforces(v, a_t, train.seat[j, 0], train.seat[j, 1], gravity, inv_g,
                                  lv, dkb)
            if c == 0 and j == 0:
                first = g
            for q in ti.static(range(3)):
                if g[q] > sacc[i_v, j, 2 * q]:
                    sacc[i_v, j, 2 * q] = g[q]
                if g[q] < sacc[i_v, j, 2 * q + 1]:
                    sacc[i_v, j, 2 * q + 1] = g[q]
            if g[0] < 0.0:
                negative[j] = 1.0
    for j in range(n_seat):
        sacc[i_v, j, SA_AIR] += negative[j] * dt
    return first


@ti.func
def func_record_gforces(t: ti.f64, s: ti.f64, v: ti.f64, a_t: ti.f64, g0: ti.template(),
                        i_v: ti.i32,
                        k: ti.i32, track: ti.template(), train: ti.template(),
                        cfg: ti.template(), rec: ti.template(), row: ti.i64):
    """One row of the g record (``--g-filter``): ``rec[i_v, row]`` gets the time ``t`` (s,
    column 0) and the trace's g ``g0`` (columns 1..3), then per car ``c`` from column
    ``4 + c (3 + 3 n_seats)`` its heartline
    ``(g_vert, g_lat, g_long)`` and each seat's (the formulas of :func:`func_car_gforces` and
    :func:`func_seat_gforces`, at the same mass points and interpolation)."""
    gravity = train.vpar[i_v][VP_G]
    inv_g = 1.0 / gravity
    h = train.vpar[i_v][VP_H]
    ncar = train.vncar[i_v]
    ci, cw = func_car_mass_points(s, i_v, k, track, train)
    n_rows = track.samp_seg.shape[1]
    n_seat = ti.cast(cfg[CFG_NSEAT], ti.i32)
    rec[i_v, row, 0] = t
    for q in ti.static(range(3)):
        rec[i_v, row, 1 + q] = g0[q]
    for c in range(ncar):
        idx = func_row(k, n_rows, ci[c])
        r0 = track.sc[idx]
        w = cw[c]
        lv = r0 + w * (track.sc[idx + 1] - r0)
        base = 4 + c * (3 + 3 * n_seat)
        g_car = func_heartline_g(v, a_t, h, gravity, inv_g, lv)
        for q in ti.static(range(3)):
            rec[i_v, row, base + q] = g_car[q]
        if n_seat > 0:
            dkb = train.seat_dkb[idx] + w * (train.seat_dkb[idx + 1] - train.seat_dkb[idx])
            for j in range(n_seat):
                g = func_seat_gforces(v, a_t, train.seat[j, 0], train.seat[j, 1], gravity,
                                      inv_g, lv, dkb)
                for q in ti.static(range(3)):
                    rec[i_v, row, base + 3 + 3 * j + q] = g[q]


@ti.func
def func_eval(s: ti.f64, v: ti.f64, phase: ti.i32, a_t: ti.f64, i_v: ti.i32, k: ti.i32,
              track: ti.template(), train: ti.template(), cfg: ti.template(),
              with_g: ti.template()) -> vec18:
    """Forces on the train at ``(s, v)`` and, with ``with_g``, its analytic g-forces.

    ``track`` and ``train`` are the kernel's :class:`TrackTables` and :class:`VariantTables`.
    Returns ``(F_drive, F_resist, F_static, lift_vmin, n_station_cars, back_of_last_car,
    M, F_gravity, g...)``: ``F_drive`` (N) acts forward whatever the motion (gravity,
    boosts), ``F_resist`` (N, >= 0) opposes the motion at speed ``v`` (rolling, brakes, drag),
    ``F_static`` (N) is the rolling resistance that can hold the train at rest (evaluated
    only when ``v == 0``, the one case that reads it; 0 otherwise), ``lift_vmin`` (m/s) the
    largest lift speed over cars on lifts (-1: none). Entries 8..17 are the g-forces of
    :func:`func_car_gforces` and :func:`func_front_gforces` in the layout of
    :func:`func_gforces_difference`, except entry 13 (in place of the energy, which
    :func:`func_energy` computes when needed): the segment holding the front, with
    ``with_g``; else 0.
    """
    tn = func_track_numbers(track, k)
    mu = train.vpar[i_v][VP_MU]
    gravity = train.vpar[i_v][VP_G]
    inv_g = 1.0 / gravity
    thesis = cfg[CFG_FRICTION] > 0.5
    forces = TrainForces(drive=0.0, resist=0.0, static=0.0, gravity=0.0, lift_vmin=-1.0,
                         n_station=0.0, mass=0.0)
    h = train.vpar[i_v][VP_H]
    extremes = GExtremes(v_max=-1e300, v_min=1e300, lat_max=0.0, long_max=0.0, negative=0.0)
    g0 = vec3(0.0, 0.0, 0.0)
    s0 = func_wrap(s, tn.length, tn.inv_length, tn.closed)
    i0 = func_interval(s0, tn.inv_ds, tn.n)
    w0 = (s0 - i0 * tn.ds) * tn.inv_ds
    ncar = train.vncar[i_v]
    ci = ti.Vector([0] * MAX_CARS, ti.i32)
    cw = vec16(0.0)
    csp = vec16(0.0)
    csw = vec16(0.0)
    b = s - func_car_points(s0, i0, w0, ncar, k, tn, track, train, ci, cw, csp, csw)
    n_rows = track.samp_seg.shape[1]  # samples per track in the flattened sc table
    g_front = 0
    if ti.static(with_g):  # the kernel's station logic needs the front's segment
        g_front = func_segment(track.samp_seg, track.seg_start, track.n_seg, k, i0, s0)
    for c in range(ncar):
        sigp = csp[c]
        m = train.vmass[i_v][c]
        forces.mass += m
        sw = csw[c]
        i = ci[c]
        w = cw[c]
        row = func_row(k, n_rows, i)
        r0 = track.sc[row]
        r1 = track.sc[row + 1]
        lv = r0 + w * (r1 - r0)  # every per-sample scalar, interpolated
        dy = r0[SC_TY] + w * (r0[SC_DYB] + w * r0[SC_DYC])
        uy = lv[SC_UY]
        by = lv[SC_BY]
        nu = m * (v * v * lv[SC_KU] + gravity * uy)
        nb = m * (v * v * lv[SC_KB] + gravity * by)
        roll = mu * (ti.abs(nu) + ti.abs(nb))
        if thesis:
            wsets = train.car[c, 2]
            roll = mu * m * gravity * (wsets * ti.abs(uy) + 0.5 * wsets * ti.abs(by))
            nu = m * gravity * uy
            nb = m * gravity * by
        fg = -m * gravity * dy
        car_force = CarForce(drive=fg, resist=roll)
        func_behaviour_forces(r0, sw, i, v, phase, nu, nb, i_v, k, track, train, car_force,
                              forces)
        forces.drive += car_force.drive * sigp
        forces.gravity += fg * sigp
        forces.resist += car_force.resist * sigp
        if v == 0.0:  # the holding friction: only a train at rest uses it
            forces.static += roll * sigp
        if ti.static(with_g):
            func_car_gforces(v, a_t, h, gravity, inv_g, lv, extremes)
    if ti.static(with_g):
        g0 = func_front_gforces(v, a_t, h * cfg[CFG_TRACE_G], gravity, inv_g,
                                func_row(k, n_rows, ci[0]), cw[0], track)
    forces.resist += 0.5 * cfg[CFG_RHO] * train.vpar[i_v][VP_CDA] * v * v
    return vec18(forces.drive, forces.resist, forces.static, forces.lift_vmin,
                 forces.n_station, b, forces.mass, forces.gravity, extremes.v_max,
                 extremes.v_min, extremes.lat_max, extremes.long_max, extremes.negative,
                 g_front, g0[0], g0[1], g0[2], 1.0)


@ti.func
def func_energy(s: ti.f64, v: ti.f64, i_v: ti.i32, k: ti.i32, track: ti.template(),
                train: ti.template()) -> ti.f64:
    """The train's mechanical energy ``sum_c m_c (v^2 / 2 + g y(sigma_c))`` (J) at ``(s, v)``.

    Only the trace and the final state report it, so the kernel evaluates it lazily (at trace
    rows and at the end of a launch) instead of on every step.
    """
    ds = track.tk[k][0]
    inv_ds = track.tk[k][4]
    length = track.tk[k][1]
    closed = track.tk[k][2]
    gravity = train.vpar[i_v][VP_G]
    s0 = func_wrap(s, length, track.tk[k][5], closed)
    i0 = func_interval(s0, inv_ds, track.tk[k][3])
    w0 = (s0 - i0 * ds) * inv_ds
    energy = 0.0
    f = s
    for c in range(train.vncar[i_v]):
        b = func_car_back(track.chain, k, c, s, i0, w0, inv_ds)[0]
        sw = func_wrap(0.5 * (f + b), length, track.tk[k][5], closed)
        i = func_interval(sw, inv_ds, track.tk[k][3])
        w = (sw - i * ds) * inv_ds
        row = func_row(k, track.chain.shape[1], i)
        y = func_hermite(track.sc[row][SC_Y], track.sc[row][SC_TY], track.sc[row + 1][SC_Y],
                         track.sc[row + 1][SC_TY], w, ds)
        energy += train.vmass[i_v][c] * (0.5 * v * v + gravity * y)
        f = b - train.car[c, 1]
    return energy


@ti.func
def func_accel(ev: ti.template(), v: ti.f64, inv_m: ti.f64) -> ti.f64:
    """Acceleration (m/s^2) from the forces: friction opposes motion, holds at rest.

    ``inv_m`` is ``1 / ev[6]`` (the train's mass), computed once per variant: a multiply
    instead of a division on the step's critical path.
    """
    a = 0.0
    if v > 0.0:
        a = (ev[0] - ev[1]) * inv_m
    elif v < 0.0:
        a = (ev[0] + ev[1]) * inv_m
    else:
        excess = ti.max(ti.abs(ev[0]) - ev[2], 0.0)
        if ev[0] < 0.0:
            excess = -excess
        a = excess * inv_m
    return a



@ti.func
def func_gforces_difference(s: ti.f64, v: ti.f64, i_v: ti.i32, k: ti.i32, track: ti.template(),
                            train: ti.template(), cfg: ti.template(), gst: ti.template(),
                            gvalid: ti.i32) -> vec10:
    """G-forces from velocity-vector differences (thesis 4.2.5), and the energy.

    Returns ``(max g_vert, min g_vert, max |g_lat|, max |g_long|, 1 if some g_vert < 0,
    energy (J), g_vert, g_lat, g_long of car 0 at the track, 1 if the g values are valid)``.
    The heartline point (Hermite-interpolated centreline + h x Hermite-interpolated up) of
    every car is remembered in ``gst``; the acceleration is the second difference of its
    positions over the last two steps, projected on the previous step's frame (valid from the
    third step on).
    """
    ds = track.tk[k][0]
    length = track.tk[k][1]
    closed = track.tk[k][2]
    n = track.tk[k][3]
    gravity = train.vpar[i_v][VP_G]
    inv_g = 1.0 / gravity
    h = train.vpar[i_v][VP_H]
    dt = cfg[CFG_DT]
    gv_max = -1e300
    gv_min = 1e300
    gl_max = 0.0
    glo_max = 0.0
    neg = 0.0
    energy = 0.0
    gv0 = 0.0
    gl0 = 0.0
    glo0 = 0.0
    valid = 1.0
    if gvalid < 2:
        valid = 0.0
    f = s
    s0 = func_wrap(s, length, track.tk[k][5], closed)
    i0 = func_interval(s0, track.tk[k][4], n)
    w0 = (s0 - i0 * ds) * track.tk[k][4]
    for c in range(train.vncar[i_v]):
        bb = func_car_back(track.chain, k, c, s, i0, w0, track.tk[k][4])
        b = bb[0]
        sig = 0.5 * (f + b)
        m = train.vmass[i_v][c]
        sw = func_wrap(sig, length, track.tk[k][5], closed)
        i = func_interval(sw, track.tk[k][4], n)
        w = (sw - i * ds) * track.tk[k][4]
        row = func_row(k, track.chain.shape[1], i)
        y = func_hermite(track.sc[row][SC_Y], track.sc[row][SC_TY], track.sc[row + 1][SC_Y],
                         track.sc[row + 1][SC_TY], w, ds)
        energy += m * (0.5 * v * v + gravity * y)
        gv = 0.0
        gl = 0.0
        glo = 0.0
        gvt = 0.0
        glt = 0.0
        glot = 0.0
        p_track = func_hermite_vec(track.geo, k, i, w, ds, 0, 3)
        p_up = func_hermite_vec(track.geo, k, i, w, ds, 6, 9)
        for slot in ti.static(range(2)):
            c_slot = c
            hh = h
            use = 1
            if ti.static(slot == 1):
                c_slot = MAX_CARS
                hh = h * cfg[CFG_TRACE_G]
                if c != 0:
                    use = 0
            if use == 1:
                p = p_track + hh * p_up
                vh = vec3(0.0, 0.0, 0.0)
                for q in ti.static(range(3)):
                    vh[q] = (p[q] - gst[i_v, c_slot, q]) / dt
                if gvalid >= 2:
                    acc_v = vec3(0.0, 0.0, 0.0)
                    for q in ti.static(range(3)):
                        acc_v[q] = (vh[q] - gst[i_v, c_slot, 3 + q]) / dt
                    acc_v[1] += gravity
                    sp = func_wrap(gst[i_v, c_slot, 6], length, track.tk[k][5], closed)
                    ip = func_interval(sp, track.tk[k][4], n)
                    wp = (sp - ip * ds) * track.tk[k][4]
                    tt = func_lerp_vec(track.geo, k, ip, wp, 3)
                    uu = func_lerp_vec(track.geo, k, ip, wp, 6)
                    uu = (uu - uu.dot(tt) * tt).normalized()
                    bv = uu.cross(tt)
                    if ti.static(slot == 0):
                        gv = acc_v.dot(uu) * inv_g
                        gl = acc_v.dot(bv) * inv_g
                        glo = acc_v.dot(tt) * inv_g
                    else:
                        gvt = acc_v.dot(uu) * inv_g
                        glt = acc_v.dot(bv) * inv_g
                        glot = acc_v.dot(tt) * inv_g
                for q in ti.static(range(3)):
                    gst[i_v, c_slot, q] = p[q]
                    if gvalid >= 1:
                        gst[i_v, c_slot, 3 + q] = vh[q]
                gst[i_v, c_slot, 6] = sig
        if valid > 0.5:
            gv_max = ti.max(gv_max, gv)
            gv_min = ti.min(gv_min, gv)
            gl_max = ti.max(gl_max, ti.abs(gl))
            glo_max = ti.max(glo_max, ti.abs(glo))
            if gv < 0.0:
                neg = 1.0
        if c == 0:
            gv0 = gvt
            gl0 = glt
            glo0 = glot
        f = b - train.car[c, 1]
    return vec10(gv_max, gv_min, gl_max, glo_max, neg, energy, gv0, gl0, glo0, valid)
