"""Triangle rasterizer: shared conventions and helpers, and the two raster designs.

Conventions (see docs/rendering.md): OpenGL clip space (visible ``-w <= x, y, z <= w``), pixel
``(x, y)`` has its centre at ``(x + 0.5, y + 0.5)`` with row 0 at the top of the image, depth
``z_ndc * 0.5 + 0.5`` in [0, 1] (smaller is nearer), front faces are counter-clockwise in NDC.
Everything here is float32 (every literal is cast, since the runtime's default float is f64)
except the coverage edge functions, which run in exact float64 on corners snapped to 1/16 px.

Passes of a frame: :mod:`.clip` (``kernel_transform``: vertices to clip space;
``kernel_clip``: near-plane clipping, culling, projection into the slot buffer), then design
A (``atomic``: :func:`tcoaster.kernels.front.kernel_clip_raster` clips, rasterizes each small
triangle with ``atomic_min`` (:func:`func_raster_rect`) and computes its shading planes in one
pass, then :func:`kernel_raster_big` draws the big ones by tiles) or design B (``tiled``:
``kernel_clip``, :func:`kernel_bin_count`, :func:`kernel_bin_offsets`, :func:`kernel_bin_fill`,
:func:`kernel_raster_tiles`, then :mod:`.shade`'s ``kernel_planes``: per drawn slot the
screen-space planes of its attributes), and last :mod:`.shade`'s ``kernel_shade_lanes``,
``kernel_shade_words`` or ``kernel_shade``, which also empties the visibility buffer for the
next frame (:func:`kernel_clear` empties a new one).

Clipped triangle buffer ("slots"): input triangle ``i_t`` owns slots ``2 i_t`` and ``2 i_t + 1``
(near-plane clipping yields at most two triangles), so the buffer is deterministic and needs no
atomic counter. Per slot:

- ``tri_screen[cap, 12]`` f32: for corner ``k`` in 0..2 ``[4k] = x``, ``[4k+1] = y`` (pixels),
  ``[4k+2] = depth`` (0..1), ``[4k+3] = 1 / w_clip``. Corners are stored so that the signed
  screen area ``func_edge(v0, v1, v2)`` is positive.
- ``tri_bary[cap, 9]`` f32, written for clipped triangles only: for corner ``k``
  ``[3k..3k+2]`` its barycentric weights on the source triangle's vertices. The source
  triangle of slot ``s`` is ``s // 2``; an unclipped slot's corners are its vertices 0, 1, 2
  (back face) or 0, 2, 1 (front face, reordered for the positive area).
- ``tri_flag[cap]`` i32: 0 empty (clipped away, culled, degenerate, off screen); else
  ``face + 4 clipped`` with face 1 front, 2 back (shaded with the normal flipped). The atomic
  pass empties the slots that covered no sample centre (nothing to shade), and
  ``kernel_planes`` adds 8 to a flat slot (one normal, one colour: lit once per slot).
- ``tri_bbox[cap, 4]`` i32: inclusive pixel range ``x0, y0, x1, y1`` of the covered centres.

Attributes (world position, normal, colour) are read from the input vertex arrays once per
drawn slot, after the raster pass, into ``tri_plane[cap]`` (32-float vectors:
``kernel_planes``); the shading pass evaluates them only for the visible samples (a visibility
buffer, as in tina).

Visibility buffer ``packed[H, W]`` i64: ``(float bits of depth) << 32 | slot``; the minimum wins,
so the nearest triangle wins and equal depths go to the lowest slot in both designs. It holds
:func:`func_empty` everywhere between frames.
"""
import taichi as ti

from .types import f32_2d, i32_1d, i32_2d, i64_2d

vec3f = ti.types.vector(3, ti.f32)
#: Row indices (vertices, triangles, slots) are masked to 26 bits where a kernel reads or writes
#: a whole row. Taichi computes ndarray addresses in 32-bit arithmetic without overflow flags,
#: so LLVM sign-extends every ``row * width + field`` separately (three instructions per
#: value); with the mask it knows the sum cannot overflow, computes ``row * width`` once in 64
#: bits and folds each field into its load. The host keeps every count below it.
INDEX_BITS = 26
INDEX_MASK = (1 << INDEX_BITS) - 1


