"""Shape generators and the car-model reader of the style loader (local style coordinates:
x to the rider's left, y up, z forward, metres)."""
from __future__ import annotations

import math
import os

import numpy as np


def circle_profile(center, radius: float, edges: int, flat: bool) -> tuple[np.ndarray, np.ndarray]:
    """Counter-clockwise ``edges``-gon of circumradius ``radius``: smooth (N points with radial
    normals) or ``flat`` (doubled vertices with face normals, 2N points)."""
    a = 2.0 * math.pi * np.arange(edges) / edges
    c = np.asarray(center, dtype=np.float64)
    ring = np.stack([np.cos(a), np.sin(a)], axis=1)
    if not flat:
        return c + radius * ring, ring.copy()
    mid = a + math.pi / edges
    face = np.stack([np.cos(mid), np.sin(mid)], axis=1)
    pts = np.repeat(c + radius * ring, 2, axis=0)
    # point 2i ends face i-1, point 2i+1 starts face i
    nrm = np.empty_like(pts)
    nrm[0::2] = np.roll(face, 1, axis=0)
    nrm[1::2] = face
    return np.roll(pts, -1, axis=0), np.roll(nrm, -1, axis=0)


def beam_mesh(start, end, width: float, height: float) -> tuple[np.ndarray, ...]:
    """A 4-sided beam (no end caps: 16 vertices, 8 triangles, flat faces) from ``start`` to
    ``end`` with a ``width`` x ``height`` rectangular section."""
    a = np.asarray(start, dtype=np.float64)
    b = np.asarray(end, dtype=np.float64)
    axis = (b - a) / np.linalg.norm(b - a)
    ref = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(ref, axis)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    corners = [0.5 * (sx * width * e1 + sy * height * e2)
               for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]  # counter-clockwise about axis
    verts, norms, tris = [], [], []
    for k in range(4):
        c0, c1 = corners[k], corners[(k + 1) % 4]
        n = c0 + c1
        n /= np.linalg.norm(n)
        base = len(verts)
        verts += [a + c0, a + c1, b + c1, b + c0]
        norms += [n] * 4
        tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(verts), np.array(norms), np.array(tris, dtype=np.int32)


def box_mesh(lo, hi) -> tuple[np.ndarray, ...]:
    """An axis-aligned box (24 vertices, 12 triangles, flat faces, outward winding)."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    verts, norms, tris = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u, v = (axis + 1) % 3, (axis + 2) % 3
            if sign < 0:
                u, v = v, u
            quad = []
            for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = np.where(sign > 0, hi, lo).astype(np.float64).copy()
                p[u] = hi[u] if du else lo[u]
                p[v] = hi[v] if dv else lo[v]
                quad.append(p)
            n = np.zeros(3)
            n[axis] = sign
            base = len(verts)
            verts += quad
            norms += [n] * 4
            tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(verts), np.array(norms), np.array(tris, dtype=np.int32)


def read_obj_mesh(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, normals and triangles of a Wavefront OBJ (``v``, ``vn``, ``f``; polygons are
    fan-triangulated; faces without normals get flat face normals). Raises ``ValueError``."""
    pos, nrm, out_v, out_n, tris = [], [], [], [], []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line_no, line in enumerate(fh, 1):
            parts = line.split()
            if not parts or parts[0].startswith("#"):
                continue
            try:
                if parts[0] == "v":
                    pos.append([float(x) for x in parts[1:4]])
                elif parts[0] == "vn":
                    nrm.append([float(x) for x in parts[1:4]])
                elif parts[0] == "f":
                    corners = []
                    for c in parts[1:]:
                        f = c.split("/")
                        vi = int(f[0])
                        vi = vi - 1 if vi > 0 else len(pos) + vi
                        ni = None
                        if len(f) >= 3 and f[2]:
                            ni = int(f[2])
                            ni = ni - 1 if ni > 0 else len(nrm) + ni
                        corners.append((pos[vi], nrm[ni] if ni is not None else None))
                    if len(corners) < 3:
                        raise ValueError("a face needs 3 corners")
                    p = np.array([c[0] for c in corners], dtype=np.float64)
                    face_n = np.cross(p[1] - p[0], p[2] - p[0])
                    ln = np.linalg.norm(face_n)
                    face_n = face_n / ln if ln > 0 else np.array([0.0, 1.0, 0.0])
                    base = len(out_v)
                    for point, normal in corners:
                        out_v.append(point)
                        out_n.append(normal if normal is not None else face_n)
                    for k in range(1, len(corners) - 1):
                        tris.append((base, base + k, base + k + 1))
            except (ValueError, IndexError) as err:
                raise ValueError(f"line {line_no}: {err}") from None
    if not tris:
        raise ValueError("no faces")
    v = np.array(out_v, dtype=np.float64).reshape(-1, 3)
    n = np.array(out_n, dtype=np.float64).reshape(-1, 3)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return v, n, np.array(tris, dtype=np.int32)


def transform_car(vertices, normals, translate, scale: float, rotate_y_deg: float):
    """Thesis 5.6.1: translate, then scale, then rotate about Y (in this order)."""
    a = math.radians(rotate_y_deg)
    c, s = math.cos(a), math.sin(a)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    v = (scale * (np.asarray(vertices) + np.asarray(translate))) @ rot.T
    return v, np.asarray(normals) @ rot.T


