"""Bundled tracks and styles, found through :mod:`importlib.resources` (works when installed)."""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from .errors import OptionError

DEFAULT_TRACK = "default"


def bundled_tracks() -> dict[str, Path]:
    """Names (file stems) and paths of the bundled ``.coaster`` tracks."""
    root = resources.files("tcoaster.tracks")
    return {p.name[: -len(".coaster")]: Path(str(p)) for p in root.iterdir()
            if p.name.endswith(".coaster")}


def bundled_styles() -> dict[str, Path]:
    """Names and paths of the bundled style files (``styles/*.toml``)."""
    root = resources.files("tcoaster.styles")
    return {p.name[: -len(".toml")]: Path(str(p)) for p in root.iterdir()
            if p.name.endswith(".toml")}


def resolve_track(arg: str | os.PathLike) -> Path:
    """A track file path: an existing path as given, else a bundled track's name.

    Raises
    ------
    OptionError
        Neither a file nor a bundled track.
    """
    path = Path(arg)
    if path.exists() and not path.is_dir():
        return path
    tracks = bundled_tracks()
    name = str(arg)
    if name.endswith(".coaster"):
        name = name[: -len(".coaster")]
    if name in tracks and os.sep not in str(arg):
        return tracks[name]  # a bare name: a bundled track unless a *file* of that name exists
    if path.is_dir():
        text = repr(str(arg)) if any(ord(c) < 32 for c in str(arg)) else str(arg)
        raise OptionError(f"TRACK: {text} is a directory, not a track file")
    raise OptionError(f"TRACK: no such file or bundled track {str(arg)!r} "
                      f"(bundled: {', '.join(sorted(tracks)) or 'none'})")
