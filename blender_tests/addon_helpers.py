"""Small scene-building helpers for the add-on tests (pure bpy)."""
import math

import bpy
import numpy as np


def link(obj, scene=None):
    (scene or bpy.context.scene).collection.objects.link(obj)
    return obj


def mesh_object(name, verts, faces, scene=None):
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(v) for v in verts], [], [tuple(f) for f in faces])
    me.update()
    return link(bpy.data.objects.new(name, me), scene)


def cube(name="Cube", size=1.0, location=(0, 0, 0), scene=None):
    h = size / 2
    v = [(x, y, z) for x in (-h, h) for y in (-h, h) for z in (-h, h)]
    f = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    ob = mesh_object(name, v, f, scene)
    ob.location = location
    return ob


def plane(name="Plane", size=2.0, location=(0, 0, 0), scene=None):
    h = size / 2
    ob = mesh_object(name, [(-h, -h, 0), (h, -h, 0), (h, h, 0), (-h, h, 0)], [(0, 1, 2, 3)], scene)
    ob.location = location
    return ob


def camera(location=(0, -6, 0), rotation=(math.pi / 2, 0, 0), scene=None, **data):
    cd = bpy.data.cameras.new("Cam")
    for k, v in data.items():
        setattr(cd, k, v)
    ob = link(bpy.data.objects.new("Cam", cd), scene)
    ob.location, ob.rotation_euler = location, rotation
    (scene or bpy.context.scene).camera = ob
    return ob


def light(kind="POINT", location=(0, 0, 3), scene=None, **data):
    ld = bpy.data.lights.new("L_" + kind, kind)
    for k, v in data.items():
        setattr(ld, k, v)
    ob = link(bpy.data.objects.new("L_" + kind, ld), scene)
    ob.location = location
    return ob


def empty_material(name):
    """(material, node tree, Material Output): only the output node (5.0 starts with a
    Principled BSDF)."""
    m = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        if n.type != "OUTPUT_MATERIAL":
            nt.nodes.remove(n)
    return m, nt, next(n for n in nt.nodes if n.type == "OUTPUT_MATERIAL")


def node_material(name, node_type, **inputs):
    """A material whose output is one shader node with ``inputs`` set."""
    m, nt, out = empty_material(name)
    node = nt.nodes.new(node_type)
    for k, v in inputs.items():
        node.inputs[k].default_value = v
    nt.links.new(node.outputs[0], out.inputs["Surface"])
    return m, node


def world(color, strength=1.0, scene=None):
    w = bpy.data.worlds.new("W")
    if bpy.app.version < (5, 0, 0):
        w.use_nodes = True
    bg = w.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*color, 1.0)
    bg.inputs["Strength"].default_value = strength
    (scene or bpy.context.scene).world = w
    return w


def cube_on_plane(sc, mode, samples):
    """The render tests' small scene: a cube on a plane lit by a point light under a grey
    world, seen from the front; ``sc.illum`` set to ``mode`` at ``samples``."""
    camera(location=(0, -5, 1), rotation=(math.radians(80), 0, 0))
    cube()
    plane(size=8, location=(0, 0, -0.5))
    light("POINT", location=(2, -2, 3), energy=500.0)
    world((0.2, 0.2, 0.2))
    sc.illum.mode = mode
    sc.illum.samples = samples
    return sc


def export(scene=None):
    from addon.export import export_scene
    bpy.context.view_layer.update()
    return export_scene(bpy.context.evaluated_depsgraph_get())


def blender_corner_normals(me):
    """(L,3) Blender's own corner normals of a mesh (5.0 or 3.x API)."""
    n = np.empty(len(me.loops) * 3, np.float32)
    if hasattr(me, "corner_normals"):
        me.corner_normals.foreach_get("vector", n)
    else:
        me.calc_normals_split()
        me.loops.foreach_get("normal", n)
    return n.reshape(-1, 3)


def exr_output(sc, path):
    """Render output: 32-bit OpenEXR at ``path`` (Blender 5's media_type set where it exists)."""
    st = sc.render.image_settings
    if hasattr(st, "media_type"):
        st.media_type = "IMAGE"
    st.file_format, st.color_depth = "OPEN_EXR", "32"
    sc.render.filepath = str(path)


def load_pixels(path):
    """(H, W, C) float32 pixels of an image file, bottom row first (Blender's order)."""
    img = bpy.data.images.load(str(path))
    px = np.array(img.pixels[:], np.float32).reshape(img.size[1], img.size[0], img.channels)
    bpy.data.images.remove(img)
    return px



def fake_panel(cls, layout):
    """A stand-in ``self`` for calling ``cls.draw(panel, context)`` with a recording layout
    (the panel's declared attributes, ``layout`` and ``_layout()``)."""
    import types
    ns = types.SimpleNamespace(layout=layout, **{k: getattr(cls, k) for k in ("OPTIONS_PANEL", "FIELDS", "OPERATOR")
                                                 if hasattr(cls, k)})
    ns._layout = lambda: layout
    return ns
