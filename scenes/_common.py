"""Shared helpers of the scene builders (pure bpy; no dependence on the add-on).

Every builder ``scenes/NAME.py`` defines ``build(scene=None) -> bpy.types.Scene``
and ends with ``if __name__ == "__main__": main(build, "NAME")``.  The helpers
here reset the file, make node materials, meshes from numpy arrays, cameras and
lights, and save the result.  Units are Blender's: metres, Watts, linear Rec.709.
"""
import argparse
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix, Vector


# --------------------------------------------------------------------------- reset

def begin(scene=None, name="Scene"):
    """Return the scene to build into.

    scene None: reset the file to an empty factory state
    (``read_factory_settings(use_empty=True)``) and return its one scene.
    A scene given: build into it as it is (no reset); the caller owns its state.
    """
    if scene is None:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
    scene.name = name
    return scene


def set_render(scene, width, height, frame_start=1, frame_end=1, frame_current=None):
    """Resolution at 100 %, frame range; the render engine is left to the caller."""
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    scene.frame_start, scene.frame_end = frame_start, frame_end
    scene.frame_set(frame_start if frame_current is None else frame_current)


def set_world(scene, color, strength=1.0):
    """Uniform world: Background node, radiance = color × strength."""
    world = bpy.data.worlds.new(scene.name + "_world")
    if bpy.app.version < (5, 0, 0):  # always node-based from 5.0 (use_nodes deprecated)
        world.use_nodes = True
    world.color = color[:3]
    bg = world.node_tree.nodes.get("Background")
    if bg is None:
        bg = world.node_tree.nodes.new("ShaderNodeBackground")
        out = world.node_tree.nodes.new("ShaderNodeOutputWorld")
        world.node_tree.links.new(bg.outputs[0], out.inputs[0])
    bg.inputs["Color"].default_value = (*color[:3], 1.0)
    bg.inputs["Strength"].default_value = strength
    scene.world = world
    return world


def linear_keys(obj):
    """Make every keyframe of ``obj``'s action LINEAR (the legacy F-curve list,
    or the 4.4+ slotted action's channelbag for the object's slot)."""
    action = obj.animation_data.action
    if hasattr(action, "layers") and len(action.layers) and hasattr(action, "slots"):
        from bpy_extras import anim_utils
        bag = anim_utils.action_get_channelbag_for_slot(action, obj.animation_data.action_slot)
        curves = bag.fcurves if bag is not None else []
    else:
        curves = action.fcurves
    for fc in curves:
        for kp in fc.keyframe_points:
            kp.interpolation = "LINEAR"
        fc.update()


def finish(scene):
    """Update the view layer (world matrices of new objects) and return the scene."""
    for layer in scene.view_layers:
        layer.update()
    return scene


def suggest_illum(scene, **settings):
    """Set ``scene.illum`` fields when the add-on is registered; unknown ones are skipped."""
    if not hasattr(scene, "illum"):
        return
    for key, value in settings.items():
        try:
            setattr(scene.illum, key, value)
        except (AttributeError, TypeError, ValueError):
            pass


# --------------------------------------------------------------------------- materials

def _material(name, color):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    mat.diffuse_color = (*color[:3], 1.0)  # viewport colour
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    out.location = (300, 0)
    return mat, nt, out


def diffuse(name, color, roughness=0.0):
    """Diffuse BSDF (Lambert at roughness 0): f = color / π."""
    mat, nt, out = _material(name, color)
    n = nt.nodes.new("ShaderNodeBsdfDiffuse")
    n.inputs["Color"].default_value = (*color[:3], 1.0)
    n.inputs["Roughness"].default_value = roughness
    nt.links.new(n.outputs[0], out.inputs["Surface"])
    return mat


def glossy(name, color, roughness=0.0):
    """Glossy BSDF (GGX, α = roughness²); roughness 0 is a perfect mirror."""
    mat, nt, out = _material(name, color)
    n = nt.nodes.new("ShaderNodeBsdfGlossy")
    n.inputs["Color"].default_value = (*color[:3], 1.0)
    n.inputs["Roughness"].default_value = roughness
    try:
        n.distribution = "GGX"  # single-scatter GGX: matchable without Cycles' tables
    except TypeError:
        pass
    nt.links.new(n.outputs[0], out.inputs["Surface"])
    mat.metallic, mat.roughness = 1.0, roughness
    return mat


def glass(name, color=(1.0, 1.0, 1.0), ior=1.5, roughness=0.0):
    """Glass BSDF (exact Fresnel dielectric at roughness 0)."""
    mat, nt, out = _material(name, color)
    n = nt.nodes.new("ShaderNodeBsdfGlass")
    n.inputs["Color"].default_value = (*color[:3], 1.0)
    n.inputs["IOR"].default_value = ior
    n.inputs["Roughness"].default_value = roughness
    try:
        n.distribution = "GGX"
    except TypeError:
        pass
    nt.links.new(n.outputs[0], out.inputs["Surface"])
    return mat


