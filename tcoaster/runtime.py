"""The one place where Taichi is imported and initialized.

Importing :mod:`tcoaster` does not initialize Taichi; the first function that runs a kernel
calls :func:`ensure_init` (with the default ``cpu``), or a caller (the CLI's ``--arch``) calls
:func:`init` first. Geometry and physics run in float64 (``default_fp=ti.f64``).
"""
from __future__ import annotations

import contextlib
import io
import os
import sys

ARCHS = ("cpu", "gpu", "vulkan", "cuda")

_state: dict[str, str | None] = {"arch": None}


def _import_taichi():
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    os.environ.setdefault("TI_ENABLE_PYBUF", "0")  # else a wrapped stdout makes Taichi log
    with contextlib.redirect_stdout(io.StringIO()):
        import taichi as ti
    return ti


def init(arch: str = "cpu", *, quiet: bool = False) -> str:
    """Initialize Taichi once and return the arch actually used (``"cpu"`` or a GPU name).

    Parameters
    ----------
    arch : {"cpu", "gpu", "cuda", "vulkan"}
        ``gpu`` tries CUDA, then Vulkan; when neither is present it falls back to the CPU and
        prints one warning line on stderr (unless ``quiet``).
    quiet : bool
        Suppress the fallback warning.

    Notes
    -----
    A second call with another arch is ignored with a warning: Taichi cannot change backends
    without dropping every array already allocated.
    """
    from .errors import OptionError

    if arch not in ARCHS:
        raise OptionError(f"--arch: expected one of {', '.join(ARCHS)}, found {arch!r}")
    if _state["arch"] is not None:
        return _state["arch"]  # type: ignore[return-value]
    ti = _import_taichi()
    wanted = {"cpu": [ti.cpu], "gpu": [ti.cuda, ti.vulkan], "cuda": [ti.cuda],
              "vulkan": [ti.vulkan]}[arch]
    cache = os.environ.get("TCOASTER_CACHE_DIR") or os.path.join(
        os.path.expanduser("~"), ".cache", "tcoaster", "taichi")
    # ti.init prints "[Taichi] Starting on arch=..." on stdout; keep stdout clean for --json.
    with contextlib.redirect_stdout(io.StringIO()):
        ti.init(arch=wanted if len(wanted) > 1 else wanted[0], default_fp=ti.f64,
                default_ip=ti.i32, offline_cache=True, offline_cache_file_path=cache,
                log_level=ti.ERROR, random_seed=0)
    from taichi.lang import impl

    used = impl.current_cfg().arch
    name = "cpu" if used in (ti.x64, ti.arm64) else str(used).split(".")[-1]
    if arch != "cpu" and name == "cpu" and not quiet:
        print(f"tcoaster: warning: no {arch} device available, running on the CPU",
              file=sys.stderr)
    _state["arch"] = name
    return name


def ensure_init() -> str:
    """Initialize Taichi on the CPU unless :func:`init` already ran; return the arch."""
    if _state["arch"] is None:
        return init("cpu")
    return _state["arch"]  # type: ignore[return-value]


def current_arch() -> str | None:
    """The arch Taichi runs on, or ``None`` before initialization."""
    return _state["arch"]


def taichi():
    """The ``taichi`` module, initialized (CPU by default)."""
    ensure_init()
    return _import_taichi()
