"""Export Blender's evaluated depsgraph into one ``engine.Scene``.

One module per datablock (mesh, material, light, camera, world, motion), as in
Cycles' ``blender/`` sync code.  ``export_scene`` walks
``depsgraph.object_instances`` once: matrices are copied while iterating
(the instance objects are only valid inside the iteration), each unique
evaluated mesh is read once.

Instancing: a mesh drawn by 2 or more depsgraph entries (collection, vertex /
face, particle and geometry-nodes instances of one object) becomes ONE
prototype object in the scene — its object-space triangles stored once — and
one ``engine.Scene.instances`` row (prototype id, world matrix) per entry; no
per-instance vertex arrays.  A mesh drawn once is flattened into world space
as before.  ``instancing=False`` flattens everything (the old behaviour).
With motion blur every drawn entry — flattened object or instance — gets its
world matrix sampled over the shutter: per-object deltas in
``Scene.object_motion``, per-instance deltas in ``Scene.instances.motion``
(moving instances still share their prototype's triangles).
"""
import numpy as np

from .. import _vendor
from . import camera as _camera
from . import light as _light
from . import material as _material
from . import mesh as _mesh
from . import motion as _motion
from . import world as _world
from .attributes import object_info as _object_info


def _identity(inst):
    """A key that names the same instance at another time (for motion blur)."""
    parent = inst.parent.name if inst.is_instance and inst.parent is not None else ""
    pid = tuple(inst.persistent_id) if inst.is_instance else ()
    return (inst.object.name, parent, pid)


def _hidden_for_render(inst, depsgraph):
    # A viewport depsgraph (the CLI loader) still contains objects hidden from
    # renders; a render depsgraph has already dropped them.
    # Likewise the originals of vertex / face instancing, which renders hide
    # (Blender's deg_object_hide_original).
    if getattr(depsgraph, "mode", "RENDER") != "VIEWPORT" or inst.is_instance:
        return False
    ob = inst.object.original
    parent = ob.parent
    if parent is not None and parent.instance_type in ("VERTS", "FACES"):
        return True
    return bool(getattr(ob, "hide_render", False))


def _info_row(obj, inst, matrix):
    """(21,) Object Info row: location, colour, alpha, pass index, random
    (attributes.object_info) and the world-to-object 3x4 (engine/shader/svm.py OI_*)."""
    try:
        inv = np.linalg.inv(matrix)
    except np.linalg.LinAlgError:
        inv = np.eye(4)
    return np.concatenate([_object_info(obj, inst), inv[:3, :4].reshape(-1)]).astype(np.float32)


def _gather_attributes(parts):
    """[(T_i, {key: (T_i,3,k)})] -> {key: (ΣT,3,k)}: a part without a key gets zeros
    (Cycles' value of a missing attribute)."""
    width = {}
    for _, attrs in parts:
        for k, a in attrs.items():
            width[k] = a.shape[2]
    return {k: np.concatenate([attrs[k] if k in attrs else np.zeros((n, 3, kk), np.float32)
                               for n, attrs in parts]).astype(np.float32)
            for k, kk in width.items()}


def _instance_matrices(depsgraph):
    mats = {}
    for inst in depsgraph.object_instances:
        if inst.object.type in _mesh.GEOMETRY_TYPES:
            mats[_identity(inst)] = np.array(inst.matrix_world, np.float64)
    return mats


