"""Motion blur: rigid object motion over the shutter (Cook, Porter & Carpenter 1984).

``Scene.object_motion`` (O, K, 4, 4) holds per object the delta transforms
``D_o(t_k)`` that move the frame-time world geometry to shutter sample time
``t_k`` (``Scene.motion_times``, frames relative to the frame);
``Scene.instances.motion`` (N, K, 4, 4) does the same per instance.  An
object or instance MOVES when some delta differs from the identity.

Structure (``MotionSet.build(scene)``): M moving SLOTS.

* The static rest stays in the static ``SceneAccel``: its base BVH is
  rebuilt WITHOUT the moving objects' triangles (they are replaced by
  degenerate ones, which ``build_bvh`` leaves out, so the BVH's primitive
  map still returns global triangle indices) and its top-level tree without
  the moving instances.
* A moving object's slot is its own BVH of its frame-time world triangles
  (the same trick: all other triangles degenerate), with samples D_o(t_k).
* A moving instance's slot is its PROTOTYPE's BVH — the same arrays as the
  static instances', no copy of the mesh — with samples D_i(t_k) · M_i.
* A top-level BVH over the slots, each boxed by the union of its box at the
  K samples (a linearly interpolated matrix moves every point on the
  segment between its sample positions, so that union holds the slot at
  every time), is walked like the instances' top level
  (engine/accel/instance.py); a slot's transform row at the ray's time is
  computed when the walk first reaches it (``lazy_row``), so a ray pays
  nothing for the slots it does not come near — 10k moving instances cost a
  top-level walk, not 10k matrix interpolations per camera ray.

At ray time t the slot's matrix is interpolated LINEARLY, element by
element, between the two motion samples around t (clamped at the ends):
exact for translations and scales, and for rotations a small-angle
approximation (the interpolated matrix is not orthonormal; Cycles decomposes
into translation, rotation quaternion and scale instead — the difference is
second order in the rotation angle between samples, and the exporter samples
3 times per shutter).  The ray is transformed by the inverse (origin and
direction, direction NOT renormalised, so the hit distance t is the same in
both frames) and intersected with the slot's BVH; the hit point and normals
are mapped back with the matrix (normals with its inverse transpose).

Per-thread scratch ``mats`` (M+1, 25) (``new_mats``): row k < M the (24,)
row of slot k (engine/accel/xform.py layout) and in column 24 the time it
was computed for; row M column 0 the current ray time (``set_time``).
"""
import numba as nb
import numpy as np
from numba.typed import List

from .accel import build_bvh
from .accel.instance import (_instances_any, _instances_closest, _top_tree, closest, instance_boxes,
                             instance_row, lazy_row, occluded)
from .accel.triangle import F32_INF, F32_ZERO
from ._jit import INLINE

MOTION_EPS = 1e-12


class MotionSet:
    """Moving objects and instances of a scene and the BVHs the kernels intersect.

    bvh: the static scene's ``SceneAccel`` (engine/accel/instance.py: base
      triangles — without the moving ones — and the static instances);
      ``bvh.data`` is the first argument of ``scene_closest`` / ``scene_any``.
    data: (top, blist, deltas, times, slot) — the second: top-level tree over
      the slots, numba.typed.List of per-slot BVH.data, (M, K, 4, 4) float64
      per-slot sample matrices, (K,) times, (M,) int32 identity map.
    moving_objects: their object ids; moving_instances: their instance ids;
      moving_triangles: triangles of the moving objects (instances: none of
      their own).
    """

    def __init__(self, bvh, data, moving_objects, moving_instances, moving_triangles):
        self.bvh = bvh
        self.data = data
        self.moving_objects = moving_objects
        self.moving_instances = moving_instances
        self.moving_triangles = moving_triangles

    @property
    def count(self):
        """M, the number of moving slots."""
        return len(self.moving_objects) + len(self.moving_instances)

    @property
    def blist(self):
        return self.data[1]

    @classmethod
    def build(cls, scene, bvh=None, enable=True):
        """Split ``scene`` into the static accel and the moving slots.

        ``bvh``: the render loop's ``SceneAccel``, reused when nothing moves.
        enable=False: treat everything as static (frame time).
        """
        from .accel.instance import SceneAccel
        om = scene.object_motion
        ins = getattr(scene, "instances", None)
        moving, moving_ins = [], []
        if enable and scene.triangle_count:
            if om is not None:
                eye = np.eye(4)
                for o in np.unique(scene.object_index):
                    if o < om.shape[0] and np.abs(om[o] - eye).max() > MOTION_EPS:
                        moving.append(int(o))
            if ins is not None:
                moving_ins = [int(i) for i in np.flatnonzero(ins.moving())]
        if bvh is None or moving or moving_ins:
            bvh = SceneAccel.build(scene, exclude=moving, exclude_instances=moving_ins)
        btype = nb.typeof(bvh.base.data)
        blist = List.empty_list(btype)
        if not (moving or moving_ins):
            data = (_top_tree(np.zeros((0, 2, 3))), blist, np.broadcast_to(np.eye(4), (1, 1, 4, 4)).copy(),
                    np.zeros(1), np.zeros(0, np.int32))
            return cls(bvh, data, [], [], 0)
        times = np.ascontiguousarray(scene.motion_times, np.float64)
        K = times.shape[0]
        samples, boxes = [], []
        for o in moving:
            tris = scene.triangles.copy()
            tris[scene.object_index != o] = 0
            blist.append(build_bvh(scene.vertices, tris).data)
            used = scene.vertices[np.unique(scene.triangles[scene.object_index == o])].astype(np.float64)
            samples.append(om[o])
            boxes.append((used.min(axis=0), used.max(axis=0)))
        for i in moving_ins:
            k = int(bvh.iproto[i])                       # the instance's prototype slot
            blist.append(bvh.protos[k])
            samples.append(ins.motion[i] @ ins.matrix[i])
            boxes.append(bvh.proto_boxes[k])
        deltas = np.ascontiguousarray(np.stack(samples), np.float64)            # (M, K, 4, 4)
        M = deltas.shape[0]
        lo = np.repeat(np.array([b[0] for b in boxes]), K, axis=0)
        hi = np.repeat(np.array([b[1] for b in boxes]), K, axis=0)
        wb = instance_boxes(lo, hi, deltas.reshape(M * K, 4, 4)).reshape(M, K, 2, 3)
        union = np.stack([wb[:, :, 0].min(axis=1), wb[:, :, 1].max(axis=1)], axis=1)
        data = (_top_tree(union), blist, deltas, times, np.arange(M, dtype=np.int32))
        n_tri = int(np.isin(scene.object_index, moving).sum())
        return cls(bvh, data, moving, moving_ins, n_tri)

    def matrices(self, t):
        """(M+1, 25) rows of every slot at time t (``new_mats`` layout; numpy
        callers, tests)."""
        mats = new_mats(self.count)
        set_time(mats, self.count, float(t))
        for k in range(self.count):
            lazy_row(self.data[2], self.data[3], mats, k)
        return mats


