"""Per-corner mesh attributes the node materials read, and Object Info values.

``corner_attributes`` reads an evaluated mesh's UV maps, colour attributes,
generic attributes, MikkTSpace tangents and Generated / Object coordinates
with ``foreach_get`` and gathers them per loop-triangle corner: arrays
(T, 3, k) float32 in the order of the caller's loop triangles, which the
engine interpolates with (1 − u − v, u, v) (engine/shader/README.md §4).

Keys (what ``needed_attributes`` asks for):

==================  ===  ==========================================================
key                 k    value
==================  ===  ==========================================================
``uv:NAME``         2    UV map NAME; ``uv:`` = the active *render* UV map
                         (``uv_layers[i].active_render``, Cycles' default UV)
``color:NAME``      4    colour attribute NAME (point or corner domain, byte or
                         float), linear RGBA as Cycles sees it (byte colours
                         sRGB-decoded); ``color:`` = the render colour attribute
                         (``color_attributes.default_color_name`` /
                         ``render_color_index``)
``attr:NAME``       3    any attribute NAME as Cycles' Attribute node reads it: a
                         UV map → (u, v, 0); a colour → RGB; float → (f, f, f);
                         2D → (x, y, 0); vector → xyz (point, corner or face domain)
``tangent:NAME``    4    MikkTSpace tangent of UV map NAME (``tangent:`` = render
                         UV) xyz + bitangent sign, object space unless a
                         ``matrix_world`` is given (then xyz = normalize(M₃ t),
                         sign × sign(det M₃), exact for rotation + uniform scale)
``generated``       3    Generated: (co − texspace_location + texspace_size) /
                         (2 texspace_size), 0.5 on a zero-size axis (Cycles'
                         mesh_texture_space), object space; co = the undeformed
                         positions given as ``orco`` (``undeformed_coordinates``)
``object``          3    object-space position
``normal``          3    corner normal (Blender's split normals: the face normal on
                         flat faces), object space: the Normal Map node's tangent
                         frame is built on its unnormalised interpolation, as Cycles'
==================  ===  ==========================================================

A key the mesh cannot provide (no such UV map / attribute) is left out of the
result; the engine then uses Cycles' value for a missing attribute (zero).
"""
import numpy as np

TEXTURE_GENERATED_NODES = {"TEX_NOISE", "TEX_VORONOI", "TEX_WAVE", "TEX_CHECKER", "TEX_GRADIENT",
                           "TEX_BRICK", "TEX_MAGIC", "TEX_MUSGRAVE", "TEX_GABOR"}
_DATA = {  # data_type → (foreach property, components, numpy dtype)
    "FLOAT": ("value", 1, np.float32), "INT": ("value", 1, np.int32),
    "INT8": ("value", 1, np.int32), "BOOLEAN": ("value", 1, np.bool_),
    "FLOAT2": ("vector", 2, np.float32), "INT32_2D": ("value", 2, np.int32),
    "FLOAT_VECTOR": ("vector", 3, np.float32), "FLOAT_COLOR": ("color", 4, np.float32),
    "BYTE_COLOR": ("color", 4, np.float32), "QUATERNION": ("value", 4, np.float32),
}


# ------------------------------------------------------------ which keys a graph needs
def _used_outputs(tree):
    used = set()
    values = [v for n in tree["nodes"].values() for v in n.get("inputs", {}).values()]
    values += list(tree.get("output", {}).values())
    for v in values:
        if isinstance(v, list) and len(v) == 2 and isinstance(v[0], str):
            used.add((v[0], v[1]))
    return used


def needed_attributes(graph):
    """Attribute keys (see the module table) the nodes of ``graph`` read, groups included."""
    need = set()
    _collect(graph, need, 0)
    return need


