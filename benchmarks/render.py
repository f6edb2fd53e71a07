"""Rasterizer frames/s at 1280x720 on a synthetic ride-like scene or a real ride, per design.

The scene: four 8-sided tubes (rails) of 0.13 m rings along a 400 m wavy curve, ~200k small
triangles, plus two big ground triangles; the camera rides along the curve 1.2 m above it,
looking 5 m ahead (sky gradient, fog, back faces culled). Every design renders the same frames
in the same run; the first frame (compilation or offline-cache load) is timed separately.

    python benchmarks/render.py [--size 1280x720] [--frames 60] [--rings 3125] [--arch cpu]
                                [--llvmpipe]
    python benchmarks/render.py --track default [--frames 60] [--lod 0 auto] [--llvmpipe]
    python benchmarks/render.py --pipeline [--track default] [--pipeline-frames 30 120]
                                [--scenes bare full] [--no-llvmpipe]

``--llvmpipe`` adds Mesa's software OpenGL (moderngl, EGL standalone context; not a tcoaster
dependency) drawing the same triangles with the same shading, interleaved with the others, and
the coverage IoU of one frame rendered by both over a black background.

``--track NAME`` replaces the synthetic scene by a real ride: the track's mesh at every LOD
plus the ground (:class:`tcoaster.render.scene.RideScene`, no train, so the mesh is static
and llvmpipe draws exactly the same triangles), viewed by ``tcoaster render``'s on-ride camera
(the matrices ``--dump-cameras`` writes) at ``--frames`` times spread evenly over the whole
ride, with the ride's sky, fog, lighting and the style's culling; each ``--lod`` entry (``0``,
``1``, ... or ``auto``: :func:`tcoaster.render.lod.select_lod` per frame) is one table.

``--pipeline`` times what a user waits for: the whole ``render_ride`` to ``.mp4`` (simulate,
place train and cameras, rasterize, HUD, read back, encode) for ``N1`` and ``N2`` frames from
ride time ``--start``, and the writer alone (the same ffmpeg/libx264 command) encoding the same
frames (made by :func:`tcoaster.render.render_stills`), interleaved; the difference over
``N2 - N1`` frames is the marginal cost per frame (start-up cancels). Three scenes: ``bare``
(``--lod 0 --no-world --no-hud --no-train``), ``full`` (textured world, HUD, train, LOD
auto) and ``full, flat world`` (the same with the style's textures off: the old world). Then one render is profiled: ffmpeg's CPU time (children rusage) and the wall time of
the render thread's steps. On the ``bare`` scene the same run also times the issue's Mesa
llvmpipe + x264 loop, interleaved with the others (moderngl, EGL; skipped with a line when
missing, or with ``--no-llvmpipe``): the mesh the command draws, the matrices its
``--dump-cameras`` file holds, Lambert shading (:data:`LLVMPIPE_FS`), each frame read back
and written by the same :class:`tcoaster.render.video.FrameWriter`; its marginal ms/frame
and the coverage IoU of its last frame against the command's. ``--scenes`` picks scenes.
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from tcoaster import runtime


def curve(s: np.ndarray) -> np.ndarray:
    """Centre line of the synthetic track at arc-ish parameter s (m)."""
    return np.stack([12.0 * np.sin(s / 40.0), 6.0 + 4.0 * np.sin(s / 23.0), -s], axis=-1)


def ride_scene(rings: int, length: float = 400.0, sides: int = 8):
    """Vertices, normals, colours (uint8), indices of the tubes plus a 2-triangle ground."""
    s = np.linspace(0.0, length, rings)
    c = curve(s)
    t = np.gradient(c, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    side = np.cross(t, [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    up = np.cross(side, t)
    ang = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring = np.cos(ang)[None, :, None] * side[:, None] + np.sin(ang)[None, :, None] * up[:, None]
    verts, norms, cols, idx = [], [], [], []
    base = 0
    colors = [(200, 40, 40), (200, 40, 40), (90, 90, 100), (90, 90, 100)]
    for k, (off_side, off_up, radius) in enumerate(
            [(-0.55, 0.0, 0.12), (0.55, 0.0, 0.12), (0.0, -0.45, 0.2), (0.0, -1.4, 0.3)]):
        centre = c + off_side * side + off_up * up
        v = (centre[:, None] + radius * ring).reshape(-1, 3)
        verts.append(v)
        norms.append(ring.reshape(-1, 3))
        cols.append(np.tile(colors[k], (len(v), 1)))
        i = np.arange(rings - 1)[:, None] * sides
        j = np.arange(sides)[None, :]
        a, b = i + j, i + (j + 1) % sides
        a2, b2 = a + sides, b + sides
        quads = np.stack([a, a2, b2, a, b2, b], axis=-1).reshape(-1, 3)
        idx.append(quads + base)
        base += len(v)
    g = 2000.0
    verts.append(np.array([[-g, 0, g], [g, 0, g], [g, 0, -g], [-g, 0, -g]], float))
    norms.append(np.tile([0.0, 1.0, 0.0], (4, 1)))
    cols.append(np.tile([60, 140, 60], (4, 1)))
    idx.append(np.array([[0, 1, 2], [0, 2, 3]]) + base)
    return (np.concatenate(verts).astype(np.float32), np.concatenate(norms).astype(np.float32),
            np.concatenate(cols).astype(np.uint8), np.concatenate(idx).astype(np.int32))


def cameras(n_frames: int, fps: float = 30.0, speed: float = 15.0):
    from tcoaster.render.raster import look_at

    for f in range(n_frames):
        s = 2.0 + speed * f / fps
        eye = curve(np.array([s]))[0] + [0.0, 1.2, 0.0]
        yield look_at(eye, curve(np.array([s + 5.0]))[0] + [0.0, 0.8, 0.0])


LLVMPIPE_VS = """
#version 330
uniform mat4 vp;
in vec3 pos; in vec3 nrm; in vec3 col;
out vec3 v_n; out vec3 v_c; out vec3 v_p;
void main() { gl_Position = vp * vec4(pos, 1.0); v_n = nrm; v_c = col; v_p = pos; }
"""
LLVMPIPE_FS = """
#version 330
uniform vec3 eye; uniform vec3 sun; uniform vec4 fog; uniform vec3 fog_color;
in vec3 v_n; in vec3 v_c; in vec3 v_p;
out vec4 frag;
void main() {
    vec3 n = normalize(v_n);
    if (!gl_FrontFacing) n = -n;
    vec3 c = v_c * (fog.z + fog.w * max(dot(n, sun), 0.0));
    float f = fog.y > fog.x ? clamp((length(v_p - eye) - fog.x) / (fog.y - fog.x), 0.0, 1.0) : 0.0;
    frag = vec4(mix(c, fog_color, f), 1.0);
}
"""
SKY_VS = """
#version 330
in vec2 xy; out vec2 v_xy;
void main() { gl_Position = vec4(xy, 0.0, 1.0); v_xy = xy; }
"""
SKY_FS = """
#version 330
uniform mat4 inv_vp; uniform vec3 zenith; uniform vec3 horizon;
in vec2 v_xy; out vec4 frag;
void main() {
    vec4 a = inv_vp * vec4(v_xy, -1.0, 1.0);
    vec4 b = inv_vp * vec4(v_xy, 1.0, 1.0);
    vec3 d = normalize(b.xyz / b.w - a.xyz / a.w);
    frag = vec4(mix(horizon, zenith, clamp(d.y, 0.0, 1.0)), 1.0);
}
"""


def llvmpipe_renderer(scene, w, h, proj, opts):
    """A function ``(view, indices=None, proj=None) -> RGB image`` drawing ``scene`` (or its
    triangles ``indices``, whose index buffer is uploaded on first use and kept) with Mesa
    llvmpipe, or None when moderngl or EGL is missing."""
    try:
        import moderngl
        ctx = moderngl.create_standalone_context(backend="egl")
    except Exception as e:  # not installed, or no EGL: skip this column
        print(f"llvmpipe: skipped ({type(e).__name__}: {e})")
        return None
    v, n, c, idx = scene
    prog = ctx.program(vertex_shader=LLVMPIPE_VS, fragment_shader=LLVMPIPE_FS)
    sky = ctx.program(vertex_shader=SKY_VS, fragment_shader=SKY_FS)
    col = c.astype(np.float32) / 255.0 if np.issubdtype(c.dtype, np.integer) else c
    data = np.concatenate([v, n, col], axis=1).astype("f4")
    vbo = ctx.buffer(data.tobytes())
    vaos = {}

    def vao_of(tris):
        key = id(tris)
        if key not in vaos:
            vaos[key] = (tris, ctx.vertex_array(
                prog, [(vbo, "3f 3f 3f", "pos", "nrm", "col")],
                ctx.buffer(np.ascontiguousarray(tris, dtype="i4").tobytes())))
        return vaos[key][1]
    quad = ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], "f4").tobytes())
    sky_vao = ctx.vertex_array(sky, [(quad, "2f", "xy")])
    fbo = ctx.simple_framebuffer((w, h))
    fbo.use()
    sun = np.asarray(opts["sun_dir"], float)
    prog["sun"].value = tuple(sun / np.linalg.norm(sun))
    fog = opts.get("fog") or (0.0, -1.0, (0.0, 0.0, 0.0))
    prog["fog"].value = (fog[0], fog[1], opts.get("ambient", 0.3), opts.get("sun_intensity", 0.7))
    prog["fog_color"].value = tuple(float(x) for x in fog[2])
    zenith, horizon = opts["background"]
    sky["zenith"].value, sky["horizon"].value = tuple(zenith), tuple(horizon)
    print(f"llvmpipe: {ctx.info['GL_RENDERER']}")

    fog_uniform = prog["fog"].value
    no_fog = (0.0, -1.0) + tuple(fog_uniform[2:])

    def render(view, indices=None, proj_=None, mask=False):
        """``mask``: black background and no fog (coverage masks; same context)."""
        vp = (proj if proj_ is None else proj_) @ view
        fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        sky["inv_vp"].write(np.linalg.inv(vp).T.astype("f4").tobytes())
        if not mask and (tuple(zenith) != (0.0, 0.0, 0.0) or tuple(horizon) != (0.0, 0.0, 0.0)):
            sky_vao.render()
        ctx.enable(moderngl.DEPTH_TEST)
        if opts.get("cull_backfaces", True):
            ctx.enable(moderngl.CULL_FACE)
        prog["fog"].value = no_fog if mask else fog_uniform
        prog["vp"].write(vp.T.astype("f4").tobytes())
        prog["eye"].value = tuple(np.linalg.inv(view)[:3, 3])
        vao_of(idx if indices is None else indices).render()
        return np.frombuffer(fbo.read(components=3), np.uint8).reshape(h, w, 3)[::-1]

    return render


def track_frames(track: str, n_frames: int, w: int, h: int, lods):
    """A real ride: ``(scene, {lod: [(indices, view, proj), ...]}, opts, info)``.

    The scene is the track at every LOD plus the ground, static (no train); the cameras are
    :func:`tcoaster.render.ride.render_ride`'s on-ride cameras (what ``--dump-cameras``
    writes) at ``n_frames`` times spread evenly over the simulated ride."""
    from tcoaster.geometry import build_table
    from tcoaster.render.mesh import build_track_mesh
    from tcoaster.physics import SimParams, Train
    from tcoaster.render import cameras as cams
    from tcoaster.render import ride
    from tcoaster.render.scene import CAR_GAP, RideScene, TrackPath

    trk = ride._load_track(track)
    sty = ride._style(None, trk)
    table = build_table(trk, ds=0.05)
    mesh = build_track_mesh(table, sty)
    path = TrackPath(table)
    train = Train.uniform(5, 600.0, sty.car.length, CAR_GAP)
    rows, summary = ride.simulate_ride(table, train, SimParams(duration=600.0))
    ride_time = float(summary["ride_time_s"])
    times = np.linspace(0.0, ride_time, n_frames, endpoint=False)
    timing = ride.ride_timing(rows, summary, times, path.length, path.closed)
    scene = RideScene(mesh, path, world=True, n_cars=0)
    far = max(2000.0, 4.0 * scene.extent)
    back, eye_offset = ride.rider_pose(sty)
    cam_list = [cams.onride_camera(path, float(s) - back, eye_offset, w / h, far)
                for s in timing.s]
    frames = {}
    for lod in lods:
        if lod == "auto":
            from tcoaster.render.lod import select_lod

            sel = select_lod(mesh, np.array([c.eye for c in cam_list]))
            idx = [scene.indices(selection=x) for x in sel]
        else:
            one = scene.indices(level=int(lod))
            idx = [one] * len(cam_list)
        frames[lod] = [(i, c.view, c.proj) for i, c in zip(idx, cam_list)]
    opts = dict(sun_dir=ride.SUN_DIR, sun_intensity=ride.SUN_INTENSITY, ambient=ride.AMBIENT,
                fog=scene.fog(), background=scene.background(),
                cull_backfaces=sty.backface_culling)
    info = (f"track {track} (style {sty.name}): {len(scene.vertices)} vertices at all LODs, "
            f"ride {ride_time:.1f} s, on-ride camera at {n_frames} times over the ride")
    return (scene.vertices, scene.normals, scene.colors), frames, opts, info


def bench(title, vnc, frames, opts, rasterizers, gl, w, h):
    """Time every renderer on ``frames`` [(indices, view, proj)], frame by frame in turn;
    print a table, image agreement and (with ``gl``) the coverage IoU against llvmpipe."""
    renderers = {cfg: (lambda fr, r=r: r.render(*vnc, fr[0], fr[1], fr[2], **opts))
                 for cfg, r in rasterizers.items()}
    if gl is not None:
        renderers["llvmpipe:-"] = lambda fr: gl(fr[1], fr[0], fr[2])
    first_s = {}
    for cfg, render in renderers.items():
        t0 = time.perf_counter()
        render(frames[0])
        first_s[cfg] = time.perf_counter() - t0
    # frame by frame, every renderer in turn: load from other processes hits all alike
    times = {cfg: [] for cfg in renderers}
    cpu = {cfg: [] for cfg in renderers}
    images = {}
    for fr in frames:
        for cfg, render in renderers.items():
            t0, c0 = time.perf_counter(), time.process_time()
            images[cfg] = render(fr)
            times[cfg].append(time.perf_counter() - t0)
            cpu[cfg].append(time.process_time() - c0)
    n_tris = np.array([len(fr[0]) for fr in frames])
    print(f"\n== {title}: triangles per frame median {int(np.median(n_tris))} "
          f"(min {n_tris.min()}, max {n_tris.max()}), {len(frames)} frames")
    print("wall = elapsed time per frame; cpu = CPU time of all this process's threads per frame")
    print(f"{'design':>8} {'tile':>5} {'first s':>8} {'median ms':>10} {'fps':>6} "
          f"{'best ms':>8} {'cpu ms':>7} {'bin entries':>12}")
    med = {}
    for cfg in renderers:
        t = np.array(times[cfg]) * 1e3
        med[cfg] = float(np.median(t))
        design, tile = cfg.split(":")
        bins = rasterizers[cfg].last_stats["bins"] if design == "tiled" else "-"
        print(f"{design:>8} {tile:>5} {first_s[cfg]:8.2f} {med[cfg]:10.2f} "
              f"{1e3 / med[cfg]:6.1f} {t.min():8.2f} {np.median(cpu[cfg]) * 1e3:7.2f} "
              f"{bins:>12}")
    names = list(images)
    for other in names[1:]:
        diff = np.abs(images[names[0]].astype(int) - images[other]).max(axis=2)
        print(f"last frame, {names[0]} vs {other}: identical pixels "
              f"{100 * np.mean(diff == 0):.3f} %, within 2 levels {100 * np.mean(diff <= 2):.3f} %")
    if gl is None:
        return
    for cfg in rasterizers:
        print(f"speed {cfg} / llvmpipe (median frame time ratio): "
              f"{med['llvmpipe:-'] / med[cfg]:.2f}x")
    # coverage masks over a black background, no fog, every frame
    mask_opts = dict(opts, background=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), fog=None)
    r = rasterizers[names[0]]
    inter = union = 0
    worst = 1.0
    for idx, view, proj in frames:
        a = np.any(gl(view, idx, proj, mask=True) > 0, axis=2)
        b = np.any(r.render(*vnc, idx, view, proj, **mask_opts) > 0, axis=2)
        i, u = int((a & b).sum()), int((a | b).sum())
        inter, union = inter + i, union + u
        if u:
            worst = min(worst, i / u)
    print(f"coverage IoU {names[0]} vs llvmpipe (black background, no fog), all "
          f"{len(frames)} frames: {inter / max(union, 1):.5f} (worst frame {worst:.5f})")


# -- the whole pipeline: render command vs the encoder alone ------------------------------------
PIPELINE_SCENES = {
    "bare": dict(lod=0, world=False, hud=False, train=False),
    "full": dict(lod="auto", world=True, hud=True, train=True),
    "full, flat world": dict(lod="auto", world=True, hud=True, train=True, style="flat"),
}


def _flat_style(track):
    """The track's style with the ``[world]`` textures off (the flat ground and the sky
    gradient of the untextured world)."""
    import dataclasses

    from tcoaster.render.ride import _load_track
    from tcoaster.styles import style_for_track

    sty = style_for_track(_load_track(track))
    return dataclasses.replace(sty, world=dataclasses.replace(
        sty.world, ground_texture=None, sky_texture=None, sky_top_texture=None))


def _timed_render(track, out, n, w, h, start, opts):
    """Wall seconds of one whole ``render_ride`` call of ``n`` frames (start-up included)."""
    from tcoaster.render.ride import render_ride

    t0 = time.perf_counter()
    render_ride(track, out, frames=n, size=(w, h), start=start, progress=False, quiet=True,
                **opts)
    return time.perf_counter() - t0


def _timed_encode(out, frames, w, h):
    """Wall seconds of the writer alone (same ffmpeg command) encoding ``frames``."""
    from tcoaster.render.video import FrameWriter

    t0 = time.perf_counter()
    with FrameWriter(out, w, h, 30.0, quiet=True) as writer:
        for f in frames:
            writer.write(f)
    return time.perf_counter() - t0


def _gl_bare_frames(track, n, w, h, start, dump):
    """What the ``bare`` command draws, for the llvmpipe loop: ``(scene arrays, LOD-0
    indices, [(view, proj)] * n, shading opts)``. The cameras are the matrices a
    ``render_ride(..., dump_cameras=dump)`` of ``n`` frames wrote (``--dump-cameras``); the
    mesh is the command's scene without world and train at LOD 0."""
    import json

    from tcoaster.render import ride
    from tcoaster.render.scene import RideScene, TrackPath
    from tcoaster.geometry import build_table
    from tcoaster.render.mesh import build_track_mesh

    ride.render_ride(track, dump.replace(".json", ".mp4"), frames=n, size=(w, h), start=start,
                     progress=False, quiet=True, dump_cameras=dump,
                     **PIPELINE_SCENES["bare"])
    with open(dump) as fh:
        cams = [(np.array(c["view"]), np.array(c["proj"])) for c in json.load(fh)]
    trk = ride._load_track(track)
    sty = ride._style(None, trk)
    table = build_table(trk, ds=0.05)
    scene = RideScene(build_track_mesh(table, sty), TrackPath(table), world=False, n_cars=0)
    idx = scene.indices(level=0)
    opts = dict(sun_dir=ride.SUN_DIR, sun_intensity=ride.SUN_INTENSITY, ambient=ride.AMBIENT,
                fog=scene.fog(), background=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                cull_backfaces=sty.backface_culling)
    return (scene.vertices, scene.normals, scene.colors), idx, cams, opts


