"""``render_ride``: a ride rendered to a video, PNG frames or a still (``tcoaster render``).

The ride's timing comes from the simulator: :func:`tcoaster.physics.simulate` with
``trace=True`` gives the first car's front arc length ``s``, speed and g-forces every 10 ms;
frame ``f`` at ``t = f / fps`` interpolates them linearly (before the first trace row, at
``t < 10 ms``, the first row is used; after the train's end state the last row is held, so
the train stands still). The train is the style's car, ``cars`` of them, placed by the chord
method (:mod:`tcoaster.render.scene`); its length in the simulation is the style car's
measured length, so physics and picture agree.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError, TcoasterError
from ..physics.simulation import RANGES
from . import cameras as cams
from .scene import CAR_GAP, RideScene, TrackPath, car_frames

CAMERAS = ("onride", "chase", "free", "top", "front", "side")
#: Sun direction (towards the sun) and lighting of ride renders.
SUN_DIR = (0.4, 1.0, 0.3)
SUN_INTENSITY, AMBIENT = 0.7, 0.35
#: Frames per LOD selection batch.
LOD_BATCH = 256


@dataclass(frozen=True)
class RideTiming:
    """Per frame: time ``t`` (s), the first car's front arc length ``s`` (m, unwrapped on a
    closed track), speed ``v`` (m/s), the max |v| so far, and the first car's g-forces at the
    track (``g_vert``, ``g_lat``, ``g_long``); ``ride_time`` (s) and ``end_state`` of the run."""

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    max_v: np.ndarray
    g_vert: np.ndarray
    g_lat: np.ndarray
    g_long: np.ndarray
    ride_time: float
    end_state: str


def simulate_ride(table, train, params):
    """Run the simulator with a trace; returns ``(rows [n, 14], summary dict)``."""
    from ..physics.simulation import simulate

    res = simulate(table, train, params, trace=True)
    return res.trace_rows(0), res.summary(0)


def ride_timing(rows: np.ndarray, summary: dict, frame_times: np.ndarray, length: float,
                closed: bool) -> RideTiming:
    """Interpolate the trace ``rows`` (columns :data:`tcoaster.physics.TRACE_COLUMNS`) at
    ``frame_times`` (s)."""
    from ..physics.simulation import TRACE_COLUMNS

    if rows.shape[0] == 0:
        raise TcoasterError("render: the simulation ended before its first trace row "
                            f"({summary.get('end_state')}); nothing to time the ride by")
    col = {name: rows[:, i] for i, name in enumerate(TRACE_COLUMNS)}
    t, s = col["t"], col["s"].copy()
    if closed and len(s) > 1:  # the trace folds s into [0, L): unwrap it
        jumps = np.diff(s)
        s[1:] += length * np.cumsum(np.where(jumps < -0.5 * length, 1.0,
                                             np.where(jumps > 0.5 * length, -1.0, 0.0)))
    speed = np.abs(col["v"])

    def at(a):
        return np.interp(frame_times, t, a)

    return RideTiming(np.asarray(frame_times, dtype=np.float64), at(s), at(col["v"]),
                      at(np.maximum.accumulate(speed)), at(col["g_vert"]), at(col["g_lat"]),
                      at(col["g_long"]), float(summary["ride_time_s"]),
                      str(summary["end_state"]))


def rider_pose(style) -> tuple[float, float]:
    """The on-ride rider in the first car: ``(back, eye_offset)`` — the rider sits ``back``
    = a third of the car's length behind its front, the eye ``eye_offset`` metres along the
    up vector = 1 m above the car's floor (its lowest local y; 1.1 m for the default box,
    negative for a car hanging below the rails)."""
    return style.car.length / 3.0, float(style.car.vertices[:, 1].min()) + 1.0


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> ``(W, H)``, both positive integers (OptionError otherwise)."""
    try:
        w, h = (int(x) for x in str(text).lower().split("x"))
    except ValueError:
        raise OptionError(f"--size: expected WIDTHxHEIGHT like 1280x720, found "
                          f"{text!r}") from None
    if w < 1 or h < 1 or w > 16384 or h > 16384:
        raise OptionError(f"--size: expected 1..16384 pixels each way, found {text!r}")
    return w, h


def _load_track(track):
    from ..track.model import Track

    if isinstance(track, Track):
        return track
    from ..track.coaster import read_track
    from ..resources import resolve_track

    return read_track(resolve_track(track))


