"""Two-level instancing: a top-level BVH over instances, one BVH per prototype.

``SceneAccel.build(scene)`` (duck-typed: vertices, triangles, object_index,
instances) makes

* ``base``: the BVH of the non-instanced triangles (prototype triangles are
  made degenerate, which ``build_bvh`` leaves out, so its primitive map still
  returns global triangle indices — the trick engine/motion.py uses);
* ``protos``: a ``numba.typed.List`` of ``BVH.data`` tuples, one per
  prototype object, built over that object's triangles in its stored frame,
  with the primitive map rewritten to GLOBAL triangle indices;
* ``top``: a BVH over the instances' world boxes (the binned-SAH builder run
  on one box per instance; its leaves reference instance ids through the
  primitive map, its triangle array is unused);
* ``imats`` (N, 24) float64 rows (engine/accel/xform.py layout) and
  ``iproto`` (N,) int32: instance → slot in ``protos``.

``SceneAccel.data`` = (base, top, protos, imats, iproto) is the one argument
of the njit traversals ``closest`` / ``occluded``.  A ray enters an instance
through the inverse matrix with its direction NOT renormalised, so hit
distances are comparable across instances and the base geometry; the hit is
reported as (t, prim, u, v, instance) with prim the global triangle index
(into the prototype's stored triangles) and instance -1 for the base
geometry.  Without instances ``closest`` is ``closest_hit`` on the base BVH
plus one branch.

Instance boxes are the prototype box's 8 corners through the matrix in
float64, widened by a relative 1e-6 of their size and position and rounded
outwards to float32: the hit a prototype BVH finds from the transformed
(float32-rounded) ray can lie a few ulps outside the exact world box, and
the box test must never cull it (the slab test's own robustness margins
are those of traverse.py).
"""
import time

import numba as nb
import numpy as np
from numba.core import types
from numba.extending import overload
from numba.typed import List

from . import build as _build
from .bvh import _aligned_node_buffer, build_bvh
from .intrinsics import stack_f32, stack_i32
from .offset import ray_scale, set_ray_scale
from .traverse import (NO_REF, _cull, any_hit, any_hit_inline, box_setup, closest_hit,
                       closest_hit_inline, origin_slack, pop_within, visit_node)
from .triangle import F32_INF, F32_ZERO
from .xform import inverse_affine, pack_affine, xform_point, xform_vector
from .._jit import INLINE, IR_INLINING

BOX_PAD = 1e-6

# closest / occluded are inlined into their callers (numba IR inlining) where
# numba >= 0.57: that is what keeps the tuple out of the hot loop (below).
# numba 0.56 (Debian's python3-numba, the Blender 3.4 binary) spends ~6 min of
# IR deep-copies on each inlined call site, and its parfor array analysis
# fails on the inlined tuple indexing: there they are called as functions
# (engine/_jit.py).
OVERLOAD_INLINE = "always" if IR_INLINING else "never"


