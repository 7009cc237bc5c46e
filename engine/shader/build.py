"""Graphs from Python in a line or two.

Each builder returns a *value*: a link to a node it added to a shared graph,
or a constant.  ``material(surface)`` closes the graph::

    from engine.shader.build import image, material, principled
    g = material(principled(base_color=image(0), roughness=0.4))
    scene = Scene(..., shaders=[g], images=[load_image_file("wood.png")],
                  attributes={"uv:": uv})

Keyword names are the node's input identifiers with spaces as underscores
(``base_color`` -> "Base Color"); ``params`` go to the node's properties.
"""
import itertools

from .graph import is_link
from .nodes import spec_of

_counter = itertools.count()


class Value(list):
    """A link [node name, output] that carries the nodes it depends on."""

    def __init__(self, name, output, nodes):
        super().__init__([name, output])
        self.nodes = nodes


def _ident(type_, spec, key):
    want = key.replace("_", " ").lower()
    for ident, _k, _d in spec.inputs:
        if ident.lower() == want or ident.lower().replace("_", " ") == want:
            return ident
    if key in ("shader", "shader_001"):
        return "Shader" if key == "shader" else "Shader_001"
    raise ValueError(f"node {type_}: no input {key!r}; inputs are {[i[0] for i in spec.inputs]}")


def add(type_, output, params=None, **inputs):
    """Add a node of ``type_``; returns its output ``output`` as a Value."""
    spec = spec_of(type_)
    if spec is None:
        raise ValueError(f"unknown node type {type_!r}")
    nodes = {}
    ins = {}
    for k, v in inputs.items():
        ident = _ident(type_, spec, k) if k not in ("Shader", "Shader_001") else k
        if isinstance(v, Value):
            nodes.update(v.nodes)
        ins[ident] = list(v) if is_link(v) else v
    name = f"{type_.lower()}.{next(_counter)}"
    nodes[name] = {"type": type_, "params": dict(params or {}), "inputs": ins}
    return Value(name, output, nodes)


def image(index, vector=None, interpolation="Linear", extension="REPEAT", output="Color"):
    """Image Texture of scene image ``index`` (UV map "uv:" unless ``vector``)."""
    kw = {} if vector is None else {"vector": vector}
    return add("TEX_IMAGE", output, {"image": int(index), "interpolation": interpolation,
                                     "extension": extension}, **kw)


def uv(name=""):
    return add("UVMAP", "UV", {"uv_map": name})


def principled(**inputs):
    return add("BSDF_PRINCIPLED", "BSDF", **inputs)


def diffuse(color=(0.8, 0.8, 0.8), **inputs):
    return add("BSDF_DIFFUSE", "BSDF", color=color, **inputs)


def emission(color=(1.0, 1.0, 1.0), strength=1.0):
    return add("EMISSION", "Emission", color=color, strength=strength)


def mix_shader(fac, a, b):
    return add("MIX_SHADER", "Shader", fac=fac, Shader=a, Shader_001=b)


def material(surface):
    """The graph with ``surface`` (a closure Value) plugged into Surface."""
    return {"nodes": dict(surface.nodes), "output": {"Surface": list(surface)}}