def _style(style, track):
    from ..styles import style_for_track

    return style_for_track(track, style)


#: Highest frame rate accepted (frames per second).
MAX_FPS = 1000.0
#: Most frames one video may hold (9.3 hours at 30 fps).
MAX_FRAMES = 1_000_000
#: The simulator's longest run (s; ``SimParams.duration``'s upper bound).
MAX_RIDE_S = RANGES["duration"][1]


def _window(start: float, end, duration, frames, fps: float) -> tuple[str, float, int]:
    """The option that sets a video's length, the ride time (s) where its frames end, and
    their count (0: the rest of the ride, known only after the simulation; the end is then
    ``start``)."""
    if frames is not None:
        return "frames", start + frames / fps, int(frames)
    if duration is not None:
        return "duration", start + duration, max(1, int(round(duration * fps)))
    if end is not None:
        return "end", float(end), max(1, int(round((end - start) * fps)))
    return "start", start, 0


def _check_number(value, name: str, *, positive=False, integer=False):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise OptionError(f"--{name}: expected a number, found {value!r}")
    if not math.isfinite(float(value)) or (positive and value <= 0):
        raise OptionError(f"--{name}: expected a {'number > 0' if positive else 'finite number'}"
                          f", found {value}")
    if integer and int(value) != value:
        raise OptionError(f"--{name}: expected an integer, found {value}")
    return value


@dataclass(frozen=True)
class RideOptions:
    """The checked options of :func:`render_ride` that shape its output.

    ``camera`` is one of :data:`CAMERAS` or ``"path"`` (then ``keyframes`` holds the parsed
    camera path); ``frames`` is 1 for a single ``.png`` given neither ``frames`` nor
    ``duration`` nor ``end``; ``lod`` is ``"auto"`` or a level; ``start`` (s, 0 when not
    given) and ``end`` (s or None) the ride-time window. The other fields are the arguments as
    given (``out`` as passed, ``fps``, ``duration`` and ``frames`` unconverted)."""

    out: str | os.PathLike
    kind: str
    width: int
    height: int
    camera: str
    keyframes: list | None
    fps: float
    duration: float | None
    frames: int | float | None
    zoom: float
    ssaa: int
    lod: str | int
    start: float = 0.0
    end: float | None = None


@dataclass(frozen=True)
class RidePhysics:
    """The train and the simulator's options of :func:`render_ride`, as given (None: the
    :class:`tcoaster.physics.SimParams` default)."""

    cars: int
    car_mass: float
    rolling: float | None
    drag: float | None
    initial_speed: float | None


@dataclass(frozen=True)
class CameraRig:
    """What every frame's camera is made from: the camera ``mode`` (:data:`CAMERAS` or
    ``"path"``), the image's ``aspect`` ratio, the ``far`` plane (m), the on-ride rider's pose
    (:func:`rider_pose`), the free camera's ``(eye, yaw, pitch)``, the fixed orthographic
    camera and the camera path's ``keyframes`` (each None where the mode does not use it)."""

    mode: str
    aspect: float
    far: float
    rider_back: float
    eye_offset: float
    free_pose: tuple | None
    ortho: cams.Camera | None
    keyframes: list | None


@dataclass(frozen=True)
class FramesWritten:
    """What the frame loop of :func:`render_ride` reports: the writer's ``encoder``, the wall
    time ``seconds`` of the loop (encoding included) and the triangles drawn per frame."""

    encoder: str
    seconds: float
    triangles: list[int]


