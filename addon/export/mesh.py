"""Evaluated meshes → world-space triangles.

Every unique evaluated mesh is read ONCE with ``foreach_get`` (loop triangles,
vertex positions, corner normals, smooth flags, material slots) into
``MeshData`` in object space.  A mesh drawn once is transformed to world
space in numpy (``MeshData.transformed``); a mesh drawn 2+ times (collection,
particle, geometry-nodes instances) is stored once in object space as an
instance prototype and each instance is one matrix (export/__init__.py), never
Python per vertex.
"""
from dataclasses import dataclass

import numpy as np

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES"}


@dataclass
class MeshData:
    """One evaluated mesh in object space.

    co (V,3) float32 vertex positions; tris (T,3) int32 vertex indices;
    normals (T,3,3) float32 corner normals (Blender's split normals);
    smooth (T,) bool; material (T,) int32 ids into the scene's material table.
    attrs: {key: (T,3,k) float32} corner attributes the materials read
    (export/attributes.py), object space.
    """
    co: np.ndarray
    tris: np.ndarray
    normals: np.ndarray
    smooth: np.ndarray
    material: np.ndarray
    attrs: dict = None

    def transformed_attrs(self, matrix):
        """``attrs`` for the world-space copy of ``transformed(matrix)``: tangents
        through the matrix (renormalised, bitangent sign flipped by a mirroring
        matrix), every attribute's corners reordered with the winding."""
        if not self.attrs:
            return {}
        a = np.asarray(matrix, np.float64)[:3, :3]
        flip = np.linalg.det(a) < 0
        out = {}
        for k, v in self.attrs.items():
            if k.startswith("tangent:") and not np.array_equal(a, np.eye(3)):
                v = v.copy()
                t = v[:, :, :3].astype(np.float64) @ a.T
                t /= np.maximum(np.linalg.norm(t, axis=2, keepdims=True), 1e-300)
                v[:, :, :3] = t
                if flip:
                    v[:, :, 3] = -v[:, :, 3]
            out[k] = np.ascontiguousarray(v[:, [0, 2, 1]]) if flip else v
        return out

    def transformed(self, matrix):
        """(vertices, triangles, normals) in world space for a 4×4 ``matrix``.

        Normals use the inverse transpose; a mirroring matrix (det < 0) flips
        the winding so that counter-clockwise stays the front side.
        """
        m = np.asarray(matrix, np.float64)
        a = m[:3, :3]
        if np.array_equal(m, np.eye(4)):      # the common case of a large mesh: nothing to do
            return self.co, self.tris, self.normals
        v = (self.co.astype(np.float64) @ a.T + m[:3, 3]).astype(np.float32)
        try:
            nmat = np.linalg.inv(a)          # row vectors: n' = n · A⁻¹  ==  A⁻ᵀ n
        except np.linalg.LinAlgError:
            nmat = np.eye(3)
        gram = nmat @ nmat.T
        if np.allclose(gram, gram[0, 0] * np.eye(3), rtol=1e-9, atol=0):
            # rotation times uniform scale: unit normals stay unit after one rescale
            n = self.normals @ (nmat / np.sqrt(gram[0, 0])).astype(np.float32)
        else:
            n = self.normals.astype(np.float64) @ nmat
            ln = np.linalg.norm(n, axis=2, keepdims=True)
            n = (n / np.where(ln > 0, ln, 1.0)).astype(np.float32)
        t = self.tris
        if np.linalg.det(a) < 0:
            t = t[:, [0, 2, 1]]
            n = n[:, [0, 2, 1]]
        return v, np.ascontiguousarray(t), np.ascontiguousarray(n)


def read_mesh(obj, material_table):
    """Read the evaluated object ``obj``'s geometry (modifiers applied) → MeshData or None."""
    try:
        me = obj.to_mesh()
    except RuntimeError:
        return None
    if me is None:
        return None
    try:
        return _read(me, obj, material_table)
    finally:
        obj.to_mesh_clear()


def _read(me, obj, material_table):
    me.calc_loop_triangles()
    tris_bl = me.loop_triangles
    T, V = len(tris_bl), len(me.vertices)
    if T == 0 or V == 0:
        return None
    co = np.empty(V * 3, np.float32)
    me.vertices.foreach_get("co", co)
    tri = np.empty(T * 3, np.int32)
    tris_bl.foreach_get("vertices", tri)
    loops = np.empty(T * 3, np.int32)
    tris_bl.foreach_get("loops", loops)
    mat_idx = np.empty(T, np.int32)
    tris_bl.foreach_get("material_index", mat_idx)
    smooth = np.empty(T, np.bool_)
    tris_bl.foreach_get("use_smooth", smooth)

    n_loops = len(me.loops)
    ln = np.empty(n_loops * 3, np.float32)
    if hasattr(me, "corner_normals"):               # 4.1+
        me.corner_normals.foreach_get("vector", ln)
    else:                                           # 3.x: split normals on demand
        me.calc_normals_split()
        me.loops.foreach_get("normal", ln)
    normals = ln.reshape(-1, 3)[loops].reshape(T, 3, 3)
    t3 = tri.reshape(T, 3)
    # Zero-length corner normals (degenerate faces) → face normal, so validation passes.
    bad_rows = np.nonzero((np.einsum("tck,tck->tc", normals, normals) < 1e-24).any(axis=1))[0]
    if bad_rows.size:
        c = co.reshape(-1, 3).astype(np.float64)
        tb = t3[bad_rows]
        fn = np.cross(c[tb[:, 1]] - c[tb[:, 0]], c[tb[:, 2]] - c[tb[:, 0]])
        fl = np.linalg.norm(fn, axis=1, keepdims=True)
        fn = np.where(fl > 0, fn / np.where(fl > 0, fl, 1), np.array([0.0, 0.0, 1.0]))
        sub = normals[bad_rows]
        zero = np.einsum("tck,tck->tc", sub, sub) < 1e-24
        sub[zero] = np.broadcast_to(fn[:, None, :], sub.shape)[zero]
        normals[bad_rows] = sub

    slots = [s.material for s in obj.material_slots] or [None]
    if not any(m is not None for m in slots) and len(me.materials):
        slots = list(me.materials)
    ids = np.array([material_table.index(m) for m in slots], np.int32)
    material = ids[np.clip(mat_idx, 0, len(ids) - 1)]
    need = set()
    for i in np.unique(material):
        need |= material_table.needed[int(i)]
    attrs = {}
    if need:
        from . import attributes as _attributes
        attrs = _attributes.corner_attributes(
            me, need, None, loops.reshape(T, 3), material_table.warnings,
            orco=_attributes.undeformed_coordinates(obj, me))
    return MeshData(co.reshape(V, 3), np.ascontiguousarray(t3), np.ascontiguousarray(normals, np.float32),
                    smooth, material, attrs)
