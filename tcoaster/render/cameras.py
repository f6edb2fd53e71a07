"""Cameras (thesis 5.4): view and projection matrices for every frame of a ride.

Every function returns a :class:`Camera` holding row-major OpenGL 4×4 ``view`` and ``proj``
matrices (:mod:`tcoaster.render.raster` conventions) and the eye position.

* :func:`free_camera` — position, yaw and pitch. Yaw turns about +Y counter-clockwise seen
  from above (right-handed): yaw 0 looks along −z, yaw 90° along −x; pitch > 0 looks up.
  Pitch is limited to ±80° and the eye never goes below ground + eye height (thesis 5.4.1).
* :func:`onride_camera` — the rider in the first car: the track point at the rider's arc
  length, offset along its up vector by the eye height, looking at the track point 5 m ahead
  along the spline (thesis Fig 5.3; for a train hanging below the rails that point is
  lowered, :func:`onride_target`), with the track's up vector as the camera's up (it rolls
  with the track).
* :func:`chase_camera` — behind and above the train, looking at its middle, world up.
* :func:`ortho_camera` — ``top`` (looking down −y, image up = −z), ``front`` (from +z
  looking along −z), ``side`` (from +x looking along −x), orthographic, framing the given
  bounds; ``zoom`` > 1 magnifies (the visible extent is divided by ``zoom``).
* :func:`path_camera` — keyframes ``{t, eye, target}`` interpolated linearly in time (eye and
  target separately), held before the first and after the last keyframe, world up.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from .raster import look_at, orthographic, perspective

#: Limit of the free camera's pitch (degrees, thesis 5.4.1).
PITCH_LIMIT_DEG = 80.0
#: The free camera's eye height above the ground (m): the "avatar's height".
FREE_EYE_HEIGHT = 1.8
#: Distance (m) along the spline to the point the on-ride camera looks at (thesis Fig 5.3).
LOOK_AHEAD = 5.0
#: An upright rider's eye height above the track (m); see :func:`onride_target`.
RIDER_EYE = 1.1
#: Vertical field of view (degrees) of the perspective cameras.
FOV_Y_DEG = 70.0
NEAR = 0.1
ORTHO_VIEWS = ("top", "front", "side")
WORLD_UP = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class Camera:
    """One frame's camera: ``view``, ``proj`` (row-major 4×4, OpenGL), ``eye`` (m) and
    ``kind`` (``"perspective"`` or ``"orthographic"``)."""

    view: np.ndarray
    proj: np.ndarray
    eye: np.ndarray
    kind: str = "perspective"


def _safe_up(fwd: np.ndarray, up: np.ndarray) -> np.ndarray:
    f = fwd / max(float(np.linalg.norm(fwd)), 1e-12)
    if np.linalg.norm(np.cross(f, up)) < 1e-6:
        return np.array([0.0, 0.0, -1.0]) if abs(f[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    return up


def _perspective_camera(eye, target, up, aspect: float, far: float) -> Camera:
    eye = np.asarray(eye, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    if np.linalg.norm(target - eye) < 1e-9:
        target = eye + np.array([0.0, 0.0, -1.0])
    up = _safe_up(target - eye, np.asarray(up, dtype=np.float64))
    return Camera(look_at(eye, target, up), perspective(FOV_Y_DEG, aspect, NEAR, far), eye)


def free_pose(eye, yaw_deg: float, pitch_deg: float, ground: float = 0.0,
              eye_height: float = FREE_EYE_HEIGHT) -> tuple[np.ndarray, float, float]:
    """The free camera's limits (thesis 5.4.1): pitch clamped to ±80°, the eye raised to at
    least ``ground + eye_height``. Returns ``(eye, yaw_deg, pitch_deg)`` after the limits."""
    eye = np.asarray(eye, dtype=np.float64).reshape(3).copy()
    if not (np.all(np.isfinite(eye)) and math.isfinite(yaw_deg) and math.isfinite(pitch_deg)):
        raise OptionError("free camera: expected finite --eye, --yaw and --pitch")
    pitch = float(np.clip(pitch_deg, -PITCH_LIMIT_DEG, PITCH_LIMIT_DEG))
    eye[1] = max(eye[1], ground + eye_height)
    return eye, float(yaw_deg), pitch


def free_direction(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """Unit view direction for yaw and pitch (degrees; see the module docstring)."""
    y, p = math.radians(yaw_deg), math.radians(pitch_deg)
    return np.array([-math.sin(y) * math.cos(p), math.sin(p), -math.cos(y) * math.cos(p)])


def free_camera(eye, yaw_deg: float, pitch_deg: float, aspect: float, far: float = 5000.0,
                ground: float = 0.0, eye_height: float = FREE_EYE_HEIGHT) -> Camera:
    """A free (walking / flying) perspective camera, limits applied (:func:`free_pose`)."""
    eye, yaw, pitch = free_pose(eye, yaw_deg, pitch_deg, ground, eye_height)
    return _perspective_camera(eye, eye + free_direction(yaw, pitch), WORLD_UP, aspect, far)


def onride_target(path, s_rider: float, eye_offset: float,
                  ahead: float = LOOK_AHEAD) -> np.ndarray:
    """The point the on-ride camera looks at: the track point ``ahead`` metres along the
    spline (thesis Fig 5.3), moved along its up vector by ``eye_offset - RIDER_EYE``. For an
    upright rider (eye 1.1 m above the track) that is the track point itself; a rider hanging
    below the rails (negative offset) looks the same 1.1 m below eye level, not up at the
    rails."""
    s = s_rider + ahead
    return path.point(s) + (eye_offset - RIDER_EYE) * path.up(s)


def onride_camera(path, s_rider: float, eye_offset: float, aspect: float,
                  far: float = 5000.0, ahead: float = LOOK_AHEAD) -> Camera:
    """The on-ride camera at arc length ``s_rider`` (m) of ``path`` (a
    :class:`~tcoaster.render.scene.TrackPath`): eye = point + ``eye_offset`` × up, looking at
    :func:`onride_target`, camera up = the track's up."""
    up = path.up(s_rider)
    eye = path.point(s_rider) + eye_offset * up
    return _perspective_camera(eye, onride_target(path, s_rider, eye_offset, ahead), up,
                               aspect, far)