def render_ride(track, out: str, *, camera: str = "onride", eye=None, yaw: float | None = None,
                pitch: float | None = None, zoom: float = 1.0, camera_path=None,
                size=(1280, 720), fps: float = 30.0, duration: float | None = None,
                frames: int | None = None, style=None, lod="auto", ssaa: int = 1,
                hud: bool = True, world: bool = True, train: bool = True,
                dump_cameras: str | None = None, cars: int = 5, car_mass: float = 600.0,
                rolling: float | None = None, drag: float | None = None,
                initial_speed: float | None = None, design: str = "atomic",
                progress: bool = True, quiet: bool = False, start: float | None = None,
                end: float | None = None) -> dict:
    """Render a ride of ``track`` to ``out`` (``.mp4``, a ``%05d.png`` pattern, or ``.png``).

    The steps: check the options (:func:`_check_ride_options`), load the track and its style,
    mesh it and time the ride by the simulator (:func:`_time_ride`), build the scene and every
    frame's camera (:func:`_camera_rig`, :func:`_frame_cameras`), draw and write the frames
    (:func:`_render_frames`), and dump the cameras (:func:`_write_camera_dump`).

    Parameters
    ----------
    track : Track or str
        A track, a ``.coaster`` path or a bundled track name.
    out : str
        Output path (:mod:`tcoaster.render.video`).
    camera : {"onride", "chase", "free", "top", "front", "side"}
        Camera mode (:mod:`tcoaster.render.cameras`); ``camera_path`` overrides it.
    eye, yaw, pitch : free camera position (m) and angles (degrees); without all three the
        free camera looks at the track's centre from above and in front of it.
    zoom : float
        Orthographic magnification (> 0).
    camera_path : str or list, optional
        A keyframe JSON file or parsed keyframes (:func:`cameras.parse_camera_path`).
    size : (int, int) or "WxH"
    fps : float
    duration, frames : the video's length (seconds or frames from ``start``; at most one,
        and not with ``end``). None of the three: the rest of the ride until the simulator's
        end state (one frame for a single ``.png``).
    start, end : float, optional
        The window of ride time (s) to render: the simulator still runs from the station,
        the first frame is at ``start`` (default 0) and the last before ``end``
        (``round((end - start) * fps)`` frames); only the window's frames are drawn.
        ``start`` past the ride's end state, or ``end <= start``, is an OptionError.
    style : str or Style, optional
        Style name or file (default: the track's).
    lod : "auto" or int
        ``auto``: per frame by the camera's distance (:func:`tcoaster.render.lod.select_lod`; level 0
        for the orthographic views); an int draws that whole level.
    ssaa : {1, 2}
    hud, world, train : draw the HUD / the ground and sky / the cars.
    dump_cameras : str, optional
        JSON file: a list with one ``{"frame", "t", "s_front", "eye", "view", "proj",
        "width", "height"}`` per frame (row-major OpenGL 4×4; ``s_front``: the first car's
        front arc length, m, unwrapped).
    cars, car_mass, rolling, drag, initial_speed : physics (:class:`tcoaster.physics.SimParams`
        defaults where None).
    design : rasterizer design (``"atomic"`` or ``"tiled"``).
    progress : bool
        tqdm progress bar on stderr.

    Returns
    -------
    dict
        ``output``, ``encoder``, ``frames``, ``width``, ``height``, ``fps``, ``seconds``
        (wall time of the frame loop incl. encoding), ``render_fps``, ``triangles``
        (median drawn per frame), ``ride_time_s``, ``end_state``.
    """
    opts = _check_ride_options(out, camera=camera, camera_path=camera_path, size=size, fps=fps,
                               duration=duration, frames=frames, zoom=zoom, ssaa=ssaa,
                               cars=cars, lod=lod, dump_cameras=dump_cameras,
                               start=start, end=end)
    physics = RidePhysics(cars, car_mass, rolling, drag, initial_speed)
    scene, rig, timing, frame_cams = _prepare_ride(track, style, opts, physics, world=world,
                                                   train=train, eye=eye, yaw=yaw, pitch=pitch)
    sty = scene.style
    written = _render_frames(scene, frame_cams, timing, opts, hud=hud, design=design,
                             progress=progress, quiet=quiet)
    if dump_cameras:
        _write_camera_dump(dump_cameras, frame_cams, timing, opts.width, opts.height)
    n_frames, seconds, tri_counts = len(frame_cams), written.seconds, written.triangles
    return {"output": os.fspath(out), "encoder": written.encoder, "frames": n_frames,
            "width": opts.width, "height": opts.height, "fps": float(fps), "seconds": seconds,
            "render_fps": n_frames / seconds if seconds > 0 else float("inf"),
            "triangles": int(np.median(tri_counts)) if tri_counts else 0,
            "camera": opts.camera, "style": sty.name, "lod": opts.lod,
            "ride_time_s": timing.ride_time, "end_state": timing.end_state}


