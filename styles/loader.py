"""Coaster styles: ``styles/*.toml`` loaded into validated, frozen dataclasses (``docs/styles.md``).

A style describes how a track is drawn (thesis 5.5): rail profiles extruded along the spline,
sleeper meshes repeated at fixed arc-length spacing, support pillars, LOD levels, colours and
a default car. Every rule is checked on load; a broken file raises :class:`StyleError` whose
message reads ``FILE: FIELD: expected X, found Y``.

Local (style) coordinates, shared by profiles, sleepers and cars: ``x`` to the rider's left
(the frame's binormal), ``y`` up (the up vector), ``z`` forward (the tangent), metres. This is
right-handed and glTF's convention for a model's front (+Z), up (+Y) and left (+X).
"""
from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OptionError, TcoasterError
from .shapes import beam_mesh, box_mesh, circle_profile, read_obj_mesh, transform_car

TRAIN_SIDES = ("above", "below")
COLOR_PARTS = ("rail", "sleeper", "support", "ground", "car", "sky_top", "sky_horizon")
DEFAULT_COLORS = {"rail": (0.75, 0.1, 0.1), "sleeper": (0.55, 0.55, 0.55),
                  "support": (0.6, 0.6, 0.6), "ground": (0.25, 0.45, 0.2),
                  "car": (0.9, 0.8, 0.1), "sky_top": (0.3, 0.5, 0.85),
                  "sky_horizon": (0.8, 0.88, 0.95)}
#: Length (m) of the default box car when a style gives no car.
DEFAULT_CAR_BOX = ((-0.6, 0.25, -2.5), (0.6, 1.35, 0.0))


class StyleError(TcoasterError):
    """A malformed style file: ``FILE: FIELD: expected EXPECTED, found FOUND``."""

    def __init__(self, file: str, field_name: str, expected: str, found: str) -> None:
        self.file = str(file)
        self.field = field_name
        self.expected = expected
        self.found = found
        super().__init__(f"{self.file}: {field_name}: expected {expected}, found {found}")


# -- dataclasses -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RailProfile:
    """A 2D rail profile extruded along the spline (thesis 5.5.2).

    ``points[N, 2]`` and unit ``normals[N, 2]`` in the (x = left, y = up) plane, metres.
    Consecutive points form the profile's edges (plus last -> first when ``closed``); two
    consecutive equal points are a doubled vertex (flat faces, thesis Fig 5.7) and form no edge.
    A closed profile runs counter-clockwise in the (x, y) plane (positive signed area), so its
    extruded faces point outwards. ``circle`` keeps the generator (center, radius, flat) so that
    a LOD level can ask for another edge count.
    """

    name: str
    points: np.ndarray
    normals: np.ndarray
    closed: bool
    color: tuple[float, float, float] | None = None
    circle: tuple[tuple[float, float], float, bool] | None = None

    @property
    def edges(self) -> np.ndarray:
        """``[E, 2]`` int32 point-index pairs of the non-degenerate edges, in order."""
        n = len(self.points)
        pairs = [(i, i + 1) for i in range(n - 1)]
        if self.closed and n > 2:
            pairs.append((n - 1, 0))
        keep = [p for p in pairs if np.linalg.norm(self.points[p[0]] - self.points[p[1]]) > 1e-12]
        return np.array(keep, dtype=np.int32).reshape(-1, 2)

    @property
    def edge_count(self) -> int:
        """Number of edges (each extruded segline adds 2 triangles per edge)."""
        return int(self.edges.shape[0])

    def with_edges(self, n: int) -> "RailProfile":
        """The same circle rail with ``n`` edges (circle rails only)."""
        if self.circle is None:
            raise ValueError(f"rail {self.name!r} is not a circle")
        center, radius, flat = self.circle
        pts, nrm = circle_profile(center, radius, n, flat)
        return RailProfile(self.name, pts, nrm, True, self.color, self.circle)


