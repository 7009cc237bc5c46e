"""Blender node trees → the graph description of engine/shader/README.md §1.

Walks links backwards from an output socket the way Cycles' ``add_nodes``
(intern/cycles/blender/shader.cpp) reads a tree, and emits plain dicts:

* only nodes reachable from the output; keys are ``node.name`` (unique in a
  tree; a group's tree is its own namespace);
* inputs by ``socket.identifier``: a link ``[node name, output identifier]``
  or the unlinked socket's ``default_value`` (float, or a list of 3 / 4);
  left out: implicit inputs (``implicit``: an unlinked Image Texture Vector
  is UV, a Normal is N: the engine's node defaults), unavailable sockets
  (``enabled`` False: the Mix node's unused kinds, the hidden ``Weight``) and
  closure sockets' values;
* links that are muted or invalid, or leave an unavailable output, are dropped
  (the input then shows its own value);
* muted nodes and reroutes are resolved, never emitted: a link through them
  goes to the source of the node's internal link (``node.internal_links``),
  and where that input is unlinked, or the output has no internal link, the
  downstream input keeps its own value.  Checked against Cycles 5.0: a muted
  Math with an unlinked 0.7 leaves the Emission colour at its own value, and
  a colour passes a muted Math unchanged (no float conversion);
* ``params``: the node properties that change its maths, Blender's enum
  strings (``_PARAMS``: one small reader per node type; any other type gets
  its plain enum / bool / number properties, and the engine warns about it);
* Principled BSDF 3.x sockets renamed to the 4.x identifiers
  (``_PRINCIPLED_3X``); its 3.x float Specular Tint / Sheen Tint become the
  4.x tint colours, its Clearcoat the Coat as Blender 4.0 versions it
  (``_principled_3x_coat``: a quarter of the weight, or Coat IOR 1.2 when linked), its
  Schlick-based sheen as 4.x's microfiber sheen (with a warning: approximate); MixRGB stays
  MIX_RGB (``Fac``, ``Color1``, ``Color2``);
* node groups: ``params["tree"]`` is the group tree's own description
  (its ``output`` from the active Group Output), recursively, to depth 64,
  with a warning for a group that contains itself.  One group tree used by
  several group nodes is described once and shared: treat it as read-only.
"""
import numpy as np

from . import material as _material
from .image import sequence_frame

MAX_GROUP_DEPTH = 64
CURVE_SAMPLES = 257          # Cycles' RAMP_TABLE_SIZE + 1: what Blender 5.0's sync bakes
RAMP_SAMPLES = 256

# Principled BSDF 3.x → 4.x socket identifiers (shared/CYCLES.md, Blender 4.0 versioning).
_PRINCIPLED_3X = {
    "Subsurface": "Subsurface Weight",
    "Specular": "Specular IOR Level",
    "Transmission": "Transmission Weight",
    "Emission": "Emission Color",
    "Clearcoat": "Coat Weight",
    "Clearcoat Roughness": "Coat Roughness",
    "Clearcoat Normal": "Coat Normal",
    "Sheen": "Sheen Weight",
}
_PRINCIPLED_3X_DROPPED = {"Subsurface Color", "Transmission Roughness"}   # no 4.x socket
_VALUE_TYPES = {"VALUE", "INT", "BOOLEAN", "VECTOR", "RGBA", "ROTATION"}
_IMPLICIT_SOCKETS = {"Normal", "Tangent", "Coat Normal", "Clearcoat Normal", "Clear Coat Normal"}
_IMPLICIT_VECTOR = {"TEX_IMAGE", "TEX_ENVIRONMENT", "TEX_SKY", "TEX_IES", "TEX_NOISE",
                    "TEX_VORONOI", "TEX_WAVE", "TEX_CHECKER", "TEX_GRADIENT", "TEX_BRICK",
                    "TEX_MAGIC", "TEX_MUSGRAVE", "TEX_GABOR"}


# ------------------------------------------------------------ params readers
def _enum_or_value(v):
    if isinstance(v, (bool, int, float, str)):
        return v
    try:
        return [float(x) for x in v]
    except TypeError:
        return None


def _props(*names):
    """A reader copying the named node properties that exist (3.4 lacks some)."""
    def read(node, ctx):
        out = {}
        for n in names:
            v = getattr(node, n, None)
            if v is not None:
                v = _enum_or_value(v)
                if v is not None:
                    out[n] = v
        return out
    return read