#: Taichi's CPU backend runs a parallel loop of ``n`` iterations as one contiguous chunk per
#: thread, but never as chunks under 512 iterations (measured: 720 iterations ran as 0-511
#: and 512-719 on two threads). Loops over few, unevenly costly items (image rows, screen
#: tiles) therefore run ``func_split_count`` iterations and map each to an item with
#: :func:`func_split_item`, so that every thread's chunk holds items spread over the screen.
SPLIT_MIN = 512


@ti.func
def func_split_count(n_items, n_threads):
    """Iterations of a loop over ``n_items`` spread over ``n_threads`` chunks
    (:data:`SPLIT_MIN`): at least ``SPLIT_MIN n_threads``, a multiple of ``n_threads``."""
    n = ti.max(n_items, SPLIT_MIN * n_threads)
    return (n + n_threads - 1) // n_threads * n_threads


@ti.func
def func_split_item(i, n_iter, n_threads):
    """The item of iteration ``i`` of :func:`func_split_count`'s ``n_iter``: chunk ``k`` of
    the threads' contiguous chunks gets items ``k, k + n_threads, k + 2 n_threads, ...``
    (items at or past the real count are skipped by the caller)."""
    chunk = n_iter // n_threads
    return (i % chunk) * n_threads + i // chunk


@ti.func
def func_f(x):
    """A float32 constant (literals are f64 under the runtime's default_fp)."""
    return ti.cast(x, ti.f32)


@ti.func
def func_empty() -> ti.i64:
    """The value of an uncovered pixel in the visibility buffer (above every packed key)."""
    return ti.cast(0x7F000000, ti.i64) << 32


@ti.func
def func_edge(ax, ay, bx, by, px, py):
    """Edge function of the directed edge a -> b at p (twice the signed area of a, b, p)."""
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax)


@ti.func
def func_edge64(ax, ay, bx, by, px, py):
    """:func:`func_edge` in float64 (``px``, ``py`` must be float64): exact for snapped corners
    (multiples of 1/16 px below ~2^20 px) and pixel centres, so an edge shared by two
    triangles evaluates to exact negatives in each (watertight coverage)."""
    ax64 = ti.cast(ax, ti.f64)
    ay64 = ti.cast(ay, ti.f64)
    return (ti.cast(bx, ti.f64) - ax64) * (py - ay64) - (ti.cast(by, ti.f64) - ay64) * (px - ax64)


@ti.func
def func_top_left(ax, ay, bx, by) -> ti.i32:
    """Tie rule for centres exactly on an edge: an edge shared by two stored triangles runs in
    opposite directions in each, so exactly one of them owns the centres on it."""
    dy = by - ay
    return (dy > 0) or (dy == 0 and bx - ax > 0)


@ti.func
def func_x_step(ay, by):
    """Step of an edge function a -> b per pixel along x: -(by - ay)."""
    return ay - by


@ti.func
def func_span(e, step, x0, xs, xe):
    """Narrow the row range [xs, xe] to the centres where an edge function with value ``e`` at
    ``x0`` and step ``step`` per pixel can be >= 0, with one pixel of margin for rounding (the
    exact test still runs per pixel)."""
    lo = xs
    hi = xe
    if step > 0.0:
        lo = ti.max(lo, x0 + ti.cast(ti.max(ti.min(ti.ceil(-e / step), 1e9), -1e9), ti.i32) - 1)
    elif step < 0.0:
        hi = ti.min(hi, x0 + ti.cast(ti.max(ti.min(ti.floor(e / -step), 1e9), -1e9), ti.i32) + 1)
    elif e < 0.0:
        hi = lo - 1  # parallel to the row and outside: nothing in this row
    return lo, hi


