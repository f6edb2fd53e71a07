"""Batch train physics: one parallel loop over variants, the time loop inside the kernel.

The model (``docs/physics.md``): a train of up to :data:`MAX_CARS` cars moves with one speed
``v`` (m/s) along the track; ``s`` (m, unwrapped) is the first car's front point. Cars sit on the
track by the chord method through a precomputed per-train chain table; car ``c``'s mass point is its
midpoint ``sigma_c(s)``, and every per-car force enters multiplied by ``d sigma_c / d s`` (virtual
work) so that the equations of motion conserve ``E = M v^2 / 2 + sum_c m_c g y(sigma_c)`` exactly.

Array layouts (all float64 unless marked int32; ``K`` tracks, ``S`` samples, ``V`` variants):

* ``geo[K, S, 12]``: position, tangent, up, d up / ds per sample;
* ``sc[K * S]`` rows of ``NSC`` float64: per-sample scalars, indices ``SC_*``, track ``k``'s
  sample ``i`` in row ``k * S + i`` (the host passes its ``[K, S, NSC]`` array reshaped;
  rows are read through :func:`~tcoaster.kernels.train.func_row`; all layouts and codes in
  :mod:`tcoaster.kernels.train`);
* ``samp_seg[K, S]`` int32: segment of each sample;
* ``chain[K, S, n_cars]``: arc distance (m) from the train's front at the sample to each car's
  back point (:func:`tcoaster.physics.prep.train_back_table`);
* ``tk[K, 6]``: ``ds, length, closed (0/1), n_samples, 1 / ds, 1 / length``;
* ``seg_start[K, G + 1]``, ``seg_beh[K, G]`` int32, ``seg_par[K, G, 4]``, ``run_end[K, G]``
  (distance from the track start to the end of the station run holding the segment, m),
  ``n_seg[K]`` int32;
* ``car[MAX_CARS, 4]``: length-table index, gap after the car (m), wheel sets, unused;
* ``vtrack[V]``, ``vncar[V]`` int32; ``vpar[V, NVP]`` (``VP_*``); ``vmass[V, MAX_CARS]`` (kg);
* ``seat[max(n_seats, 1), 2]``: each seat's offset (left, up) from the track (m);
  ``seat_dkb[K * S]`` (``[1]`` without seats): ``d kb / ds`` per sample (1/m^2), rows as ``sc``;
* ``cfg[NCFG]`` (``CFG_*``); ``state[V, NST]`` (``ST_*``); ``acc[V, NACC]`` (``AC_*``);
* ``gst[V, MAX_CARS + 1, 7]``: velocity-difference memory (previous heartline point, previous
  half-step velocity, previous midpoint), slot ``MAX_CARS`` = car 0 at the track;
* ``sacc[V, max(n_seats, 1), NSA]``: per-seat g extremes and airtime (``SA_*``);
* ``trace[V, R, NTR]``: trace rows of this launch (``TR_*``), NaN where none was written;
* ``g_record[V, R, 4 + n_cars (3 + 3 n_seats)]``: the g record of this launch (``[1, 1, 1]``
  without ``--g-filter``), NaN where none was written.

The host passes them in four groups (``tcoaster.physics``): the track tables ``geo .. n_seg``
(:class:`~tcoaster.kernels.train.TrackTables`), the train and variants ``car .. seat_dkb``
(:class:`~tcoaster.kernels.train.VariantTables`), the run numbers ``cfg .. row0``, and the
run state ``state, acc, gst, sacc`` followed by this launch's ``trace`` and ``g_record``.

A step is a sequence of named stages (``ti.func``, inlined by Taichi, so the kernel compiles
to one loop as if written in one piece), each reading and updating a few local structs:
:data:`Constants` (one variant's numbers, fixed for the launch), :data:`Ride` (the ``state``
row), :data:`Totals` (the ``acc`` row), :data:`Memo` (what a step leaves to the next so it can
skip a force pass) and :data:`Step` (one step's scratch values).
"""
import taichi as ti

# layouts, codes and the ti.func building blocks (the kernel reads them as globals)
from .train import *  # noqa: F401,F403

vec2 = ti.types.vector(2, ti.f64)