def _with(base, extra):
    def read(node, ctx):
        p = base(node, ctx)
        p.update(extra(node, ctx))
        return p
    return read


def _tex_mapping(node, ctx):
    """The node's hidden Texture Mapping panel (Cycles applies it) when not identity."""
    tm = getattr(node, "texture_mapping", None)
    if tm is None:
        return {}
    d = dict(translation=list(tm.translation), rotation=list(tm.rotation), scale=list(tm.scale),
             vector_type=tm.vector_type, mapping=[tm.mapping_x, tm.mapping_y, tm.mapping_z],
             use_min=bool(tm.use_min), use_max=bool(tm.use_max), min=list(tm.min), max=list(tm.max))
    identity = (d["translation"] == [0, 0, 0] and d["rotation"] == [0, 0, 0]
                and d["scale"] == [1, 1, 1] and d["mapping"] == ["X", "Y", "Z"]
                and not d["use_min"] and not d["use_max"])
    return {} if identity else {"texture_mapping": d}


def _sky_legacy(node):
    """Blender < 5.0's Sky Texture as 5.0 versions it: NISHITA is SINGLE_SCATTERING,
    dust_density is aerosol_density."""
    out = {}
    if getattr(node, "sky_type", None) == "NISHITA":
        out["sky_type"] = "SINGLE_SCATTERING"
    if not hasattr(node, "aerosol_density") and hasattr(node, "dust_density"):
        out["aerosol_density"] = float(node.dust_density)
    return out


def _texture(*names):
    return _with(_props(*names), _tex_mapping)


def _ramp(node, ctx):
    """Color Ramp: stops, modes, and Cycles' 256-entry table (colorramp_to_array)."""
    cr = node.color_ramp
    elements = [[float(e.position), *map(float, e.color)] for e in cr.elements]
    table = [list(map(float, cr.evaluate(i / (RAMP_SAMPLES - 1)))) for i in range(RAMP_SAMPLES)]
    return dict(elements=elements, interpolation=cr.interpolation, color_mode=cr.color_mode,
                hue_interpolation=cr.hue_interpolation, table=table)


def _curve_range(mapping, n):
    """Cycles' curvemapping_minmax: min of the first points' x, max of the last points' x
    over the first n curves."""
    cs = [c for c in list(mapping.curves)[:n] if len(c.points)]
    if not cs:
        return 0.0, 1.0
    return (min(float(c.points[0].location[0]) for c in cs),
            max(float(c.points[len(c.points) - 1].location[0]) for c in cs))


def _curves(n, composite):
    """CURVE_RGB (4 curves, C applied first), CURVE_VEC (3), CURVE_FLOAT (1).

    As Blender 5.0's Cycles sync bakes them (blender/util.h
    ``curvemapping_color_to_array`` / ``curvemapping_float_to_array``):
    ``range`` = [min_x, max_x], the smallest first and largest last point x of
    the curves used (``curvemapping_minmax``: RGB all 4, Vector 3, Float 1);
    ``table``: CURVE_SAMPLES rows at x_i = min_x + i / (CURVE_SAMPLES - 1) ·
    (max_x - min_x) (float32, as Cycles computes it) of what the kernel looks
    up: RGB [R(C(x)), G(C(x)), B(C(x))], Vector [X(x), Y(x), Z(x)], Float
    [F(x)]; ``curves``: each curve in bpy order (RGB: R, G, B, C) at the same
    x_i; ``clip`` = [clip_min_x, clip_max_x]; ``extrapolate``: extend mode
    EXTRAPOLATED (else the end values hold).
    """
    def read(node, ctx):
        m = node.mapping
        if hasattr(m, "initialize"):
            m.initialize()
        m.update()
        curves = list(m.curves)
        lo, hi = _curve_range(m, 4 if composite else n)
        lo32, rng = np.float32(lo), np.float32(np.float32(hi) - np.float32(lo))
        xs = [float(lo32 + np.float32(i) / np.float32(CURVE_SAMPLES - 1) * rng)
              for i in range(CURVE_SAMPLES)]
        tables = [[float(m.evaluate(c, x)) for x in xs] for c in curves]
        if composite:
            ci = curves[3]
            table = [[float(m.evaluate(c, float(m.evaluate(ci, x)))) for c in curves[:3]]
                     for x in xs]
        else:
            table = [[t[i] for t in tables[:n]] for i in range(CURVE_SAMPLES)]
        return dict(curves=tables, table=table, range=[float(lo), float(hi)],
                    clip=[float(m.clip_min_x), float(m.clip_max_x)],
                    extend=m.extend, extrapolate=m.extend == "EXTRAPOLATED")
    return read