@ti.func
def func_raster_rect(tri_screen: ti.template(), tri_bbox: ti.template(), slot, rx0, ry0, rx1, ry1,
                     packed: ti.template(), use_atomic: ti.template()):
    """Depth-test triangle ``slot`` into ``packed`` over the pixels of its box inside a rect.

    Edge functions run in exact float64 arithmetic, stepped incrementally along each row (the
    steps are exact too, so the values equal a direct evaluation and do not depend on where
    the rect starts: both designs give identical coverage). Returns 1 when some centre was
    covered, else 0."""
    hit = 0
    x0 = ti.max(tri_bbox[slot, 0], rx0)
    y0 = ti.max(tri_bbox[slot, 1], ry0)
    x1 = ti.min(tri_bbox[slot, 2], rx1)
    y1 = ti.min(tri_bbox[slot, 3], ry1)
    if x0 <= x1 and y0 <= y1:
        ax = ti.cast(tri_screen[slot, 0], ti.f64)
        ay = ti.cast(tri_screen[slot, 1], ti.f64)
        bx = ti.cast(tri_screen[slot, 4], ti.f64)
        by = ti.cast(tri_screen[slot, 5], ti.f64)
        cx = ti.cast(tri_screen[slot, 8], ti.f64)
        cy = ti.cast(tri_screen[slot, 9], ti.f64)
        area = func_edge64(ax, ay, bx, by, cx, cy)
        # depth = (e0 az + e1 bz + e2 cz) / area, with the 1 / area folded into the weights
        az = ti.cast(tri_screen[slot, 2], ti.f64) / area
        bz = ti.cast(tri_screen[slot, 6], ti.f64) / area
        cz = ti.cast(tri_screen[slot, 10], ti.f64) / area
        tl0 = func_top_left(bx, by, cx, cy)
        tl1 = func_top_left(cx, cy, ax, ay)
        tl2 = func_top_left(ax, ay, bx, by)
        step0 = func_x_step(by, cy)
        step1 = func_x_step(cy, ay)
        step2 = func_x_step(ay, by)
        low = ti.cast(slot, ti.i64)
        px0 = ti.cast(x0, ti.f64) + 0.5
        inside = False
        if ti.static(not use_atomic):  # tile passes: a tile wholly inside a big triangle
            inside = func_rect_inside(ax, ay, bx, by, cx, cy, x0, y0, x1, y1)
        for y in range(y0, y1 + 1):
            py = ti.cast(y, ti.f64) + 0.5
            e0 = func_edge64(bx, by, cx, cy, px0, py)
            e1 = func_edge64(cx, cy, ax, ay, px0, py)
            e2 = func_edge64(ax, ay, bx, by, px0, py)
            if inside:  # every centre covered: no edge tests (same depth arithmetic)
                hit |= func_raster_row(e0, e1, e2, step0, step1, step2, az, bz, cz, tl0, tl1, tl2,
                                low, y, x0, x1, packed, use_atomic, False)
            else:
                xs = x0
                xe = x1
                if x1 - x0 >= 8:  # wide rows: skip the centres outside the row's span
                    xs, xe = func_span(e0, step0, x0, xs, xe)
                    xs, xe = func_span(e1, step1, x0, xs, xe)
                    xs, xe = func_span(e2, step2, x0, xs, xe)
                    e0 += (xs - x0) * step0  # exact: integer times a multiple of 1/16
                    e1 += (xs - x0) * step1
                    e2 += (xs - x0) * step2
                hit |= func_raster_row(e0, e1, e2, step0, step1, step2, az, bz, cz, tl0, tl1,
                                       tl2, low, y, xs, xe, packed, use_atomic, True)
    return hit


@ti.func
def func_rect_inside(ax, ay, bx, by, cx, cy, x0, y0, x1, y1) -> ti.i32:
    """Whether every pixel centre of [x0, x1] x [y0, y1] is strictly inside the triangle (the
    edge functions are affine: their minimum over the rect is at a corner; exact float64)."""
    lx = ti.cast(x0, ti.f64) + 0.5
    hx = ti.cast(x1, ti.f64) + 0.5
    ly = ti.cast(y0, ti.f64) + 0.5
    hy = ti.cast(y1, ti.f64) + 0.5
    ok = True
    for px, py in ti.static(((0, 0), (1, 0), (0, 1), (1, 1))):
        qx = hx if ti.static(px) else lx
        qy = hy if ti.static(py) else ly
        ok = ok and func_edge64(bx, by, cx, cy, qx, qy) > 0.0 \
            and func_edge64(cx, cy, ax, ay, qx, qy) > 0.0 \
            and func_edge64(ax, ay, bx, by, qx, qy) > 0.0
    return ok