#: One variant's numbers for a whole launch: its index ``i_v`` and track ``k``, the time step
#: ``dt`` (s), the track's ``length`` (m), ``closed`` (0/1) and ``inv_length`` (1/m), the
#: train's inverse mass ``inv_m`` (1/kg), the ``integrator`` code (``INT_*``),
#: ``g_difference`` (1: g-forces from velocity differences), ``inv_dt`` (1/s) and ``drag_c``
#: (s/m): ``dt`` times the derivative of the drag's deceleration by ``|v|`` per unit ``|v|``,
#: ``dt rho CdA / M``, of the linearly implicit drag (:func:`func_integrator_step`).
Constants = ti.types.struct(i_v=ti.i32, k=ti.i32, dt=ti.f64, length=ti.f64, closed=ti.f64,
                            inv_length=ti.f64, inv_m=ti.f64, integrator=ti.i32,
                            g_difference=ti.i32, inv_dt=ti.f64, drag_c=ti.f64)
#: A variant's state row (``ST_*``) in registers: position ``s`` (m, unwrapped), speed ``v``
#: (m/s), ``phase`` (``PH_*``), station ``timer`` (s), arrival ``target`` (m), ``left``
#: (1 once the train left its first station), dispatches ``ndisp``, first end state ``end``
#: (``END_*``) and its time ``end_time`` (s), ``done`` (1: stopped simulating), ``gvalid``
#: (steps of velocity-difference memory, up to 2), ``station_seg`` (segment of the station
#: arrived at), ``steps`` taken, tangential acceleration ``a_t`` (m/s^2), car 0's track g
#: ``gv0, gl0, glo0``, ``energy`` (J) and the start position ``s_start`` (m).
Ride = ti.types.struct(s=ti.f64, v=ti.f64, phase=ti.i32, timer=ti.f64, target=ti.f64,
                       left=ti.f64, ndisp=ti.f64, end=ti.i32, end_time=ti.f64, done=ti.i32,
                       gvalid=ti.i32, station_seg=ti.i32, steps=ti.i64, a_t=ti.f64,
                       gv0=ti.f64, gl0=ti.f64, glo0=ti.f64, energy=ti.f64, s_start=ti.f64)
#: A variant's accumulators (``AC_*``): distance (m), max and min |v| (m/s), max and min
#: vertical g, max |lateral| and |longitudinal| g, airtime (s), energy lost (J), running steps.
Totals = ti.types.struct(dist=ti.f64, vmax=ti.f64, vmin=ti.f64, gvmax=ti.f64, gvmin=ti.f64,
                         glat=ti.f64, glong=ti.f64, air=ti.f64, elost=ti.f64, nrun=ti.f64)
#: What a step leaves to the next: ``evc`` (the forces at the current state, valid when
#: ``have_evc``), ``lift_prev`` (the lift speed the last pass saw, -1: none), ``gw`` (the
#: g-forces of a train waiting at ``s_gw``, valid when ``gw_ok``) and the state ``(s_e, v_e)``
#: whose energy is still to be evaluated when ``e_dirty``.
Memo = ti.types.struct(evc=vec18, have_evc=ti.i32, lift_prev=ti.f64, gw=vec18, gw_ok=ti.i32,
                       s_gw=ti.f64, e_dirty=ti.i32, s_e=ti.f64, v_e=ti.f64)
#: One step's scratch values: the state before it (``s_old``, ``v_old``), the position the
#: integrator reached (``s_int``), the predicted final speed ``v_pred`` (``predicted``: 1 if a
#: constraint set it) and the phase of the force pass there (``phase_eval``), ``constrained``
#: (1 if a lift, station or stop set the speed), the ``event`` (``END_*``), ``need_g`` (1 while
#: the step's g-forces are still to be evaluated) and the g-forces ``g`` (:func:`func_eval`'s
#: layout).
Step = ti.types.struct(s_old=ti.f64, v_old=ti.f64, s_int=ti.f64, v_pred=ti.f64,
                       predicted=ti.i32, phase_eval=ti.i32, constrained=ti.i32, event=ti.i32,
                       need_g=ti.i32, g=vec18)


