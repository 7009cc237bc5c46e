"""illum's renderer: numpy + numba, never Blender (no bpy, no mathutils).

Public interface (shared/DESIGN.md): ``engine.Scene`` and its tables,
``engine.render(scene, settings, progress=None, cancel=None) -> RenderOutput``.

Note: ``engine.render`` is the function (the module of the same name is
``sys.modules['engine.render']``); ``from engine.render import X`` works as usual.
"""
from ._cache import configure as _configure_numba_cache

_configure_numba_cache()        # before any kernel is compiled or loaded (engine/_cache.py)
from .scene import Scene, Materials, Lights, Camera, Instances  # noqa: F401,E402
from .render import render, RenderSettings, RenderOutput  # noqa: F401,E402  (binds the function)

__all__ = ["Scene", "Materials", "Lights", "Camera", "Instances", "render", "RenderSettings", "RenderOutput"]