def _collect(tree, need, depth):
    if tree is None or depth > 64:
        return
    used = _used_outputs(tree)
    for name, node in tree["nodes"].items():
        t, p, inputs = node["type"], node.get("params", {}), node.get("inputs", {})

        def out(ident, name=name):
            return (name, ident) in used
        if t == "TEX_COORD" and not p.get("from_instancer"):
            if out("UV"):
                need.add("uv:")
            if out("Generated"):
                need.add("generated")
            if out("Object") and not p.get("object"):
                need.add("object")
        elif t == "UVMAP" and not p.get("from_instancer"):
            need.add("uv:" + p.get("uv_map", ""))
        elif t == "TEX_IMAGE" and not _linked(inputs.get("Vector")):
            need.add("uv:")
        elif t in TEXTURE_GENERATED_NODES and not _linked(inputs.get("Vector")):
            need.add("generated")
        elif t == "NORMAL_MAP" and p.get("space", "TANGENT") == "TANGENT":
            need.update(("tangent:" + p.get("uv_map", ""), "uv:" + p.get("uv_map", ""), "normal"))
        elif t == "TANGENT":
            if p.get("direction_type") == "UV_MAP":
                need.update(("tangent:" + p.get("uv_map", ""), "uv:" + p.get("uv_map", "")))
            else:
                need.add("generated")
        elif t == "NEW_GEOMETRY" and out("Tangent"):
            need.add("generated")
        elif t == "ATTRIBUTE" and p.get("attribute_type", "GEOMETRY") == "GEOMETRY":
            nm = p.get("attribute_name", "")
            if nm:
                need.update(("attr:" + nm, "color:" + nm))
        elif t == "VERTEX_COLOR":
            need.add("color:" + p.get("layer_name", ""))
        elif t == "GROUP":
            _collect(p.get("tree"), need, depth + 1)
        if t in ("BSDF_PRINCIPLED", "BSDF_GLOSSY", "BSDF_ANISOTROPIC") and \
                "Tangent" not in inputs and _anisotropic(inputs):
            need.add("generated")     # Cycles' default tangent: radial around Z of Generated


def _linked(v):
    return isinstance(v, list) and len(v) == 2 and isinstance(v[0], str)


def _anisotropic(inputs):
    a = inputs.get("Anisotropic", inputs.get("Anisotropy", 0.0))
    return _linked(a) or (isinstance(a, float) and a != 0.0)


# ------------------------------------------------------------ corner data
class _Mesh:
    """Lazily read per-mesh arrays shared by several keys."""

    def __init__(self, mesh, lt):
        self.mesh, self.lt = mesh, lt
        self._vi = self._co = self._poly = None

    @property
    def loop_vertex(self):
        if self._vi is None:
            self._vi = np.empty(len(self.mesh.loops), np.int32)
            self.mesh.loops.foreach_get("vertex_index", self._vi)
        return self._vi

    @property
    def co(self):
        if self._co is None:
            self._co = np.empty(len(self.mesh.vertices) * 3, np.float32)
            self.mesh.vertices.foreach_get("co", self._co)
            self._co = self._co.reshape(-1, 3)
        return self._co

    @property
    def tri_polygon(self):
        if self._poly is None:
            tris = self.mesh.loop_triangles
            if len(tris) != len(self.lt):
                self.mesh.calc_loop_triangles()
                tris = self.mesh.loop_triangles
            self._poly = np.empty(len(tris), np.int32)
            tris.foreach_get("polygon_index", self._poly)
        return self._poly

    def corners(self, per_elem, domain):
        """(T, 3, k) of a per-vertex / per-corner / per-face (N, k) array."""
        if domain == "POINT":
            return per_elem[self.loop_vertex[self.lt]]
        if domain == "CORNER":
            return per_elem[self.lt]
        if domain == "FACE":
            return np.repeat(per_elem[self.tri_polygon][:, None, :], 3, axis=1)
        return None


def render_uv_layer(mesh, name=""):
    """The UV layer named ``name``; "" → the active render UV map (Cycles' default)."""
    layers = mesh.uv_layers
    if name:
        return layers.get(name)
    return next((layer for layer in layers if layer.active_render), layers.active)