@ti.kernel
def kernel_simulate(geo: f64_3d, sc: vsc_1d, samp_seg: i32_2d, chain: f64_3d, tk: vtk_1d,
                    seg_start: f64_2d, seg_beh: i32_2d, seg_par: f64_3d, run_end: f64_2d,
                    n_seg: i32_1d, car: f64_2d, vtrack: i32_1d, vncar: i32_1d, vpar: vvp_1d,
                    vmass: vms_1d, seat: f64_2d, seat_dkb: f64_1d, cfg: f64_1d, n_steps: ti.i32,
                    n_total: ti.i64, every: ti.i64, row0: ti.i64, g_every: ti.i64,
                    g_row0: ti.i64, state: f64_2d, acc: f64_2d, gst: f64_3d, sacc: f64_3d,
                    trace: f64_3d, g_record: f64_3d):
    """Advance every variant by up to ``n_steps`` steps (never past step ``n_total``).

    Serial in time, parallel over variants ``i_v``; ``state``/``acc``/``gst`` are read at the
    start and written back at the end, so consecutive launches continue the same run.
    ``every > 0`` writes a trace row every ``every`` steps into ``trace[i_v, row - row0]``,
    and one at the step where the variant ends (or reaches ``n_total``) into the next row;
    ``g_every > 0`` the same into ``g_record[i_v, row - g_row0]`` every ``g_every`` steps
    (:func:`~tcoaster.kernels.train.func_record_gforces`; not at a step that ran off or was
    unstable), the g series that ``--g-filter`` filters.
    Step counts are 64-bit.
    One pass over the cars per step in the common case: the forces and analytic g-forces at
    the new state are evaluated together and reused as the next step's initial forces. The
    pass runs at the predicted constrained speed (the last lift speed, the station carry), so
    lifts and station carries need one pass too; a second pass runs only when the prediction
    missed or a behaviour changed the position or the phase (same bits either way). The energy
    is evaluated only for trace rows and the final state.
    """
    track = ti.static(TrackTables(geo, sc, samp_seg, chain, tk, seg_start, seg_beh, seg_par,
                                  run_end, n_seg))
    train = ti.static(VariantTables(car, vtrack, vncar, vpar, vmass, seat,
                                    seat_dkb))
    for i_v0 in range(vtrack.shape[0]):
        const = func_constants(i_v0 & ROW_MASK, track, train, cfg)
        ride = func_load_ride(state, const.i_v)
        totals = func_load_totals(acc, const.i_v)
        memo = func_start_memo(ride)
        for _ in range(n_steps):
            if ride.done == 0 and ride.steps < n_total:
                step = func_start_step(ride)
                if ride.phase == PH_WAITING:
                    func_wait_in_station(ride, memo, step, const, cfg)
                else:
                    func_integrate(ride, totals, memo, step, const, track, train, cfg)
                    if step.event != END_UNSTABLE:
                        func_constrain(ride, memo, step, const, track, train, cfg)
                func_count_step(ride, totals, step, const)
                if step.event != END_RAN_OFF and step.event != END_UNSTABLE:
                    func_step_gforces(ride, totals, memo, step, const, track, train, cfg, gst,
                                      sacc)
                func_end_run(ride, step, const, cfg)
                if g_every > 0 and step.event != END_RAN_OFF and step.event != END_UNSTABLE \
                        and (ride.steps % g_every == 0 or ride.done == 1
                             or ride.steps == n_total):
                    g_row = (ride.steps + g_every - 1) // g_every - 1 - g_row0
                    if g_row >= 0 and g_row < g_record.shape[1]:
                        func_record_gforces(ride.steps * const.dt, ride.s, ride.v, ride.a_t,
                                            vec3(ride.gv0, ride.gl0, ride.glo0), const.i_v,
                                            const.k, track, train, cfg, g_record, g_row)
                if every > 0 and (ride.steps % every == 0 or ride.done == 1
                                  or ride.steps == n_total):
                    func_write_trace_row(ride, memo, const, track, train, every, row0,
                                         n_total, trace)
        if memo.e_dirty == 1:
            ride.energy = func_energy(memo.s_e, memo.v_e, const.i_v, const.k, track, train)
        func_store_ride(ride, const, state)
        func_store_totals(totals, const, acc)


# -- loading and storing a variant -----------------------------------------------------------

@ti.func
def func_constants(i_v: ti.i32, track: ti.template(), train: ti.template(),
                   cfg: ti.template()) -> Constants:
    """Variant ``i_v``'s :data:`Constants` (``i_v`` already masked, see ``ROW_MASK``)."""
    k = train.vtrack[i_v] & ROW_MASK  # the masks only tell LLVM the indices are small (func_row)
    total_m = 0.0  # summed in func_eval's order, so 1 / total_m is 1 / ev[6] exactly
    for c in range(train.vncar[i_v]):
        total_m += train.vmass[i_v][c]
    inv_m = 1.0 / total_m
    return Constants(i_v=i_v, k=k, dt=cfg[CFG_DT], length=track.tk[k][1],
                     closed=track.tk[k][2], inv_length=track.tk[k][5], inv_m=inv_m,
                     integrator=ti.cast(cfg[CFG_INTEGRATOR], ti.i32),
                     g_difference=cfg[CFG_GMETHOD] > 0.5, inv_dt=1.0 / cfg[CFG_DT],
                     drag_c=cfg[CFG_DT] * cfg[CFG_RHO] * train.vpar[i_v][VP_CDA] * inv_m)


