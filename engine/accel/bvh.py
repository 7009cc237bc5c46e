"""The BVH object: build once from a triangle mesh, trace batches of rays."""
import time

import numba
import numpy as np

from . import build as _build
from . import offset as _offset
from . import traverse as _traverse
from . import wide as _wide


def _aligned_node_buffer(n_nodes, words=16):
    """(words * n_nodes,) uint32 buffer starting on a 64-byte boundary."""
    raw = np.zeros(words * n_nodes + 16, np.uint32)
    skip = (-raw.ctypes.data % 64) // 4
    return raw[skip:skip + words * n_nodes]


class BVH:
    """Bounding volume hierarchy over a triangle mesh.

    Attributes
    ----------
    data : tuple of arrays (nf, ni, tri, prim_map), the one argument the njit
        kernels ``traverse.closest_hit`` / ``traverse.any_hit`` take: nf / ni
        hold the binary tree (traverse.py layout; closest hit walks it) and,
        from ni[traverse.WIDE_AT], its 4-wide collapse (wide.py; any hit);
        nf[offset.RAY_SCALE_AT] the ray scale of its triangles' box (offset.py).
    build_seconds : float, wall time of ``build_bvh`` (binary build + collapse).
    node_count : int, binary inner nodes (each holds two child boxes).
    triangle_count : int.
    """

    def __init__(self, data, build_seconds, node_count, triangle_count):
        self.data = data
        self.build_seconds = build_seconds
        self.node_count = node_count
        self.triangle_count = triangle_count

    @staticmethod
    def _rays(origins, directions, tmax):
        o = np.ascontiguousarray(origins, dtype=np.float32).reshape(-1, 3)
        d = np.ascontiguousarray(directions, dtype=np.float32).reshape(-1, 3)
        if o.shape != d.shape:
            raise ValueError(f"origins {o.shape} and directions {d.shape} differ in shape")
        tm = np.ascontiguousarray(np.broadcast_to(np.asarray(tmax, np.float32), (o.shape[0],)))
        return o, d, tm

    def intersect(self, origins, directions, tmax=np.inf):
        """Closest hits of rays o + t d with 0 < t < tmax.

        origins, directions : (N, 3) float (directions need not be unit; t is
            in units of |d|). tmax : scalar or (N,).
        Returns t (N,) float32 (inf on a miss), prim (N,) int32 original
        triangle index (-1 on a miss), u, v (N,) float32 barycentrics with
        hit = (1-u-v) v0 + u v1 + v v2.
        """
        return batch_closest(_traverse.intersect_batch, self.data, origins, directions, tmax)

    def occluded(self, origins, directions, tmax=np.inf):
        """(N,) bool: True where some triangle is hit with 0 < t < tmax."""
        return batch_occluded(_traverse.occluded_batch, self.data, origins, directions, tmax)


def batch_closest(kernel, data, origins, directions, tmax):
    """``BVH.intersect`` through a batch kernel ``kernel(data, o, d, tmax, t, prim, u, v)``
    (the BVH's, or a structure's of accel/structures.py): rays checked and cast, outputs
    allocated, the kernel run where there are rays."""
    o, d, tm = BVH._rays(origins, directions, tmax)
    n = o.shape[0]
    t = np.empty(n, np.float32)
    prim = np.empty(n, np.int32)
    u = np.empty(n, np.float32)
    v = np.empty(n, np.float32)
    if n:
        kernel(data, o, d, tm, t, prim, u, v)
    return t, prim, u, v


def batch_occluded(kernel, data, origins, directions, tmax):
    """``BVH.occluded`` through a batch kernel ``kernel(data, o, d, tmax, out)``."""
    o, d, tm = BVH._rays(origins, directions, tmax)
    out = np.empty(o.shape[0], np.bool_)
    if o.shape[0]:
        kernel(data, o, d, tm, out)
    return out


def build_bvh(vertices, triangles):
    """Binned-SAH BVH over triangles (T, 3) int indexing vertices (V, 3) float
    (build.py), with a 4-wide copy collapsed from it (wide.py) for any-hit rays.

    Triangles of zero area (exactly, in float64 from the float32 vertices) or
    with non-finite vertices are left out of the tree: they are never hit.
    Raises ValueError on out-of-range indices.
    """
    t0 = time.perf_counter()
    verts = np.ascontiguousarray(vertices, dtype=np.float32).reshape(-1, 3)
    tris = np.ascontiguousarray(triangles, dtype=np.int32).reshape(-1, 3)
    n_tri = tris.shape[0]
    if n_tri >= (1 << 27):
        raise ValueError(f"triangles: {n_tri} exceeds the 2**27 a leaf reference can address")
    if n_tri and (tris.min() < 0 or tris.max() >= verts.shape[0]):
        bad = int(np.flatnonzero((tris < 0).any(1) | (tris >= verts.shape[0]).any(1))[0])
        raise ValueError(f"triangles[{bad}] = {tris[bad].tolist()} indexes outside "
                         f"the {verts.shape[0]} vertices")
    keep = np.empty(n_tri, np.bool_)
    _build.usable_triangles(verts, tris, keep)
    order = np.flatnonzero(keep).astype(np.int32) if not keep.all() else \
        np.arange(n_tri, dtype=np.int32)
    n_used = order.shape[0]
    pb = np.empty(6 * n_used, np.float32)
    _build.prim_bounds(verts, tris, order, pb)
    # binary tree (closest hit) and its 4-wide collapse (any hit) in one buffer
    bbuf = np.zeros(16 * max(n_used, 1), np.uint32)
    n_bin = _build.build_tree(pb, order, bbuf.view(np.float32), bbuf.view(np.int32),
                              numba.get_num_threads())
    wbuf = np.zeros(_wide.NODE_WORDS * (n_bin + 2), np.uint32)
    n_wide = _wide.collapse(bbuf.view(np.float32), bbuf.view(np.int32),
                            wbuf.view(np.float32), wbuf.view(np.int32))
    wb = -(-16 * n_bin // _wide.NODE_WORDS) * _wide.NODE_WORDS   # 128-byte aligned
    buf = _aligned_node_buffer(1, wb + _wide.NODE_WORDS * n_wide)
    buf[:16 * n_bin] = bbuf[:16 * n_bin]
    buf[wb:] = wbuf[:_wide.NODE_WORDS * n_wide]
    del bbuf, wbuf
    nf = buf.view(np.float32)
    ni = buf.view(np.int32)
    ni[_traverse.WIDE_AT] = wb
    # the scene-scaled ray offset (offset.py) from the root box, the union of its two children
    nf[_offset.RAY_SCALE_AT] = _offset.ray_scale(np.minimum(nf[0:3], nf[6:9]), np.maximum(nf[3:6], nf[9:12]))
    n_nodes = n_bin
    tri = np.empty(9 * n_used, np.float32)
    _build.gather_triangles(verts, tris, order, tri)
    data = (nf, ni, tri, order)
    return BVH(data, time.perf_counter() - t0, n_nodes, n_tri)