def _check_ride_options(out, *, camera: str, camera_path, size, fps: float,
                        duration: float | None, frames: int | None, zoom: float, ssaa: int,
                        cars: int, lod, dump_cameras: str | None, start: float | None = None,
                        end: float | None = None) -> RideOptions:
    """Check the options of :func:`render_ride` that need no track (OptionError otherwise)
    and load the camera path; the arguments are :func:`render_ride`'s."""
    from .video import output_kind

    width, height = parse_size(size) if isinstance(size, str) else (int(size[0]), int(size[1]))
    if width < 1 or height < 1:
        raise OptionError(f"--size: expected positive sizes, found {width}x{height}")
    kind = output_kind(out)
    keyframes = None
    if camera_path is not None:
        keyframes = cams.load_camera_path(camera_path) if isinstance(
            camera_path, (str, os.PathLike)) else cams.parse_camera_path(camera_path)
        camera = "path"
    elif camera not in CAMERAS:
        raise OptionError(f"--camera: expected one of {', '.join(CAMERAS)}, found {camera!r}")
    _check_number(fps, "fps", positive=True)
    if fps > MAX_FPS:
        raise OptionError(f"--fps: expected at most {MAX_FPS:g} frames per second, found {fps:g}")
    _check_number(duration, "duration", positive=True)
    _check_number(frames, "frames", positive=True, integer=True)
    _check_number(zoom, "zoom", positive=True)
    if duration is not None and frames is not None:
        raise OptionError("--duration and --frames: expected at most one of them")
    _check_number(start, "start")
    _check_number(end, "end")
    start = 0.0 if start is None else float(start)
    if start < 0.0:
        raise OptionError(f"--start: expected a ride time >= 0 s, found {start:g}")
    if end is not None:
        if duration is not None or frames is not None:
            raise OptionError("--end: expected either --end or --duration/--frames, not both")
        if float(end) <= start:
            raise OptionError(f"--end: expected a time after --start ({start:g} s), found "
                              f"{float(end):g}")
        end = float(end)
    # the ride is simulated up to the window's end, within the simulator's longest run
    name, last, count = _window(start, end, duration, frames, fps)
    if last + 1.0 > MAX_RIDE_S:
        raise OptionError(f"--{name}: expected a video ending before ride time "
                          f"{MAX_RIDE_S - 1.0:g} s, found one ending at {last:g} s")
    if count > MAX_FRAMES:
        raise OptionError(f"--{'frames' if frames is not None else 'fps'}: expected at most "
                          f"{MAX_FRAMES} frames in the video, found {count}")
    if ssaa not in (1, 2):
        raise OptionError(f"--ssaa: expected 1 or 2, found {ssaa!r}")
    _check_number(cars, "cars", positive=True, integer=True)
    if isinstance(lod, str) and lod != "auto":
        try:
            lod = int(lod)
        except ValueError:
            raise OptionError(f"--lod: expected auto, 0, 1 or 2, found {lod!r}") from None
    if kind == "png" and frames is None and duration is None and end is None:
        frames = 1
    window = duration if end is None else end - start
    if kind == "png" and (frames or 0) > 1 or kind == "png" and window is not None \
            and round(window * fps) > 1:
        raise OptionError(f"{out}: a single .png holds one frame (use --frames 1, or a "
                          "pattern like frames/%05d.png)")
    if dump_cameras:
        d = os.path.dirname(os.path.abspath(os.fspath(dump_cameras)))
        if not os.path.isdir(d):
            raise OptionError(f"--dump-cameras: the directory {d} does not exist")
    return RideOptions(out, kind, width, height, camera, keyframes, fps, duration, frames,
                       zoom, ssaa, lod, start, end)


