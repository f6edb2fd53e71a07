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
    _short_source_positions(ti)
    return ti


def _short_source_positions(ti) -> None:
    """Make Taichi 1.7's kernel front end note each statement's source position as
    ``File "...", line N, in func:`` and the source line, without the caret line under it.

    Taichi's AST transformer formats that note, wrapped by :class:`textwrap.TextWrapper` with
    a caret hint, for every statement and expression of every kernel it materializes -- in
    every process, the offline cache notwithstanding (the cache skips compiling, not the
    front end) -- although only a compile error ever prints it. With the ~15 kernels a ride
    video uses that was ~3 s of each command's start (measured on the 2-core EPYC VM,
    2026-12-17: ``tcoaster simulate default`` 4.2-4.3 -> 3.1 s, ``tcoaster render default
    --frames 1`` 9.2 -> 6.2 s; the compiled kernels and their cache keys are the same).
    Applied only to the Taichi 1.7 front end it was measured on; ``TCOASTER_TAICHI_POS_INFO=full``
    keeps Taichi's own.
    """
    version = getattr(ti, "__version__", ())
    if isinstance(version, str):
        version = tuple(version.split("."))
    if os.environ.get("TCOASTER_TAICHI_POS_INFO", "short") == "full" or \
            tuple(str(v) for v in version[:2]) != ("1", "7"):
        return
    try:
        from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext
    except ImportError:  # pragma: no cover - another Taichi layout
        return
    if not callable(getattr(ASTTransformerContext, "get_pos_info", None)) or \
            getattr(ASTTransformerContext.get_pos_info, "_tcoaster", False):
        return

    def get_pos_info(self, node) -> str:
        return (f'File "{self.file}", line {node.lineno + self.lineno_offset}, in '
                f"{self.func.func.__name__}:\n{self.src[node.lineno - 1]}\n")

    get_pos_info._tcoaster = True
    ASTTransformerContext.get_pos_info = get_pos_info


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
    before = _thread_ids()
    # ti.init prints "[Taichi] Starting on arch=..." on stdout; keep stdout clean for --json.
    with contextlib.redirect_stdout(io.StringIO()):
        ti.init(arch=wanted if len(wanted) > 1 else wanted[0], default_fp=ti.f64,
                default_ip=ti.i32, offline_cache=True, offline_cache_file_path=cache,
                log_level=ti.ERROR, random_seed=0)
    from taichi.lang import impl

    used = impl.current_cfg().arch
    name = "cpu" if used in (ti.x64, ti.arm64) else str(used).split(".")[-1]
    if name == "cpu" and os.environ.get("TCOASTER_PIN_THREADS", "1") != "0":
        _pin_workers([t for t in _thread_ids() if t not in before],
                     int(impl.current_cfg().cpu_max_num_threads))
    if arch != "cpu" and name == "cpu" and not quiet:
        print(f"tcoaster: warning: no {arch} device available, running on the CPU",
              file=sys.stderr)
    _state["arch"] = name
    return name


def _thread_ids() -> list[int]:
    """This process's thread ids, ascending (Linux; empty elsewhere)."""
    try:
        return sorted(int(t) for t in os.listdir(f"/proc/{os.getpid()}/task"))
    except OSError:
        return []


def _pin_workers(new_threads: list[int], n_workers: int) -> None:
    """Pin Taichi's CPU worker threads (the last ``n_workers`` threads ``ti.init`` started)
    one per allowed CPU, round robin.

    Taichi wakes its workers for every parallel loop; Linux tends to wake them on the waking
    thread's CPU and spreads them only later, so on this project's 2-vCPU machine the two
    workers of a short loop often ran one after the other (each took ~half of the process's
    CPU time while a frame's wall time equalled one worker's). Pinned, frames rendered 1.11x
    faster (interleaved blocks of frames, one process). Set ``TCOASTER_PIN_THREADS=0`` to
    leave the threads to the scheduler (e.g. when other jobs pin or load the same cores).
    """
    if not hasattr(os, "sched_setaffinity"):
        return
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        return
    for i, tid in enumerate(new_threads[-n_workers:] if n_workers > 0 else []):
        try:
            os.sched_setaffinity(tid, {cpus[i % len(cpus)]})
        except OSError:  # the thread is gone or the CPU set changed: leave it to the scheduler
            pass


@contextlib.contextmanager
def lane_vectors():
    """Compile the kernels first called inside this block with Taichi vectors kept as LLVM
    vectors on the CPU (``real_matrix_scalarize`` off), so that 8-float vector arithmetic
    becomes AVX instructions; elsewhere (GPUs) nothing changes.

    Only kernels written for it use it (``kernel_shade_lanes``): with the option on for the
    whole program, other kernels fail to compile in Taichi 1.7. The option is read when a
    kernel instance is compiled, and an instance is always compiled under the same setting,
    so the offline cache stays consistent.
    """
    ensure_init()
    if _state["arch"] != "cpu":
        yield
        return
    from taichi.lang import impl

    cfg = impl.current_cfg()
    before = cfg.real_matrix_scalarize
    cfg.real_matrix_scalarize = False
    try:
        yield
    finally:
        cfg.real_matrix_scalarize = before


def cpu_threads() -> int:
    """Threads of Taichi's CPU backend (1 on a GPU: there the value only spreads loop items,
    see :data:`tcoaster.kernels.raster.SPLIT_MIN`)."""
    ensure_init()
    if _state["arch"] != "cpu":
        return 1
    from taichi.lang import impl

    return max(1, int(impl.current_cfg().cpu_max_num_threads))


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
