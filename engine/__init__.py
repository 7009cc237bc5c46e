"""illum's renderer: numpy + numba, never Blender (no bpy, no mathutils).

Public interface (shared/DESIGN.md): ``engine.Scene`` and its tables,
``engine.render(scene, settings, progress=None, cancel=None) -> RenderOutput``.

Note: ``engine.render`` is the function (the module of the same name is
``sys.modules['engine.render']``); ``from engine.render import X`` works as usual.
"""
from .scene import Scene, Materials, Lights, Camera, Instances  # noqa: F401
from .render import render, RenderSettings, RenderOutput  # noqa: F401  (binds the function)

__all__ = ["Scene", "Materials", "Lights", "Camera", "Instances", "render", "RenderSettings", "RenderOutput"]