def export_scene(depsgraph, *, frame_set=None, width=None, height=None, name=None,
                 motion_samples=_motion.MOTION_SAMPLES, instancing=True, camera=None):
    """Build an ``engine.Scene`` of the evaluated ``depsgraph``.

    frame_set(frame, subframe): how to move the depsgraph in time for motion
      blur (RenderEngine.frame_set in a render; scene.frame_set otherwise).
    width/height: override the output resolution (material previews).
    camera: an ``engine.Camera`` to use instead of the scene camera's (the viewport's).
    instancing: meshes drawn 2+ times become prototypes + instance matrices
      (module doc); False flattens every instance into world space.
    Export warnings (unsupported nodes, ...) are in ``scene.warnings``.
    """
    engine = _vendor.load_engine()
    scene = depsgraph.scene
    warnings = []
    mats = _material.MaterialTable(frame=int(scene.frame_current))
    meshes = {}                                   # unique evaluated mesh → MeshData (or None)
    parts_v, parts_t, parts_n, parts_s, parts_m, parts_o = [], [], [], [], [], []
    parts_a, infos = [], []                       # corner attributes per part; Object Info per object
    object_names, keys, light_rows = [], [], []
    entries = []                                  # (mesh key, world matrix, identity, name) per drawn mesh
    n_verts = 0

    for inst in depsgraph.object_instances:
        obj = inst.object
        t = obj.type
        if t == "LIGHT":
            if not _hidden_for_render(inst, depsgraph):
                light_rows.append(_light.light_row(obj.data, np.array(inst.matrix_world),
                                                   obj.name))
            continue
        if t not in _mesh.GEOMETRY_TYPES or not getattr(inst, "show_self", True):
            continue
        if _hidden_for_render(inst, depsgraph):
            continue
        data = obj.data
        key = (obj.name, data.as_pointer() if data is not None else 0)
        if key not in meshes:
            meshes[key] = _mesh.read_mesh(obj, mats)
        md = meshes[key]
        if md is None:
            continue
        m = np.array(inst.matrix_world, np.float64)
        name_i = (obj.name if not inst.is_instance else
                  f"{inst.parent.name if inst.parent else ''}/{obj.name}[{len(entries)}]")
        entries.append((key, m, _identity(inst), name_i, _info_row(obj, inst, m)))

    counts = {}
    for e in entries:
        counts[e[0]] = counts.get(e[0], 0) + 1
    instanced = {k for k, c in counts.items() if c >= 2} if instancing else set()
    proto_id = {}
    inst_obj, inst_mat, inst_names, inst_keys, inst_infos = [], [], [], [], []

    def add_part(md, v, tri, nrm, oid, attrs):
        nonlocal n_verts
        parts_a.append((len(tri), attrs))
        parts_v.append(v)
        parts_t.append(tri + n_verts)
        parts_n.append(nrm)
        parts_s.append(md.smooth)
        parts_m.append(md.material)
        parts_o.append(np.full(len(tri), oid, np.int32))
        n_verts += len(v)

    for key, m, ident, name_i, info in entries:
        md = meshes[key]
        if key in instanced:
            if key not in proto_id:                # the prototype: object-space data, once
                proto_id[key] = len(object_names)
                object_names.append(key[0])
                infos.append(info)
                add_part(md, md.co, md.tris, md.normals, proto_id[key], md.attrs or {})
            inst_obj.append(proto_id[key])
            inst_mat.append(m)
            inst_names.append(name_i)
            inst_keys.append((ident, m))
            inst_infos.append(info)                # its own random, location, inverse matrix
            continue
        v, tri, nrm = md.transformed(m)
        oid = len(object_names)
        object_names.append(name_i)
        infos.append(info)
        keys.append((oid, (ident, m)))
        add_part(md, v, tri, nrm, oid, md.transformed_attrs(m))

    cam = camera if camera is not None else _camera.export_camera(engine, depsgraph, scene, width, height)
    # the world's images join the materials' ImageTable before build() reads its specs
    wld = _world.export(scene.world, mats.images, warnings, int(scene.frame_current))
    lights = _light.build_lights(engine, light_rows)
    materials, graphs, images = mats.build(engine)
    warnings = mats.warnings + warnings

    cat = lambda parts, shape, dt: (np.concatenate(parts) if parts  # noqa: E731
                                    else np.zeros(shape, dt))
    kw = dict(vertices=cat(parts_v, (0, 3), np.float32),
              triangles=cat(parts_t, (0, 3), np.int32),
              normals=cat(parts_n, (0, 3, 3), np.float32),
              smooth=cat(parts_s, (0,), np.bool_),
              material=cat(parts_m, (0,), np.int32),
              object_index=cat(parts_o, (0,), np.int32))
    kw.update(shaders=graphs, images=images, attributes=_gather_attributes(parts_a) or None,
              object_info=np.array(infos, np.float32).reshape(-1, 21) if infos else None)

    inst_motion = None
    times = _motion.sample_times(scene, motion_samples) if scene.render.use_motion_blur else ()
    if len(times) > 1 and (keys or inst_keys):
        if frame_set is None:
            orig = scene.original if hasattr(scene, "original") else scene
            frame_set = lambda f, sub: orig.frame_set(f, subframe=sub)  # noqa: E731
        deltas = _motion.object_motion([k for _, k in keys] + inst_keys, lambda: _instance_matrices(depsgraph),
                                       int(scene.frame_current), times, frame_set)
        om = np.broadcast_to(np.eye(4), (len(object_names), len(times), 4, 4)).copy()  # prototypes: still
        if keys:
            om[np.array([oid for oid, _ in keys], np.int64)] = deltas[:len(keys)]
        kw["object_motion"] = om
        kw["motion_times"] = times
        inst_motion = deltas[len(keys):] if inst_keys else None
    if inst_obj:
        kw["instances"] = engine.Instances.make(object=np.array(inst_obj, np.int32),
                                                matrix=np.array(inst_mat, np.float64),
                                                names=inst_names, motion=inst_motion,
                                                object_info=np.array(inst_infos, np.float32))

    return engine.Scene(materials=materials, lights=lights, camera=cam, world=wld.color,
                        world_shader=wld.graph, world_map_resolution=wld.map_resolution,
                        object_names=object_names, name=name or scene.name,
                        warnings=warnings, **kw)
