"""Textures for the rasterizer: mip chains and the arrays the kernels sample
(:mod:`tcoaster.kernels.texture`; docs/rendering.md, "Textures").

A :class:`Texture` is a power-of-two RGB image with its mip chain (each level the 2 x 2 box
average of the one above, down to 1 x 1), a filter and a wrap mode; a :class:`TextureSet`
packs textures into the ``texels`` / ``tex_info`` arrays, and a triangle names its texture by
index into the set (the third column of the rasterizer's ``uvs``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import OptionError

FILTERS = ("nearest", "bilinear", "trilinear", "bilinear_mipmap")
#: ``wrap`` values: repeat both axes, clamp v only (a skybox side), clamp both.
WRAPS = {"repeat": 0, "clamp_u": 1, "clamp_v": 2, "clamp": 3}


def mip_chain(image: np.ndarray) -> list[np.ndarray]:
    """``float32 [h, w, 3]`` levels of ``image`` (uint8 0..255 or floats 0..1, power-of-two
    sides): level 0 the image, each next level the mean of 2 x 2 texels (of 2 x 1 once one
    side is 1), down to 1 x 1."""
    a = np.asarray(image)
    level = a.astype(np.float32) * np.float32(1.0 / 255.0) if a.dtype == np.uint8 else \
        a.astype(np.float32)
    levels = [level]
    while level.shape[0] > 1 or level.shape[1] > 1:
        h, w = level.shape[:2]
        if h > 1:
            level = 0.5 * (level[0::2] + level[1::2])
        if w > 1:
            level = 0.5 * (level[:, 0::2] + level[:, 1::2])
        levels.append(np.ascontiguousarray(level, dtype=np.float32))
    return levels


def _power_of_two(n: int) -> bool:
    return n >= 1 and n & (n - 1) == 0


@dataclass(frozen=True, eq=False)
class Texture:
    """An RGB texture: ``levels`` (``float32 [h, w, 3]``, level 0 first), ``filter`` (one of
    :data:`FILTERS`) and ``wrap`` (a key of :data:`WRAPS`)."""

    name: str
    levels: tuple
    filter: str = "trilinear"
    wrap: str = "repeat"

    @classmethod
    def from_image(cls, name: str, image: np.ndarray, filter: str = "trilinear",
                   wrap: str = "repeat") -> "Texture":
        """A texture from an ``[h, w, 3]`` RGB image (uint8 or 0..1 floats) with power-of-two
        sides, its mip chain made by :func:`mip_chain`."""
        a = np.asarray(image)
        if a.ndim != 3 or a.shape[2] != 3:
            raise OptionError(f"texture {name}: expected an [h, w, 3] RGB image, found shape "
                              f"{a.shape}")
        if not (_power_of_two(a.shape[0]) and _power_of_two(a.shape[1])):
            raise OptionError(f"texture {name}: expected power-of-two sides, found "
                              f"{a.shape[1]}x{a.shape[0]}")
        return cls.from_levels(name, mip_chain(a), filter, wrap)

    @classmethod
    def from_levels(cls, name: str, levels, filter: str = "trilinear",
                    wrap: str = "repeat") -> "Texture":
        """A texture with the given mip ``levels`` (float 0..1 ``[h, w, 3]`` each, power-of-two
        sides; any contents, e.g. for tests whose levels differ in colour)."""
        from ..kernels.texture import MAX_LEVELS

        if filter not in FILTERS:
            raise OptionError(f"texture {name}: filter: expected one of {', '.join(FILTERS)}, "
                              f"found {filter!r}")
        if wrap not in WRAPS:
            raise OptionError(f"texture {name}: wrap: expected one of {', '.join(WRAPS)}, "
                              f"found {wrap!r}")
        lv = tuple(np.ascontiguousarray(np.asarray(x, dtype=np.float32)) for x in levels)
        if not lv or len(lv) > MAX_LEVELS or any(
                x.ndim != 3 or x.shape[2] != 3 or not _power_of_two(x.shape[0])
                or not _power_of_two(x.shape[1]) for x in lv):
            raise OptionError(f"texture {name}: expected 1..{MAX_LEVELS} [h, w, 3] levels "
                              "with power-of-two sides")
        return cls(name, lv, filter, wrap)

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of level 0."""
        return int(self.levels[0].shape[1]), int(self.levels[0].shape[0])


class TextureSet:
    """Textures packed for the kernels: ``texels`` ``int32 [T]`` (RGB bytes) and ``tex_info``
    ``int32 [n * TEX_STRIDE]`` (layout in :mod:`tcoaster.kernels.texture`); texture ``i`` of
    ``textures`` has index ``i``."""

    def __init__(self, textures) -> None:
        from ..kernels.texture import TEX_STRIDE

        self.textures = tuple(textures)
        info = np.zeros(max(len(self.textures), 1) * TEX_STRIDE, dtype=np.int32)
        chunks, off = [], 0
        for i, t in enumerate(self.textures):
            base = i * TEX_STRIDE
            info[base:base + 3] = (len(t.levels), FILTERS.index(t.filter), WRAPS[t.wrap])
            for k, lv in enumerate(t.levels):
                h, w = lv.shape[:2]
                info[base + 4 + 3 * k:base + 7 + 3 * k] = (off, w, h)
                chunks.append(lv.reshape(-1, 3))
                off += w * h
        rgb = np.concatenate(chunks) if chunks else np.zeros((1, 3), np.float32)
        b = np.clip(np.rint(rgb.astype(np.float64) * 255.0), 0, 255).astype(np.int32)
        #: One word per texel, ``r | g << 8 | b << 16`` (bytes of the 0..1 levels, rounded).
        self.texels = np.ascontiguousarray(b[:, 0] | b[:, 1] << 8 | b[:, 2] << 16)
        self.tex_info = info
        self._device = None

    def __len__(self) -> int:
        return len(self.textures)

    def index(self, name: str) -> int:
        """Index of the texture called ``name``."""
        for i, t in enumerate(self.textures):
            if t.name == name:
                return i
        raise KeyError(name)

    def device_arrays(self):
        """``(texels, tex_info)`` as Taichi ndarrays, made once (a GPU then keeps them; NumPy
        arguments would be copied at every launch)."""
        if self._device is None:
            from .. import runtime

            ti = runtime.taichi()
            tx = ti.ndarray(ti.i32, shape=(self.texels.size,))
            tx.from_numpy(self.texels)
            info = ti.ndarray(ti.i32, shape=(self.tex_info.shape[0],))
            info.from_numpy(self.tex_info)
            self._device = (tx, info)
        return self._device


def read_texture_image(path: str | Path, style_file: str, key: str) -> np.ndarray:
    """The RGB ``uint8 [h, w, 3]`` image of the PNG ``path`` named by ``key`` of the style
    ``style_file``; a missing, unreadable or non-power-of-two file is a
    :class:`tcoaster.styles.StyleError` naming both files and the key."""
    import cv2

    from ..styles import StyleError

    p = Path(path)
    if not p.is_file():
        raise StyleError(style_file, key, "an existing .png file", f"{p} (missing)")
    data = np.fromfile(str(p), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if img is None:
        raise StyleError(style_file, key, "a readable PNG image", f"{p} (corrupt or not an "
                         "image)")
    h, w = img.shape[:2]
    if not (_power_of_two(h) and _power_of_two(w)):
        raise StyleError(style_file, key, "a PNG with power-of-two sides", f"{p} ({w}x{h})")
    return np.ascontiguousarray(img[..., ::-1])
