"""Motion blur: rigid object motion over the shutter (Cook, Porter & Carpenter 1984).

``Scene.object_motion`` (O, K, 4, 4) holds per object the delta transforms
``D_o(t_k)`` that move the frame-time world geometry to shutter sample time
``t_k`` (``Scene.motion_times``, frames relative to the frame).  An object
MOVES when some delta differs from the identity.

Structure (``MotionSet.build(scene)``):

* the static rest stays in the main BVH, rebuilt WITHOUT the moving
  triangles (they are replaced by degenerate ones, which ``build_bvh`` leaves
  out, so the BVH's primitive map still returns global triangle indices);
* every moving object gets its own BVH of its frame-time triangles (the same
  trick: all other triangles degenerate), passed to numba as a
  ``numba.typed.List`` of ``BVH.data`` tuples.

At ray time t the delta is interpolated LINEARLY, element by element, between
the two motion samples around t (clamped at the ends): exact for
translations and scales, and for rotations a small-angle approximation (the
interpolated matrix is not orthonormal; Cycles decomposes into translation,
rotation quaternion and scale instead — the difference is second order in
the rotation angle between samples, and the exporter samples 3 times per
shutter).  The ray is transformed by the inverse delta (origin and direction,
direction NOT renormalised, so the hit distance t is the same in both frames)
and intersected with the object's frame-time BVH; the hit point and normals
are mapped back with the delta (normals with its inverse transpose).

``motion_matrices(deltas, times, t, out)`` fills out (M, 24): row k holds the
3×4 delta of moving object k at time t (12, row-major) and its inverse (12).
"""
import numba as nb
import numpy as np
from numba.typed import List

from .accel import build_bvh
from .accel.instance import closest, instance_row, object_ray, occluded
from .accel.traverse import any_hit, closest_hit
from .accel.xform import inverse_affine, xform_normal, xform_point, xform_vector  # noqa: F401

MOTION_EPS = 1e-12


class MotionSet:
    """Moving objects of a scene and the BVHs the kernels intersect.

    bvh: the static scene's ``SceneAccel`` (engine/accel/instance.py: base
      triangles — without the moving ones — and instances); ``bvh.data`` is
      the first argument of ``scene_closest`` / ``scene_any``.
    blist: numba.typed.List of BVH.data tuples, one per moving object.
    deltas (M, K, 4, 4) float64, times (K,) float64.
    moving_objects: their object ids; moving_triangles: count.
    """

    def __init__(self, bvh, blist, deltas, times, moving_objects, moving_triangles):
        self.bvh = bvh
        self.blist = blist
        self.deltas = deltas
        self.times = times
        self.moving_objects = moving_objects
        self.moving_triangles = moving_triangles

    @property
    def count(self):
        return len(self.moving_objects)

    @classmethod
    def build(cls, scene, bvh=None, enable=True):
        """Split ``scene`` into the static BVH and per-object moving BVHs.

        ``bvh``: the render loop's ``SceneAccel``, reused when nothing moves.
        enable=False: treat every object as static (frame time).
        """
        from .accel.instance import SceneAccel
        om = scene.object_motion
        moving = []
        if enable and om is not None and scene.triangle_count:
            eye = np.eye(4)
            present = np.unique(scene.object_index)
            for o in present:
                if o < om.shape[0] and np.abs(om[o] - eye).max() > MOTION_EPS:
                    moving.append(int(o))
        if bvh is None or moving:
            bvh = SceneAccel.build(scene, exclude=moving)   # moving triangles left out of the tree
        blist = List()
        for o in moving:
            tris = scene.triangles.copy()
            tris[scene.object_index != o] = 0
            blist.append(build_bvh(scene.vertices, tris).data)
        if not moving:
            blist = List.empty_list(nb.typeof(bvh.base.data))
            deltas = np.broadcast_to(np.eye(4), (1, 1, 4, 4)).copy()
            times = np.zeros(1)
            n_tri = 0
        else:
            deltas = np.ascontiguousarray(om[moving], np.float64)
            times = np.ascontiguousarray(scene.motion_times, np.float64)
            n_tri = int(np.isin(scene.object_index, moving).sum())
        return cls(bvh, blist, deltas, times, moving, n_tri)

    def matrices(self, t):
        """(M, 24) delta and inverse at time t (numpy callers, tests)."""
        out = np.zeros((max(self.count, 1), 24))
        motion_matrices(self.deltas, self.times, float(t), out)
        return out


@nb.njit(cache=True, error_model="numpy")
def motion_matrices(deltas, times, t, out):
    """Linearly interpolated deltas at time t and their inverses (module doc)."""
    M = deltas.shape[0]
    K = times.shape[0]
    for k in range(M):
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
                out[k, 4 * r + c] = (1.0 - f) * deltas[k, j, r, c] + f * deltas[k, j1, r, c]
        inverse_affine(out[k], out[k], 12)


@nb.njit(cache=True, error_model="numpy")
def scene_closest(acc, blist, mats, nmov, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest hit over the static scene (``SceneAccel.data``: base geometry and
    instances) and the moving objects at the time of ``mats``.

    Returns (t, prim, u, v, k): the hit's transform slot (``hit_matrix``):
    k = -1 static non-instanced, 0 <= k < nmov the moving object's slot (its
    delta is mats[k]), k >= nmov instance k - nmov.  A moving object is an
    instance whose matrix is re-interpolated per ray time; prim is the global
    triangle index.
    """
    t, prim, u, v, inst = closest(acc, ox, oy, oz, dx, dy, dz, tmax)
    k_hit = -1 if inst < 0 else nmov + inst
    for k in range(nmov):
        lox, loy, loz, ldx, ldy, ldz = object_ray(mats[k], ox, oy, oz, dx, dy, dz)
        lim = t if t < tmax else tmax
        t2, p2, u2, v2 = closest_hit(blist[k], lox, loy, loz, ldx, ldy, ldz, lim)
        if p2 >= 0 and t2 < t:
            t, prim, u, v, k_hit = t2, p2, u2, v2, k
    return t, prim, u, v, k_hit


@nb.njit(cache=True, error_model="numpy")
def scene_any(acc, blist, mats, nmov, ox, oy, oz, dx, dy, dz, tmax):
    """True when the static scene (base and instances) or a moving object (at
    the time of ``mats``) blocks the segment."""
    if occluded(acc, ox, oy, oz, dx, dy, dz, tmax):
        return True
    for k in range(nmov):
        lox, loy, loz, ldx, ldy, ldz = object_ray(mats[k], ox, oy, oz, dx, dy, dz)
        if any_hit(blist[k], lox, loy, loz, ldx, ldy, ldz, tmax):
            return True
    return False


@nb.njit(cache=True, inline="always", error_model="numpy")
def hit_matrix(acc, mats, nmov, k):
    """The (24,) transform row of slot k (scene_closest): a moving object's
    delta at the ray's time or an instance's matrix (mats[0], unused, for k = -1)."""
    if k < 0:
        return mats[0]
    if k < nmov:
        return mats[k]
    return instance_row(acc, k - nmov)