def chase_camera(path, s_front: float, s_back: float, aspect: float, far: float = 5000.0,
                 behind: float = 10.0, above: float = 5.0) -> Camera:
    """Behind and above the train: the eye ``above`` metres over the track point ``behind``
    metres behind the last car's back, looking at the train's middle (world up)."""
    eye = path.point(s_back - behind) + above * WORLD_UP
    target = path.point(0.5 * (s_front + s_back))
    return _perspective_camera(eye, target, WORLD_UP, aspect, far)


def ortho_camera(view_name: str, lo, hi, aspect: float, zoom: float = 1.0,
                 margin: float = 1.05) -> Camera:
    """An orthographic ``top``/``front``/``side`` camera framing the box ``lo..hi`` (m) with a
    5 % margin at ``zoom`` 1; the visible width and height are divided by ``zoom``."""
    if view_name not in ORTHO_VIEWS:
        raise OptionError(f"--camera: expected one of {', '.join(ORTHO_VIEWS)}, found "
                          f"{view_name!r}")
    if not (math.isfinite(zoom) and zoom > 0):
        raise OptionError(f"--zoom: expected a number > 0, found {zoom}")
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    c, half = 0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 0.5)
    depth = 2.0 * float(np.linalg.norm(half)) + 10.0
    if view_name == "top":
        eye, up, hw, hh, d = c + [0, half[1] + depth, 0], (0, 0, -1), half[0], half[2], 1
    elif view_name == "front":
        eye, up, hw, hh, d = c + [0, 0, half[2] + depth], (0, 1, 0), half[0], half[1], 2
    else:
        eye, up, hw, hh, d = c + [half[0] + depth, 0, 0], (0, 1, 0), half[2], half[1], 0
    half_h = margin * max(hh, hw / aspect) / zoom
    far = depth + 2.0 * half[d] + depth
    view = look_at(eye, c, up)
    return Camera(view, orthographic(half_h * aspect, half_h, NEAR, far), eye, "orthographic")


# -- camera paths ---------------------------------------------------------------------------------
def _vec3(v, where: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise OptionError(f"{where}: expected 3 finite numbers, found {json.dumps(v)[:60]}")
    return a


def parse_camera_path(data, file: str = "camera path") -> list[tuple[float, np.ndarray,
                                                                      np.ndarray]]:
    """Validate keyframes: a JSON list (or ``{"keyframes": [...]}``) of ``{"t": seconds,
    "eye": [x, y, z], "target": [x, y, z]}`` with strictly increasing ``t``."""
    if isinstance(data, dict) and "keyframes" in data:
        data = data["keyframes"]
    if not isinstance(data, list) or not data:
        raise OptionError(f"{file}: expected a non-empty list of keyframes "
                          "{\"t\", \"eye\", \"target\"}")
    out = []
    for i, kf in enumerate(data):
        where = f"{file}: keyframes[{i}]"
        if not isinstance(kf, dict) or not {"t", "eye", "target"} <= set(kf):
            raise OptionError(f"{where}: expected an object with t, eye and target")
        t = kf["t"]
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise OptionError(f"{where}.t: expected a finite number, found {t!r}")
        if out and t <= out[-1][0]:
            raise OptionError(f"{where}.t: expected > {out[-1][0]} (increasing), found {t}")
        out.append((float(t), _vec3(kf["eye"], f"{where}.eye"),
                    _vec3(kf["target"], f"{where}.target")))
    return out


def load_camera_path(path) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """Read and validate a ``--camera-path`` JSON file (:func:`parse_camera_path`)."""
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except json.JSONDecodeError as err:
        raise OptionError(f"{path}: expected JSON, found an error at line {err.lineno}: "
                          f"{err.msg}") from None
    except UnicodeDecodeError:
        raise OptionError(f"{path}: expected UTF-8 JSON text") from None
    return parse_camera_path(data, str(path))


def path_pose(keyframes, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Eye and target at time ``t`` (s): linear between keyframes, held outside."""
    ts = np.array([k[0] for k in keyframes])
    eyes = np.array([k[1] for k in keyframes])
    targets = np.array([k[2] for k in keyframes])
    eye = np.array([np.interp(t, ts, eyes[:, j]) for j in range(3)])
    target = np.array([np.interp(t, ts, targets[:, j]) for j in range(3)])
    return eye, target


def path_camera(keyframes, t: float, aspect: float, far: float = 5000.0) -> Camera:
    """The ``--camera-path`` camera at time ``t`` (s)."""
    eye, target = path_pose(keyframes, t)
    return _perspective_camera(eye, target, WORLD_UP, aspect, far)
