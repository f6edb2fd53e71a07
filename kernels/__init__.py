"""Taichi kernels of tcoaster (installed as ``tcoaster.kernels``).

Only free ``@ti.kernel`` (``kernel_*``) and ``@ti.func`` (``func_*``) functions live here: no
I/O, no module state, every runtime number is an argument. ``ti.init`` happens in
:mod:`tcoaster.runtime`, never here.
"""
import os as _os

_os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
_os.environ.setdefault("TI_ENABLE_PYBUF", "0")