def _time_ride(table, path: TrackPath, style, physics: RidePhysics,
               opts: RideOptions, times=None) -> RideTiming:
    """Simulate the ride of the style's train on ``table`` and time every frame.

    The simulation runs from the station to ``start + frames / fps + 1``, ``start + duration
    + 1`` or ``end + 1`` seconds, or 600 s when none is given; then the video has ``frames``
    frames, ``round(duration * fps)`` or ``round((end - start) * fps)`` (at least 1), or one
    per ``1 / fps`` of the simulator's ride time from ``start`` on; the first is at ``t =
    start``. A ``start`` past the ride time of a ride that reached its end state is an
    OptionError.
    ``times`` (s), when given, are the frame times instead (the simulation then runs
    ``max(times) + 1`` seconds).
    """
    from ..physics.simulation import SimParams, Train

    frames, duration, fps = opts.frames, opts.duration, opts.fps
    train = Train.uniform(int(physics.cars), float(physics.car_mass), style.car.length,
                          CAR_GAP)
    phys = {k: float(v) for k, v in (("rolling", physics.rolling), ("drag", physics.drag),
                                     ("initial_speed", physics.initial_speed)) if v is not None}
    start, end = opts.start, opts.end
    _, last, n_frames = _window(start, end, duration, frames, fps)
    if times is not None:
        sim_duration = float(np.max(times)) + 1.0 if len(times) else 1.0
    elif n_frames:
        sim_duration = last + 1.0
    else:  # the rest of the ride
        sim_duration = max(600.0, start + 1.0)
    rows, summary = simulate_ride(table, train, SimParams(duration=sim_duration, **phys))
    if times is not None:
        return ride_timing(rows, summary, np.asarray(times, dtype=np.float64), path.length,
                           path.closed)
    ride_time = float(summary["ride_time_s"])
    if start > 0.0 and start > ride_time and summary["end_state"] != "timeout":
        raise OptionError(f"--start: {start:g} s is past the ride's end ({summary['end_state']}"
                          f" at {ride_time:g} s)")
    if not n_frames:
        n_frames = int(math.floor((ride_time - start) * fps + 1e-9)) + 1
    return ride_timing(rows, summary, start + np.arange(n_frames) / fps, path.length,
                       path.closed)


def _camera_rig(scene: RideScene, style, opts: RideOptions, *, eye=None,
                yaw: float | None = None, pitch: float | None = None) -> CameraRig:
    """The camera set-up of a ride of ``scene``: aspect, far plane (``max(2000, 4 extent)``
    m), rider pose, and the free (``eye``, ``yaw``, ``pitch``; see :func:`render_ride`) or
    orthographic camera where ``opts.camera`` asks for one."""
    camera = opts.camera
    aspect = opts.width / opts.height
    far = max(2000.0, 4.0 * scene.extent)
    lo, hi = scene.track_bounds()
    rider_back, eye_offset = rider_pose(style)
    free_pose = None
    if camera == "free":
        if eye is None and yaw is None and pitch is None:
            c, e = scene.center, max(scene.extent, 20.0)
            eye_default = c + np.array([0.0, 0.25 * e, 0.6 * e])
            free_pose = (eye_default, 0.0, -math.degrees(math.atan2(0.25, 0.6)))
        else:
            if eye is None:
                raise OptionError("--eye: expected X Y Z with --yaw/--pitch")
            free_pose = (np.asarray(eye, dtype=np.float64), float(yaw or 0.0),
                         float(pitch or 0.0))
    ortho = None
    if camera in cams.ORTHO_VIEWS:
        ortho = cams.ortho_camera(camera, lo, hi, aspect, float(opts.zoom))
    return CameraRig(camera, aspect, far, rider_back, eye_offset, free_pose, ortho,
                     opts.keyframes)


def _frame_cameras(rig: CameraRig, path: TrackPath, timing: RideTiming, n_cars: int,
                   car_length: float) -> list[cams.Camera]:
    """Every frame's camera: the rider's, the chase camera behind the train of ``n_cars``
    cars of ``car_length`` (m), the free or orthographic camera, or the camera path's."""
    frame_cams = []
    for f in range(len(timing.t)):
        sf = float(timing.s[f])
        if rig.mode == "onride":
            cam = cams.onride_camera(path, sf - rig.rider_back, rig.eye_offset, rig.aspect,
                                     rig.far)
        elif rig.mode == "chase":  # behind the last car's back (the chord method)
            _, bs, _, _ = car_frames(path, sf, n_cars, car_length, CAR_GAP)
            cam = cams.chase_camera(path, sf, float(bs[-1]), rig.aspect, rig.far)
        elif rig.mode == "free":
            cam = cams.free_camera(*rig.free_pose, aspect=rig.aspect, far=rig.far)
        elif rig.mode == "path":
            cam = cams.path_camera(rig.keyframes, float(timing.t[f]), rig.aspect, rig.far)
        else:
            cam = rig.ortho
        frame_cams.append(cam)
    return frame_cams


