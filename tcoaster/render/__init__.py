"""Headless rendering: the Taichi rasterizer (:mod:`tcoaster.render.raster`) and, later,
cameras, scene assembly, HUD and video output. Conventions: docs/rendering.md."""