@ti.func
def func_load_ride(state: ti.template(), i_v: ti.i32) -> Ride:
    """Variant ``i_v``'s state row as a :data:`Ride`."""
    return Ride(s=state[i_v, ST_S], v=state[i_v, ST_V],
                phase=ti.cast(state[i_v, ST_PHASE], ti.i32), timer=state[i_v, ST_TIMER],
                target=state[i_v, ST_TARGET], left=state[i_v, ST_LEFT],
                ndisp=state[i_v, ST_NDISP], end=ti.cast(state[i_v, ST_END], ti.i32),
                end_time=state[i_v, ST_ENDT], done=ti.cast(state[i_v, ST_DONE], ti.i32),
                gvalid=ti.cast(state[i_v, ST_GVALID], ti.i32),
                station_seg=ti.cast(state[i_v, ST_STSEG], ti.i32),
                steps=ti.cast(state[i_v, ST_STEPS], ti.i64), a_t=state[i_v, ST_A],
                gv0=state[i_v, ST_GV0], gl0=state[i_v, ST_GL0], glo0=state[i_v, ST_GLO0],
                energy=state[i_v, ST_E], s_start=state[i_v, ST_SSTART])


@ti.func
def func_load_totals(acc: ti.template(), i_v: ti.i32) -> Totals:
    """Variant ``i_v``'s accumulator row as :data:`Totals`."""
    return Totals(dist=acc[i_v, AC_DIST], vmax=acc[i_v, AC_VMAX], vmin=acc[i_v, AC_VMIN],
                  gvmax=acc[i_v, AC_GVMAX], gvmin=acc[i_v, AC_GVMIN], glat=acc[i_v, AC_GLAT],
                  glong=acc[i_v, AC_GLONG], air=acc[i_v, AC_AIR], elost=acc[i_v, AC_ELOST],
                  nrun=acc[i_v, AC_NRUN])


@ti.func
def func_start_memo(ride: ti.template()) -> Memo:
    """An empty :data:`Memo`: no forces to reuse, the energy evaluated at the start state."""
    return Memo(evc=vec18(0.0), have_evc=0, lift_prev=-1.0, gw=vec18(0.0), gw_ok=0, s_gw=0.0,
                e_dirty=0, s_e=ride.s, v_e=ride.v)


@ti.func
def func_store_ride(ride: ti.template(), const: ti.template(), state: ti.template()):
    """Write ``ride`` back to its state row (``ST_SSTART`` never changes)."""
    i_v = const.i_v
    state[i_v, ST_S] = ride.s
    state[i_v, ST_V] = ride.v
    state[i_v, ST_T] = ride.steps * const.dt
    state[i_v, ST_PHASE] = ride.phase
    state[i_v, ST_TIMER] = ride.timer
    state[i_v, ST_TARGET] = ride.target
    state[i_v, ST_LEFT] = ride.left
    state[i_v, ST_NDISP] = ride.ndisp
    state[i_v, ST_END] = ride.end
    state[i_v, ST_ENDT] = ride.end_time
    state[i_v, ST_DONE] = ride.done
    state[i_v, ST_GVALID] = ride.gvalid
    state[i_v, ST_STSEG] = ride.station_seg
    state[i_v, ST_STEPS] = ride.steps
    state[i_v, ST_A] = ride.a_t
    state[i_v, ST_GV0] = ride.gv0
    state[i_v, ST_GL0] = ride.gl0
    state[i_v, ST_GLO0] = ride.glo0
    state[i_v, ST_E] = ride.energy


@ti.func
def func_store_totals(totals: ti.template(), const: ti.template(), acc: ti.template()):
    """Write ``totals`` back to their accumulator row."""
    i_v = const.i_v
    acc[i_v, AC_DIST] = totals.dist
    acc[i_v, AC_VMAX] = totals.vmax
    acc[i_v, AC_VMIN] = totals.vmin
    acc[i_v, AC_GVMAX] = totals.gvmax
    acc[i_v, AC_GVMIN] = totals.gvmin
    acc[i_v, AC_GLAT] = totals.glat
    acc[i_v, AC_GLONG] = totals.glong
    acc[i_v, AC_AIR] = totals.air
    acc[i_v, AC_ELOST] = totals.elost
    acc[i_v, AC_NRUN] = totals.nrun