def emission(name, color, strength):
    """Emission: radiance = color × strength, two-sided."""
    mat, nt, out = _material(name, color)
    n = nt.nodes.new("ShaderNodeEmission")
    n.inputs["Color"].default_value = (*color[:3], 1.0)
    n.inputs["Strength"].default_value = strength
    nt.links.new(n.outputs[0], out.inputs["Surface"])
    return mat


def principled(name, color, roughness=0.5, specular=0.5, metallic=0.0):
    """Principled BSDF with the 4.x/5.0 input names."""
    mat, nt, out = _material(name, color)
    n = nt.nodes.new("ShaderNodeBsdfPrincipled")
    n.inputs["Base Color"].default_value = (*color[:3], 1.0)
    n.inputs["Roughness"].default_value = roughness
    n.inputs["Metallic"].default_value = metallic
    key = "Specular IOR Level" if "Specular IOR Level" in n.inputs else "Specular"
    n.inputs[key].default_value = specular
    nt.links.new(n.outputs[0], out.inputs["Surface"])
    mat.roughness, mat.metallic = roughness, metallic
    return mat


# --------------------------------------------------------------------------- meshes

def link(scene, obj):
    scene.collection.objects.link(obj)
    return obj


def mesh_object(scene, name, verts, faces, materials=(), material_index=None,
                smooth=False, location=(0.0, 0.0, 0.0)):
    """Object from vertices (V, 3) and faces.

    faces: an (F, k) int array (all polygons of k corners: filled with
    foreach_set, fast for millions) or a list of index sequences (from_pydata).
    material_index: (F,) ints into ``materials``; smooth: bool or (F,) bools.
    """
    me = bpy.data.meshes.new(name)
    verts = np.ascontiguousarray(verts, dtype=np.float32).reshape(-1, 3)
    if isinstance(faces, np.ndarray):
        faces = np.ascontiguousarray(faces, dtype=np.int32)
        nf, k = faces.shape
        me.vertices.add(len(verts))
        me.vertices.foreach_set("co", verts.ravel())
        me.loops.add(nf * k)
        me.loops.foreach_set("vertex_index", faces.ravel())
        me.polygons.add(nf)
        me.polygons.foreach_set("loop_start", np.arange(0, nf * k, k, dtype=np.int32))
        if bpy.app.version < (4, 0, 0):
            me.polygons.foreach_set("loop_total", np.full(nf, k, dtype=np.int32))
    else:
        me.from_pydata(verts.tolist(), [], [list(f) for f in faces])
    me.update(calc_edges=True)
    for m in materials:
        me.materials.append(m)
    nf = len(me.polygons)
    if material_index is not None:
        me.polygons.foreach_set("material_index", np.asarray(material_index, dtype=np.int32))
    flags = np.broadcast_to(np.asarray(smooth, dtype=bool), (nf,))
    me.polygons.foreach_set("use_smooth", np.ascontiguousarray(flags))
    me.update()
    obj = bpy.data.objects.new(name, me)
    obj.location = location
    return link(scene, obj)


def vertex_instancer(scene, name, points):
    """A point-only mesh object (mesh ``NAME_points``) with instance_type 'VERTS':
    every child object is drawn once per point (``points`` (N, 3))."""
    me = bpy.data.meshes.new(name + "_points")
    pts = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
    me.vertices.add(len(pts))
    me.vertices.foreach_set("co", pts.ravel())
    me.update()
    obj = link(scene, bpy.data.objects.new(name, me))
    obj.instance_type = "VERTS"
    return obj


def quad(p0, p1, p2, p3):
    """One quad's corners, listed counter-clockwise seen from the side its normal faces."""
    return np.array([p0, p1, p2, p3], dtype=np.float64)


def grid(nx, ny, size_x, size_y, height=None):
    """A regular grid on z = 0 centred at the origin: vertices (V, 3), quads (F, 4).

    height: optional function h(x, y) on arrays, displacing z.
    Quads wind counter-clockwise seen from +Z; face (i, j) has index j * nx + i.
    """
    xs = np.linspace(-size_x / 2, size_x / 2, nx + 1)
    ys = np.linspace(-size_y / 2, size_y / 2, ny + 1)
    X, Y = np.meshgrid(xs, ys)
    Z = np.zeros_like(X) if height is None else height(X, Y)
    verts = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    a = (j * (nx + 1) + i).ravel()
    faces = np.stack([a, a + 1, a + nx + 2, a + nx + 1], axis=1)
    return verts, faces


