"""Coaster styles: the bundled ``*.toml`` files of this package and their loader.

``tcoaster.styles`` is both the package data (``styles/*.toml``, found through
:mod:`importlib.resources`) and the API (``docs/styles.md``): :func:`load_style`,
:func:`resolve_style` and the dataclasses live in :mod:`tcoaster.styles.loader`, the shape
generators in :mod:`tcoaster.styles.shapes`. The loader sits in this package rather than in
``tcoaster/styles.py`` because this package would shadow a module of that name.
"""
from .loader import (CarModel, DrawGeometry, LodLevel, RailProfile, SleeperMesh,
                     SleeperPlacement, Style, StyleError, SupportStyle, load_style, parse_style,
                     resolve_style, style_for_track)
from .shapes import beam_mesh, box_mesh, circle_profile, read_obj_mesh, transform_car

__all__ = ["CarModel", "DrawGeometry", "LodLevel", "RailProfile", "SleeperMesh",
           "SleeperPlacement", "Style", "StyleError", "SupportStyle", "beam_mesh", "box_mesh",
           "circle_profile", "load_style", "parse_style", "read_obj_mesh", "resolve_style",
           "style_for_track",
           "transform_car"]
