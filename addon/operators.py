"""Operators of the Illum add-on.

``ILLUM_OT_bake_radiosity`` ("Bake Radiosity to Vertex Colors"): export the
evaluated scene, solve radiosity with the Radiosity panel's settings (a cached
solution is reused, as in a render), and write the per-corner radiance
(``engine.radiosity.bake_vertex_colors``: B / π, linear) into a FLOAT_COLOR
CORNER colour attribute named ``IllumRadiosity`` on every exported mesh object.

Mapping back: ``export_scene`` concatenates the loop triangles of each
evaluated object (``depsgraph.object_instances`` order, ``Scene.object_index``
names the part; degenerate triangles are dropped by ``engine.Scene``, a
mirroring matrix swaps corners 1 and 2).  The bake re-reads each real mesh
object's evaluated loop triangles, repeats those two steps, and writes the
colours at the triangles' loop indices of the ORIGINAL mesh — only where the
evaluated mesh has the original's topology (no generating modifiers).
Instances (collections, particles, geometry nodes) and non-mesh geometry are
skipped and listed in the report.
"""
import importlib
import time
import traceback

import bpy
import numpy as np

from . import _vendor

ATTRIBUTE = "IllumRadiosity"


def _loop_triangles(me):
    """(T,3) vertex indices and (T,3) loop indices of ``me``'s loop triangles."""
    me.calc_loop_triangles()
    T = len(me.loop_triangles)
    vi = np.empty(T * 3, np.int32)
    li = np.empty(T * 3, np.int32)
    me.loop_triangles.foreach_get("vertices", vi)
    me.loop_triangles.foreach_get("loops", li)
    return vi.reshape(T, 3), li.reshape(T, 3)


def _colour_attribute(me):
    attr = me.color_attributes.get(ATTRIBUTE)
    if attr is not None and (attr.domain != 'CORNER' or attr.data_type != 'FLOAT_COLOR'):
        me.color_attributes.remove(attr)
        attr = None
    if attr is None:
        attr = me.color_attributes.new(ATTRIBUTE, 'FLOAT_COLOR', 'CORNER')
    return attr


def bake_objects(depsgraph, sc, colours):
    """Write ``colours`` ((T,3,3) per exported triangle) onto the real mesh objects of
    the exported scene ``sc``.  Returns (baked object names, skipped 'name: why')."""
    from .export import mesh as _mesh
    from .export.material import MaterialTable
    scene_mod = importlib.import_module("engine.scene")
    baked, skipped = [], []
    oidx = np.asarray(sc.object_index)
    for oid, name in enumerate(sc.object_names):
        sel = np.nonzero(oidx == oid)[0]
        ob = bpy.data.objects.get(name)
        if ob is None:                  # the exporter names instances 'parent/object[k]'
            skipped.append(f"{name}: instance")
            continue
        if ob.type != 'MESH':
            skipped.append(f"{name}: {ob.type.lower()}, not a mesh")
            continue
        if ob.data.library is not None:
            skipped.append(f"{name}: linked mesh")
            continue
        ob_eval = ob.evaluated_get(depsgraph)
        md = _mesh.read_mesh(ob_eval, MaterialTable())
        if md is None:
            skipped.append(f"{name}: no triangles")
            continue
        m = np.array(ob_eval.matrix_world, np.float64)
        v, tri, _ = md.transformed(m)
        keep = scene_mod._nondegenerate(np.ascontiguousarray(v), np.ascontiguousarray(tri))
        if int(keep.sum()) != len(sel):
            skipped.append(f"{name}: {len(sel)} exported triangles, {int(keep.sum())} read back")
            continue
        me = ob.data
        _, loops = _loop_triangles(me)
        me_eval = ob_eval.to_mesh()
        try:
            _, loops_eval = _loop_triangles(me_eval)
        finally:
            ob_eval.to_mesh_clear()
        if loops.shape != loops_eval.shape or not np.array_equal(loops, loops_eval):
            skipped.append(f"{name}: modifiers change the topology")
            continue
        c = np.asarray(colours[sel], np.float32)            # engine corner order
        if np.linalg.det(m[:3, :3]) < 0:
            c = c[:, [0, 2, 1]]                             # the exporter swapped corners 1, 2
        rgba = np.zeros((len(me.loops), 4), np.float32)
        rgba[:, 3] = 1.0
        rgba[loops[keep].ravel(), :3] = c.reshape(-1, 3)
        attr = _colour_attribute(me)
        attr.data.foreach_set("color", rgba.ravel())
        try:
            me.color_attributes.active_color = attr
        except (AttributeError, TypeError):
            pass
        me.update()
        baked.append(name)
    return baked, skipped


class ILLUM_OT_bake_radiosity(bpy.types.Operator):
    """Solve radiosity for the scene and store the radiance per face corner in the
    "IllumRadiosity" colour attribute of each mesh object"""
    bl_idname = "illum.bake_radiosity"
    bl_label = "Bake Radiosity to Vertex Colors"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and hasattr(context.scene, "illum")

    def execute(self, context):
        from .export import export_scene
        from .properties import mode_options
        t0 = time.perf_counter()
        try:
            _vendor.load_engine()
            rad = importlib.import_module("engine.radiosity")
            depsgraph = context.evaluated_depsgraph_get()
            sc = export_scene(depsgraph, instancing=False)   # patches are per instance
            if sc.triangle_count == 0:
                self.report({'ERROR'}, "Illum: nothing to bake (the scene has no triangles)")
                return {'CANCELLED'}
            sol = rad.solve_scene(sc, None, mode_options(context.scene.illum, "RADIOSITY"))   # any mode
            if sol is None:
                self.report({'ERROR'}, "Illum: radiosity bake cancelled")
                return {'CANCELLED'}
            colours = rad.bake_vertex_colors(sc, sol)
            baked, skipped = bake_objects(depsgraph, sc, colours)
        except Exception as exc:  # never let an exception reach Blender
            traceback.print_exc()
            self.report({'ERROR'}, f"Illum: bake failed: {type(exc).__name__}: {exc}")
            return {'CANCELLED'}
        dt = time.perf_counter() - t0
        reused = " (reused solution)" if sol.stats.get("reused") else ""
        msg = (f"Illum: baked {sol.patches.count} patches into '{ATTRIBUTE}' on "
               f"{len(baked)} object(s) in {dt:.2f}s{reused}")
        if skipped:
            msg += "; skipped " + ", ".join(skipped)
        if not baked:
            self.report({'ERROR'}, msg)
            return {'CANCELLED'}
        self.report({'INFO'}, msg)
        return {'FINISHED'}


_classes = (ILLUM_OT_bake_radiosity,)


def register():
    for c in _classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