def _image(node, ctx):
    p = _props("interpolation", "extension", "projection", "projection_blend")(node, ctx)
    img = node.image
    p["image"] = (ctx.images.index(img, getattr(node, "image_user", None), ctx.frame,
                                   where=f"{ctx.where}: node '{node.name}'")
                  if ctx.images is not None and img is not None else -1)
    if img is not None and img.source == "SEQUENCE":
        p["frame"] = sequence_frame(getattr(node, "image_user", None), ctx.frame)
    p.update(_tex_mapping(node, ctx))
    return p


def _tex_coord(node, ctx):
    """``object``: the node's Object (its name) or None; ``object_matrix``: that object's
    world-to-object 3×4 (rows), what Cycles' NODE_TEXCO_OBJECT_WITH_TRANSFORM applies to
    the hit position for the Object output."""
    ob = getattr(node, "object", None)
    p = {"from_instancer": bool(getattr(node, "from_instancer", False)),
         "object": ob.name if ob is not None else None}
    if ob is not None:
        try:
            inv = np.linalg.inv(np.array(ob.matrix_world, np.float64))
        except np.linalg.LinAlgError:
            inv = np.eye(4)
        p["object_matrix"] = [[float(x) for x in row] for row in inv[:3]]
    return p


def _output_value(node, ctx):
    return {"value": _enum_or_value(node.outputs[0].default_value)}


def _group(node, ctx):
    return {"tree": ctx.group_tree(node)}


_NONE = _props()
_PARAMS = {
    "MATH": _props("operation", "use_clamp"),
    "VECT_MATH": _props("operation"),
    "MIX": _props("data_type", "blend_type", "clamp_factor", "clamp_result", "factor_mode"),
    "MIX_RGB": _props("blend_type", "use_clamp", "use_alpha"),
    "VALTORGB": _ramp,
    "CURVE_RGB": _curves(3, True),
    "CURVE_VEC": _curves(3, False),
    "CURVE_FLOAT": _curves(1, False),
    "MAP_RANGE": _props("data_type", "interpolation_type", "clamp"),
    "CLAMP": _props("clamp_type"),
    "TEX_IMAGE": _image,
    "TEX_ENVIRONMENT": _image,
    "TEX_SKY": _with(_texture("sky_type", "sun_disc", "sun_size", "sun_intensity", "sun_elevation",
                              "sun_rotation", "altitude", "air_density", "aerosol_density",
                              "ozone_density", "sun_direction", "turbidity", "ground_albedo"),
                     lambda node, ctx: _sky_legacy(node)),
    "TEX_COORD": _tex_coord,
    "UVMAP": _props("uv_map", "from_instancer"),
    "ATTRIBUTE": _props("attribute_type", "attribute_name"),
    "VERTEX_COLOR": _props("layer_name"),
    "NORMAL_MAP": _props("space", "uv_map"),
    "TANGENT": _props("direction_type", "axis", "uv_map"),
    "BUMP": _props("invert"),
    "MAPPING": _props("vector_type"),
    "TEX_CHECKER": _texture(),
    "TEX_GRADIENT": _texture("gradient_type"),
    "TEX_NOISE": _texture("noise_dimensions", "noise_type", "normalize"),
    "TEX_VORONOI": _texture("voronoi_dimensions", "feature", "distance", "normalize"),
    "TEX_WAVE": _texture("wave_type", "bands_direction", "rings_direction", "wave_profile"),
    "TEX_BRICK": _texture("offset", "offset_frequency", "squash", "squash_frequency"),
    "TEX_MAGIC": _texture("turbulence_depth"),
    "TEX_WHITE_NOISE": _props("noise_dimensions"),
    "BSDF_PRINCIPLED": _props("distribution", "subsurface_method"),
    "BSDF_GLOSSY": _props("distribution"),
    "BSDF_ANISOTROPIC": _props("distribution"),
    "BSDF_GLASS": _props("distribution"),
    "BSDF_REFRACTION": _props("distribution"),
    "BSDF_SHEEN": _props("distribution"),
    "BSDF_VELVET": _NONE,
    "BSDF_DIFFUSE": _NONE,
    "SEPARATE_COLOR": _props("mode"),
    "COMBINE_COLOR": _props("mode"),
    "VALUE": _output_value,
    "RGB": _output_value,
    "GROUP": _group,
}
for _t in ("SEPRGB", "COMBRGB", "SEPXYZ", "COMBXYZ", "SEPHSV", "COMBHSV", "HUE_SAT",
           "BRIGHTCONTRAST", "GAMMA", "INVERT", "RGBTOBW", "FRESNEL", "LAYER_WEIGHT",
           "NEW_GEOMETRY", "OBJECT_INFO", "LIGHT_PATH", "EMISSION", "BACKGROUND", "MIX_SHADER",
           "ADD_SHADER", "BSDF_TRANSPARENT", "BSDF_TRANSLUCENT", "HOLDOUT", "GROUP_INPUT"):
    _PARAMS[_t] = _NONE