def _render_frames(scene: RideScene, frame_cams: list, timing: RideTiming, opts: RideOptions,
                   *, hud: bool, design: str, progress: bool, quiet: bool) -> FramesWritten:
    """Draw every frame of ``scene`` seen by ``frame_cams`` (the train placed by ``timing``,
    the levels picked per :data:`LOD_BATCH` frames for LOD auto, the HUD on top) and write
    them to ``opts.out``; the time measured spans the loop and the writer's closing."""
    from tqdm import tqdm

    from .raster import Rasterizer
    from .video import FrameWriter

    width, height, camera, lod = opts.width, opts.height, opts.camera, opts.lod
    mesh, n_frames = scene.mesh, len(frame_cams)
    rast = Rasterizer(width, height, ssaa=int(opts.ssaa), design=design)
    buf = np.empty((height, width, 3), dtype=np.uint8)
    use_auto = lod == "auto" and camera not in cams.ORTHO_VIEWS
    fixed_level = 0 if lod == "auto" else int(lod)
    selections: list = []
    tri_counts = []
    t0 = time.perf_counter()
    with FrameWriter(opts.out, width, height, opts.fps, quiet=quiet) as writer:
        bar = tqdm(total=n_frames, unit="frame", file=sys.stderr, disable=not progress,
                   desc="render", leave=False)
        try:
            for f in range(n_frames):
                cam = frame_cams[f]
                if use_auto and f % LOD_BATCH == 0:
                    from .lod import select_lod

                    eyes = np.array([c.eye for c in frame_cams[f:f + LOD_BATCH]])
                    selections = select_lod(mesh, eyes)
                img, n_tris = draw_frame(rast, scene, cam, timing, f, camera=camera,
                                         selection=selections[f % LOD_BATCH] if use_auto
                                         else None, level=fixed_level, hud=hud, out=buf)
                tri_counts.append(n_tris)
                writer.write(img)
                bar.update(1)
        finally:
            bar.close()
        encoder = writer.encoder
    return FramesWritten(encoder, time.perf_counter() - t0, tri_counts)


def draw_frame(rast, scene: RideScene, cam, timing: RideTiming, f: int, *, camera: str,
               selection=None, level: int = 0, hud: bool = True, out=None):
    """Draw frame ``f`` of a ride: place the train at ``timing.s[f]`` (the first car hidden
    when the on-ride eye is inside it), draw the LOD ``selection`` (or the whole ``level``),
    the world (the skybox when ``cam`` is inside it) and the cars seen by ``cam`` with
    ``rast``, and the HUD on top. Returns
    ``(image, triangles drawn)``; ``image`` is ``out`` when given."""
    from .hud import draw_hud

    scene.place_train(float(timing.s[f]),
                      hide_first_car_if_inside=cam.eye if camera == "onride" else None)
    idx = scene.indices(selection=selection, eye=cam.eye) if selection is not None else \
        scene.indices(level=level, eye=cam.eye)
    textured = scene.textures is not None
    img = rast.render(scene.vertices, scene.normals, scene.colors, idx, cam.view, cam.proj,
                      sun_dir=SUN_DIR, sun_intensity=SUN_INTENSITY, ambient=AMBIENT,
                      fog=scene.fog(), background=scene.background(),
                      cull_backfaces=scene.style.backface_culling, out=out,
                      uvs=scene.uvs if textured else None,
                      textures=scene.textures if textured else None)
    if hud:
        draw_hud(img, 3.6 * abs(timing.v[f]), 3.6 * timing.max_v[f], timing.g_vert[f],
                 timing.g_lat[f], timing.g_long[f])
    return img, len(idx)


#: The train and simulator keywords of :func:`render_ride` that :func:`render_stills` takes.
SIMULATE_OPTIONS = ("cars", "car_mass", "rolling", "drag", "initial_speed")