class SceneAccel:
    """Acceleration structure of a scene with (optional) instances (module doc).

    base: BVH of the non-instanced triangles.  top_data: BVH.data-shaped tuple
    over instance boxes.  protos: typed List of prototype BVH.data.
    imats (max(N,1), 24), iproto (N,) int32, proto_objects: prototype object
    ids in ``protos`` order, proto_boxes (P, 2, 3) float64 their stored-frame
    boxes (lo, hi).  build_seconds: total wall time.
    """

    def __init__(self, base, top_data, protos, imats, iproto, proto_objects, build_seconds,
                 proto_triangles=0, proto_boxes=None):
        self.base = base
        self.top_data = top_data
        self.protos = protos
        self.imats = imats
        self.iproto = iproto
        self.proto_objects = proto_objects
        self.build_seconds = build_seconds
        self.proto_triangles = proto_triangles
        self.proto_boxes = proto_boxes if proto_boxes is not None else np.zeros((0, 2, 3))

    @property
    def data(self):
        # Without instances the instance members are None, so that the njit
        # traversals compile to the base BVH's alone (closest, occluded).
        if self.iproto.shape[0] == 0:
            return (self.base.data, None, None, None, None)
        return (self.base.data, self.top_data, self.protos, self.imats, self.iproto)

    @property
    def instance_count(self):
        return int(self.iproto.shape[0])

    @classmethod
    def build(cls, scene, base=None, exclude=(), exclude_instances=()):
        """Build for ``scene``; ``base``: a BVH over all triangles to reuse when
        the scene has no instances and nothing is excluded.  ``exclude``: object
        ids left out of the base BVH, ``exclude_instances``: instance ids left
        out of the top-level tree (moving objects and instances, engine/motion.py;
        their matrices and prototypes stay, so instance ids are unchanged)."""
        t0 = time.perf_counter()
        ins = getattr(scene, "instances", None)
        oi = scene.object_index
        if len(exclude):
            base = None
        if ins is None or ins.count == 0:
            if base is None:
                tris = scene.triangles
                if len(exclude):
                    tris = tris.copy()
                    tris[np.isin(oi, list(exclude))] = 0         # degenerate: left out of the tree
                base = build_bvh(scene.vertices, tris)
                if len(exclude):          # the ray scale follows the objects left out too
                    set_ray_scale(base.data, ray_scale(*_scene_box(scene)))
            empty = List.empty_list(nb.typeof(base.data))
            return cls(base, _top_tree(np.zeros((0, 2, 3))), empty, pack_affine(np.zeros((0, 4, 4))),
                       np.zeros(0, np.int32), [], time.perf_counter() - t0)
        proto_objects = [int(o) for o in np.unique(ins.object)]
        proto_mask = np.isin(oi, proto_objects)
        tris = scene.triangles.copy()
        tris[proto_mask | np.isin(oi, list(exclude))] = 0                                  # degenerate: left out of the tree
        base = build_bvh(scene.vertices, tris)
        protos = List.empty_list(nb.typeof(base.data))
        lo = np.zeros((len(proto_objects), 3))
        hi = np.zeros((len(proto_objects), 3))
        for k, o in enumerate(proto_objects):
            sel = np.flatnonzero(oi == o).astype(np.int32)
            b = build_bvh(scene.vertices, scene.triangles[sel])
            nf, ni, tri, order = b.data
            protos.append((nf, ni, tri, np.ascontiguousarray(sel[order])))
            used = scene.vertices[np.unique(scene.triangles[sel])].astype(np.float64)
            lo[k], hi[k] = used.min(axis=0), used.max(axis=0)
        slot = {o: k for k, o in enumerate(proto_objects)}
        iproto = np.array([slot[int(o)] for o in ins.object], np.int32)
        keep = np.ones(ins.count, bool)
        keep[np.asarray(exclude_instances, np.int64)] = False
        kept = np.flatnonzero(keep).astype(np.int32)
        nf, ni, tri, order = _top_tree(instance_boxes(lo[iproto[kept]], hi[iproto[kept]], ins.matrix[kept]))
        # the ray offset's scale (offset.py) follows the whole scene, instances included
        set_ray_scale(base.data, ray_scale(*_scene_box(scene, proto_objects, lo[iproto], hi[iproto], ins.matrix)))
        return cls(base, (nf, ni, tri, np.ascontiguousarray(kept[order])), protos, pack_affine(ins.matrix),
                   iproto, proto_objects, time.perf_counter() - t0, int(proto_mask.sum()),
                   np.stack([lo, hi], axis=1))


def _scene_box(scene, proto_objects=(), lo=None, hi=None, matrices=None):
    """(lo, hi) float64 world box of the scene's triangles that are drawn
    directly (not prototypes) and of its instances (prototype boxes lo / hi
    under ``matrices``), for the ray offset's scale (offset.py)."""
    drawn = ~np.isin(scene.object_index, list(proto_objects)) if len(proto_objects) else slice(None)
    used = scene.vertices[np.unique(scene.triangles[drawn])].astype(np.float64)
    used = used[np.isfinite(used).all(axis=1)]
    boxes = [np.stack([used.min(axis=0), used.max(axis=0)])[None]] if len(used) else []
    if matrices is not None and len(matrices):
        boxes.append(instance_boxes(lo, hi, matrices))
    if not boxes:
        return np.zeros(3), np.zeros(3)
    b = np.concatenate(boxes)
    return b[:, 0].min(axis=0), b[:, 1].max(axis=0)


