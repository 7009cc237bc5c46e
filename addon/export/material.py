"""Blender materials → node-graph descriptions (engine/shader) and table rows.

Every material becomes the description of its node tree (export/shader.py);
the engine compiles it and derives both the physically based closure (PATH)
and the classic Phong coefficients (LOCAL, WHITTED, DISTRIBUTED, RADIOSITY)
from it (engine/shader/closure.py) — the add-on holds no mapping of its own.

As Cycles (blender/shader.cpp): a material without a node tree is a Diffuse
BSDF of its viewport colour (``diffuse_color``); a face without a material
(no slot, an empty slot) uses Cycles' default surface (scene/shader.cpp,
ShaderManager::add_default): a Principled BSDF with every input at its default
(base colour 0.8, roughness 0.5, IOR 1.5, Multiscatter GGX), in every mode.  ``material.illum`` with
``use_node_tree`` off replaces all of this by its own Phong coefficients (a
row of ``engine.Materials``, no graph).
"""
import bpy
import numpy as np

from . import attributes as _attributes
from . import shader as _shader
from .image import ImageTable

_COLUMNS = ("ka", "kd", "ks", "n", "mirror", "transmittance", "ior", "emission",
            "base_color", "roughness", "metallic", "specular", "transmission", "multiscatter")
DEFAULT_ROW = dict(ka=(0.8,) * 3, kd=(0.8,) * 3, ks=(0.0,) * 3, n=32.0, mirror=(0.0,) * 3,
                   transmittance=(0.0,) * 3, ior=1.5, emission=(0.0,) * 3, base_color=(0.8,) * 3,
                   roughness=0.5, metallic=0.0, specular=0.0, transmission=0.0, multiscatter=0.0)


def uses_nodes(idblock):
    """Material / world uses its node tree (always from 5.0, where use_nodes is deprecated)."""
    if bpy.app.version >= (5, 0, 0):
        return idblock.node_tree is not None
    return bool(getattr(idblock, "use_nodes", False))


def diffuse_graph(color):
    """The graph of a Diffuse BSDF of ``color`` (Cycles' node-less material)."""
    c = [float(x) for x in tuple(color)[:3]] + [1.0]
    return {"nodes": {"Diffuse BSDF": {"type": "BSDF_DIFFUSE", "params": {},
                                       "inputs": {"Color": c, "Roughness": 0.0}}},
            "output": {"Surface": ["Diffuse BSDF", "BSDF"]}}


def default_surface_graph():
    """The graph of Cycles' default surface: a Principled BSDF with its default inputs."""
    return {"nodes": {"Principled BSDF": {"type": "BSDF_PRINCIPLED",
                                          "params": {"distribution": "MULTI_GGX"}, "inputs": {}}},
            "output": {"Surface": ["Principled BSDF", "BSDF"]}}


def _row_from_overrides(ill):
    """``material.illum`` values with ``use_node_tree`` off."""
    kd = np.asarray(ill.kd, np.float64)
    tr = np.asarray(ill.transmittance, np.float64)
    return dict(ka=np.asarray(ill.ka, np.float64), kd=kd, ks=np.asarray(ill.ks, np.float64),
                n=float(ill.n), mirror=np.asarray(ill.mirror, np.float64), transmittance=tr,
                ior=float(ill.ior), emission=np.asarray(ill.emission, np.float64),
                base_color=kd, roughness=float(ill.roughness), metallic=float(ill.metallic),
                specular=0.5, transmission=float(np.clip(tr.max(), 0, 1)), multiscatter=0.0)


class MaterialTable:
    """Collects unique materials during export; ``index(mat)`` → row id.

    ``graphs[i]`` is row i's graph (None for ``material.illum`` overrides),
    ``needed[i]`` the corner attributes it reads, ``images`` the ImageTable
    the graphs' Image Texture nodes index."""

    def __init__(self, frame=None, images=None):
        self.rows = []
        self.names = []
        self.graphs = []
        self.needed = []
        self._ids = {}
        self.warnings = []
        self.frame = frame
        self.images = images if images is not None else ImageTable(self.warnings)

    def index(self, mat):
        key = None if mat is None else mat.original.name if hasattr(mat, "original") else mat.name
        if key not in self._ids:
            self._ids[key] = len(self.rows)
            row, graph = dict(DEFAULT_ROW), None
            ill = getattr(mat, "illum", None) if mat is not None else None
            if ill is not None and not ill.use_node_tree:
                row = _row_from_overrides(ill)
            elif mat is None:
                graph = default_surface_graph()
            else:
                graph = _shader.material_graph(mat, self.images, self.warnings, self.frame)
                if graph is None:
                    graph = diffuse_graph(mat.diffuse_color)
                else:            # an unsupported closure renders as the viewport colour
                    graph["fallback_color"] = [float(x) for x in tuple(mat.diffuse_color)[:3]]
            self.rows.append(row)
            self.graphs.append(graph)
            self.needed.append(_attributes.needed_attributes(graph) if graph is not None else set())
            self.names.append("(default)" if mat is None else mat.name)
        return self._ids[key]

    def build(self, engine):
        """(``engine.Materials`` of the collected rows, graphs, image specs)."""
        if not self.rows:
            self.index(None)
        cols = {c: np.array([r[c] for r in self.rows], np.float32) for c in _COLUMNS}
        mats = engine.Materials.make(len(self.rows), names=list(self.names), **cols)
        return mats, list(self.graphs), self.images.specs()