@dataclass(frozen=True, eq=False)
class SleeperMesh:
    """A sleeper's 3D mesh in local coordinates (thesis 5.5.3): ``vertices[V, 3]`` (m),
    unit ``normals[V, 3]``, ``triangles[T, 3]`` int32 (counter-clockwise seen from outside)."""

    name: str
    vertices: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    color: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class SleeperPlacement:
    """Sleepers of mesh ``mesh`` at ``s = offset + i * spacing`` (m) along the whole spline."""

    mesh: str
    spacing: float
    offset: float


@dataclass(frozen=True)
class LodLevel:
    """One level of detail (thesis 5.5.7, Table 5.1).

    ``seglines`` per segment (divides the level above's); ``rail_edges`` maps circle-rail
    names to this level's edge count; ``rail_profiles`` maps rail names to the profile drawn
    instead at this level; ``sleepers`` the placements drawn; ``support_edges`` the pillar's
    edge count.
    """

    seglines: int
    rail_edges: dict[str, int]
    rail_profiles: dict[str, str]
    sleepers: tuple[SleeperPlacement, ...]
    support_edges: int


@dataclass(frozen=True)
class DrawGeometry:
    """What a segment with ``draw = NAME`` shows: rails, sleeper meshes, supports or not."""

    name: str
    rails: tuple[str, ...]
    sleepers: tuple[str, ...]
    supports: bool


@dataclass(frozen=True)
class SupportStyle:
    """Support pillars (thesis 5.5.4): cylinder ``radius`` (m); ``extra_height`` (m, any sign)
    added to the pillar's top above the track's centreline (thesis Fig 5.14's ``-h``)."""

    radius: float
    extra_height: float


@dataclass(frozen=True, eq=False)
class CarModel:
    """A car mesh in local coordinates after translate, scale and rotate-Y (thesis 5.6.1).

    ``length`` is ``max z - min z`` of the transformed vertices; ``front`` is ``max z``.
    """

    vertices: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    color: tuple[float, float, float]
    source: str

    @property
    def length(self) -> float:
        """Car length (m) along z, measured from the transformed vertices."""
        return float(self.vertices[:, 2].max() - self.vertices[:, 2].min())

    @property
    def front(self) -> float:
        """Largest z (m): the car's front edge."""
        return float(self.vertices[:, 2].max())


#: Texture filters of ``[world] filter`` (:mod:`tcoaster.kernels.texture`).
WORLD_FILTERS = ("nearest", "bilinear", "trilinear", "bilinear_mipmap")
#: The world's texture keys (``[world]``) and their default bundled textures.
WORLD_TEXTURES = {"ground_texture": "grass", "sky_texture": "sky", "sky_top_texture": "sky_top"}


@dataclass(frozen=True)
class WorldStyle:
    """The textured world of ``[world]`` (docs/styles.md): texture files (None: ``"none"``,
    the flat ground colour or the sky gradient), the ground texture's repeat length
    ``ground_tile`` (m), the skybox's ``sky_margin`` (m above the track's top) and the
    texture ``filter``; ``file`` is the style file that named them (for error messages)."""

    ground_texture: str | None = None
    sky_texture: str | None = None
    sky_top_texture: str | None = None
    ground_tile: float = 10.0
    sky_margin: float = 30.0
    filter: str = "trilinear"
    file: str = ""


def _world(ck: "_Checker", d: Any, base_dir: Path) -> WorldStyle:
    from .textures import BUNDLED, bundled_texture

    keys = set(WORLD_TEXTURES) | {"ground_tile", "sky_margin", "filter"}
    ck.keys(d, "world", keys)
    paths = {}
    for key, default in WORLD_TEXTURES.items():
        v = d.get(key, default)
        name = f"world.{key}"
        if not isinstance(v, str) or not v:
            raise ck.fail(name, "a bundled texture name, a .png file or 'none'", v)
        if v == "none":
            paths[key] = None
            continue
        bundled = bundled_texture(v)
        if bundled is not None:
            paths[key] = str(bundled)
            continue
        p = Path(v) if Path(v).is_absolute() else base_dir / v
        if not v.lower().endswith(".png") or not p.is_file():
            raise ck.fail(name, f"a bundled texture ({', '.join(BUNDLED)}), an existing .png "
                          "file or 'none'", repr(v))
        paths[key] = str(p)
    flt = d.get("filter", "trilinear")
    if flt not in WORLD_FILTERS:
        raise ck.fail("world.filter", "one of " + ", ".join(WORLD_FILTERS), repr(flt))
    return WorldStyle(paths["ground_texture"], paths["sky_texture"], paths["sky_top_texture"],
                      ck.number(d.get("ground_tile", 10.0), "world.ground_tile", positive=True),
                      ck.number(d.get("sky_margin", 30.0), "world.sky_margin",
                                non_negative=True), flt, ck.file)