def render_color_attribute(mesh, name=""):
    """The colour attribute named ``name``; "" → the render colour attribute."""
    ca = getattr(mesh, "color_attributes", None)
    if ca is None or len(ca) == 0:
        return None
    if name:
        return ca.get(name)
    dflt = getattr(ca, "default_color_name", None)
    if dflt:
        return ca.get(dflt)
    i = getattr(ca, "render_color_index", 0)     # 3.x: index in domain order (point, corner)
    ordered = sorted(ca, key=lambda a: a.domain != "POINT")
    return ordered[i] if 0 <= i < len(ordered) else ordered[0]


def _uv(md, name):
    layer = render_uv_layer(md.mesh, name)
    if layer is None:
        return None
    buf = np.empty(len(md.mesh.loops) * 2, np.float32)
    layer.data.foreach_get("uv", buf)
    return md.corners(buf.reshape(-1, 2), "CORNER")


def _attribute_values(attr):
    """(N, k) float32 values of a bpy attribute (colours: linear RGBA) or None."""
    spec = _DATA.get(attr.data_type)
    if spec is None or attr.domain not in ("POINT", "CORNER", "FACE"):
        return None
    prop, k, dt = spec
    n = len(attr.data)
    buf = np.empty(n * k, dt)
    attr.data.foreach_get(prop, buf)
    return buf.reshape(n, k).astype(np.float32, copy=False)


def _color(md, name):
    attr = render_color_attribute(md.mesh, name)
    if attr is None:
        return None
    vals = _attribute_values(attr)
    return None if vals is None else md.corners(vals, attr.domain)


def _attr(md, name):
    if md.mesh.uv_layers.get(name) is not None:         # 3.x: UV maps are not attributes
        uv = _uv(md, name)
        return np.concatenate([uv, np.zeros(uv.shape[:2] + (1,), np.float32)], axis=2)
    attr = md.mesh.attributes.get(name)
    if attr is None:
        return None
    vals = _attribute_values(attr)
    if vals is None:
        return None
    k = vals.shape[1]
    if k == 1:
        vals = np.repeat(vals, 3, axis=1)
    elif k == 2:
        vals = np.concatenate([vals, np.zeros((len(vals), 1), np.float32)], axis=1)
    else:
        vals = vals[:, :3]
    return md.corners(np.ascontiguousarray(vals), attr.domain)


def _corner_normals(mesh):
    """(L, 3) Blender's corner normals (face normals on flat faces), object space."""
    n = np.empty(len(mesh.loops) * 3, np.float32)
    if hasattr(mesh, "corner_normals"):            # 4.1+
        mesh.corner_normals.foreach_get("vector", n)
    else:
        mesh.calc_normals_split()
        mesh.loops.foreach_get("normal", n)
    return n.reshape(-1, 3)


def generated(co, mesh):
    """Blender's Generated coordinates of object-space points ``co`` (N, 3) (Cycles' formula)."""
    loc = np.asarray(mesh.texspace_location, np.float32)
    size = np.asarray(mesh.texspace_size, np.float32)
    inv = np.where(size != 0, np.float32(0.5) / np.where(size != 0, size, 1), 0).astype(np.float32)
    off = loc * inv - np.float32(0.5)
    return (co * inv - off).astype(np.float32)


