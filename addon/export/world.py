"""The world → a shader graph, a fallback colour and the importance-map setting.

The World Output's Surface is described like a material's
(export/shader.py ``world_graph``: engine/shader/README.md §1), so an
Environment Texture, a Sky texture behind a Mapping, or a Mix Shader of two
Backgrounds by Light Path reach the engine as the graph the engine evaluates
per escaped ray (a constant graph folds to a uniform colour there).  Its
images go into the scene's one ImageTable, shared with the materials.

* ``color``: (3,) float32 fallback radiance: Background Colour × Strength of
  the unlinked socket values (a linked socket contributes its own
  ``default_value``), Mix Shader by its unlinked Fac, Add Shader summed;
  clipped at 0.  No world → black, as an empty factory scene in Cycles; a
  world without a node tree (3.x ``use_nodes`` off) → ``world.color``.
* ``graph``: the description, or None where the world has no node tree.
* ``map_resolution``: Cycles' Settings > Importance Sampling
  (``world.cycles.sampling_method``): AUTOMATIC → -1, NONE → 0, MANUAL →
  ``sample_map_resolution``; Cycles' default (-1) where the properties are
  missing (Cycles not registered); Blender 2.9x's bool ``sample_as_light``
  → MANUAL / NONE.
"""
from collections import namedtuple

import numpy as np

from . import shader as _shader
from .material import uses_nodes

WorldExport = namedtuple("WorldExport", "color graph map_resolution")
AUTOMATIC, NONE = -1, 0

_MAX_FALLBACK_DEPTH = 64


def map_resolution(world):
    """``world_map_resolution`` of ``engine.Scene`` from ``world.cycles`` (module doc)."""
    cy = getattr(world, "cycles", None) if world is not None else None
    if cy is None:
        return AUTOMATIC
    method = getattr(cy, "sampling_method", None)
    res = int(getattr(cy, "sample_map_resolution", 1024) or 0)
    if method is None:                                   # Blender 2.9x
        as_light = getattr(cy, "sample_as_light", None)
        if as_light is None:
            return AUTOMATIC
        method = "MANUAL" if as_light else "NONE"
    if method == "NONE":
        return NONE
    if method == "MANUAL":
        return max(res, 1)
    return AUTOMATIC


def _fallback(links, sock, depth=0):
    """(3,) radiance of the closure fed into ``sock`` from unlinked values (module doc)."""
    src = links.source(sock)
    if src is None or depth > _MAX_FALLBACK_DEPTH:
        return np.zeros(3)
    node = src[0]
    inputs = {s.identifier: s for s in node.inputs}
    if node.type in ("BACKGROUND", "EMISSION"):
        col, strength = inputs.get("Color"), inputs.get("Strength")
        c = np.asarray(col.default_value[:3], np.float64) if col is not None else np.ones(3)
        return c * (float(strength.default_value) if strength is not None else 1.0)
    if node.type == "MIX_SHADER":
        f = float(np.clip(inputs["Fac"].default_value, 0.0, 1.0))
        return ((1.0 - f) * _fallback(links, inputs["Shader"], depth + 1)
                + f * _fallback(links, inputs["Shader_001"], depth + 1))
    if node.type == "ADD_SHADER":
        return (_fallback(links, inputs["Shader"], depth + 1)
                + _fallback(links, inputs["Shader_001"], depth + 1))
    return np.zeros(3)


def fallback_color(world):
    """(3,) float32 fallback radiance of ``world`` (module doc)."""
    if world is None:
        return np.zeros(3, np.float32)
    tree = world.node_tree if uses_nodes(world) else None
    if tree is None:
        return np.clip(np.asarray(world.color[:3], np.float32), 0, None)
    out = _shader._output_node(tree, "OUTPUT_WORLD")
    surface = _shader._input(out, "Surface") if out is not None else None
    if surface is None:
        return np.zeros(3, np.float32)
    rgb = _fallback(_shader._Tree(tree), surface)
    return np.clip(np.nan_to_num(rgb, nan=0.0, posinf=0.0, neginf=0.0), 0, None).astype(np.float32)


def export(world, images, warnings, frame=None):
    """``WorldExport`` of ``world`` (None allowed); ``images``: the scene's ImageTable."""
    if world is None:
        return WorldExport(np.zeros(3, np.float32), None, AUTOMATIC)
    graph = _shader.world_graph(world, images, warnings, frame)
    return WorldExport(fallback_color(world), graph, map_resolution(world))

