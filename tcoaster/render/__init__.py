"""Headless rendering (docs/rendering.md): the Taichi rasterizer (:mod:`.raster`), cameras
(:mod:`.cameras`), the world and train (:mod:`.scene`), the HUD (:mod:`.hud`), frame writers
(:mod:`.video`) and whole rides (:mod:`.ride`, ``tcoaster render``)."""


def __getattr__(name):
    """Lazy re-exports (importing :mod:`tcoaster.render` stays cheap): :func:`render_ride`
    and :func:`render_stills` of :mod:`.ride`."""
    if name in ("render_ride", "render_stills"):
        from . import ride

        return getattr(ride, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["render_ride", "render_stills"]