# -- the stages of one step ------------------------------------------------------------------

@ti.func
def func_start_step(ride: ti.template()) -> Step:
    """A new step's :data:`Step`: nothing constrained, no event, g-forces still to do."""
    return Step(s_old=ride.s, v_old=ride.v, s_int=ride.s, v_pred=ride.v, predicted=0,
                phase_eval=ride.phase, constrained=0, event=END_NONE, need_g=1, g=vec18(0.0))


@ti.func
def func_wait_in_station(ride: ti.template(), memo: ti.template(), step: ti.template(),
                         const: ti.template(), cfg: ti.template()):
    """A train waiting in a station stays at rest until the wait is over, then departs."""
    ride.timer += const.dt
    ride.v = 0.0
    step.constrained = 1
    memo.have_evc = 0
    if ride.timer >= cfg[CFG_WAIT] - 1e-9 * const.dt:
        ride.phase = PH_DEPARTING
        ride.ndisp += 1.0


@ti.func
def func_integrator_step(s: ti.f64, v: ti.f64, a0: ti.f64, damp: ti.f64, phase: ti.i32,
                         const: ti.template(), track: ti.template(), train: ti.template(),
                         cfg: ti.template()) -> vec2:
    """``(s, v)`` after one step of the run's integrator, from the acceleration ``a0`` at
    ``(s, v)``: semi-implicit Euler (``v`` first), explicit Euler or classic RK4 (three more
    force passes).

    The Euler methods take the drag linearly implicit: ``v1 = v + dt a0 damp`` with
    ``damp = 1 / (1 + dt rho CdA |v| / M)`` (the drag's deceleration ``k v |v|`` linearized
    about ``v``: ``dt`` times its derivative is ``2 k |v| dt``), so a stiff drag (a light car,
    a large CdA) relaxes to the terminal speed instead of overshooting. RK4 is explicit.
    """
    dt = const.dt
    s1 = s
    v1 = v
    if const.integrator == INT_RK4:
        i_v = const.i_v
        k = const.k
        v2 = v + 0.5 * dt * a0
        ev = func_eval(s + 0.5 * dt * v, v2, phase, 0.0, i_v, k, track, train, cfg, False)
        a2 = func_accel(ev, v2, const.inv_m)
        v3 = v + 0.5 * dt * a2
        ev = func_eval(s + 0.5 * dt * v2, v3, phase, 0.0, i_v, k, track, train, cfg, False)
        a3 = func_accel(ev, v3, const.inv_m)
        v4 = v + dt * a3
        ev = func_eval(s + dt * v3, v4, phase, 0.0, i_v, k, track, train, cfg, False)
        a4 = func_accel(ev, v4, const.inv_m)
        v1 = v + dt / 6.0 * (a0 + 2.0 * a2 + 2.0 * a3 + a4)
        s1 = s + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    elif const.integrator == INT_EULER:
        v1 = v + dt * a0 * damp
        s1 = s + dt * v
    else:
        v1 = v + dt * a0 * damp
        s1 = s + dt * v1
    return vec2(s1, v1)


@ti.func
def func_stop_at_turn(s: ti.f64, v: ti.f64, a0: ti.f64, sv: ti.template(), phase: ti.i32,
                      const: ti.template(), track: ti.template(), train: ti.template(),
                      cfg: ti.template()):
    """Stop handling: when the step from ``(s, v)`` to ``sv = (s1, v1)`` reverses or zeroes
    the speed and the holding friction at ``s1`` can keep the train at rest, it stops where
    it turned (half the distance covered while decelerating at ``a0``) instead."""
    if v != 0.0 and (sv[1] == 0.0 or (sv[1] > 0.0) != (v > 0.0)):
        evs = func_eval(sv[0], 0.0, phase, 0.0, const.i_v, const.k, track, train, cfg, False)
        if ti.abs(evs[0]) <= evs[2]:
            tau = const.dt
            if a0 != 0.0:
                tau = ti.min(const.dt, ti.abs(v / a0))
            sv[0] = s + 0.5 * v * tau
            sv[1] = 0.0