def instance_boxes(lo, hi, matrices):
    """(N, 2, 3) float64 world boxes of object boxes [lo, hi] (N, 3) under (N, 4, 4) matrices."""
    lo = np.asarray(lo, np.float64).reshape(-1, 3)
    hi = np.asarray(hi, np.float64).reshape(-1, 3)
    bits = np.array([[(c >> k) & 1 for k in range(3)] for c in range(8)], bool)   # (8, 3)
    corners = np.where(bits[None], hi[:, None, :], lo[:, None, :])                # (N, 8, 3)
    m = np.asarray(matrices, np.float64).reshape(-1, 4, 4)
    w = np.einsum("nij,nkj->nki", m[:, :3, :3], corners) + m[:, None, :3, 3]
    return np.stack([w.min(axis=1), w.max(axis=1)], axis=1)


def _top_tree(boxes):
    """BVH.data-shaped tuple over (N, 2, 3) boxes (module doc: padding)."""
    n = boxes.shape[0]
    lo, hi = boxes[:, 0], boxes[:, 1]
    pad = BOX_PAD * ((hi - lo).max(axis=1, initial=0.0) + np.abs(boxes).max(axis=(1, 2), initial=0.0))
    lo32 = np.nextafter((lo - pad[:, None]).astype(np.float32), np.float32(-np.inf))
    hi32 = np.nextafter((hi + pad[:, None]).astype(np.float32), np.float32(np.inf))
    pb = np.ascontiguousarray(np.concatenate([lo32, hi32], axis=1).reshape(-1), np.float32)
    order = np.arange(n, dtype=np.int32)
    buf = _aligned_node_buffer(max(n, 1))
    nf = buf.view(np.float32)
    ni = buf.view(np.int32)
    _build.build_tree(pb, order, nf, ni, nb.get_num_threads())
    return (nf, ni, np.zeros(0, np.float32), order)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def object_ray(m, ox, oy, oz, dx, dy, dz):
    """The ray in the frame of the object whose (24,) transform row is m:
    through the inverse, direction not renormalised (t is frame-independent)."""
    lox, loy, loz = xform_point(m, 12, ox, oy, oz)
    ldx, ldy, ldz = xform_vector(m, 12, dx, dy, dz)
    return lox, loy, loz, ldx, ldy, ldz


@nb.njit(cache=True, error_model="numpy")
def lazy_row(deltas, times, mats, k):
    """Refresh mats[k] (engine/motion.py layout: (M+1, 25), row M column 0 the
    ray time, column 24 of row k the time row k holds) to slot k's delta at
    the ray time, linearly interpolated between motion samples, and its inverse."""
    M = mats.shape[0] - 1
    t = mats[M, 0]
    if mats[k, 24] == t:
        return
    K = times.shape[0]
    if K == 1 or t <= times[0]:
        j, f = 0, 0.0
    elif t >= times[K - 1]:
        j, f = K - 2, 1.0
    else:
        j = 0
        while j < K - 2 and times[j + 1] <= t:
            j += 1
        f = (t - times[j]) / (times[j + 1] - times[j])
    j1 = j + 1 if K > 1 else 0
    for r in range(3):
        for c in range(4):
            mats[k, 4 * r + c] = (1.0 - f) * deltas[k, j, r, c] + f * deltas[k, j1, r, c]
    inverse_affine(mats[k], mats[k], 12)
    mats[k, 24] = t


