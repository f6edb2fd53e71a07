"""File formats and atomic writes.

* :mod:`tcoaster.io.coaster` -- the thesis's text track format (``.coaster``);
* :mod:`tcoaster.io.atomic` -- writes that replace a file completely or not at all.
"""
from __future__ import annotations

from .atomic import atomic_open, atomic_write_bytes, atomic_write_text
from .coaster import format_track, parse_track, read_track, read_track_stream, write_track

__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write_text", "format_track",
           "parse_track", "read_track", "read_track_stream", "write_track"]