@ti.func
def func_integrate(ride: ti.template(), totals: ti.template(), memo: ti.template(),
                   step: ti.template(), const: ti.template(), track: ti.template(),
                   train: ti.template(), cfg: ti.template()):
    """Move a train that is not waiting by one step, from the forces at the step's start
    (the last step's pass when it is still valid), and book the energy lost on the way.

    The work booked is the resisting force the step applied (with the implicit drag,
    ``max(F_resist damp + sign(v) F_drive (1 - damp), 0)``) times the path at the step's mean
    speed ``(|v| + |v1|) dt / 2`` (the Euler methods; the path ``|s1 - s|`` for RK4 and a
    stop at a turn), so that on the level it equals the kinetic energy lost. A step that leaves the
    physical range (``|v| > SPEED_LIMIT``, or not finite) is not taken: the event is
    ``END_UNSTABLE`` and the state stays the last stable one.
    """
    ev0 = memo.evc
    if memo.have_evc == 0:
        ev0 = func_eval(ride.s, ride.v, ride.phase, 0.0, const.i_v, const.k, track, train, cfg,
                        False)
    a0 = func_accel(ev0, ride.v, const.inv_m)
    damp = 1.0 / (1.0 + const.drag_c * ti.abs(ride.v))
    sv = func_integrator_step(ride.s, ride.v, a0, damp, ride.phase, const, track, train, cfg)
    func_stop_at_turn(ride.s, ride.v, a0, sv, ride.phase, const, track, train, cfg)
    if ti.abs(sv[1]) <= SPEED_LIMIT:
        f_res = ev0[1]
        path = ti.abs(sv[0] - ride.s)
        if const.integrator != INT_RK4:
            f_res = ti.max(ev0[1] * damp + ti.math.sign(ride.v) * ev0[0] * (1.0 - damp), 0.0)
            if sv[1] != 0.0 or ride.v == 0.0:  # not stopped at a turn: the mean speed's path
                path = 0.5 * (ti.abs(ride.v) + ti.abs(sv[1])) * const.dt
        totals.elost += f_res * path
        ride.s = sv[0]
        ride.v = sv[1]
    else:
        step.event = END_UNSTABLE
    step.s_int = ride.s


@ti.func
def func_predict_speed(ride: ti.template(), memo: ti.template(), step: ti.template(),
                       const: ti.template(), track: ti.template(), train: ti.template()):
    """Predict the step's final speed from its constraints (a lift's speed from the last pass,
    the station carry), so that one pass there usually serves as the step's g-forces and the
    next step's forces; :func:`func_keep_pass` checks the prediction (it only saves work,
    never changes bits)."""
    step.v_pred = ride.v
    step.predicted = 0
    if memo.lift_prev >= 0.0 and step.v_pred < memo.lift_prev:
        step.v_pred = memo.lift_prev
        step.predicted = 1
    if ride.phase == PH_ARRIVING:
        vmin_p = track.seg_par[const.k, ride.station_seg, 2] * train.vpar[const.i_v][VP_LIFT]
        if step.v_pred < vmin_p:
            step.v_pred = vmin_p
            step.predicted = 1


@ti.func
def func_station(ride: ti.template(), step: ti.template(), ev1: ti.template(),
                 const: ti.template(), track: ti.template(), train: ti.template()):
    """Station behaviour from the pass ``ev1`` at the new state: a running train whose front
    enters a station arrives (braked down to, and carried at, the station speed up to the end
    of the station run, then waiting; a completed ride on an open track); a departing train
    runs once no car is in a station and its front has left it."""
    k = const.k
    g_f = ti.cast(ev1[13], ti.i32)  # the front's segment at s
    b_f = track.seg_beh[k, g_f]
    # folded s >= 0: always on a closed track
    front_station = (b_f == B_STATION or b_f == B_SHUTTLE) and \
        (const.closed > 0.5 or ride.s >= 0.0)
    if ride.phase == PH_RUNNING and front_station and ride.v > 0.0:
        ride.phase = PH_ARRIVING
        ride.station_seg = g_f
        ride.target = ride.s + (track.run_end[k, g_f]
                                - func_wrap(ride.s, const.length, const.inv_length, const.closed))
    if ride.phase == PH_ARRIVING:
        vmin_st = track.seg_par[k, ride.station_seg, 2] * train.vpar[const.i_v][VP_LIFT]
        if ride.v < vmin_st:
            ride.v = vmin_st
            step.constrained = 1
        if ride.s >= ride.target or ride.v <= 0.0:
            if ride.s >= ride.target:
                ride.s = ride.target
            ride.v = 0.0
            step.constrained = 1
            ride.phase = PH_WAITING
            ride.timer = 0.0
            if ride.left > 0.5 and const.closed < 0.5:
                step.event = END_COMPLETED
    if ride.phase == PH_DEPARTING and ev1[4] == 0.0 and not front_station:
        ride.phase = PH_RUNNING
        ride.left = 1.0