def uv_sphere(radius=1.0, segments=32, rings=16):
    """UV sphere: vertices (V, 3) and a list of quads/triangles (outward normals)."""
    verts = [(0.0, 0.0, radius)]
    for r in range(1, rings):
        th = math.pi * r / rings
        for s in range(segments):
            ph = 2 * math.pi * s / segments
            verts.append((radius * math.sin(th) * math.cos(ph),
                          radius * math.sin(th) * math.sin(ph), radius * math.cos(th)))
    verts.append((0.0, 0.0, -radius))
    south = len(verts) - 1

    def v(r, s):  # ring r in 1..rings-1
        return 1 + (r - 1) * segments + s % segments

    faces = [(0, v(1, s), v(1, s + 1)) for s in range(segments)]
    for r in range(1, rings - 1):
        faces += [(v(r, s), v(r + 1, s), v(r + 1, s + 1), v(r, s + 1)) for s in range(segments)]
    faces += [(v(rings - 1, s), south, v(rings - 1, s + 1)) for s in range(segments)]
    return np.array(verts), faces


def torus(major=1.0, minor=0.25, major_segments=48, minor_segments=24):
    """Torus around +Z: vertices (V, 3), quads (F, 4) with outward normals."""
    u = 2 * np.pi * np.arange(major_segments) / major_segments
    v = 2 * np.pi * np.arange(minor_segments) / minor_segments
    U, V = np.meshgrid(u, v, indexing="ij")
    R = major + minor * np.cos(V)
    verts = np.stack([R * np.cos(U), R * np.sin(U), minor * np.sin(V)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(major_segments), np.arange(minor_segments), indexing="ij")
    i1, j1 = (i + 1) % major_segments, (j + 1) % minor_segments
    idx = lambda a, b: (a * minor_segments + b).ravel()
    faces = np.stack([idx(i, j), idx(i1, j), idx(i1, j1), idx(i, j1)], axis=1)
    return verts, faces


def box(size=(1.0, 1.0, 1.0), center=(0.0, 0.0, 0.0), inward=False):
    """Axis-aligned box: 8 vertices and 6 quads, normals outward (or inward)."""
    sx, sy, sz = (s / 2 for s in size)
    c = np.asarray(center, dtype=np.float64)
    verts = c + np.array([[-sx, -sy, -sz], [sx, -sy, -sz], [sx, sy, -sz], [-sx, sy, -sz],
                          [-sx, -sy, sz], [sx, -sy, sz], [sx, sy, sz], [-sx, sy, sz]])
    faces = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4],
                      [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])
    if inward:
        faces = faces[:, ::-1].copy()
    return verts, faces


# --------------------------------------------------------------------------- camera, lights

def look_at_matrix(location, target, up=(0.0, 0.0, 1.0)):
    """World matrix of a camera/light at ``location`` whose local -Z points at ``target``."""
    loc, tgt = Vector(location), Vector(target)
    forward = (tgt - loc).normalized()
    right = forward.cross(Vector(up)).normalized()
    true_up = right.cross(forward)
    rot = Matrix((right, true_up, -forward)).transposed()
    return Matrix.Translation(loc) @ rot.to_4x4()


def camera(scene, location, target, lens=35.0, sensor=36.0, up=(0.0, 0.0, 1.0), name="Camera"):
    """Perspective camera looking at ``target``; becomes the scene camera."""
    cam = bpy.data.cameras.new(name)
    cam.lens, cam.sensor_width, cam.sensor_fit = lens, sensor, "AUTO"
    obj = link(scene, bpy.data.objects.new(name, cam))
    obj.matrix_world = look_at_matrix(location, target, up)
    scene.camera = obj
    return obj


def light(scene, kind, name, location, target=None, energy=10.0, color=(1.0, 1.0, 1.0),
          up=(0.0, 0.0, 1.0), **props):
    """Light of ``kind`` (POINT, SPOT, SUN, AREA); -Z aims at ``target`` when given.

    energy: Watts (POINT/SPOT/AREA) or irradiance W/m² (SUN).  ``props`` are set
    on the light datablock (shadow_soft_size, spot_size, size, size_y, shape, angle...).
    """
    data = bpy.data.lights.new(name, kind)
    data.energy, data.color = energy, color[:3]
    for key, value in props.items():
        setattr(data, key, value)
    obj = link(scene, bpy.data.objects.new(name, data))
    if target is not None:
        if abs((Vector(target) - Vector(location)).normalized().dot(Vector(up))) > 0.999:
            up = (0.0, 1.0, 0.0)
        obj.matrix_world = look_at_matrix(location, target, up)
    else:
        obj.location = location
    return obj


# --------------------------------------------------------------------------- script entry

def parse_args(default_name):
    """Arguments after ``--`` (``blender -b -P f.py -- -o x.blend``) or all of them (python f.py)."""
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    p = argparse.ArgumentParser(description=f"Build the illum scene '{default_name}' and save it.")
    p.add_argument("-o", "--output", default=default_name + ".blend",
                   help="where to save the .blend (default: ./%(default)s)")
    return p.parse_args(argv)


def save(path):
    """Save the current file as ``path`` (absolute path made; folders created)."""
    path = os.path.abspath(path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=path, check_existing=False, compress=False)
    return path


def main(build, name):
    args = parse_args(name)
    build()
    print("saved", save(args.output))