_BASE_PROPS = None


def _generic_params(node, ctx):
    """An unlisted node type: its own enum / bool / int / float properties."""
    global _BASE_PROPS
    if _BASE_PROPS is None:
        import bpy
        _BASE_PROPS = {p.identifier for p in bpy.types.ShaderNode.bl_rna.properties}
    out = {}
    for p in node.bl_rna.properties:
        if p.identifier in _BASE_PROPS or p.type not in ("ENUM", "BOOLEAN", "INT", "FLOAT"):
            continue
        if p.type == "ENUM" and getattr(p, "is_enum_flag", False):
            continue
        v = _enum_or_value(getattr(node, p.identifier, None))
        if v is not None:
            out[p.identifier] = v
    return out


# ------------------------------------------------------------ sockets
def implicit(node, sock):
    """An input Cycles links implicitly when unlinked (Cycles' LINK_* socket flags).

    Texture Vectors (UV for images, Generated for procedurals, the direction
    for environment / sky), Normals (N) and Tangents: Blender hides their
    value (``hide_value``) and the engine's node defaults supply them.
    """
    if not getattr(sock, "hide_value", False):
        return False
    ident = sock.identifier
    return ident in _IMPLICIT_SOCKETS or (ident == "Vector" and node.type in _IMPLICIT_VECTOR)


def constant(sock):
    """An unlinked input's value: float, or a list of 3 / 4 floats; None for closures."""
    if sock.type not in _VALUE_TYPES:
        return None
    v = getattr(sock, "default_value", None)
    if v is None or isinstance(v, str):
        return None
    if isinstance(v, (bool, int, float)):
        return float(v)
    vals = [float(x) for x in v]
    if len(vals) == 2:
        vals.append(0.0)
    return vals


def _is_principled_3x(node):
    return node.type == "BSDF_PRINCIPLED" and node.inputs.get("Specular IOR Level") is None


def _principled_3x_coat(inputs):
    """A 3.x Clearcoat as Blender 4.0's versioning converts it (version_principled_bsdf_coat):
    a constant Clearcoat c → Coat Weight c / 4 with Coat IOR 1.5; a linked one keeps
    its link and gets Coat IOR 1.2 instead (which also roughly quarters the reflectance).
    Cycles 3.x's clearcoat was a different lobe (GTR1 with 0.25 c Schlick F0 0.04, added
    over the base), so a 3.x file renders as Blender 4.0+ shows it after versioning, not as
    Cycles 3.4 did: measured on a red rough Principled sphere (Clearcoat 1, roughness 0.03)
    over a grey floor in a uniform world, Clearcoat changes the sphere's mean RGB by
    (−2.0, +1.0, +5.4) % in Cycles 3.4.1 and the versioned Coat 0.25 by (+0.0, +3.4, +8.1) %
    in Cycles 5.0.1 (±0.2 %)."""
    v = inputs.get("Coat Weight")
    if v is None:
        return
    if isinstance(v, float):
        inputs["Coat Weight"] = 0.25 * v
        inputs["Coat IOR"] = 1.5
    else:
        inputs["Coat IOR"] = 1.2