@nb.njit(cache=True)
def new_mats(nmov):
    """Per-thread scratch of scene_closest / scene_any (module doc): no row valid."""
    mats = np.zeros((nmov + 1, 25))
    mats[:, 24] = np.nan
    return mats


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def set_time(mats, nmov, t):
    """The ray time of the next scene_closest / scene_any calls."""
    mats[nmov, 0] = t


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def scene_closest(acc, mo, mats, nmov, ox, oy, oz, dx, dy, dz, tmax):
    """_scene_closest with the ray in float64 whatever the caller holds (float32
    origins after offset_ray_origin): one specialisation of the traversal, not
    one per caller's scalar types (each a cold compile of the whole traversal)."""
    f = np.float64
    return _scene_closest(acc, mo, mats, nmov, f(ox), f(oy), f(oz), f(dx), f(dy), f(dz), f(tmax))


@nb.njit(cache=True, error_model="numpy")
def _scene_closest(acc, mo, mats, nmov, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest hit over the static scene (``SceneAccel.data``: base geometry and
    instances) and the moving slots (``MotionSet.data``) at the time in ``mats``.

    Returns (t, prim, u, v, k): the hit's transform slot (``hit_matrix``):
    k = -1 static non-instanced, 0 <= k < nmov the moving slot k (its row is
    mats[k]), k >= nmov static instance k - nmov.  prim is the global
    triangle index.
    """
    t, prim, u, v, inst = closest(acc, ox, oy, oz, dx, dy, dz, tmax)
    k_hit = -1 if inst < 0 else nmov + inst
    if nmov > 0:
        tl = t if prim >= 0 else np.float32(tmax)
        t2, p2, u2, v2, k2 = _instances_closest(mo[0], mo[1], mats, mo[4], (mo[2], mo[3]),
                                                ox, oy, oz, dx, dy, dz, tl, prim, u, v)
        if k2 >= 0:
            return t2, p2, u2, v2, k2
        if prim < 0:
            return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO, np.int32(-1)
    return t, prim, u, v, k_hit


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def scene_any(acc, mo, mats, nmov, ox, oy, oz, dx, dy, dz, tmax):
    """_scene_any with the segment in float64 (as scene_closest)."""
    f = np.float64
    return _scene_any(acc, mo, mats, nmov, f(ox), f(oy), f(oz), f(dx), f(dy), f(dz), f(tmax))


@nb.njit(cache=True, error_model="numpy")
def _scene_any(acc, mo, mats, nmov, ox, oy, oz, dx, dy, dz, tmax):
    """True when the static scene (base and instances) or a moving slot (at
    the time in ``mats``) blocks the segment."""
    if occluded(acc, ox, oy, oz, dx, dy, dz, tmax):
        return True
    if nmov > 0:
        return _instances_any(mo[0], mo[1], mats, mo[4], (mo[2], mo[3]), ox, oy, oz, dx, dy, dz, tmax)
    return False


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def slot_instance(nmov, k):
    """The instance id of slot k for shading (its Object Info row): k - nmov for a
    static instance; -1 for the static base and for the moving slots, whose
    shading keeps their object's (a moving instance: its prototype's) row."""
    return k - nmov if k >= nmov else -1


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def hit_matrix(acc, mats, nmov, k):
    """The transform row of slot k (scene_closest): a moving slot's row at the
    ray's time or a static instance's matrix (mats[0], unused, for k = -1)."""
    if k < 0:
        return mats[0]
    if k < nmov:
        return mats[k]
    return instance_row(acc, k - nmov)