def render_stills(track, times, *, size=(960, 540), style=None, camera: str = "onride",
                  world: bool = True, hud: bool = False, train: bool = True, lod="auto",
                  **simulate_options) -> list[np.ndarray]:
    """On-ride (or other camera) stills of ``track`` at the ride times ``times`` (s).

    One simulation from the station (as :func:`render_ride`), no file written: still ``i``
    is the same image as the frame of :func:`render_ride` with the same options whose time
    is ``times[i]`` (a time past the train's end state shows the train standing there).

    Parameters
    ----------
    track : Track or str
        A track, a ``.coaster`` path or a bundled track name.
    times : sequence of float
        Ride times (s, >= 0), in any order.
    size : (int, int) or "WxH"
        Image size (pixels).
    style : str or Style, optional
        Style name or file (default: the track's).
    camera : {"onride", "chase", "free", "top", "front", "side"}
        Camera mode (the free camera at its default pose).
    world, hud, train : draw the ground and sky / the HUD / the cars.
    lod : "auto" or int
        As in :func:`render_ride`.
    **simulate_options
        ``cars``, ``car_mass``, ``rolling``, ``drag``, ``initial_speed`` as in
        :func:`render_ride`.

    Returns
    -------
    list of numpy.ndarray
        One ``uint8 [H, W, 3]`` RGB image per time.
    """
    from .raster import Rasterizer

    unknown = sorted(set(simulate_options) - set(SIMULATE_OPTIONS))
    if unknown:
        raise OptionError(f"render_stills: unknown option {unknown[0]!r} (expected "
                          f"{', '.join(SIMULATE_OPTIONS)})")
    t = np.asarray(list(times), dtype=np.float64).reshape(-1)
    if t.size and (not np.all(np.isfinite(t)) or float(t.min()) < 0.0):
        raise OptionError(f"render_stills: expected ride times >= 0 s, found {t.tolist()}")
    phys = {"cars": 5, "car_mass": 600.0, "rolling": None, "drag": None,
            "initial_speed": None}
    phys.update(simulate_options)
    opts = _check_ride_options("still.png", camera=camera, camera_path=None, size=size,
                               fps=30.0, duration=None, frames=None, zoom=1.0, ssaa=1,
                               cars=phys["cars"], lod=lod, dump_cameras=None)
    if t.size == 0:
        return []
    scene, rig, timing, frame_cams = _prepare_ride(track, style, opts, RidePhysics(**phys),
                                                   world=world, train=train, times=t)
    rast = Rasterizer(opts.width, opts.height)
    selections = _lod_selections(scene, opts, frame_cams)
    level = 0 if opts.lod == "auto" else int(opts.lod)
    out = []
    for f, cam in enumerate(frame_cams):
        img, _ = draw_frame(rast, scene, cam, timing, f, camera=opts.camera,
                            selection=selections[f] if selections is not None else None,
                            level=level, hud=hud)
        out.append(np.array(img, copy=True))
    return out


def _lod_selections(scene: RideScene, opts: RideOptions, frame_cams: list):
    """The LOD selection of every frame for ``lod auto`` with a perspective camera (None
    otherwise), in batches of :data:`LOD_BATCH` like :func:`_render_frames`."""
    from .lod import select_lod

    if opts.lod != "auto" or opts.camera in cams.ORTHO_VIEWS:
        return None
    sel = []
    for a in range(0, len(frame_cams), LOD_BATCH):
        sel.extend(select_lod(scene.mesh, np.array([c.eye for c in frame_cams[a:a + LOD_BATCH]])))
    return sel


def _prepare_ride(track, style, opts: RideOptions, physics: RidePhysics, *, world: bool,
                  train: bool, eye=None, yaw=None, pitch=None, times=None):
    """Load the track and style, mesh it, time the ride (at ``times`` when given) and make
    every frame's camera: ``(scene, rig, timing, frame_cams)``."""
    from .. import runtime
    from ..geometry.table import build_table
    from .mesh import build_track_mesh

    trk = _load_track(track)
    sty = _style(style, trk)
    if opts.lod != "auto" and not 0 <= int(opts.lod) < sty.n_levels:
        raise OptionError(f"--lod: expected auto or a level in 0..{sty.n_levels - 1} for "
                          f"style {sty.name}, found {opts.lod}")
    runtime.ensure_init()
    table = build_table(trk, ds=0.05)
    mesh = build_track_mesh(table, sty)
    path = TrackPath(table)
    n_cars = int(physics.cars)
    scene = RideScene(mesh, path, world=world, n_cars=n_cars if train else 0)  # (textures:
    timing = _time_ride(table, path, sty, physics, opts, times=times)         # errors first)
    rig = _camera_rig(scene, sty, opts, eye=eye, yaw=yaw, pitch=pitch)
    frame_cams = _frame_cameras(rig, path, timing, n_cars, sty.car.length)
    return scene, rig, timing, frame_cams