@nb.njit(cache=True, error_model="numpy")
def _instances_closest(top, protos, imats, iproto, lazy, ox, oy, oz, dx, dy, dz, t, prim, u, v):
    """Nearest instance hit closer than t (the base hit or tmax): top-level walk.
    lazy: None (static instances) or (deltas, times): moving slots, whose rows
    ``lazy_row`` computes at the ray time on first use (engine/motion.py)."""
    nf, ni, _, pmap = top
    inst = np.int32(-1)
    fox, foy, foz = np.float32(ox), np.float32(oy), np.float32(oz)
    fdx, fdy, fdz = np.float32(dx), np.float32(dy), np.float32(dz)
    if fdx == F32_ZERO and fdy == F32_ZERO and fdz == F32_ZERO:
        return t, prim, u, v, inst
    slack = origin_slack(nf, fox, foy, foz, fdx, fdy, fdz)
    ix, iy, iz, fx, fy, fz, nx, ny, nz = box_setup(fdx, fdy, fdz)
    st_ref = stack_i32()
    st_t = stack_f32()
    sp = 0
    node = 0
    while True:
        cur, far, tfar = visit_node(nf, ni, node, fox, foy, foz, ix, iy, iz, fx, fy, fz, nx, ny, nz,
                                    slack, _cull(t, slack))
        if far != NO_REF:
            st_ref[sp] = far
            st_t[sp] = tfar
            sp += 1
        while cur < 0:
            if cur != NO_REF:
                code = ~cur
                start = code >> 4
                for j in range(start, start + (code & 15)):
                    i = pmap[j]
                    if lazy is not None:          # pruned at compile time for static instances
                        lazy_row(lazy[0], lazy[1], imats, i)
                    lox, loy, loz, ldx, ldy, ldz = object_ray(imats[i], ox, oy, oz, dx, dy, dz)
                    t2, p2, u2, v2 = closest_hit(protos[iproto[i]], lox, loy, loz, ldx, ldy, ldz, t)
                    if p2 >= 0 and t2 < t:
                        t, prim, u, v, inst = t2, p2, u2, v2, i
            cur, sp = pop_within(st_ref, st_t, sp, _cull(t, slack))
            if cur == NO_REF:
                return t, prim, u, v, inst
        node = cur


def _no_instances(acc):
    """At typing time: ``acc`` is SceneAccel.data of a scene without instances
    (its instance members are None) — the traversal is then the base BVH's alone."""
    return isinstance(acc.types[1], types.NoneType)


