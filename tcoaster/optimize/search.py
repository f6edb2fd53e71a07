"""CMA-ES over track shapes, each generation evaluated as one batch (``docs/optimize.md``).

The optimizer is pycma's ask/tell :class:`cma.CMAEvolutionStrategy` on the free variables
scaled to ``[0, 1]`` (bounds handled by pycma). A generation's ``population`` candidates are
evaluated together: the free variables are applied to the start track with the editor's own
tools (:func:`candidate`), all candidates are sampled by one :func:`~tcoaster.build_table` call
and ridden by one :func:`~tcoaster.simulate` call (one train per track), and the objective is
computed in NumPy. When the batch's tables would exceed ``max_batch_bytes`` the population is
split into chunks of equal size, each still one build and one simulate.

Feasibility: a candidate that fails the screening checks of :func:`screen` gets the objective
``INFEASIBLE * (1 + number of failed checks)`` and is not ridden; one the editor refuses
(below ground), or whose ride does not end as the start track's ride ends (or as
``end_state`` says), gets ``INFEASIBLE * 2``; all larger than any feasible objective
(feasible objectives are capped just below ``INFEASIBLE``). The returned
track passes the full :func:`tcoaster.track.validate.validate`: the best candidates are kept
and checked in order at the end.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import TcoasterError
from ..geometry.table import BYTES_PER_SAMPLE, build_table
from ..physics.simulation import END_STATES, seats_worst, simulate
from ..track import editor
from ..track.model import Track
from ..track.validate import (DEFAULT_CLEARANCE_M, DEFAULT_MAX_CLOSING_MISMATCH_DEG,
                              DEFAULT_MAX_CURVATURE, DEFAULT_MIN_SEGMENT_M, validate)
from .rider import frame_terms, rider_g
from .spec import FreeVar, Goal, OptimizeSpec

#: Objective of an infeasible candidate (times 1 + the number of failed checks).
INFEASIBLE = 1e9
#: Default memory bound (bytes) of one chunk's tables, prepared physics tables and traces.
MAX_BATCH_BYTES = 2 * 2**30
#: Physics-side bytes per sample of a prepared track (geo, sc, chain rows; kernels.physics).
PHYSICS_BYTES_PER_SAMPLE = 8 * (12 + 16 + 16)
#: Feasible candidates kept for the final full validation.
ELITE = 16


@dataclass
class Timing:
    """Seconds spent per stage over the whole run."""

    candidates: float = 0.0
    geometry: float = 0.0
    screening: float = 0.0
    physics: float = 0.0
    objective: float = 0.0


@dataclass(frozen=True)
class OptimizeResult:
    """What :func:`optimize` found.

    ``track`` is the best feasible track (None when none was found); ``objective`` and
    ``start_objective`` its and the start track's objective; ``goals`` one dict per goal
    (``name``, ``quantity``, ``segments``, ``target``/``min``/``max``, ``start``, ``final``);
    ``offsets`` the best free-variable values (offsets from the start, m or degrees); ``log``
    one dict per generation (``generation``, ``best``, ``median``, ``sigma``, ``evaluations``,
    ``seconds``, ``feasible``: the generation's feasible candidates); ``timing`` seconds per
    stage; ``interrupted`` whether Ctrl-C stopped it.
    """

    track: Track | None
    objective: float
    start_objective: float
    goals: list
    offsets: list
    evaluations: int
    generations: int
    seconds: float
    log: list
    timing: dict
    interrupted: bool
    feasible: bool
    chunk_size: int

    @property
    def candidates_per_second(self) -> float:
        return self.evaluations / self.seconds if self.seconds > 0 else 0.0

    def as_dict(self) -> dict:
        """The ``--json`` summary."""
        return {"feasible": self.feasible, "objective": _finite(self.objective),
                "start_objective": _finite(self.start_objective), "goals": self.goals,
                "offsets": self.offsets, "evaluations": self.evaluations,
                "generations": self.generations, "seconds": self.seconds,
                "candidates_per_second": self.candidates_per_second,
                "chunk_size": self.chunk_size, "timing": self.timing,
                "interrupted": self.interrupted}


def _finite(x):
    return float(x) if x is not None and math.isfinite(x) else None


# -- candidates ----------------------------------------------------------------------------
def _key_point(track: Track, k: int) -> np.ndarray:
    if k < track.n_segments:
        return np.asarray(track.segments[k].start, dtype=float)
    return np.asarray(track.segments[-1].end, dtype=float)


def _aux_point(track: Track, k: int, side: str) -> np.ndarray:
    n = track.n_segments
    if side == "in":
        return np.asarray(track.segments[(k - 1) % n].aux_end, dtype=float)
    return np.asarray(track.segments[k % n].aux_start, dtype=float)


def apply_free(track: Track, var: FreeVar, offset: float) -> Track:
    """Track with one free variable applied: ``offset`` added to the current value (m on
    ``axis``, or degrees of the segment's roll), with the editor's continuity-keeping tools."""
    if var.op == "roll":
        return editor.set_roll(track, var.index, track.segments[var.index].roll_deg + offset)
    axis = "xyz".index(var.axis)
    if var.op == "move-key":
        p = _key_point(track, var.index)
        p[axis] += offset
        return editor.move_key(track, var.index, p)
    a = _aux_point(track, var.index, var.side)
    a[axis] += offset
    return editor.move_aux(track, var.index, var.side, a)


def candidate(spec: OptimizeSpec, offsets) -> Track:
    """The start track with every free variable's offset applied, in the spec's order.

    Raises ``TcoasterError`` when an editor tool refuses (e.g. a curve below ground).
    """
    track = spec.track
    pairs = list(zip(spec.free, offsets))
    if any(var.op == "element" for var, _ in pairs):  # rebuild the recipe first
        track = recipe_candidate(spec, [(v, off) for v, off in pairs if v.op == "element"])
    for var, off in pairs:
        if var.op != "element":
            track = apply_free(track, var, float(off))
    return track


def recipe_candidate(spec: OptimizeSpec, element_vars) -> Track:
    """The spec's element recipe built with each ``(var, offset)`` added to its parameter."""
    import copy

    from ..track.elements.spec import build

    recipe = copy.deepcopy(spec.recipe)
    for var, off in element_vars:
        recipe["element"][var.index][var.param] = var.start + float(off)
    return build(recipe)


def offsets_of(spec: OptimizeSpec, x: np.ndarray) -> np.ndarray:
    """Free-variable offsets for CMA's unit-cube point ``x`` (coordinates past the free
    variables, see :func:`unit_start`, are ignored)."""
    low = np.array([v.low for v in spec.free])
    high = np.array([v.high for v in spec.free])
    unit = np.clip(np.asarray(x, dtype=float)[:len(spec.free)], 0.0, 1.0)
    return low + unit * (high - low)


def unit_start(spec: OptimizeSpec) -> np.ndarray:
    """The start track (every offset 0) in CMA's unit cube. pycma needs at least two
    dimensions, so a single free variable gets a second, ignored coordinate."""
    x0 = [(0.0 - v.low) / (v.high - v.low) for v in spec.free]
    return np.array(x0 + [0.5] * max(0, 2 - len(x0)))


# -- screening -----------------------------------------------------------------------------
def _self_intersects(pos: np.ndarray, s: np.ndarray, closed: bool, length: float,
                     clearance: float) -> bool:
    """Whether two samples closer than ``clearance`` lie more than ``clearance * pi / 2``
    apart along the track (validate's rule), by a k-d tree over samples ~clearance/4 apart."""
    from scipy.spatial import cKDTree

    step = _step(s, clearance)
    m = len(s) - 1 if closed else len(s)
    pts, arc = pos[:m:step], s[:m:step]
    pairs = cKDTree(pts).query_pairs(clearance, output_type="ndarray")
    return _far_apart(arc[pairs[:, 0]], arc[pairs[:, 1]], closed, length, clearance) \
        if len(pairs) else False


def _step(s: np.ndarray, clearance: float) -> int:
    return max(1, int(clearance / 4.0 / max(float(s[1] - s[0]), 1e-9)))


def _far_apart(a: np.ndarray, b: np.ndarray, closed: bool, length: float,
               clearance: float) -> bool:
    gap = np.abs(a - b)
    if closed:
        gap = np.minimum(gap, length - gap)
    return bool((gap > clearance * math.pi / 2.0).any())


def changed_segments(spec: OptimizeSpec) -> set[int]:
    """Segments whose shape a free variable can change (a roll changes no position)."""
    track, out = spec.track, set()
    n = track.n_segments
    if any(var.op == "element" for var in spec.free):  # a rebuilt recipe may change anything
        return set(range(n))
    for var in spec.free:
        if var.op == "roll":
            continue
        k = var.index
        if k > 0 or track.closed:
            out.add((k - 1) % n)
        if k < n:
            out.add(k % n)
    return out


class IntersectionScreen:
    """Self-intersection screening that re-checks only what the free variables can move.

    The samples of the segments no free variable touches keep their positions in every
    candidate, so their pairs among themselves are checked once, on the start track; per
    candidate only the moved segments' samples are paired, with each other and with a k-d tree
    of the fixed samples built once. Arc gaps use each candidate's own segment starts.
    """

    def __init__(self, spec: OptimizeSpec, clearance: float = DEFAULT_CLEARANCE_M):
        from scipy.spatial import cKDTree

        self.clearance = clearance
        self.moved = np.array(sorted(changed_segments(spec)), dtype=np.int64)
        # element variables rebuild the track (its segment count may change): check it whole
        self.everything = any(var.op == "element" for var in spec.free)
        table = build_table([spec.track], ds=spec.params.ds)
        n = int(table.n_samples[0])
        s = table.distance(0)
        step = _step(s, clearance)
        m = n - 1 if spec.track.closed else n
        idx = np.arange(0, m, step)
        seg = table.segment[0, idx]
        fixed = ~np.isin(seg, self.moved)
        self.fixed_seg = seg[fixed]
        self.fixed_local = s[idx][fixed] - table.seg_start[0, self.fixed_seg]
        pts = table.position[0, idx][fixed]
        self.tree = cKDTree(pts) if len(pts) else None
        pairs = self.tree.query_pairs(clearance, output_type="ndarray") if len(pts) else \
            np.zeros((0, 2), dtype=np.int64)
        arc = s[idx][fixed]
        self.fixed_clash = bool(len(pairs)) and _far_apart(
            arc[pairs[:, 0]], arc[pairs[:, 1]], spec.track.closed, float(table.length[0]),
            clearance)

    def fails(self, table, k: int, closed: bool) -> bool:
        """Whether track ``k`` of ``table`` (a candidate of the spec) intersects itself."""
        from scipy.spatial import cKDTree

        if self.fixed_clash:
            return True
        n = int(table.n_samples[k])
        s = table.distance(k)
        length = float(table.length[k])
        step = _step(s, self.clearance)
        m = n - 1 if closed else n
        idx = np.arange(0, m, step)
        moved = np.full(len(idx), True) if self.everything else \
            np.isin(table.segment[k, idx], self.moved)
        if not moved.any():
            return False
        pts, arc = table.position[k, idx][moved], s[idx][moved]
        own = cKDTree(pts)
        pairs = own.query_pairs(self.clearance, output_type="ndarray")
        if len(pairs) and _far_apart(arc[pairs[:, 0]], arc[pairs[:, 1]], closed, length,
                                     self.clearance):
            return True
        if self.tree is None:
            return False
        cross = own.sparse_distance_matrix(self.tree, self.clearance, output_type="ndarray")
        if not len(cross):
            return False
        j = cross["j"]
        fixed_arc = table.seg_start[k, self.fixed_seg[j]] + self.fixed_local[j]
        return _far_apart(arc[cross["i"]], fixed_arc, closed, length, self.clearance)


def screen(tracks: list[Track], table, intersections: IntersectionScreen | None = None
           ) -> np.ndarray:
    """Number of failed design checks per track of ``table`` (0 = passes the screening).

    The checks of ``tcoaster validate`` with its default limits, on the batch table:
    curvature, parts below ground (sampled), short segments, the closing frame, and
    self-intersection (a k-d tree over samples 1/4 of the clearance apart; with
    ``intersections``, only the segments the free variables move are re-checked). G1 is kept
    by the editor tools that make the candidates. The full :func:`validate` runs on the result.
    """
    fails = np.zeros(len(tracks), dtype=np.int64)
    kappa2 = np.einsum("ksi,ksi->ks", table.curvature, table.curvature)
    mismatch = table.closing_mismatch_deg()
    for k, track in enumerate(tracks):
        n = int(table.n_samples[k])
        fails[k] += int(kappa2[k, :n].max() > DEFAULT_MAX_CURVATURE ** 2)
        fails[k] += int(table.position[k, :n, 1].min() < -1e-9)
        g = track.n_segments
        fails[k] += int((np.diff(table.seg_start[k, :g + 1]) < DEFAULT_MIN_SEGMENT_M).any())
        if track.closed:
            fails[k] += int(abs(mismatch[k]) > DEFAULT_MAX_CLOSING_MISMATCH_DEG)
        if intersections is not None:
            fails[k] += int(intersections.fails(table, k, track.closed))
        else:
            fails[k] += int(_self_intersects(table.position[k, :n], table.distance(k),
                                             track.closed, float(table.length[k]),
                                             DEFAULT_CLEARANCE_M))
    return fails


# -- objective -----------------------------------------------------------------------------
def _segment_value(goal: Goal, g, dt_row: float) -> float:
    on = (g.segment >= goal.segments[0]) & (g.segment <= goal.segments[1])
    if not on.any():
        return math.nan
    q = goal.quantity
    if q == "max_g_vert":
        return float(np.nanmax(np.where(on, g.vert, -np.inf)))
    if q == "min_g_vert":
        return float(np.nanmin(np.where(on, g.vert, np.inf)))
    if q == "max_abs_g_lat":
        return float(np.nanmax(np.where(on, np.abs(g.lat), -np.inf)))
    if q == "max_abs_g_long":
        return float(np.nanmax(np.where(on, np.abs(g.long), -np.inf)))
    rows = on.any(axis=1)
    if q == "max_speed_mps":
        return float(np.abs(g.speed[rows]).max())
    if q == "min_speed_mps":
        return float(np.abs(g.speed[rows]).min())
    # airtime_s: rows with some car on the segments at negative vertical g
    return float(((np.where(on, g.vert, 1.0) < 0.0).any(axis=1)).sum() * dt_row)


def goal_values(spec: OptimizeSpec, table, results, k: int, i_v: int) -> list[float]:
    """Each goal's value for track ``k`` of ``table`` ridden as variant ``i_v``."""
    out, g, terms = [], None, None
    for goal in spec.goals:
        if goal.quantity.startswith("seat_"):  # simulate --json's seats_worst
            out.append(seats_worst(results.seats[i_v])[goal.quantity[len("seat_"):]])
            continue
        if goal.segments is None:
            out.append(float(getattr(results, goal.quantity)[i_v]))
            continue
        if g is None:
            rows = results.trace_rows(i_v)
            terms = frame_terms(table, k)
            g = rider_g(table, k, rows, spec.train, spec.params, terms)
        out.append(_segment_value(goal, g, spec.params.trace_every))
    return out


def objective(spec: OptimizeSpec, values: list[float]) -> float:
    """Sum of the goals' penalties, capped below :data:`INFEASIBLE`."""
    total = sum(goal.penalty(v) for goal, v in zip(spec.goals, values))
    return min(total, INFEASIBLE * (1 - 1e-9)) if math.isfinite(total) else INFEASIBLE * 0.999


# -- evaluating a population ---------------------------------------------------------------
@dataclass
class Evaluation:
    """One candidate's outcome."""

    track: Track | None
    objective: float
    values: list | None
    end_state: str | None


def _needs_trace(spec: OptimizeSpec) -> bool:
    return any(goal.segments is not None for goal in spec.goals)


def chunk_size(spec: OptimizeSpec, max_batch_bytes: int = MAX_BATCH_BYTES) -> int:
    """Candidates per build + simulate call so one chunk stays within ``max_batch_bytes``."""
    from ..track.editor import track_length

    samples = track_length(spec.track) * 1.25 / spec.params.ds + 2
    per_track = samples * (BYTES_PER_SAMPLE + PHYSICS_BYTES_PER_SAMPLE)
    if _needs_trace(spec):
        per_track += spec.params.duration / spec.params.trace_every * 14 * 8
    return int(max(1, min(spec.population, max_batch_bytes // max(per_track, 1))))


def evaluate(spec: OptimizeSpec, offsets: list[np.ndarray], expected_end: str | None,
             timing: Timing, max_batch_bytes: int = MAX_BATCH_BYTES,
             intersections: IntersectionScreen | None = None, cluster=None,
             ride_all: bool = False) -> list[Evaluation]:
    """Evaluate candidates: build each, screen, ride the ones that pass (every one with
    ``ride_all``) as one batch per chunk (on the workers of a started ``cluster``, one chunk
    per worker at least, when given)."""
    t0 = time.perf_counter()
    out: list[Evaluation] = []
    built: list[tuple[int, Track]] = []
    for i, off in enumerate(offsets):
        try:
            built.append((i, candidate(spec, off)))
            out.append(Evaluation(None, INFEASIBLE * 2, None, None))
        except TcoasterError:
            out.append(Evaluation(None, INFEASIBLE * 2, None, None))
    timing.candidates += time.perf_counter() - t0
    size = chunk_size(spec, max_batch_bytes)
    if cluster is not None and built:
        size = min(size, -(-len(built) // len(cluster.actors)))
        chunks = ((built[c0:c0 + size],) for c0 in range(0, len(built), size))
        for part, spent in cluster.map(evaluate_chunk, chunks,
                                       shared=(spec, expected_end, intersections)):
            for i, e in part:
                out[i] = e
            for key, value in spent.__dict__.items():
                setattr(timing, key, getattr(timing, key) + value)
        return out
    for c0 in range(0, len(built), size):
        _evaluate_chunk(spec, built[c0:c0 + size], out, expected_end, timing, intersections,
                        ride_all)
    return out


def evaluate_chunk(spec: OptimizeSpec, expected_end: str | None,
                   intersections: IntersectionScreen | None, chunk: list[tuple[int, Track]]
                   ) -> tuple[list[tuple[int, Evaluation]], Timing]:
    """One chunk of :func:`evaluate` on a cluster worker: ``[(index, Evaluation)]`` and the
    seconds per stage."""
    timing = Timing()
    out: dict[int, Evaluation] = {}
    _evaluate_chunk(spec, chunk, out, expected_end, timing, intersections)
    return sorted(out.items(), key=lambda kv: kv[0]), timing


def _evaluate_chunk(spec: OptimizeSpec, chunk: list[tuple[int, Track]], out: list,
                    expected_end: str | None, timing: Timing,
                    intersections: IntersectionScreen | None, ride_all: bool = False) -> None:
    t0 = time.perf_counter()
    tracks = [t for _, t in chunk]
    table = build_table(tracks, ds=spec.params.ds)
    t1 = time.perf_counter()
    fails = screen(tracks, table, intersections)
    t_screen = time.perf_counter()
    # only the candidates that pass the screening are ridden (all with ride_all: the start
    # track, whose end state the candidates must match): the others are infeasible whatever
    # their ride (INFEASIBLE * (1 + failed checks))
    ridden = np.arange(len(chunk)) if ride_all else np.flatnonzero(fails == 0)
    sim_table = table if len(ridden) == len(chunk) else table.select(ridden)
    results = simulate(sim_table, spec.train, spec.params, trace=_needs_trace(spec)) \
        if len(ridden) else None
    t2 = time.perf_counter()
    row = np.full(len(chunk), -1)
    row[ridden] = np.arange(len(ridden))
    for k, (i, track) in enumerate(chunk):
        r = int(row[k])
        end = END_STATES[int(results.end_state[r])] if r >= 0 else None
        bad = int(fails[k]) + int(end is not None and expected_end is not None
                                  and end != expected_end)
        if bad:
            out[i] = Evaluation(track, INFEASIBLE * (1 + bad), None, end)
            continue
        values = goal_values(spec, sim_table, results, r, r)
        out[i] = Evaluation(track, objective(spec, values), values, end)
    t3 = time.perf_counter()
    timing.geometry += t1 - t0
    timing.screening += t_screen - t1
    timing.physics += t2 - t_screen
    timing.objective += t3 - t2


# -- the CMA-ES loop -----------------------------------------------------------------------
def _goal_report(spec: OptimizeSpec, start: Evaluation, best: Evaluation | None) -> list:
    rows = []
    for j, goal in enumerate(spec.goals):
        rows.append({"name": goal.name, "quantity": goal.quantity,
                     "segments": list(goal.segments) if goal.segments else None,
                     "target": goal.target, "min": goal.low, "max": goal.high,
                     "weight": goal.weight,
                     "start": _finite(start.values[j]) if start.values else None,
                     "final": _finite(best.values[j]) if best and best.values else None})
    return rows


def _final_choice(elite: list[tuple[float, int, np.ndarray, Track, list]]):
    """The best kept candidate that passes the full validation (or None)."""
    for value, _, off, track, values in sorted(elite, key=lambda e: (e[0], e[1])):
        if not validate(track):
            return value, off, track, values
    return None


def optimize(spec: OptimizeSpec, *, progress: bool = False,
             on_generation: Callable[[dict], None] | None = None,
             max_batch_bytes: int = MAX_BATCH_BYTES, cluster=None) -> OptimizeResult:
    """Run CMA-ES on ``spec``'s free variables; every generation is one batched evaluation.

    Parameters
    ----------
    spec : OptimizeSpec
        From :func:`tcoaster.optimize.spec.load_spec`.
    progress : bool
        Show a progress bar (tqdm, on stderr) over the generations.
    on_generation : callable, optional
        Called with each generation's log row.
    max_batch_bytes : int
        Memory bound of one build + simulate chunk (see :func:`chunk_size`).
    cluster : Cluster, str or True, optional
        Evaluate each generation's chunks on Ray workers
        (:class:`tcoaster.physics.cluster.Cluster`, an address, or True for a local
        instance); a cluster not started yet is started here and stopped at the end. The
        result is the same as without it.

    Returns
    -------
    OptimizeResult
        Deterministic for a given spec (``seed``) on one machine. The search stops early once
        a feasible candidate meets every goal exactly (objective 0: possible when all goals
        are bounds, ``min``/``max``); ``generations`` then says how many ran. Ctrl-C ends the
        search after
        the current generation's work is dropped; the best so far is returned with
        ``interrupted = True``.
    """
    import cma

    from ..physics.cluster import as_cluster

    cl = as_cluster(cluster)
    owner = cl is not None and not cl.started
    timing = Timing()
    t_start = time.perf_counter()
    x0 = unit_start(spec)
    start_eval = evaluate(spec, [offsets_of(spec, x0)], spec.end_state, timing,
                          max_batch_bytes, ride_all=True)[0]
    intersections = IntersectionScreen(spec)
    expected_end = spec.end_state or start_eval.end_state
    elite: list = []
    counter = 0
    if start_eval.values is not None and start_eval.objective < INFEASIBLE:
        elite.append((start_eval.objective, counter, offsets_of(spec, x0), start_eval.track,
                      start_eval.values))
    es = cma.CMAEvolutionStrategy(list(x0), spec.sigma, {
        "popsize": spec.population, "seed": spec.seed, "bounds": [0.0, 1.0],
        "verbose": -9, "maxiter": spec.generations, "tolfun": 0.0, "tolx": 1e-12,
        "tolfunhist": 0.0, "tolflatfitness": spec.generations + 1})
    log, evaluations, interrupted, generation = [], 1, False, 0
    best_value = elite[0][0] if elite else math.inf
    bar = _progress_bar(spec.generations) if progress else None
    try:
        if owner:
            cl.start()
        for generation in range(1, spec.generations + 1):
            xs = es.ask()
            offs = [offsets_of(spec, x) for x in xs]
            evals = evaluate(spec, offs, expected_end, timing, max_batch_bytes, intersections,
                             cl)
            values = [e.objective for e in evals]
            es.tell(xs, values)
            evaluations += len(evals)
            for e, off in zip(evals, offs):
                counter += 1
                if e.values is not None and e.objective < INFEASIBLE:
                    elite.append((e.objective, counter, off, e.track, e.values))
            elite = sorted(elite, key=lambda e: (e[0], e[1]))[:ELITE]
            best_value = elite[0][0] if elite else math.inf
            row = {"generation": generation, "best": best_value,
                   "median": float(np.median(values)), "sigma": float(es.sigma),
                   "evaluations": evaluations,
                   "seconds": time.perf_counter() - t_start,
                   "feasible": sum(e.values is not None and e.objective < INFEASIBLE
                                   for e in evals)}
            log.append(row)
            if on_generation is not None:
                on_generation(row)
            if bar is not None:
                bar.set_postfix(best=f"{best_value:.4g}", refresh=False)
                bar.update(1)
            if best_value == 0.0:  # every goal met (bounds only): nothing can do better
                break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        if owner:
            cl.stop(graceful=not interrupted and sys.exc_info()[0] is None)
    chosen = _final_choice(elite)
    seconds = time.perf_counter() - t_start
    best = None if chosen is None else Evaluation(chosen[2], chosen[0], chosen[3], None)
    return OptimizeResult(
        track=None if chosen is None else chosen[2],
        objective=math.inf if chosen is None else chosen[0],
        start_objective=start_eval.objective, goals=_goal_report(spec, start_eval, best),
        offsets=[] if chosen is None else [float(o) for o in chosen[1]],
        evaluations=evaluations, generations=generation if not interrupted else len(log),
        seconds=seconds, log=log,
        timing={k: round(v, 6) for k, v in timing.__dict__.items()},
        interrupted=interrupted, feasible=chosen is not None,
        chunk_size=chunk_size(spec, max_batch_bytes))


def _progress_bar(total: int):
    from tqdm import tqdm

    return tqdm(total=total, unit="gen", desc="optimize", leave=False)


__all__ = ["ELITE", "INFEASIBLE", "MAX_BATCH_BYTES", "OptimizeResult", "apply_free",
           "candidate", "chunk_size", "evaluate", "evaluate_chunk", "goal_values", "objective",
           "optimize", "screen"]
