"""The ride HUD (thesis Fig 6.3), drawn with OpenCV into an RGB frame.

Top left, on a darkened panel: speed (km/h), the maximum speed so far (km/h), vertical,
lateral and longitudinal g. Bottom left: a g-g diagram (lateral g to the right, longitudinal g
up, rings at 1 and 2 g, ±2.5 g across) with the current value as a red dot. Sizes scale with
the image height (designed at 720 rows). Values are the physics trace's first-car g-forces.
"""
from __future__ import annotations

import math

import numpy as np

#: g range of the g-g plot's radius.
GG_RANGE = 2.5


def hud_layout(width: int, height: int) -> dict[str, tuple[int, int, int, int]]:
    """Pixel boxes ``(x0, y0, x1, y1)`` of the text panel and the g-g plot."""
    s = height / 720.0
    panel = (int(10 * s), int(10 * s), int(10 * s + 300 * s), int(10 * s + 200 * s))
    r = int(70 * s)
    cx, cy = int(10 * s) + r + 2, height - int(10 * s) - r - 2
    gg = (cx - r - 2, cy - r - 2, cx + r + 3, cy + r + 3)
    return {"panel": panel, "gg": gg}


def _darken(image: np.ndarray, box) -> None:
    x0, y0, x1, y1 = box
    h, w = image.shape[:2]
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
    if x1 > x0 and y1 > y0:
        region = image[y0:y1, x0:x1]
        region[...] = (region.astype(np.uint16) * 2 // 5).astype(np.uint8)


def draw_hud(image: np.ndarray, speed_kmh: float, max_speed_kmh: float, g_vert: float,
             g_lat: float, g_long: float) -> np.ndarray:
    """Draw the HUD into ``image`` (``uint8 [H, W, 3]`` RGB, C-contiguous) in place and
    return it. NaN values show as ``--``."""
    import cv2

    h, w = image.shape[:2]
    s = h / 720.0
    lay = hud_layout(w, h)
    font = cv2.FONT_HERSHEY_SIMPLEX
    thick = max(1, int(round(2 * s)))
    white, grey, red = (255, 255, 255), (160, 160, 160), (255, 40, 40)

    def fmt(v, f):
        return "--" if not math.isfinite(v) else f.format(v)

    _darken(image, lay["panel"])
    x0, y0 = lay["panel"][0] + int(10 * s), lay["panel"][1]
    lines = [(fmt(speed_kmh, "{:5.1f} km/h"), 1.1), (fmt(max_speed_kmh, "max {:5.1f} km/h"), 0.7),
             (fmt(g_vert, "vert {:+5.2f} g"), 0.7), (fmt(g_lat, "lat  {:+5.2f} g"), 0.7),
             (fmt(g_long, "long {:+5.2f} g"), 0.7)]
    y = y0
    for text, scale in lines:
        y += int(34 * s * scale / 0.7) if scale > 1 else int(32 * s)
        cv2.putText(image, text, (x0, y), font, scale * s, white, thick, cv2.LINE_AA)

    gx0, gy0, gx1, gy1 = lay["gg"]
    _darken(image, lay["gg"])
    r = (gx1 - gx0 - 5) // 2
    cx, cy = gx0 + r + 2, gy0 + r + 2
    for ring in (1.0, 2.0):
        cv2.circle(image, (cx, cy), int(r * ring / GG_RANGE), grey, 1, cv2.LINE_AA)
    cv2.line(image, (cx - r, cy), (cx + r, cy), grey, 1)
    cv2.line(image, (cx, cy - r), (cx, cy + r), grey, 1)
    if math.isfinite(g_lat) and math.isfinite(g_long):
        dx = float(np.clip(g_lat / GG_RANGE, -1, 1)) * r
        dy = float(np.clip(g_long / GG_RANGE, -1, 1)) * r
        cv2.circle(image, (int(round(cx + dx)), int(round(cy - dy))), max(2, int(5 * s)), red,
                   -1, cv2.LINE_AA)
    return image