def closest(acc, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest hit with 0 < t < tmax over the base geometry and every instance
    (njit code only; the implementation is chosen by acc's type below).

    Returns (t float32 (inf on a miss), prim int32 global triangle (-1: miss),
    u, v float32 barycentrics in the prototype's triangle, instance int32
    (-1: base geometry))."""
    raise NotImplementedError("closest is for njit code; use closest_batch")


@overload(closest, inline=OVERLOAD_INLINE, jit_options={"error_model": "numpy"})
def _closest_impl(acc, ox, oy, oz, dx, dy, dz, tmax):
    # Without instances the base traversal is inlined and nothing else of acc
    # is touched: reading any array of the tuple in a hot loop costs NRT
    # reference counts worth a whole small-scene traversal (measured 2x).
    # Inlined code takes its CALLER's error model: every njit function that
    # calls closest / occluded must use error_model="numpy" (1/0 = inf in the
    # slab test; the Python model would raise ZeroDivisionError).
    if _no_instances(acc):
        def base_only(acc, ox, oy, oz, dx, dy, dz, tmax):
            t, prim, u, v = closest_hit_inline(acc[0], ox, oy, oz, dx, dy, dz, tmax)
            return t, prim, u, v, np.int32(-1)
        return base_only

    def with_instances(acc, ox, oy, oz, dx, dy, dz, tmax):
        t, prim, u, v = closest_hit_inline(acc[0], ox, oy, oz, dx, dy, dz, tmax)
        tl = t if prim >= 0 else np.float32(tmax)
        t2, p2, u2, v2, inst = _instances_closest(acc[1], acc[2], acc[3], acc[4], None, ox, oy, oz, dx,
                                                  dy, dz, tl, prim, u, v)
        if p2 < 0:
            return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO, np.int32(-1)
        return t2, p2, u2, v2, inst
    return with_instances


@nb.njit(cache=True, error_model="numpy")
def _instances_any(top, protos, imats, iproto, lazy, ox, oy, oz, dx, dy, dz, tmax):
    """True when an instance blocks the segment (lazy: as _instances_closest)."""
    nf, ni, _, pmap = top
    fox, foy, foz = np.float32(ox), np.float32(oy), np.float32(oz)
    fdx, fdy, fdz = np.float32(dx), np.float32(dy), np.float32(dz)
    if fdx == F32_ZERO and fdy == F32_ZERO and fdz == F32_ZERO:
        return False
    tlim = np.float32(tmax)
    slack = origin_slack(nf, fox, foy, foz, fdx, fdy, fdz)
    tc = _cull(tlim, slack)
    ix, iy, iz, fx, fy, fz, nx, ny, nz = box_setup(fdx, fdy, fdz)
    st_ref = stack_i32()
    sp = 0
    node = 0
    while True:
        cur, far, _ = visit_node(nf, ni, node, fox, foy, foz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, tc)
        if far != NO_REF:
            st_ref[sp] = far
            sp += 1
        while cur < 0:
            if cur != NO_REF:
                code = ~cur
                start = code >> 4
                for j in range(start, start + (code & 15)):
                    i = pmap[j]
                    if lazy is not None:          # pruned at compile time for static instances
                        lazy_row(lazy[0], lazy[1], imats, i)
                    lox, loy, loz, ldx, ldy, ldz = object_ray(imats[i], ox, oy, oz, dx, dy, dz)
                    if any_hit(protos[iproto[i]], lox, loy, loz, ldx, ldy, ldz, tmax):
                        return True
            if sp == 0:
                return False
            sp -= 1
            cur = st_ref[sp]
        node = cur


def occluded(acc, ox, oy, oz, dx, dy, dz, tmax):
    """True when the base geometry or some instance is hit with 0 < t < tmax
    (njit code only, like closest)."""
    raise NotImplementedError("occluded is for njit code; use occluded_batch")


@overload(occluded, inline=OVERLOAD_INLINE, jit_options={"error_model": "numpy"})
def _occluded_impl(acc, ox, oy, oz, dx, dy, dz, tmax):
    if _no_instances(acc):
        def base_only(acc, ox, oy, oz, dx, dy, dz, tmax):
            return any_hit_inline(acc[0], ox, oy, oz, dx, dy, dz, tmax)
        return base_only

    def with_instances(acc, ox, oy, oz, dx, dy, dz, tmax):
        if any_hit_inline(acc[0], ox, oy, oz, dx, dy, dz, tmax):
            return True
        return _instances_any(acc[1], acc[2], acc[3], acc[4], None, ox, oy, oz, dx, dy, dz, tmax)
    return with_instances


def instance_row(acc, inst):
    """The (24,) transform row of instance ``inst`` of SceneAccel.data (a
    constant row, unused, for the base geometry's inst = -1 and for scenes
    without instances).  njit code only."""
    raise NotImplementedError("instance_row is for njit code")


_NO_ROW = np.zeros(24)


@overload(instance_row, inline=OVERLOAD_INLINE)
def _instance_row_impl(acc, inst):
    if _no_instances(acc):
        return lambda acc, inst: _NO_ROW

    def row(acc, inst):
        if inst < 0:
            return _NO_ROW
        return acc[3][inst]
    return row


@nb.njit(cache=True, parallel=True, error_model="numpy")
def closest_batch(acc, o, d, tmax, t_out, prim_out, u_out, v_out, inst_out):
    """closest for rays o[i] + t d[i], t < tmax[i] (tests, benchmarks)."""
    base, top, protos, imats, iproto = acc       # parfors cannot pass nested tuples: unpack
    for i in nb.prange(o.shape[0]):
        t, p, u, v, k = closest((base, top, protos, imats, iproto), o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2], tmax[i])
        t_out[i] = t
        prim_out[i] = p
        u_out[i] = u
        v_out[i] = v
        inst_out[i] = k


@nb.njit(cache=True, parallel=True, error_model="numpy")
def occluded_batch(acc, o, d, tmax, out):
    """occluded for rays o[i] + t d[i], t < tmax[i]."""
    base, top, protos, imats, iproto = acc
    for i in nb.prange(o.shape[0]):
        out[i] = occluded((base, top, protos, imats, iproto), o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2], tmax[i])
