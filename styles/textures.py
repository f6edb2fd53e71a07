"""The bundled world textures (``styles/textures/*.png``) and the script that makes them.

Run ``python -m tcoaster.styles.textures`` to regenerate the PNGs; they are procedural and
deterministic (fixed seeds, filtered noise from NumPy's PCG64 generator), so the files shipped
as package data are exactly what this module writes (``tests/test_texture.py`` checks it).

- ``grass``: 256 x 256, repeats in both directions; grass-green noise at three scales with
  gravel specks, and a two-texel gravel path along its left and top edges, so the repeated
  texture draws a grid of paths on the ground (one cell per ``world.ground_tile`` metres) —
  the motion cues of an on-ride video.
- ``gravel``: 256 x 256, repeats; grey-brown gravel noise.
- ``sky``: 1024 x 256, the skybox's four sides side by side (repeats horizontally): row 0 is
  the top edge (the style's zenith colour), the last row the horizon, with clouds between.
- ``sky_top``: 256 x 256, the skybox's ceiling: the zenith colour with faint clouds fading
  out towards its edges.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

#: Bundled texture names -> (width, height, seed).
BUNDLED = {"grass": (256, 256, 11), "gravel": (256, 256, 12), "sky": (1024, 256, 13),
           "sky_top": (256, 256, 14)}
#: Colours of the generated sky (the default style's ``sky_top`` / ``sky_horizon``).
SKY_TOP = (0.3, 0.5, 0.85)
SKY_HORIZON = (0.82, 0.88, 0.95)


def texture_dir() -> Path:
    """The folder of the bundled textures."""
    return Path(__file__).resolve().parent / "textures"


def bundled_texture(name: str) -> Path | None:
    """Path of the bundled texture ``name`` (None when there is no such texture)."""
    if name not in BUNDLED:
        return None
    return texture_dir() / f"{name}.png"


def _noise(rng: np.random.Generator, h: int, w: int, scale: float) -> np.ndarray:
    """Periodic noise ``[h, w]`` in 0..1: white noise low-passed by a Gaussian of
    ``scale`` texels in the frequency domain (periodic, so the texture tiles)."""
    white = rng.standard_normal((h, w))
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.fftfreq(w)[None, :]
    filt = np.exp(-2.0 * (np.pi * scale) ** 2 * (fx * fx + fy * fy))
    n = np.real(np.fft.ifft2(np.fft.fft2(white) * filt))
    n -= n.min()
    return n / max(float(n.max()), 1e-12)


def _to_u8(rgb: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)


def make_grass(w: int, h: int, seed: int) -> np.ndarray:
    """The ``grass`` texture, ``uint8 [h, w, 3]`` RGB."""
    rng = np.random.default_rng(seed)
    n = 0.5 * _noise(rng, h, w, 12.0) + 0.3 * _noise(rng, h, w, 4.0) \
        + 0.2 * _noise(rng, h, w, 1.0)
    dark, light = np.array([0.17, 0.33, 0.12]), np.array([0.36, 0.55, 0.22])
    rgb = dark + (light - dark) * n[..., None]
    specks = rng.random((h, w)) < 0.01
    gravel = np.array([0.55, 0.5, 0.42])
    rgb[specks] = gravel * (0.8 + 0.4 * rng.random((int(specks.sum()), 1)))
    path = gravel * (0.85 + 0.3 * _noise(rng, h, w, 1.0))[..., None]
    edge = np.zeros((h, w), bool)
    edge[:, :2] = True
    edge[:2, :] = True
    rgb[edge] = path[edge]
    return _to_u8(rgb)


def make_gravel(w: int, h: int, seed: int) -> np.ndarray:
    """The ``gravel`` texture, ``uint8 [h, w, 3]`` RGB."""
    rng = np.random.default_rng(seed)
    n = 0.4 * _noise(rng, h, w, 6.0) + 0.6 * _noise(rng, h, w, 0.7)
    dark, light = np.array([0.33, 0.3, 0.26]), np.array([0.68, 0.64, 0.56])
    return _to_u8(dark + (light - dark) * n[..., None])


def _clouds(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """Cloud cover 0..1 (periodic noise, thresholded softly)."""
    n = 0.6 * _noise(rng, h, w, 24.0) + 0.4 * _noise(rng, h, w, 6.0)
    return np.clip((n - 0.5) / 0.25, 0.0, 1.0) ** 1.5


def make_sky(w: int, h: int, seed: int) -> np.ndarray:
    """The ``sky`` texture (the four sides), ``uint8 [h, w, 3]`` RGB."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, h)[:, None, None]          # 0 at the top edge, 1 the horizon
    top, hor = np.array(SKY_TOP), np.array(SKY_HORIZON)
    base = top + (hor - top) * t ** 0.6
    cover = _clouds(rng, h, w)[..., None] * (np.sin(np.pi * t) ** 2) * 0.85
    cloud = np.array([0.97, 0.97, 0.98]) - 0.12 * _noise(rng, h, w, 3.0)[..., None]
    rgb = base * (1.0 - cover) + cloud * cover
    return _to_u8(np.broadcast_to(rgb, (h, w, 3)))


def make_sky_top(w: int, h: int, seed: int) -> np.ndarray:
    """The ``sky_top`` texture (the ceiling), ``uint8 [h, w, 3]`` RGB."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    r = np.maximum(np.abs(x + 0.5 - w / 2) / (w / 2), np.abs(y + 0.5 - h / 2) / (h / 2))
    fade = np.clip((0.8 - r) / 0.5, 0.0, 1.0)[..., None]
    cover = _clouds(rng, h, w)[..., None] * fade * 0.6
    top = np.array(SKY_TOP)
    rgb = top * (1.0 - cover) + np.array([0.95, 0.95, 0.97]) * cover
    return _to_u8(rgb)


MAKERS = {"grass": make_grass, "gravel": make_gravel, "sky": make_sky, "sky_top": make_sky_top}


def make_texture(name: str) -> np.ndarray:
    """The bundled texture ``name`` as generated, ``uint8 [h, w, 3]`` RGB."""
    w, h, seed = BUNDLED[name]
    return MAKERS[name](w, h, seed)


def write_textures(folder: str | os.PathLike | None = None) -> list[Path]:
    """Generate every bundled texture into ``folder`` (default: :func:`texture_dir`) as PNG
    files (written atomically); returns their paths."""
    import cv2

    from ..atomic import atomic_write_bytes

    out = Path(folder) if folder is not None else texture_dir()
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in BUNDLED:
        ok, buf = cv2.imencode(".png", np.ascontiguousarray(make_texture(name)[..., ::-1]),
                               [cv2.IMWRITE_PNG_COMPRESSION, 9])
        if not ok:
            raise RuntimeError(f"could not encode {name}.png")
        path = out / f"{name}.png"
        atomic_write_bytes(path, buf.tobytes())
        paths.append(path)
    return paths


if __name__ == "__main__":
    for p in write_textures():
        print(p)