def _timed_llvmpipe(gl, idx, cams, out, n, w, h):
    """Wall seconds of the llvmpipe + x264 loop: ``n`` frames drawn by Mesa llvmpipe
    (Lambert shading, :data:`LLVMPIPE_FS`), read back and written by the same
    :class:`tcoaster.render.video.FrameWriter` (ffmpeg/libx264 ``veryfast``) as RGB."""
    from tcoaster.render.video import FrameWriter

    t0 = time.perf_counter()
    with FrameWriter(out, w, h, 30.0, quiet=True) as writer:
        for view, proj in cams[:n]:
            writer.write(gl(view, idx, proj))
    return time.perf_counter() - t0


class _Profile:
    """Wall time spent in the named functions of one render (wrapped for the run)."""

    def __init__(self):
        import tcoaster.render.hud as hud
        import tcoaster.render.lod as lod
        import tcoaster.render.raster as raster
        import tcoaster.render.scene as scene
        import tcoaster.render.video as video

        self.targets = [(raster.Rasterizer, "render", "rasterize (kernels + front end)"),
                        (hud, "draw_hud", "HUD (OpenCV)"),
                        (scene.RideScene, "place_train", "train placement"),
                        (scene.RideScene, "indices", "index arrays (LOD ranges)"),
                        (lod, "select_lod", "LOD selection"),
                        (video.FrameWriter, "write", "writer.write (copy + queue)")]
        self.totals = {label: 0.0 for _, _, label in self.targets}
        self._saved = []

    def __enter__(self):
        for owner, name, label in self.targets:
            fn = getattr(owner, name)
            self._saved.append((owner, name, fn))

            def wrapped(*a, _fn=fn, _label=label, **k):
                t0 = time.perf_counter()
                try:
                    return _fn(*a, **k)
                finally:
                    self.totals[_label] += time.perf_counter() - t0
            setattr(owner, name, wrapped)
        return self

    def __exit__(self, *exc):
        for owner, name, fn in self._saved:
            setattr(owner, name, fn)