@dataclass(frozen=True, eq=False)
class Style:
    """A validated coaster style. See ``docs/styles.md`` for the file format."""

    name: str
    path: str
    description: str
    backface_culling: bool
    lod_distance: float
    train_side: str
    colors: dict[str, tuple[float, float, float]]
    rails: dict[str, RailProfile]
    sleepers: dict[str, SleeperMesh]
    geometries: dict[str, DrawGeometry]
    lod: tuple[LodLevel, ...]
    support: SupportStyle
    car: CarModel
    world: WorldStyle = WorldStyle()

    @property
    def n_levels(self) -> int:
        """Number of LOD levels."""
        return len(self.lod)

    def rail_profile(self, level: int, rail: str) -> RailProfile:
        """The profile drawn for ``rail`` at LOD ``level`` (substitutes and edge counts applied)."""
        lv = self.lod[level]
        prof = self.rails[lv.rail_profiles.get(rail, rail)]
        if rail in lv.rail_edges:
            prof = prof.with_edges(lv.rail_edges[rail])
        return prof

    def geometry(self, name: str) -> DrawGeometry | None:
        """The draw geometry ``name``: ``None`` for ``none`` (draws nothing); a name the style
        does not define falls back to ``track``."""
        if name == "none":
            return None
        return self.geometries.get(name, self.geometries["track"])

    def level_thresholds(self) -> np.ndarray:
        """Distances (m) where levels 1..L-1 start: the last at ``lod_distance``, the others
        sharing ``[0, lod_distance)`` evenly (thesis 5.5.7)."""
        n = self.n_levels
        if n == 1:
            return np.zeros(0)
        return self.lod_distance * np.arange(1, n, dtype=np.float64) / (n - 1)


