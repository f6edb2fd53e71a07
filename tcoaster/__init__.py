"""tcoaster: a Taichi-parallel batch roller-coaster simulator and renderer.

The pipeline, one package per stage (``docs/architecture.md``)::

    file --(track)--> Track --(geometry)--> TrackTable --(physics)--> Results
                                                       \\--(render)--> frames, video

This module re-exports the public API: :func:`read_track` / :func:`write_track`
(:mod:`tcoaster.track`), :func:`build_table` (:mod:`tcoaster.geometry`), :func:`simulate` and
the train types (:mod:`tcoaster.physics`), :func:`autobank` and ``optimize(spec)``
(:mod:`tcoaster.optimize`, a callable package). Importing the package does not import or initialize
Taichi; the first kernel call does (see :mod:`tcoaster.runtime`).
"""
from __future__ import annotations

import os as _os
from importlib import import_module as _import_module

# Run from a source checkout (the repository root on sys.path, e.g. `python -m` there or a Ray
# worker started there), this package lacks `kernels`, `tracks` and `styles`, which an install
# maps in from the repository's top-level folders (pyproject's package-dir): find them there.
_ROOT = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if not _os.path.isdir(_os.path.join(_os.path.dirname(__file__), "kernels")) and \
        _os.path.isfile(_os.path.join(_ROOT, "kernels", "__init__.py")):
    __path__.append(_ROOT)  # type: ignore[name-defined]


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("tcoaster")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "0.1.0"

# The re-exports load on first use (PEP 562), so ``import tcoaster`` -- and the command line,
# which must install its Ctrl-C handling before anything heavy -- starts in milliseconds.
_EXPORTS = {
    "OptionError": "errors", "TcoasterError": "errors", "TrackError": "errors",
    "TrackFormatError": "errors",
    "TrackTable": "geometry", "build_table": "geometry",
    "autobank": "optimize",
    "Car": "physics", "Results": "physics", "SimParams": "physics", "Train": "physics",
    "Variants": "physics", "simulate": "physics",
    "BEHAVIORS": "track", "Behavior": "track", "Segment": "track", "Track": "track",
    "read_track": "track", "write_track": "track",
}
_SUBPACKAGES = ("geometry", "optimize", "physics", "track")

__all__ = ["BEHAVIORS", "Behavior", "Car", "OptionError", "Results", "Segment", "SimParams",
           "TcoasterError", "Track", "TrackError", "TrackFormatError", "TrackTable", "Train",
           "Variants", "__version__", "autobank", "build_table", "geometry", "optimize",
           "physics", "read_track", "simulate", "track", "write_track"]


def __getattr__(name: str):
    if name == "__version__":
        globals()[name] = value = _package_version()
        return value
    if name in _SUBPACKAGES:
        return _import_module(f".{name}", __name__)
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'tcoaster' has no attribute {name!r}")
    value = getattr(_import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