@ti.func
def func_raster_row(e0, e1, e2, step0, step1, step2, az, bz, cz, tl0, tl1, tl2, low, y, xs, xe,
                    packed: ti.template(), use_atomic: ti.template(), test: ti.template()):
    """Depth-test the centres xs..xe of row y (edge values e* at xs, stepped exactly);
    ``test`` false: all known to be inside. Returns 1 when some centre was covered (depth in
    range), else 0."""
    hit = 0
    for x in range(xs, xe + 1):
        covered = True
        if ti.static(test):
            covered = (e0 > 0.0 or (e0 == 0.0 and tl0)) and (e1 > 0.0 or (e1 == 0.0 and tl1)) \
                and (e2 > 0.0 or (e2 == 0.0 and tl2))
        if covered:
            z = ti.cast(e0 * az + e1 * bz + e2 * cz, ti.f32)
            if func_f(0.0) <= z and z <= func_f(1.0):
                hit = 1
                key = (ti.cast(ti.bit_cast(z, ti.i32), ti.i64) << 32) | low
                if ti.static(use_atomic):
                    ti.atomic_min(packed[y, x], key)
                elif key < packed[y, x]:
                    packed[y, x] = key
        e0 += step0
        e1 += step1
        e2 += step2
    return hit


@ti.kernel
def kernel_clear(packed: i64_2d, big_count: i32_1d):
    """Empty a new visibility buffer and big-triangle list (frames leave them empty)."""
    for y in range(packed.shape[0]):  # rows in parallel: a 2-D ndrange costs ~2x here
        for x in range(packed.shape[1]):
            packed[y, x] = func_empty()
    big_count[0] = 0


#: Pixels per vector step of :func:`func_raster_rect_lanes` (the visibility buffer viewed as
#: ``[H, W / LANES]`` vectors of keys, as in :mod:`tcoaster.kernels.shade`).
LANES = 8
keys_2d = ti.types.ndarray(dtype=ti.types.vector(LANES, ti.i64), ndim=2)


@ti.func
def func_exact_corners(tri_screen: ti.template(), slot) -> ti.i32:
    """Whether every corner of slot's triangle lies within 2^20 px of the origin: then its edge
    functions are exact at every pixel centre of the screen (products of two differences of
    multiples of 1/16 px below 2^21, 50 significant bits), so stepping them from any pixel
    gives the values :func:`func_raster_rect` gets. A clipped triangle's corner can lie far
    beyond the screen; such a triangle takes the pixel-by-pixel path."""
    lim = func_f(1048576.0)
    ok = 1
    for k in ti.static(range(3)):
        if not (ti.abs(tri_screen[slot, 4 * k]) < lim and ti.abs(tri_screen[slot, 4 * k + 1]) < lim):
            ok = 0
    return ok


