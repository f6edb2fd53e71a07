"""Typed ndarray argument annotations shared by the kernels (``DTYPE_NDIMd``)."""
import taichi as ti

f32_1d = ti.types.ndarray(dtype=ti.f32, ndim=1)
f32_2d = ti.types.ndarray(dtype=ti.f32, ndim=2)
f32_3d = ti.types.ndarray(dtype=ti.f32, ndim=3)
f64_1d = ti.types.ndarray(dtype=ti.f64, ndim=1)
f64_2d = ti.types.ndarray(dtype=ti.f64, ndim=2)
f64_3d = ti.types.ndarray(dtype=ti.f64, ndim=3)
i32_1d = ti.types.ndarray(dtype=ti.i32, ndim=1)
i32_2d = ti.types.ndarray(dtype=ti.i32, ndim=2)
i64_2d = ti.types.ndarray(dtype=ti.i64, ndim=2)
u32_2d = ti.types.ndarray(dtype=ti.u32, ndim=2)
u8_3d = ti.types.ndarray(dtype=ti.u8, ndim=3)
# per-sample rows of the physics scalars (``tcoaster.kernels.train.NSC_ROW`` = 16 per row), every
# track's rows one after the other; read through ``tcoaster.kernels.train.func_row``
vsc_1d = ti.types.ndarray(dtype=ti.types.vector(16, ti.f64), ndim=1)
# one row per track (``tk``), per variant (``vpar``, ``vmass``) of the physics kernel
vtk_1d = ti.types.ndarray(dtype=ti.types.vector(6, ti.f64), ndim=1)
vvp_1d = ti.types.ndarray(dtype=ti.types.vector(10, ti.f64), ndim=1)
vms_1d = ti.types.ndarray(dtype=ti.types.vector(16, ti.f64), ndim=1)
# rasterizer rows: vertex positions, normals, colours (3 float32), clip and screen positions
# (4 float32), triangle vertex indices (3 int32); read with masked row indices
# (``tcoaster.kernels.raster.INDEX_MASK``)
vf3_1d = ti.types.ndarray(dtype=ti.types.vector(3, ti.f32), ndim=1)
vf4_1d = ti.types.ndarray(dtype=ti.types.vector(4, ti.f32), ndim=1)
vi3_1d = ti.types.ndarray(dtype=ti.types.vector(3, ti.i32), ndim=1)
