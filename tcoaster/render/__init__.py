"""Headless rendering (docs/rendering.md): the Taichi rasterizer (:mod:`.raster`), cameras
(:mod:`.cameras`), the world and train (:mod:`.scene`), the HUD (:mod:`.hud`), frame writers
(:mod:`.video`) and whole rides (:mod:`.ride`, ``tcoaster render``)."""
