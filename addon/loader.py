"""Load a .blend file or a ``scenes/*.py`` builder into an ``engine.Scene``.

Used by the ``illum`` CLI (engine/cli.py) through Blender's ``bpy`` module;
the engine itself never imports this.  A builder is a Python file defining
``build()`` that builds into the current bpy data (scenes/README.md: it resets
the file itself with ``read_factory_settings(use_empty=True)``); it is
imported by path, so it needs not be in a package.
"""
import importlib.util
import os
import sys

import bpy

from . import properties
from .export import export_scene


def _run_builder(path):
    name = "illum_scene_" + os.path.splitext(os.path.basename(path))[0]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    folder = os.path.dirname(os.path.abspath(path))
    added = folder not in sys.path
    if added:
        sys.path.insert(0, folder)           # builders import _common beside them
    try:
        spec.loader.exec_module(mod)
        if not hasattr(mod, "build"):
            raise ValueError(f"scene builder {path!r} defines no build()")
        built = mod.build()
    finally:
        if added:
            sys.path.remove(folder)
    if isinstance(built, bpy.types.Scene) and bpy.context.window is not None:
        bpy.context.window.scene = built
    return built if isinstance(built, bpy.types.Scene) else bpy.context.scene


def file_settings(scene):
    """The scene's illum settings as ``engine.RenderSettings`` keywords ({} without the add-on),
    with every mode's options (``illum render --mode`` may pick another mode than the file's;
    the CLI keeps the options of the mode it renders)."""
    s = getattr(scene, "illum", None)
    return properties.settings_dict(s, all_modes=True) if s is not None else {}


def load_scene(path, frame=None, width=None, height=None, percent=None):
    """(engine.Scene, settings dict) of a .blend file or a scenes/*.py builder.

    frame: the frame to export (default: the file's current frame).
    width/height/percent: override the file's output resolution.
    """
    pkg = sys.modules[__package__]
    pkg.register()
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".blend":
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path))
        scene = bpy.context.scene
    elif ext == ".py":
        scene = _run_builder(path)
    else:
        raise ValueError(f"scene {path!r}: expected a .blend file or a .py scene builder")
    r = scene.render
    if width:
        r.resolution_x = int(width)
    if height:
        r.resolution_y = int(height)
    if percent:
        r.resolution_percentage = int(percent)
    out = export_frame(scene, frame, name=os.path.splitext(os.path.basename(path))[0])
    return out, file_settings(scene)


def export_frame(scene, frame=None, name=None):
    """``engine.Scene`` of the bpy ``scene`` at ``frame`` (default: its current frame):
    the frame set, the scene's depsgraph evaluated and exported.  Shared by ``load_scene``
    (the CLI) and the add-on's "Render Animation on Cluster" (addon/cluster_ops.py)."""
    if frame is not None:
        scene.frame_set(int(frame))
    depsgraph = bpy.context.evaluated_depsgraph_get()
    if depsgraph.scene.original != scene:
        depsgraph = scene.view_layers[0].depsgraph
    return export_scene(depsgraph, name=name)