@ti.func
def func_keep_pass(ride: ti.template(), memo: ti.template(), step: ti.template(),
                   ev1: ti.template()):
    """Keep the pass ``ev1`` as the step's g-forces and the next step's forces when it ran at
    exactly the final state (speed, phase, position), else drop it."""
    if step.constrained == step.predicted and ride.v == step.v_pred and \
            ride.phase == step.phase_eval and ride.s == step.s_int:
        step.g = ev1
        step.need_g = 0
        memo.evc = ev1
        memo.have_evc = 1
    else:
        memo.have_evc = 0


@ti.func
def func_constrain(ride: ti.template(), memo: ti.template(), step: ti.template(),
                   const: ti.template(), track: ti.template(), train: ti.template(),
                   cfg: ti.template()):
    """One pass (forces and g-forces) at the integrated state and the predicted speed, then
    the end checks and the speed constraints: running off an open track, lifts, stations,
    a completed lap, a stall."""
    step.phase_eval = ride.phase
    func_predict_speed(ride, memo, step, const, track, train)
    a_p = 0.0
    if step.predicted == 0:
        a_p = (ride.v - step.v_old) / const.dt
    ev1 = func_eval(ride.s, step.v_pred, ride.phase, a_p, const.i_v, const.k, track, train, cfg,
                    True)
    memo.lift_prev = ev1[3]
    if const.closed < 0.5 and (ride.s > const.length or ev1[5] < 0.0):
        step.event = END_RAN_OFF
        step.need_g = 0
    else:
        if ev1[3] >= 0.0 and ride.v < ev1[3]:  # a lift carries the train at its speed
            ride.v = ev1[3]
            step.constrained = 1
        func_station(ride, step, ev1, const, track, train)
        if const.closed > 0.5 and ride.s - ride.s_start >= const.length:
            step.event = END_COMPLETED
        if (ride.phase == PH_RUNNING or ride.phase == PH_DEPARTING) and ride.v == 0.0 \
                and step.v_old == 0.0 and ride.s == step.s_old:
            step.event = END_STALLED
        func_keep_pass(ride, memo, step, ev1)


@ti.func
def func_count_step(ride: ti.template(), totals: ti.template(), step: ti.template(),
                    const: ti.template()):
    """Count the step; its tangential acceleration (0 when a constraint set the speed), the
    distance and the speed extremes (the minimum only while running freely)."""
    ride.steps += 1
    ride.a_t = 0.0
    if step.constrained == 0:
        ride.a_t = (ride.v - step.v_old) / const.dt
    ds = ti.abs(ride.s - step.s_old)
    totals.dist += ds
    av = ti.abs(ride.v)
    # the step's mean speed too, so that distance <= ride time * max speed holds exactly
    am = ds * const.inv_dt
    am = av if av > am else am
    # comparisons, not ti.max/ti.min (NaN-preserving, three instructions each on x86):
    # nothing here is NaN
    totals.vmax = am if am > totals.vmax else totals.vmax
    if ride.phase == PH_RUNNING:
        totals.vmin = av if av < totals.vmin else totals.vmin
        totals.nrun += 1.0