def pipeline(track: str, w: int, h: int, n1: int, n2: int, start: float, repeats: int,
             llvmpipe: bool = True, scenes=None) -> None:
    """Marginal ms per frame of the whole render command (``render_ride`` to ``.mp4``,
    frames ``n2 - n1`` more) and of the encoder alone on the same frames, interleaved
    (command, encoder, command, encoder, ...), then where one render's time went."""
    import os
    import resource
    import tempfile

    from tcoaster.render import video
    from tcoaster.render.ride import render_stills

    print(f"pipeline: {track}, {w}x{h}, frames {n1} and {n2} from ride time {start:g} s, "
          f"{repeats} interleaved repeats; libx264 veryfast yuv420p (imageio-ffmpeg), "
          f"threads {video.X264_THREADS or 'default'}")
    tmp = tempfile.mkdtemp()
    out = os.path.join(tmp, "p.mp4")
    for name, opts in PIPELINE_SCENES.items():
        if scenes and name not in scenes:
            continue
        if opts.get("style") == "flat":
            opts = dict(opts, style=_flat_style(track))
        stills = render_stills(track, start + np.arange(n2) / 30.0, size=(w, h),
                               **{k: v for k, v in opts.items()})
        _timed_render(track, out, 2, w, h, start, opts)           # compile / cache load
        gl = None
        if name == "bare" and llvmpipe:
            vnc, idx, gl_cams, gl_opts = _gl_bare_frames(track, n2, w, h, start,
                                                         os.path.join(tmp, "cams.json"))
            gl = llvmpipe_renderer(vnc + (idx,), w, h, gl_cams[0][1], gl_opts)
        cmd = {n1: [], n2: []}
        enc = {n1: [], n2: []}
        glt = {n1: [], n2: []}
        for _ in range(repeats):
            for n in (n1, n2):
                cmd[n].append(_timed_render(track, out, n, w, h, start, opts))
                enc[n].append(_timed_encode(out, stills[:n], w, h))
                if gl is not None:
                    glt[n].append(_timed_llvmpipe(gl, idx, gl_cams, out, n, w, h))
        d = n2 - n1
        cm = [1e3 * (b - a) / d for a, b in zip(cmd[n1], cmd[n2])]
        em = [1e3 * (b - a) / d for a, b in zip(enc[n1], enc[n2])]
        ratios = [c / e for c, e in zip(cm, em)]
        shown = {k: (v if k != "style" else "textures none") for k, v in opts.items()}
        print(f"  {name} ({shown}): whole command {min(cm):.1f}-{max(cm):.1f} ms/frame, "
              f"encoder alone {min(em):.1f}-{max(em):.1f} ms/frame, ratio "
              f"{min(ratios):.2f}-{max(ratios):.2f}x (per repeat: "
              + ", ".join(f"{r:.2f}" for r in ratios) + ")")
        if gl is not None:
            gm = [1e3 * (b - a) / d for a, b in zip(glt[n1], glt[n2])]
            print(f"    llvmpipe + x264 loop (same mesh, --dump-cameras matrices, writer): "
                  f"{min(gm):.1f}-{max(gm):.1f} ms/frame, ratio to the encoder "
                  + ", ".join(f"{g / e:.2f}" for g, e in zip(gm, em))
                  + "; speed of the command vs the loop (loop / command) "
                  + ", ".join(f"{g / c:.2f}x" for g, c in zip(gm, cm)))
            a = np.any(gl(gl_cams[-1][0], idx, gl_cams[-1][1]) > 0, axis=2)
            b = np.any(stills[n2 - 1] > 0, axis=2)
            print(f"    same picture: coverage IoU of frame {n2 - 1}, llvmpipe vs the command's "
                  f"{(a & b).sum() / max((a | b).sum(), 1):.5f}")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        with _Profile() as prof:
            t = _timed_render(track, out, n2, w, h, start, opts)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        ff = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        print(f"    profile of one {n2}-frame render ({1e3 * t / n2:.1f} ms/frame wall): "
              f"ffmpeg CPU {1e3 * ff / n2:.1f} ms/frame; in the render thread "
              + ", ".join(f"{k} {1e3 * v / n2:.2f}" for k, v in prof.totals.items())
              + " ms/frame")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--rings", type=int, default=3125, help="rings per tube (16 tris each)")
    ap.add_argument("--track", default=None,
                    help="a bundled track name or .coaster file instead of the synthetic scene")
    ap.add_argument("--lod", nargs="+", default=["0", "auto"],
                    help="with --track: LOD levels to time (integers or auto)")
    ap.add_argument("--ssaa", type=int, default=1)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--configs", nargs="+", default=None,
                    help="design:tile_size entries (default atomic:32 tiled:32 tiled:16; "
                         "atomic:32 with --track)")
    ap.add_argument("--llvmpipe", action="store_true", help="also time Mesa llvmpipe")
    ap.add_argument("--pipeline", action="store_true",
                    help="the whole render command vs the encoder alone (marginal ms/frame)")
    ap.add_argument("--pipeline-frames", type=int, nargs=2, default=[30, 120],
                    metavar=("N1", "N2"), help="the two video lengths of --pipeline")
    ap.add_argument("--start", type=float, default=30.0, help="--pipeline's ride time (s)")
    ap.add_argument("--repeats", type=int, default=2, help="--pipeline's interleaved repeats")
    ap.add_argument("--scenes", nargs="+", default=None, choices=list(PIPELINE_SCENES),
                    help="--pipeline's scenes (default all)")
    ap.add_argument("--no-llvmpipe", action="store_true",
                    help="--pipeline without the llvmpipe + x264 loop on the bare scene")
    ap.add_argument("--x264-threads", type=int, default=None,
                    help="--pipeline: libx264 -threads (tcoaster.render.video.X264_THREADS)")
    args = ap.parse_args()
    if args.x264_threads is not None:
        from tcoaster.render import video

        video.X264_THREADS = args.x264_threads
    if args.configs is None:
        args.configs = ["atomic:32"] if args.track else ["atomic:32", "tiled:32", "tiled:16"]
    arch = runtime.init(args.arch)
    from tcoaster.render.raster import Rasterizer, perspective

    w, h = (int(x) for x in args.size.lower().split("x"))
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}, "
          f"python {platform.python_version()}, taichi arch {arch}, image {w}x{h}, "
          f"ssaa {args.ssaa}")
    if args.pipeline:
        pipeline(args.track or "default", w, h, *args.pipeline_frames, args.start,
                 args.repeats, llvmpipe=not args.no_llvmpipe, scenes=args.scenes)
        return
    if args.track:
        vnc, runs, opts, info = track_frames(args.track, args.frames, w, h, args.lod)
        print(info)
    else:
        scene = ride_scene(args.rings)
        vnc = scene[:3]
        print(f"scene: {len(scene[3])} triangles ({len(scene[0])} vertices), "
              f"{args.frames} frames")
        proj = perspective(70.0, w / h, 0.1, 1000.0)
        opts = dict(sun_dir=(0.4, 1.0, 0.3), fog=(100.0, 900.0, (0.75, 0.82, 0.95)),
                    background=((0.3, 0.5, 0.9), (0.75, 0.82, 0.95)), cull_backfaces=True)
        runs = {"synthetic": [(scene[3], v, proj) for v in cameras(args.frames)]}
    rasterizers = {}
    for cfg in args.configs:
        design, tile = cfg.split(":")
        rasterizers[cfg] = Rasterizer(w, h, ssaa=args.ssaa, design=design, tile_size=int(tile))
    gl = None
    if args.llvmpipe:
        first = next(iter(runs.values()))[0]
        gl = llvmpipe_renderer(vnc + (first[0],), w, h, first[2], opts)
    else:
        print("llvmpipe: skipped (add --llvmpipe; needs moderngl, not a tcoaster dependency)")
    for name, frames in runs.items():
        title = name if name == "synthetic" else f"LOD {name}"
        bench(title, vnc, frames, opts, rasterizers, gl, w, h)


if __name__ == "__main__":
    main()