def undeformed_coordinates(obj, mesh):
    """(V, 3) float32 positions before deformation (Blender's orco) or None.

    Cycles' Generated uses the mesh's undeformed coordinates (CD_ORCO) where
    deforming modifiers or shape keys moved the vertices: an armature-posed
    character keeps its texture.  They are the original mesh's positions when
    the evaluated ``mesh`` has the same vertex count; None where modifiers
    changed the topology (array, subdivision: Cycles then reads positions or
    an interpolated orco this cannot see) or nothing deforms.
    """
    orig = getattr(obj, "original", None) or obj
    data = getattr(orig, "data", None)
    if orig.type != "MESH" or data is None or data == mesh:
        return None
    if not len(orig.modifiers) and getattr(data, "shape_keys", None) is None:
        return None
    if len(data.vertices) != len(mesh.vertices):
        return None
    co = np.empty(len(data.vertices) * 3, np.float32)
    data.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def _tangent(md, name, matrix, warnings):
    mesh = md.mesh
    layer = render_uv_layer(mesh, name)
    if layer is None:
        return None
    uvname = layer.name            # calc_tangents reallocates layers: `layer` goes stale
    L = len(mesh.loops)
    t, s = np.empty(L * 3, np.float32), np.empty(L, np.float32)
    try:
        mesh.calc_tangents(uvmap=uvname)
        mesh.loops.foreach_get("tangent", t)
        mesh.loops.foreach_get("bitangent_sign", s)
        mesh.free_tangents()
        tan = np.concatenate([t.reshape(-1, 3), s[:, None]], axis=1)[md.lt]
    except RuntimeError:                                 # n-gons: MikkTSpace on the triangles
        tan = _triangle_tangents(md, uvname)
        if tan is None:
            if warnings is not None:
                warnings.append(f"mesh '{mesh.name}': tangents of UV map '{uvname}' "
                                "could not be computed")
            return None
    if matrix is not None:
        m = np.asarray(matrix, np.float64)[:3, :3]
        v = tan[..., :3].astype(np.float64) @ m.T
        ln = np.linalg.norm(v, axis=-1, keepdims=True)
        tan[..., :3] = v / np.where(ln > 0, ln, 1)
        if np.linalg.det(m) < 0:
            tan[..., 3] = -tan[..., 3]
    return np.ascontiguousarray(tan, np.float32)


def _triangle_tangents(md, uvname):
    """MikkTSpace on a temporary mesh of the loop triangles (as Cycles does for n-gons)."""
    import bpy
    mesh, lt = md.mesh, md.lt
    T = len(lt)
    uv = _uv(md, uvname)
    smooth = np.empty(len(mesh.polygons), np.bool_)
    mesh.polygons.foreach_get("use_smooth", smooth)
    tm = bpy.data.meshes.new("illum tangents")
    try:
        tm.vertices.add(len(mesh.vertices))
        tm.vertices.foreach_set("co", md.co.ravel())
        tm.loops.add(T * 3)
        tm.loops.foreach_set("vertex_index", md.loop_vertex[lt].ravel())
        tm.polygons.add(T)
        tm.polygons.foreach_set("loop_start", np.arange(0, 3 * T, 3, dtype=np.int32))
        if "loop_total" in tm.polygons[0].bl_rna.properties and \
                not tm.polygons[0].bl_rna.properties["loop_total"].is_readonly:
            tm.polygons.foreach_set("loop_total", np.full(T, 3, np.int32))
        tm.polygons.foreach_set("use_smooth", smooth[md.tri_polygon])
        tm.update(calc_edges=True)
        tm.uv_layers.new(name=uvname).data.foreach_set("uv", uv.ravel())
        tm.calc_tangents(uvmap=uvname)
        t, s = np.empty(T * 9, np.float32), np.empty(T * 3, np.float32)
        tm.loops.foreach_get("tangent", t)
        tm.loops.foreach_get("bitangent_sign", s)
        return np.concatenate([t.reshape(T, 3, 3), s.reshape(T, 3, 1)], axis=2)
    except RuntimeError:
        return None
    finally:
        bpy.data.meshes.remove(tm)