def first_drop_time(track, *, style=None, **simulate_options) -> float:
    """Ride time (s) at which the train's front crosses the crest of the first drop.

    The ride is simulated as :func:`render_ride` does (the style's train, ``simulate_options``
    as in :func:`render_stills`). With ``y`` the front's height along the trace and
    ``d(t) = y(t) - min(y after t)`` the height still to lose, the first drop is the first
    place where ``d`` reaches half its maximum (the biggest descent of the ride); its crest is
    the next local maximum of ``y`` from there. 0 for a ride that never descends.
    """
    from ..geometry.table import build_table
    from ..physics.simulation import SimParams, TRACE_COLUMNS, Train
    from .. import runtime

    unknown = sorted(set(simulate_options) - set(SIMULATE_OPTIONS))
    if unknown:
        raise OptionError(f"first_drop_time: unknown option {unknown[0]!r}")
    trk = _load_track(track)
    sty = _style(style, trk)
    runtime.ensure_init()
    table = build_table(trk, ds=0.05)
    phys = {k: float(v) for k, v in simulate_options.items()
            if k in ("rolling", "drag", "initial_speed") and v is not None}
    train = Train.uniform(int(simulate_options.get("cars", 5)),
                          float(simulate_options.get("car_mass", 600.0)), sty.car.length,
                          CAR_GAP)
    rows, _ = simulate_ride(table, train, SimParams(**phys))
    return drop_crest_time(rows[:, TRACE_COLUMNS.index("t")], rows[:, TRACE_COLUMNS.index("y")])


def drop_crest_time(t: np.ndarray, y: np.ndarray) -> float:
    """The crest time of the first drop of a height trace ``y(t)`` (see
    :func:`first_drop_time`)."""
    t, y = np.asarray(t, np.float64), np.asarray(y, np.float64)
    if len(y) < 2:
        return 0.0
    to_lose = y - np.minimum.accumulate(y[::-1])[::-1]
    if float(to_lose.max()) <= 1e-6:
        return 0.0
    i = int(np.flatnonzero(to_lose >= 0.5 * float(to_lose.max()))[0])
    while i + 1 < len(y) and y[i + 1] >= y[i]:
        i += 1
    return float(t[i])


def _write_camera_dump(file, frame_cams: list, timing: RideTiming, width: int,
                       height: int) -> None:
    """Write every frame's camera to the JSON ``file`` (atomically; the format is
    :func:`render_ride`'s ``dump_cameras``)."""
    from ..atomic import atomic_write_text

    entries = [{"frame": f, "t": float(timing.t[f]), "s_front": float(timing.s[f]),
                "eye": [float(x) for x in c.eye],
                "view": np.asarray(c.view, dtype=float).tolist(),
                "proj": np.asarray(c.proj, dtype=float).tolist(),
                "width": width, "height": height}
               for f, c in enumerate(frame_cams)]
    atomic_write_text(file, json.dumps(entries))


def ride_triangle_counts(table, style, mesh, fps: float = 30.0) -> dict:
    """Drawn triangles per frame along the on-ride camera path (LOD auto).

    The ride is timed by the simulator with the default train (5 cars of the style's car
    length); each frame's camera eye is the on-ride rider's (:func:`tcoaster.render.ride.
    rider_pose`), and :func:`tcoaster.render.lod.select_lod` picks the levels. Returns ``frames``,
    ``fps`` and the ``min``, ``median`` and ``max`` of the drawn triangles per frame.
    """
    from .lod import select_lod
    from ..physics.simulation import SimParams, Train
    from .scene import CAR_GAP, TrackPath

    if not (0 < fps <= MAX_FPS):
        raise OptionError(f"--fps: expected a number in (0, {MAX_FPS:g}], found {fps}")
    path = TrackPath(table)
    rows, summary = simulate_ride(table, Train.uniform(5, 600.0, style.car.length, CAR_GAP),
                                  SimParams())
    n = int(np.floor(float(summary["ride_time_s"]) * fps)) + 1
    timing = ride_timing(rows, summary, np.arange(n) / fps, path.length, path.closed)
    back, eye_offset = rider_pose(style)
    eyes = np.array([path.point(s - back) + eye_offset * path.up(s - back)
                     for s in np.asarray(timing.s, dtype=np.float64)])
    counts = np.array([sel.triangles["total_triangles"] for sel in select_lod(mesh, eyes)])
    return {"frames": int(n), "fps": float(fps), "min": int(counts.min()),
            "median": float(np.median(counts)), "max": int(counts.max())}