def _tint_3x(t, base):
    """A 3.x float tint t → the 4.x tint colour: lerp(white, base / luminance(base), t)."""
    lum = 0.2126 * base[0] + 0.7152 * base[1] + 0.0722 * base[2]
    tint = [c / lum for c in base[:3]] if lum > 0 else [1.0, 1.0, 1.0]
    return [1.0 + (c - 1.0) * t for c in tint] + [1.0]


class _Tree:
    """Links of one node tree, indexed by the socket they end at (O(links) once)."""

    def __init__(self, tree):
        self.into = {}
        for link in tree.links:
            self.into.setdefault(link.to_socket.as_pointer(), []).append(link)

    def link(self, sock):
        """The live link into input ``sock`` or None (muted / invalid links dropped)."""
        for link in self.into.get(sock.as_pointer(), ()):
            if getattr(link, "is_muted", False) or not getattr(link, "is_valid", True):
                continue
            if not getattr(link.from_socket, "enabled", True):
                continue
            return link
        return None

    def source(self, sock):
        """(node, output socket) that feeds input ``sock`` through reroutes and muted nodes."""
        for _ in range(100000):                     # a reroute / mute cycle ends the walk
            link = self.link(sock)
            if link is None:
                return None
            node, out = link.from_node, link.from_socket
            if node.type != "REROUTE" and not node.mute:
                return node, out
            ptr = out.as_pointer()
            inner = next((il.from_socket for il in node.internal_links
                          if il.to_socket.as_pointer() == ptr), None)
            if inner is None:
                return None
            sock = inner
        return None


# ------------------------------------------------------------ the walk
class _Walk:
    def __init__(self, images, warnings, where, frame, depth=0, stack=(), cache=None):
        self.images, self.warnings, self.where, self.frame = images, warnings, where, frame
        self.depth, self.stack = depth, stack
        self.cache = {} if cache is None else cache      # group tree name → description

    def warn(self, msg):
        self.warnings.append(f"{self.where}: {msg}")

    def describe(self, tree, out_sockets):
        links = _Tree(tree)
        nodes, output, todo = {}, {}, []

        def value(sock, owner=None):
            src = links.source(sock)
            if src is None:
                return None if owner is not None and implicit(owner, sock) else constant(sock)
            node, out = src
            if node.name not in nodes:
                nodes[node.name] = None              # placeholder: emitted once
                todo.append(node)
            return [node.name, out.identifier]

        for s in out_sockets:
            v = value(s)
            if v is not None:
                output[s.identifier] = v
        while todo:
            node = todo.pop()
            nodes[node.name] = self.node(node, value)
        return {"nodes": nodes, "output": output}

    def node(self, node, value):
        self.current = node
        reader = _PARAMS.get(node.type, _generic_params)
        params = reader(node, self)
        inputs = {}
        p3x = _is_principled_3x(node)
        for s in node.inputs:
            if not getattr(s, "enabled", True) or s.type == "CUSTOM":
                continue
            ident = s.identifier
            if p3x:
                if ident in _PRINCIPLED_3X_DROPPED:
                    continue
                ident = _PRINCIPLED_3X.get(ident, ident)
            v = value(s, node)
            if v is not None:
                inputs[ident] = v
        if p3x:
            self._principled_3x_tints(node, inputs)
            _principled_3x_coat(inputs)
        return {"type": node.type, "params": params, "inputs": inputs}

    def _principled_3x_tints(self, node, inputs):
        base = inputs.get("Base Color")
        if not (isinstance(base, list) and base and isinstance(base[0], float)):
            base = [1.0, 1.0, 1.0, 1.0]            # linked base colour: the white tint
        sheen = inputs.get("Sheen Weight")
        if not isinstance(sheen, float) or sheen > 0.0:
            # 3.x's sheen is Disney's Schlick-shaped sheen over the diffuse; its socket becomes
            # Sheen Weight as in Blender 4.0's versioning, rendered by the 4.x microfiber sheen
            self.warn(f"node '{node.name}': Blender 3.x Principled sheen (a different, Schlick-based "
                      "model) is rendered as the 4.x microfiber sheen: approximate")
        for name in ("Specular Tint", "Sheen Tint"):
            v = inputs.get(name)
            if isinstance(v, float):
                inputs[name] = _tint_3x(v, base)
            elif v is not None:
                self.warn(f"node '{node.name}': Blender 3.x float '{name}' is linked: "
                          "used as a grey tint colour")

    def group_tree(self, node):
        tree = node.node_tree
        if tree is None:
            self.warn(f"node '{node.name}': the group has no node tree: outputs unlinked")
            return {"nodes": {}, "output": {}}
        key = tree.name_full if hasattr(tree, "name_full") else tree.name
        if key in self.stack:
            self.warn(f"node '{node.name}': node group '{tree.name}' contains itself "
                      f"({' > '.join(self.stack + (key,))}): outputs unlinked")
            return {"nodes": {}, "output": {}}
        if self.depth + 1 > MAX_GROUP_DEPTH:
            self.warn(f"node '{node.name}': node groups nested deeper than {MAX_GROUP_DEPTH}: "
                      "outputs unlinked")
            return {"nodes": {}, "output": {}}
        if key not in self.cache:
            sub = _Walk(self.images, self.warnings, f"{self.where}: group '{tree.name}'",
                        self.frame, self.depth + 1, self.stack + (key,), self.cache)
            out = _group_output(tree)
            socks = [s for s in out.inputs if s.type != "CUSTOM"] if out is not None else []
            self.cache[key] = sub.describe(tree, socks)
        return self.cache[key]


