"""The chapter's acceleration structures side by side: brute force
(brute.py), a uniform grid (grid.py), an octree (octree.py) and the BVH
(bvh.py), built from the same mesh and traced through one interface.

``build_structure(kind, vertices, triangles)`` with kind in ``KINDS`` returns
an object with ``intersect(origins, directions, tmax)`` -> (t, prim, u, v)
and ``occluded(...)`` -> bool, exactly as ``BVH`` (for "bvh" it is the BVH),
plus ``build_seconds`` and ``triangle_count``.  All four use the same
watertight triangle test on the same float32 triangles, so they find the same
closest t bit for bit; only the triangle among equally near ones may differ
(tests/test_accel_structures.py).  bench/accel_structures.py measures rays/s
against triangle count: the O(n·m) of brute force against O(m log n).

The renderer itself always uses the BVH; these exist to measure the claim.
"""
import time

import numba
import numpy as np
from numba import njit, prange

from . import brute as _brute
from . import build as _build
from . import grid as _grid
from . import octree as _octree
from .bvh import batch_closest, batch_occluded, build_bvh
from .traverse import CHUNK

KINDS = ("brute", "grid", "octree", "bvh")


@njit(cache=True, parallel=True, error_model="numpy")
def _brute_closest(data, o, d, tmax, t_out, prim_out, u_out, v_out):
    """brute.closest_hit for rays o[i] + t d[i], t < tmax[i]."""
    n = o.shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            t, p, u, v = _brute.closest_hit(data, o[i, 0], o[i, 1], o[i, 2],
                                           d[i, 0], d[i, 1], d[i, 2], tmax[i])
            t_out[i] = t
            prim_out[i] = p
            u_out[i] = u
            v_out[i] = v


@njit(cache=True, parallel=True, error_model="numpy")
def _brute_occluded(data, o, d, tmax, out):
    """brute.any_hit for rays o[i] + t d[i], t < tmax[i]."""
    n = o.shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            out[i] = _brute.any_hit(data, o[i, 0], o[i, 1], o[i, 2],
                                    d[i, 0], d[i, 1], d[i, 2], tmax[i])


@njit(cache=True, parallel=True, error_model="numpy")
def _grid_closest(data, o, d, tmax, t_out, prim_out, u_out, v_out):
    """grid.closest_hit for rays o[i] + t d[i], t < tmax[i]."""
    n = o.shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            t, p, u, v = _grid.closest_hit(data, o[i, 0], o[i, 1], o[i, 2],
                                           d[i, 0], d[i, 1], d[i, 2], tmax[i])
            t_out[i] = t
            prim_out[i] = p
            u_out[i] = u
            v_out[i] = v


@njit(cache=True, parallel=True, error_model="numpy")
def _grid_occluded(data, o, d, tmax, out):
    """grid.any_hit for rays o[i] + t d[i], t < tmax[i]."""
    n = o.shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            out[i] = _grid.any_hit(data, o[i, 0], o[i, 1], o[i, 2],
                                    d[i, 0], d[i, 1], d[i, 2], tmax[i])


@njit(cache=True, parallel=True, error_model="numpy")
def _octree_closest(data, o, d, tmax, t_out, prim_out, u_out, v_out):
    """octree.closest_hit for rays o[i] + t d[i], t < tmax[i]."""
    n = o.shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            t, p, u, v = _octree.closest_hit(data, o[i, 0], o[i, 1], o[i, 2],
                                           d[i, 0], d[i, 1], d[i, 2], tmax[i])
            t_out[i] = t
            prim_out[i] = p
            u_out[i] = u
            v_out[i] = v


@njit(cache=True, parallel=True, error_model="numpy")
def _octree_occluded(data, o, d, tmax, out):
    """octree.any_hit for rays o[i] + t d[i], t < tmax[i]."""
    n = o.shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            out[i] = _octree.any_hit(data, o[i, 0], o[i, 1], o[i, 2],
                                    d[i, 0], d[i, 1], d[i, 2], tmax[i])


_KERNELS = {"brute": (_brute_closest, _brute_occluded), "grid": (_grid_closest, _grid_occluded),
            "octree": (_octree_closest, _octree_occluded)}


