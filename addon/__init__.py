"""illum: a Blender render engine for the classic illumination algorithms.

This folder is both a legacy add-on (``bl_info``, Blender 3.x/4.x) and an
extension (``blender_manifest.toml``, Blender 4.2+).  All imports inside it are
relative, so it works as ``addon`` (from the repository), as ``illum`` (legacy
install) and as ``bl_ext.<repo>.illum`` (extension).

Finding the renderer (``engine``, numpy + numba, never bpy) — see
``_vendor.py``: the installed zip carries ``engine/`` in ``<addon>/vendor/``,
which is put on ``sys.path`` first; from the repository, ``engine`` is the
top-level package next to ``addon/``.  The renderer is imported lazily (on the
first render or export), so registering never compiles numba kernels.
"""

bl_info = {
    "name": "Illum",
    "author": "illum contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties > Render > Render Engine > Illum",
    "description": "Classic illumination algorithms (Phong, Gouraud, Whitted, "
                   "distributed ray tracing, radiosity, path tracing) measured against Cycles",
    "category": "Render",
}

from . import properties, ui, engine, operators, cluster_ops  # noqa: E402

_registered = False


def register():
    """Register properties, the render engine and the panels (idempotent)."""
    global _registered
    if _registered:
        return
    properties.register()
    engine.register()
    operators.register()
    cluster_ops.register()
    ui.register()
    _registered = True


def unregister():
    """Undo ``register()``; safe to call when not registered."""
    global _registered
    if not _registered:
        return
    ui.unregister()
    cluster_ops.unregister()
    operators.unregister()
    engine.unregister()
    properties.unregister()
    _registered = False