def _group_output(tree):
    outs = [n for n in tree.nodes if n.type == "GROUP_OUTPUT"]
    return next((n for n in outs if getattr(n, "is_active_output", False)),
                outs[0] if outs else None)


def _output_node(tree, kind):
    """Cycles' ntreeShaderOutputNode: the active output targeting ALL / CYCLES, else the first."""
    outs = [n for n in tree.nodes if n.type == kind
            and getattr(n, "target", "ALL") in ("ALL", "CYCLES")]
    return next((n for n in outs if n.is_active_output), outs[0] if outs else None)


# ------------------------------------------------------------ public
def graph_from_tree(tree, output_socket, images, warnings, where, frame=None):
    """Describe the part of node ``tree`` that feeds ``output_socket``.

    output_socket: one input socket of the tree's output node (a Material
      Output's Surface) or a list of them; their identifiers key ``output``
      (an unlinked closure socket is left out, an unlinked value socket is its
      constant).
    images: an ``image.ImageTable`` (None → every image -1); warnings: list
      appended to, each message prefixed with ``where`` ("material 'M'");
      frame: the scene frame for image sequences.
    """
    socks = list(output_socket) if isinstance(output_socket, (list, tuple)) else [output_socket]
    return _Walk(images, warnings, where, frame).describe(tree, socks)


def _input(node, identifier):
    return next((s for s in node.inputs if s.identifier == identifier), None)


def _shader_graph(idblock, kind, images, warnings, where, frame):
    tree = idblock.node_tree if _material.uses_nodes(idblock) else None
    if tree is None:
        return None
    out = _output_node(tree, kind)
    if out is None:
        warnings.append(f"{where}: no output node for Cycles: rendering black")
        return {"nodes": {}, "output": {}}
    links = _Tree(tree)
    for ident, what in (("Displacement", "displacement"), ("Volume", "volume")):
        s = _input(out, ident)
        if s is not None and links.source(s) is not None:
            warnings.append(f"{where}: {what} is not supported: ignored")
    surface = _input(out, "Surface")
    return graph_from_tree(tree, [surface] if surface is not None else [], images, warnings,
                           where, frame)


def material_graph(mat, images, warnings, frame=None):
    """The description of material ``mat``'s Surface, or None without a node tree.

    The active Material Output targeting All / Cycles is used; a linked
    Displacement or Volume adds a warning and is ignored.
    """
    if mat is None:
        return None
    return _shader_graph(mat, "OUTPUT_MATERIAL", images, warnings, f"material '{mat.name}'", frame)


def world_graph(world, images, warnings, frame=None):
    """The description of ``world``'s Surface (Background), or None without a node tree."""
    if world is None:
        return None
    return _shader_graph(world, "OUTPUT_WORLD", images, warnings, f"world '{world.name}'", frame)