class Structure:
    """Brute force, grid or octree over a triangle mesh, with BVH's interface.

    Attributes
    ----------
    kind : "brute", "grid" or "octree".
    data : the tuple the njit per-ray functions ``<kind>.closest_hit(data, ...)``
        / ``<kind>.any_hit(data, ...)`` take (layouts in brute.py, grid.py, octree.py).
    build_seconds : float, wall time of the build.
    triangle_count : int.
    cells : int, grid cells or octree nodes (0 for brute force).
    references : int, triangle entries over all cells (duplicates counted).
    """

    def __init__(self, kind, data, build_seconds, triangle_count, cells, references):
        self.kind = kind
        self.data = data
        self.build_seconds = build_seconds
        self.triangle_count = triangle_count
        self.cells = cells
        self.references = references

    def intersect(self, origins, directions, tmax=np.inf):
        """Closest hits, as ``BVH.intersect``: t (N,) float32 (inf on a miss),
        prim (N,) int32 (-1 on a miss), u, v (N,) float32."""
        return batch_closest(_KERNELS[self.kind][0], self.data, origins, directions, tmax)

    def occluded(self, origins, directions, tmax=np.inf):
        """(N,) bool: True where some triangle is hit with 0 < t < tmax."""
        return batch_occluded(_KERNELS[self.kind][1], self.data, origins, directions, tmax)


def _triangles(vertices, triangles):
    """float32 vertices, int32 triangles, the leaf order (usable triangles, as
    build_bvh keeps them), their boxes (6T,) float32 and the (9T,) vertex array."""
    verts = np.ascontiguousarray(vertices, dtype=np.float32).reshape(-1, 3)
    tris = np.ascontiguousarray(triangles, dtype=np.int32).reshape(-1, 3)
    if tris.shape[0] and (tris.min() < 0 or tris.max() >= verts.shape[0]):
        bad = int(np.flatnonzero((tris < 0).any(1) | (tris >= verts.shape[0]).any(1))[0])
        raise ValueError(f"triangles[{bad}] = {tris[bad].tolist()} indexes outside "
                         f"the {verts.shape[0]} vertices")
    keep = np.empty(tris.shape[0], np.bool_)
    _build.usable_triangles(verts, tris, keep)
    order = np.flatnonzero(keep).astype(np.int32)
    pb = np.empty(6 * order.shape[0], np.float32)
    _build.prim_bounds(verts, tris, order, pb)
    tri = np.empty(9 * order.shape[0], np.float32)
    _build.gather_triangles(verts, tris, order, tri)
    return order, pb, tri


def _mesh_box(pb):
    """(lo (3,), hi (3,)) float64 of the triangle boxes; the unit cube when there are none."""
    if pb.shape[0] == 0:
        return np.zeros(3), np.ones(3)
    b = pb.reshape(-1, 6).astype(np.float64)
    return b[:, :3].min(0), b[:, 3:].max(0)


def build_brute_force(vertices, triangles):
    """All triangles in one list (brute.py)."""
    t0 = time.perf_counter()
    order, pb, tri = _triangles(vertices, triangles)
    return Structure("brute", (tri, order), time.perf_counter() - t0, len(triangles), 0, len(order))


def build_grid(vertices, triangles):
    """Uniform grid, about grid.DENSITY cells per triangle (grid.py)."""
    t0 = time.perf_counter()
    order, pb, tri = _triangles(vertices, triangles)
    lo, hi, res = _grid.grid_shape(*_mesh_box(pb), order.shape[0])
    box = np.concatenate([lo, hi])
    cell = (hi - lo) / res
    n_cells = int(np.prod(res.astype(np.int64)))
    start = np.zeros(n_cells + 1, np.int32)
    ids = np.empty(0, np.int32)
    _grid.fill_cells(pb, box, cell, res, start, ids, True)
    np.cumsum(start, out=start)
    ids = np.empty(int(start[-1]), np.int32)
    offs = start[:-1].copy()
    _grid.fill_cells(pb, box, cell, res, offs, ids, False)
    data = (tri, order, box, cell, res, start, ids)
    return Structure("grid", data, time.perf_counter() - t0, len(triangles), n_cells, ids.shape[0])


def build_octree(vertices, triangles):
    """Octree split at cell centres (octree.py)."""
    t0 = time.perf_counter()
    order, pb, tri = _triangles(vertices, triangles)
    lo, hi = _mesh_box(pb)
    pad = _octree.PAD * max(float((hi - lo).max()), 1e-30)
    # the root is the padded mesh box; triangle boxes are padded the same
    root = np.concatenate([lo - 2 * pad, hi + 2 * pad])
    pbp = pb.astype(np.float64).reshape(-1, 6)
    pbp[:, :3] -= pad
    pbp[:, 3:] += pad
    boxes, child, start, ids = _octree.build_cells(pbp.ravel(), root)
    data = (tri, order, boxes, child, start, ids)
    return Structure("octree", data, time.perf_counter() - t0, len(triangles), child.shape[0], ids.shape[0])


def build_structure(kind, vertices, triangles):
    """The structure ``kind`` (one of KINDS) over the mesh; "bvh" is build_bvh's BVH."""
    builders = {"brute": build_brute_force, "grid": build_grid, "octree": build_octree, "bvh": build_bvh}
    if kind not in builders:
        raise ValueError(f"build_structure: kind {kind!r} is not one of {', '.join(KINDS)}")
    return builders[kind](vertices, triangles)