@ti.func
def func_step_gforces(ride: ti.template(), totals: ti.template(), memo: ti.template(),
                      step: ti.template(), const: ti.template(), track: ti.template(),
                      train: ti.template(), cfg: ti.template(), gst: ti.template(),
                      sacc: ti.template()):
    """The step's g-forces (the kept pass; the last ones of a train waiting in place; a pass
    of their own; or the velocity differences) folded into the totals, and with seats the
    seats' (:func:`func_seat_pass`, at the step's final ``(s, v, a_t)``, the arguments of the
    step's analytic g); the new state's energy becomes due."""
    if step.need_g == 1 and not const.g_difference:
        if ride.phase == PH_WAITING and memo.gw_ok == 1 and ride.s == memo.s_gw \
                and ride.v == 0.0 and ride.a_t == 0.0:
            step.g = memo.gw  # waiting in place: the same arguments, the same values
        else:
            step.g = func_eval(ride.s, ride.v, ride.phase, ride.a_t, const.i_v, const.k, track,
                               train, cfg, True)
            memo.gw_ok = 0
            if ride.phase == PH_WAITING and ride.v == 0.0 and ride.a_t == 0.0:
                memo.gw = step.g
                memo.gw_ok = 1
                memo.s_gw = ride.s
        if ride.phase != PH_WAITING:
            memo.evc = step.g
            memo.have_evc = 1
    if const.g_difference:
        gd = func_gforces_difference(ride.s, ride.v, const.i_v, const.k, track, train, cfg, gst,
                                     ride.gvalid)
        for q in ti.static(range(10)):
            step.g[8 + q] = gd[q]
    ride.gvalid = ti.min(ride.gvalid + 1, 2)
    if step.g[17] > 0.5:
        totals.gvmax = step.g[8] if step.g[8] > totals.gvmax else totals.gvmax
        totals.gvmin = step.g[9] if step.g[9] < totals.gvmin else totals.gvmin
        totals.glat = step.g[10] if step.g[10] > totals.glat else totals.glat
        totals.glong = step.g[11] if step.g[11] > totals.glong else totals.glong
        totals.air += step.g[12] * const.dt
        ride.gv0 = step.g[14]
        ride.gl0 = step.g[15]
        ride.glo0 = step.g[16]
        if cfg[CFG_NSEAT] > 0.5:
            g_seat = func_seat_pass(ride.s, ride.v, ride.a_t, const.dt, const.i_v, const.k,
                                    track, train, cfg, sacc)
            if cfg[CFG_TRACE_SEAT] > 0.5:
                ride.gv0 = g_seat[0]
                ride.gl0 = g_seat[1]
                ride.glo0 = g_seat[2]
    memo.s_e = ride.s
    memo.v_e = ride.v
    memo.e_dirty = 1


@ti.func
def func_end_run(ride: ti.template(), step: ti.template(), const: ti.template(),
                 cfg: ti.template()):
    """Record the step's event as the end state if it is the first; stop simulating the
    variant unless the run continues after its end (never after running off the track or
    an unstable step)."""
    if step.event != END_NONE:
        if ride.end == END_NONE or step.event == END_UNSTABLE:
            ride.end = step.event
            ride.end_time = ride.steps * const.dt
        if cfg[CFG_CONTINUE] < 0.5 or step.event == END_RAN_OFF or \
                step.event == END_UNSTABLE:
            ride.done = 1


@ti.func
def func_write_trace_row(ride: ti.template(), memo: ti.template(), const: ti.template(),
                         track: ti.template(), train: ti.template(), every: ti.i64,
                         row0: ti.i64, n_total: ti.i64, trace: ti.template()):
    """Write the state after step ``ride.steps`` as its trace row ``ceil(steps / every) - 1``
    (a multiple of ``every``, or the step where the variant ended or the run reached
    ``n_total``, which takes the next row and the end-state code), if that row belongs to
    this launch (the energy is evaluated here when due)."""
    row = (ride.steps + every - 1) // every - 1 - row0
    if row >= 0 and row < trace.shape[1]:
        k = const.k
        i_v = const.i_v
        sw = func_wrap(ride.s, const.length, const.inv_length, const.closed)
        i_f = func_interval(sw, track.tk[k][4], track.tk[k][3])
        w_f = (sw - i_f * track.tk[k][0]) / track.tk[k][0]
        g_f = func_segment(track.samp_seg, track.seg_start, track.n_seg, k, i_f, sw)
        p_f = func_hermite_vec(track.geo, k, i_f, w_f, track.tk[k][0], 0, 3)
        code = 0.0  # moving
        if ride.done == 1:
            code = 3.0 + ride.end
        elif ride.steps == n_total:
            code = 3.0 + END_TIMEOUT
            if ride.end != END_NONE:
                code = 3.0 + ride.end
        elif ride.phase == PH_WAITING:
            code = 2.0
        elif ride.v == 0.0:
            code = 1.0
        trace[i_v, row, TR_T] = ride.steps * const.dt
        trace[i_v, row, TR_S] = sw
        trace[i_v, row, TR_V] = ride.v
        trace[i_v, row, TR_A] = ride.a_t
        for q in ti.static(range(3)):
            trace[i_v, row, TR_X + q] = p_f[q]
        trace[i_v, row, TR_GV] = ride.gv0
        trace[i_v, row, TR_GL] = ride.gl0
        trace[i_v, row, TR_GLONG] = ride.glo0
        if memo.e_dirty == 1:
            ride.energy = func_energy(memo.s_e, memo.v_e, i_v, k, track, train)
            memo.e_dirty = 0
        trace[i_v, row, TR_E] = ride.energy
        trace[i_v, row, TR_SEG] = g_f
        trace[i_v, row, TR_BEH] = track.seg_beh[k, g_f]
        trace[i_v, row, TR_STATE] = code