# -- validation ------------------------------------------------------------------------------
class _Checker:
    def __init__(self, file: str) -> None:
        self.file = file

    def fail(self, name: str, expected: str, found: Any) -> StyleError:
        return StyleError(self.file, name, expected, found if isinstance(found, str)
                          else _show(found))

    def keys(self, d: Any, name: str, allowed: set[str], required: set[str] = frozenset()):
        if not isinstance(d, dict):
            raise self.fail(name or "file", "a table", d)
        for k in d:
            if k not in allowed:
                raise self.fail(f"{name}.{k}" if name else k,
                                "one of the keys " + ", ".join(sorted(allowed)), "unknown key")
        for k in sorted(required):
            if k not in d:
                raise self.fail(f"{name}.{k}" if name else k, "a value", "nothing")
        return d

    def number(self, v: Any, name: str, *, positive=False, non_negative=False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.fail(name, "a finite number", v)
        if positive and not v > 0:
            raise self.fail(name, "a number > 0", v)
        if non_negative and v < 0:
            raise self.fail(name, "a number >= 0", v)
        return float(v)

    def integer(self, v: Any, name: str, minimum: int) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(name, "an integer", v)
        if v < minimum:
            raise self.fail(name, f"an integer >= {minimum}", v)
        return int(v)

    def string(self, v: Any, name: str) -> str:
        if not isinstance(v, str) or not v or any(c.isspace() for c in v):
            raise self.fail(name, "a one-word name", v)
        return v

    def boolean(self, v: Any, name: str) -> bool:
        if not isinstance(v, bool):
            raise self.fail(name, "true or false", v)
        return v

    def vector(self, v: Any, name: str, n: int) -> np.ndarray:
        if not isinstance(v, list) or len(v) != n:
            raise self.fail(name, f"a list of {n} numbers", v)
        return np.array([self.number(x, f"{name}[{i}]") for i, x in enumerate(v)])

    def rows(self, v: Any, name: str, n: int, min_rows: int = 1) -> np.ndarray:
        if not isinstance(v, list) or len(v) < min_rows:
            raise self.fail(name, f"a list of at least {min_rows} [{n} numbers] rows", v)
        return np.array([self.vector(r, f"{name}[{i}]", n) for i, r in enumerate(v)])

    def unit_rows(self, v: Any, name: str, n: int) -> np.ndarray:
        a = self.rows(v, name, n)
        ln = np.linalg.norm(a, axis=1)
        bad = np.flatnonzero(ln < 1e-12)
        if bad.size:
            raise self.fail(f"{name}[{bad[0]}]", "a non-zero normal", v[bad[0]])
        return a / ln[:, None]

    def color(self, v: Any, name: str) -> tuple[float, float, float]:
        c = self.vector(v, name, 3)
        if np.any(c < 0) or np.any(c > 1):
            raise self.fail(name, "an RGB colour with components in [0, 1]", v)
        return tuple(float(x) for x in c)

    def names(self, v: Any, name: str, known: dict) -> tuple[str, ...]:
        if not isinstance(v, list):
            raise self.fail(name, "a list of names", v)
        for i, x in enumerate(v):
            self.string(x, f"{name}[{i}]")
            if x not in known:
                raise self.fail(f"{name}[{i}]", "one of " + (", ".join(known) or "(none)"),
                                repr(x))
        return tuple(v)


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _rail(ck: _Checker, d: Any, i: int) -> RailProfile:
    name = f"rails[{i}]"
    ck.keys(d, name, {"name", "circle", "points", "normals", "closed", "color"}, {"name"})
    rname = ck.string(d["name"], f"{name}.name")
    color = ck.color(d["color"], f"{name}.color") if "color" in d else None
    if "circle" in d:
        if "points" in d or "normals" in d or "closed" in d:
            raise ck.fail(f"{name}.circle", "either circle or points/normals", "both")
        c = ck.keys(d["circle"], f"{name}.circle", {"center", "radius", "edges", "flat"},
                    {"radius", "edges"})
        center = ck.vector(c.get("center", [0.0, 0.0]), f"{name}.circle.center", 2)
        radius = ck.number(c["radius"], f"{name}.circle.radius", positive=True)
        edges = ck.integer(c["edges"], f"{name}.circle.edges", 3)
        flat = ck.boolean(c.get("flat", False), f"{name}.circle.flat")
        pts, nrm = circle_profile(center, radius, edges, flat)
        return RailProfile(rname, pts, nrm, True, color, ((float(center[0]), float(center[1])),
                                                          radius, flat))
    for key in ("points", "normals"):
        if key not in d:
            raise ck.fail(f"{name}.{key}", "a value (or a circle)", "nothing")
    pts = ck.rows(d["points"], f"{name}.points", 2, min_rows=2)
    nrm = ck.unit_rows(d["normals"], f"{name}.normals", 2)
    if len(nrm) != len(pts):
        raise ck.fail(f"{name}.normals", f"{len(pts)} normals (one per point)", str(len(nrm)))
    closed = ck.boolean(d.get("closed", True), f"{name}.closed")
    prof = RailProfile(rname, pts, nrm, closed, color)
    if prof.edge_count == 0:
        raise ck.fail(f"{name}.points", "at least one edge (two different points)", "none")
    if closed:
        x, y = pts[:, 0], pts[:, 1]
        area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
        if area <= 0:
            raise ck.fail(f"{name}.points", "a counter-clockwise closed profile "
                          "(positive area in the x-left, y-up plane)", f"area {area:.6g} m^2")
    return prof


def _sleeper(ck: _Checker, d: Any, i: int) -> SleeperMesh:
    name = f"sleepers[{i}]"
    ck.keys(d, name, {"name", "beam", "vertices", "normals", "triangles", "color"}, {"name"})
    sname = ck.string(d["name"], f"{name}.name")
    color = ck.color(d["color"], f"{name}.color") if "color" in d else None
    if "beam" in d:
        if any(k in d for k in ("vertices", "normals", "triangles")):
            raise ck.fail(f"{name}.beam", "either beam or vertices/normals/triangles", "both")
        b = ck.keys(d["beam"], f"{name}.beam", {"from", "to", "width", "height"},
                    {"from", "to", "width", "height"})
        a = ck.vector(b["from"], f"{name}.beam.from", 3)
        e = ck.vector(b["to"], f"{name}.beam.to", 3)
        if np.linalg.norm(e - a) < 1e-9:
            raise ck.fail(f"{name}.beam.to", "a point other than beam.from", b["to"])
        w = ck.number(b["width"], f"{name}.beam.width", positive=True)
        h = ck.number(b["height"], f"{name}.beam.height", positive=True)
        v, n, t = beam_mesh(a, e, w, h)
        return SleeperMesh(sname, v, n, t, color)
    for key in ("vertices", "normals", "triangles"):
        if key not in d:
            raise ck.fail(f"{name}.{key}", "a value (or a beam)", "nothing")
    v = ck.rows(d["vertices"], f"{name}.vertices", 3)
    n = ck.unit_rows(d["normals"], f"{name}.normals", 3)
    if len(n) != len(v):
        raise ck.fail(f"{name}.normals", f"{len(v)} normals (one per vertex)", str(len(n)))
    tri_list = d["triangles"]
    if not isinstance(tri_list, list) or not tri_list:
        raise ck.fail(f"{name}.triangles", "a list of [i, j, k] index triples", tri_list)
    tris = []
    for k, tri in enumerate(tri_list):
        if not isinstance(tri, list) or len(tri) != 3:
            raise ck.fail(f"{name}.triangles[{k}]", "3 vertex indices", tri)
        for c, idx in enumerate(tri):
            if isinstance(idx, bool) or not isinstance(idx, int) or not 0 <= idx < len(v):
                raise ck.fail(f"{name}.triangles[{k}][{c}]",
                              f"a vertex index in 0..{len(v) - 1}", idx)
        tris.append(tri)
    return SleeperMesh(sname, v, n, np.array(tris, dtype=np.int32), color)


def _level(ck: _Checker, d: Any, i: int, rails: dict, sleepers: dict) -> LodLevel:
    name = f"lod[{i}]"
    ck.keys(d, name, {"seglines", "rail_edges", "rail_profiles", "sleepers", "support_edges"},
            {"seglines"})
    seglines = ck.integer(d["seglines"], f"{name}.seglines", 1)
    edges: dict[str, int] = {}
    for r, n in ck.keys(d.get("rail_edges", {}), f"{name}.rail_edges", set(rails)).items():
        if rails[r].circle is None:
            raise ck.fail(f"{name}.rail_edges.{r}", "a circle rail (others use rail_profiles)",
                          "a points rail")
        edges[r] = ck.integer(n, f"{name}.rail_edges.{r}", 3)
    subs: dict[str, str] = {}
    for r, other in ck.keys(d.get("rail_profiles", {}), f"{name}.rail_profiles",
                            set(rails)).items():
        ck.string(other, f"{name}.rail_profiles.{r}")
        if other not in rails:
            raise ck.fail(f"{name}.rail_profiles.{r}", "one of " + ", ".join(rails), repr(other))
        subs[r] = other
    placements = []
    sl = d.get("sleepers", [])
    if not isinstance(sl, list):
        raise ck.fail(f"{name}.sleepers", "a list of {mesh, spacing} tables", sl)
    for k, p in enumerate(sl):
        pn = f"{name}.sleepers[{k}]"
        ck.keys(p, pn, {"mesh", "spacing", "offset"}, {"mesh", "spacing"})
        mesh = ck.string(p["mesh"], f"{pn}.mesh")
        if mesh not in sleepers:
            raise ck.fail(f"{pn}.mesh", "one of " + (", ".join(sleepers) or "(no sleepers)"),
                          repr(mesh))
        spacing = ck.number(p["spacing"], f"{pn}.spacing", positive=True)
        offset = ck.number(p.get("offset", 0.5 * spacing), f"{pn}.offset", non_negative=True)
        placements.append(SleeperPlacement(mesh, spacing, offset))
    support_edges = ck.integer(d.get("support_edges", 12), f"{name}.support_edges", 3)
    return LodLevel(seglines, edges, subs, tuple(placements), support_edges)


def _car(ck: _Checker, d: Any, base_dir: Path, color) -> CarModel:
    ck.keys(d, "car", {"box", "obj", "translate", "scale", "rotate_y_deg", "color"})
    if "box" in d and "obj" in d:
        raise ck.fail("car.obj", "either car.box or car.obj", "both")
    color = ck.color(d["color"], "car.color") if "color" in d else color
    if "obj" in d:
        rel = d["obj"]
        if not isinstance(rel, str) or not rel:
            raise ck.fail("car.obj", "a path to an OBJ file", rel)
        path = Path(rel) if Path(rel).is_absolute() else base_dir / rel
        try:
            v, n, t = read_obj_mesh(path)
        except OSError as err:
            raise ck.fail("car.obj", "a readable OBJ file", f"{path} ({err.strerror})") from None
        except ValueError as err:
            raise ck.fail("car.obj", "a valid OBJ file", f"{path}: {err}") from None
        source = str(path)
    else:
        box = ck.keys(d.get("box", {"min": list(DEFAULT_CAR_BOX[0]),
                                    "max": list(DEFAULT_CAR_BOX[1])}),
                      "car.box", {"min", "max"}, {"min", "max"})
        lo = ck.vector(box["min"], "car.box.min", 3)
        hi = ck.vector(box["max"], "car.box.max", 3)
        if np.any(hi <= lo):
            raise ck.fail("car.box.max", "every component > car.box.min", box["max"])
        v, n, t = box_mesh(lo, hi)
        source = "box"
    translate = ck.vector(d.get("translate", [0.0, 0.0, 0.0]), "car.translate", 3)
    scale = ck.number(d.get("scale", 1.0), "car.scale", positive=True)
    rot = ck.number(d.get("rotate_y_deg", 0.0), "car.rotate_y_deg")
    v, n = transform_car(v, n, translate, scale, rot)
    if float(v[:, 2].max() - v[:, 2].min()) <= 0:
        raise ck.fail("car", "a car with a length along z", "length 0")
    return CarModel(v, n, t, color, source)


def parse_style(data: dict, file: str, base_dir: Path | None = None) -> Style:
    """Validate a decoded style table (``tomllib`` output) from ``file``; see :func:`load_style`."""
    ck = _Checker(file)
    top = {"name", "description", "backface_culling", "lod_distance", "train_side", "colors",
           "rails", "sleepers", "geometry", "lod", "support", "car", "world"}
    ck.keys(data, "", top, {"rails", "lod", "geometry"})
    name = ck.string(data.get("name", Path(file).stem), "name")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise ck.fail("description", "a string", desc)
    culling = ck.boolean(data.get("backface_culling", True), "backface_culling")
    lod_distance = ck.number(data.get("lod_distance", 200.0), "lod_distance", positive=True)
    side = data.get("train_side", "above")
    if side not in TRAIN_SIDES:
        raise ck.fail("train_side", "one of " + ", ".join(TRAIN_SIDES), side)
    colors = dict(DEFAULT_COLORS)
    for k, v in ck.keys(data.get("colors", {}), "colors", set(COLOR_PARTS)).items():
        colors[k] = ck.color(v, f"colors.{k}")

    rails: dict[str, RailProfile] = {}
    if not isinstance(data["rails"], list) or not data["rails"]:
        raise ck.fail("rails", "a non-empty array of [[rails]] tables", data["rails"])
    for i, r in enumerate(data["rails"]):
        prof = _rail(ck, r, i)
        if prof.name in rails:
            raise ck.fail(f"rails[{i}].name", "a name not used by another rail", repr(prof.name))
        rails[prof.name] = prof
    sleepers: dict[str, SleeperMesh] = {}
    sl = data.get("sleepers", [])
    if not isinstance(sl, list):
        raise ck.fail("sleepers", "an array of [[sleepers]] tables", sl)
    for i, s in enumerate(sl):
        mesh = _sleeper(ck, s, i)
        if mesh.name in sleepers:
            raise ck.fail(f"sleepers[{i}].name", "a name not used by another sleeper",
                          repr(mesh.name))
        sleepers[mesh.name] = mesh

    geometries: dict[str, DrawGeometry] = {}
    geo = ck.keys(data["geometry"], "geometry", set(data["geometry"])
                  if isinstance(data["geometry"], dict) else set())
    if "track" not in geo:
        raise ck.fail("geometry.track", "a [geometry.track] table (every style draws 'track')",
                      "nothing")
    for gname, g in geo.items():
        gn = f"geometry.{gname}"
        if gname == "none":
            raise ck.fail(gn, "a geometry name other than 'none' (it draws nothing)", "'none'")
        ck.keys(g, gn, {"rails", "sleepers", "supports"}, {"rails"})
        geometries[gname] = DrawGeometry(
            gname, ck.names(g["rails"], f"{gn}.rails", rails),
            ck.names(g.get("sleepers", list(sleepers)), f"{gn}.sleepers", sleepers),
            ck.boolean(g.get("supports", True), f"{gn}.supports"))

    levels_raw = data["lod"]
    if not isinstance(levels_raw, list) or not levels_raw:
        raise ck.fail("lod", "a non-empty array of [[lod]] tables (level 0 first)", levels_raw)
    levels = tuple(_level(ck, d, i, rails, sleepers) for i, d in enumerate(levels_raw))
    for i in range(1, len(levels)):
        above, here = levels[i - 1].seglines, levels[i].seglines
        if above % here:
            raise ck.fail(f"lod[{i}].seglines", f"a divisor of lod[{i - 1}].seglines ({above})",
                          str(here))

    sup = ck.keys(data.get("support", {}), "support", {"radius", "extra_height"})
    support = SupportStyle(ck.number(sup.get("radius", 0.3), "support.radius", positive=True),
                           ck.number(sup.get("extra_height", 0.0), "support.extra_height"))
    car = _car(ck, data.get("car", {}), base_dir or Path(file).parent, colors["car"])
    world = _world(ck, data.get("world", {}), base_dir or Path(file).parent)
    return Style(name, file, desc, culling, lod_distance, side, colors, rails, sleepers,
                 geometries, levels, support, car, world)


def load_style(path: str | os.PathLike) -> Style:
    """Load and validate a style file.

    Raises
    ------
    StyleError
        Bad TOML or a broken rule; the message names the file and the field.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise StyleError(str(p), "toml", "valid TOML", str(err)) from None
    return parse_style(data, str(p), p.parent)


def resolve_style(arg: str | os.PathLike) -> Style:
    """Load a style given as a ``.toml`` path or the name of a bundled style.

    Raises
    ------
    OptionError
        Neither a file nor a bundled style.
    """
    from ..resources import bundled_styles

    p = Path(arg)
    if p.is_file():
        return load_style(p)
    styles = bundled_styles()
    name = str(arg)[:-5] if str(arg).endswith(".toml") else str(arg)
    if name in styles:
        return load_style(styles[name])
    raise OptionError(f"--style: no such file or bundled style {str(arg)!r} "
                      f"(bundled: {', '.join(sorted(styles)) or 'none'})")


def style_for_track(track, style=None) -> Style:
    """The style to draw ``track`` with: ``style`` (a Style, name or path) when given, else the
    track's own style; a track naming a style that is not bundled falls back to ``default``
    with one warning line on stderr (its file still loads and renders)."""
    import sys

    from ..resources import bundled_styles

    if isinstance(style, Style):
        return style
    if style:
        return resolve_style(style)
    try:
        return resolve_style(track.style)
    except OptionError:
        if track.style in bundled_styles():
            raise
        print(f"tcoaster: warning: the track's style {track.style!r} is not bundled; "
              "using 'default'", file=sys.stderr)
        return resolve_style("default")