@ti.func
def func_raster_rect_lanes(tri_screen: ti.template(), slot, x0, y0, x1, y1, tx0, tx1,
                           packed_groups: ti.template()) -> ti.i32:
    """:func:`func_raster_rect` for the rect [x0, x1] x [y0, y1] of the tile whose columns are
    [tx0, tx1] (multiples of ``LANES``: the rect is widened to whole groups inside the tile),
    ``LANES`` pixels per step with lane vectors. The coverage test, depths and keys are those
    of :func:`func_raster_rect`: the edge values ``e + k step`` are exact, the depth is the
    same expression, rounded to float32 lane by lane (Taichi 1.7 cannot convert whole
    vectors). A rect of whole groups wholly inside the triangle skips the edge tests (the
    widened part of a rect lies outside the triangle's box, so the edge tests reject it).
    Returns 0, drawing nothing, when the edge tests are needed and the edge functions may be
    inexact (:func:`func_exact_corners`): the pixel-by-pixel path then draws the rect."""
    gx0 = ti.max(x0 - x0 % LANES, tx0)
    gx1 = ti.min(x1 + (LANES - 1 - x1 % LANES), tx1)
    # the same setup as func_raster_rect, written out: a shared ti.func returning the fifteen
    # values measured 3-5 % slower frames (interleaved A/B), and here the divisions wait
    # until the rect is known to take this path
    ax = ti.cast(tri_screen[slot, 0], ti.f64)
    ay = ti.cast(tri_screen[slot, 1], ti.f64)
    bx = ti.cast(tri_screen[slot, 4], ti.f64)
    by = ti.cast(tri_screen[slot, 5], ti.f64)
    cx = ti.cast(tri_screen[slot, 8], ti.f64)
    cy = ti.cast(tri_screen[slot, 9], ti.f64)
    inside = 0  # every centre of the widened rect inside: no edge tests
    if gx0 == x0 and gx1 == x1:
        inside = func_rect_inside(ax, ay, bx, by, cx, cy, x0, y0, x1, y1)
    done = 0
    if inside or func_exact_corners(tri_screen, slot):
        done = 1
    if done == 1:
        area = func_edge64(ax, ay, bx, by, cx, cy)
        az = ti.cast(tri_screen[slot, 2], ti.f64) / area
        bz = ti.cast(tri_screen[slot, 6], ti.f64) / area
        cz = ti.cast(tri_screen[slot, 10], ti.f64) / area
        tl0 = func_top_left(bx, by, cx, cy)
        tl1 = func_top_left(cx, cy, ax, ay)
        tl2 = func_top_left(ax, ay, bx, by)
        step0 = func_x_step(by, cy)
        step1 = func_x_step(cy, ay)
        step2 = func_x_step(ay, by)
        low = ti.Vector([ti.cast(slot, ti.i64) for _ in ti.static(range(LANES))], dt=ti.i64)
        lane = ti.Vector([ti.cast(j, ti.f64) for j in ti.static(range(LANES))], dt=ti.f64)
        px0 = ti.cast(gx0, ti.f64) + 0.5
        zero = func_f(0.0)
        one = func_f(1.0)
        for y in range(y0, y1 + 1):
            py = ti.cast(y, ti.f64) + 0.5
            r0 = func_edge64(bx, by, cx, cy, px0, py)
            r1 = func_edge64(cx, cy, ax, ay, px0, py)
            r2 = func_edge64(ax, ay, bx, by, px0, py)
            for g in range(gx0 // LANES, (gx1 + 1) // LANES):
                k = lane + ti.cast(g * LANES - gx0, ti.f64)  # pixels from gx0: exact
                e0 = r0 + k * step0
                e1 = r1 + k * step1
                e2 = r2 + k * step2
                z64 = e0 * az + e1 * bz + e2 * cz
                z = ti.Vector([ti.cast(z64[j], ti.f32) for j in ti.static(range(LANES))],
                              dt=ti.f32)
                bits = ti.Vector([ti.bit_cast(z[j], ti.i32) for j in ti.static(range(LANES))],
                                 dt=ti.i32)
                key = (ti.cast(bits, ti.i64) << 32) | low
                ok = (z >= zero) & (z <= one)
                if not inside:  # the tie rule per edge: >= 0 where the edge owns its centres
                    c0 = e0 > 0.0
                    c1 = e1 > 0.0
                    c2 = e2 > 0.0
                    if tl0:
                        c0 = e0 >= 0.0
                    if tl1:
                        c1 = e1 >= 0.0
                    if tl2:
                        c2 = e2 >= 0.0
                    ok = ok & c0 & c1 & c2
                old = packed_groups[y, g]
                packed_groups[y, g] = ti.select(ok & (key < old), key, old)
    return done


@ti.func
def func_tile_count(packed: ti.template(), tile_size):
    """Screen tiles of ``tile_size`` samples over the visibility buffer."""
    n_tx = (packed.shape[1] + tile_size - 1) // tile_size
    return n_tx * ((packed.shape[0] + tile_size - 1) // tile_size)


@ti.func
def func_big_tile(tile, tri_screen: ti.template(), tri_bbox: ti.template(),
                  big_list: ti.template(), big_count: ti.template(), tile_size,
                  packed: ti.template(), packed_groups: ti.template(), lanes: ti.template()):
    """:func:`kernel_raster_big` for one screen tile: every big triangle over it."""
    height = packed.shape[0]
    width = packed.shape[1]
    n_tx = (width + tile_size - 1) // tile_size
    rx0 = (tile % n_tx) * tile_size
    ry0 = (tile // n_tx) * tile_size
    rx1 = ti.min(rx0 + tile_size, width) - 1
    ry1 = ti.min(ry0 + tile_size, height) - 1
    for k in range(big_count[0]):
        slot = big_list[k]
        # the part of the triangle's box in this tile; skip it when one edge has all of it
        # outside (a thin triangle's box holds many such tiles; coverage is unchanged)
        x0 = ti.max(tri_bbox[slot, 0], rx0)
        y0 = ti.max(tri_bbox[slot, 1], ry0)
        x1 = ti.min(tri_bbox[slot, 2], rx1)
        y1 = ti.min(tri_bbox[slot, 3], ry1)
        if x0 <= x1 and y0 <= y1 and func_tile_overlap(tri_screen, slot, x0, y0, x1, y1):
            done = 0
            if ti.static(lanes):
                done = func_raster_rect_lanes(tri_screen, slot, x0, y0, x1, y1, rx0, rx1,
                                              packed_groups)
            if done == 0:
                func_raster_rect(tri_screen, tri_bbox, slot, rx0, ry0, rx1, ry1, packed,
                                 False)


@ti.kernel
def kernel_raster_big(tri_screen: f32_2d, tri_bbox: i32_2d, big_list: i32_1d,
                      big_count: i32_1d, tile_size: ti.i32, n_threads: ti.i32, packed: i64_2d,
                      packed_groups: keys_2d, lanes: ti.template()):
    """Design A, pass 4: the big triangles, one thread per screen tile (it owns its pixels;
    tiles spread over the CPU threads, :data:`SPLIT_MIN`); then empties the list for the
    next frame. With ``lanes`` (compiled under :func:`tcoaster.runtime.lane_vectors`;
    ``packed_groups`` is ``packed`` viewed as :data:`keys_2d`; tile edges multiples of
    ``LANES``) the tiles go ``LANES`` pixels per step (:func:`func_raster_rect_lanes`)."""
    func_big_pass(tri_screen, tri_bbox, big_list, big_count, tile_size, n_threads, packed,
                  packed_groups, lanes)


@ti.func
def func_big_pass(tri_screen: ti.template(), tri_bbox: ti.template(), big_list: ti.template(),
                  big_count: ti.template(), tile_size, n_threads, packed: ti.template(),
                  packed_groups: ti.template(), lanes: ti.template()):
    """:func:`kernel_raster_big`'s body: a parallel loop over the tiles when called at a
    kernel's top level (Taichi inlines functions before it parallelizes the outermost
    loops), then a serial task that empties the list."""
    n_tiles = func_tile_count(packed, tile_size)
    n_iter = func_split_count(n_tiles, n_threads)
    for it in range(n_iter):
        tile = func_split_item(it, n_iter, n_threads)
        if tile < n_tiles:
            func_big_tile(tile, tri_screen, tri_bbox, big_list, big_count, tile_size, packed,
                          packed_groups, lanes)
    big_count[0] = 0  # runs after the parallel loop (a separate serial task)


@ti.func
def func_tile_overlap(tri_screen: ti.template(), slot, x0, y0, x1, y1) -> ti.i32:
    """Whether some pixel centre of the rect [x0, x1] x [y0, y1] may lie inside the triangle
    (no edge has the whole rect on its outer side)."""
    lx = ti.cast(x0, ti.f64) + 0.5
    hx = ti.cast(x1, ti.f64) + 0.5
    ly = ti.cast(y0, ti.f64) + 0.5
    hy = ti.cast(y1, ti.f64) + 0.5
    ok = 1
    for e in ti.static(range(3)):
        ax = ti.cast(tri_screen[slot, 4 * e], ti.f64)
        ay = ti.cast(tri_screen[slot, 4 * e + 1], ti.f64)
        bx = ti.cast(tri_screen[slot, 4 * ((e + 1) % 3)], ti.f64)
        by = ti.cast(tri_screen[slot, 4 * ((e + 1) % 3) + 1], ti.f64)
        # the edge function grows along (-(by - ay), bx - ax): test the rect's best corner
        px = hx if ay - by > 0 else lx
        py = hy if bx - ax > 0 else ly
        if func_edge64(ax, ay, bx, by, px, py) < 0.0:
            ok = 0
    return ok


@ti.kernel
def kernel_bin_count(tri_screen: f32_2d, tri_flag: i32_1d, tri_bbox: i32_2d, n_slots: ti.i32,
                     tile_size: ti.i32, n_tx: ti.i32, n_tiles: ti.i32, tile_count: i32_1d):
    """Design B, pass 2: how many triangles touch each tile (``tile_count`` is zeroed first)."""
    for tile in range(n_tiles):
        tile_count[tile] = 0
    for slot in range(n_slots):
        if tri_flag[slot] != 0:
            for ty in range(tri_bbox[slot, 1] // tile_size, tri_bbox[slot, 3] // tile_size + 1):
                for tx in range(tri_bbox[slot, 0] // tile_size,
                                tri_bbox[slot, 2] // tile_size + 1):
                    if func_tile_overlap(tri_screen, slot, tx * tile_size, ty * tile_size,
                                         tx * tile_size + tile_size - 1,
                                         ty * tile_size + tile_size - 1):
                        ti.atomic_add(tile_count[ty * n_tx + tx], 1)


@ti.kernel
def kernel_bin_offsets(tile_count: i32_1d, n_tiles: ti.i32, tile_offset: i32_1d,
                       tile_cursor: i32_1d) -> ti.i32:
    """Design B, pass 3: exclusive prefix sum of the tile counts; returns the bin total."""
    total = 0
    for _ in range(1):  # one thread; the inner loop runs in order
        running = 0
        for tile in range(n_tiles):
            tile_offset[tile] = running
            tile_cursor[tile] = running
            running += tile_count[tile]
        total = running
    return total


@ti.kernel
def kernel_bin_fill(tri_screen: f32_2d, tri_flag: i32_1d, tri_bbox: i32_2d, n_slots: ti.i32,
                    tile_size: ti.i32, n_tx: ti.i32, tile_cursor: i32_1d, bins: i32_1d):
    """Design B, pass 4: write each triangle's slot into the bins of the tiles it touches."""
    for slot in range(n_slots):
        if tri_flag[slot] != 0:
            for ty in range(tri_bbox[slot, 1] // tile_size, tri_bbox[slot, 3] // tile_size + 1):
                for tx in range(tri_bbox[slot, 0] // tile_size,
                                tri_bbox[slot, 2] // tile_size + 1):
                    if func_tile_overlap(tri_screen, slot, tx * tile_size, ty * tile_size,
                                         tx * tile_size + tile_size - 1,
                                         ty * tile_size + tile_size - 1):
                        bins[ti.atomic_add(tile_cursor[ty * n_tx + tx], 1)] = slot


@ti.kernel
def kernel_raster_tiles(tri_screen: f32_2d, tri_bbox: i32_2d, bins: i32_1d, tile_offset: i32_1d,
                        tile_count: i32_1d, tile_size: ti.i32, n_threads: ti.i32,
                        packed: i64_2d):
    """Design B, pass 5: one thread per tile rasterizes its bin with plain compare-and-store
    (it owns the samples: no atomics; tiles spread over the CPU threads,
    :data:`SPLIT_MIN`)."""
    height = packed.shape[0]
    width = packed.shape[1]
    n_tx = (width + tile_size - 1) // tile_size
    n_ty = (height + tile_size - 1) // tile_size
    n_iter = func_split_count(n_tx * n_ty, n_threads)
    for it in range(n_iter):
        tile = func_split_item(it, n_iter, n_threads)
        if tile >= n_tx * n_ty:
            continue
        rx0 = (tile % n_tx) * tile_size
        ry0 = (tile // n_tx) * tile_size
        rx1 = ti.min(rx0 + tile_size, width) - 1
        ry1 = ti.min(ry0 + tile_size, height) - 1
        for k in range(tile_offset[tile], tile_offset[tile] + tile_count[tile]):
            func_raster_rect(tri_screen, tri_bbox, bins[k], rx0, ry0, rx1, ry1, packed, False)