def corner_attributes(mesh, names, matrix_world=None, loop_tri_loops=None, warnings=None,
                      orco=None):
    """{key: (T, 3, k) float32} of the keys in ``names`` the evaluated ``mesh`` has.

    loop_tri_loops: (T, 3) int loop indices of the triangles, as the caller
      read them (``loop_triangles.foreach_get("loops")``); None reads them.
    matrix_world: 4×4; only tangents use it (world-space tangents for a
      flattened mesh); None keeps them in object space (instance prototypes).
    warnings: optional list for tangents that could not be computed.
    orco: (V, 3) undeformed positions for "generated"
      (``undeformed_coordinates(obj, mesh)``); None → the mesh's positions.
    """
    if loop_tri_loops is None:
        mesh.calc_loop_triangles()
        loop_tri_loops = np.empty(len(mesh.loop_triangles) * 3, np.int32)
        mesh.loop_triangles.foreach_get("loops", loop_tri_loops)
    lt = np.asarray(loop_tri_loops, np.int64).reshape(-1, 3)
    md = _Mesh(mesh, lt)
    out = {}
    for key in sorted(names):
        kind, _, name = key.partition(":")
        if kind == "uv":
            v = _uv(md, name)
        elif kind == "color":
            v = _color(md, name)
        elif kind == "attr":
            v = _attr(md, name)
        elif kind == "tangent":
            v = _tangent(md, name, matrix_world, warnings)
        elif key == "generated":
            v = generated(md.co if orco is None else orco, mesh)[md.loop_vertex[lt]]
        elif key == "object":
            v = md.co[md.loop_vertex[lt]]
        elif key == "normal":
            v = _corner_normals(mesh)[lt]
        else:
            v = None
        if v is not None:
            out[key] = np.ascontiguousarray(v, np.float32)
    return out


# ------------------------------------------------------------ Object Info
def _hash_string(s):
    """Cycles' util/hash.h hash_string (bytes of the UTF-8 name, unsigned)."""
    i = 0
    for b in s.encode("utf-8"):
        i = (i * 37 + b) & 0xFFFFFFFF
    return i


def _rot(x, k):
    return ((x << k) | (x >> (32 - k))) & 0xFFFFFFFF


def hash_uint2(kx, ky):
    """Cycles' hash_uint2 (Bob Jenkins' lookup3 final mix)."""
    M = 0xFFFFFFFF
    a = b = c = (0xDEADBEEF + (2 << 2) + 13) & M
    a, b = (a + kx) & M, (b + ky) & M
    c = ((c ^ b) - _rot(b, 14)) & M
    a = ((a ^ c) - _rot(c, 11)) & M
    b = ((b ^ a) - _rot(a, 25)) & M
    c = ((c ^ b) - _rot(b, 16)) & M
    a = ((a ^ c) - _rot(c, 4)) & M
    b = ((b ^ a) - _rot(a, 14)) & M
    c = ((c ^ b) - _rot(b, 24)) & M
    return c


def object_random(obj, instance=None):
    """Object Info › Random as Cycles computes it (intern/cycles/blender/object.cpp).

    An instance: the depsgraph instance's ``random_id``; an object drawn
    itself: hash_uint2(hash_string(name), 0); then float(id) · 2⁻³² in float32
    (scene/object.cpp).  Equal to Cycles' value bit for bit (checked).
    """
    if instance is not None and instance.is_instance:
        rid = int(instance.random_id) & 0xFFFFFFFF
    else:
        rid = hash_uint2(_hash_string(obj.name), 0)
    return np.float32(np.float32(rid) * np.float32(1.0 / 4294967296.0))


def object_info(obj, instance=None):
    """(9,) float32 Object Info values: location xyz, color rgba, pass_index, random.

    obj: the (evaluated) object; instance: its ``depsgraph.object_instances``
    entry, read while iterating (location from its matrix, random from its
    random_id); None → the object's own matrix and name hash.
    """
    m = instance.matrix_world if instance is not None else obj.matrix_world
    loc = [m[0][3], m[1][3], m[2][3]]
    return np.array([*loc, *obj.color, float(obj.pass_index), object_random(obj, instance)],
                    np.float32)
