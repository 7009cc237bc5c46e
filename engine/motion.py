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
import math

import numba as nb
import numpy as np
from numba.typed import List

from .accel import build_bvh
from .accel.traverse import any_hit, closest_hit

MOTION_EPS = 1e-12


class MotionSet:
    """Moving objects of a scene and the BVHs the kernels intersect.

    bvh: main BVH (static triangles only when something moves).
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

        ``bvh``: the render loop's BVH over all triangles, reused when nothing
        moves.  enable=False: treat every object as static (frame time).
        """
        om = scene.object_motion
        moving = []
        if enable and om is not None and scene.triangle_count:
            eye = np.eye(4)
            present = np.unique(scene.object_index)
            for o in present:
                if o < om.shape[0] and np.abs(om[o] - eye).max() > MOTION_EPS:
                    moving.append(int(o))
        if bvh is None or moving:
            tris = scene.triangles.copy()
            mov_mask = np.isin(scene.object_index, moving)
            tris[mov_mask] = 0                          # degenerate: left out of the tree
            bvh = build_bvh(scene.vertices, tris)
        blist = List()
        for o in moving:
            tris = scene.triangles.copy()
            tris[scene.object_index != o] = 0
            blist.append(build_bvh(scene.vertices, tris).data)
        if not moving:
            blist = List.empty_list(nb.typeof(bvh.data))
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
def _inverse_affine(a, out, o):
    """Inverse of the 3×4 affine a[0:12] into out[o:o+12] (identity if singular)."""
    m00, m01, m02, m03 = a[0], a[1], a[2], a[3]
    m10, m11, m12, m13 = a[4], a[5], a[6], a[7]
    m20, m21, m22, m23 = a[8], a[9], a[10], a[11]
    c00 = m11 * m22 - m12 * m21
    c01 = m12 * m20 - m10 * m22
    c02 = m10 * m21 - m11 * m20
    det = m00 * c00 + m01 * c01 + m02 * c02
    if abs(det) < 1e-300:
        for k in range(12):
            out[o + k] = 0.0
        out[o + 0] = 1.0
        out[o + 5] = 1.0
        out[o + 10] = 1.0
        return
    inv = 1.0 / det
    i00 = c00 * inv
    i01 = (m02 * m21 - m01 * m22) * inv
    i02 = (m01 * m12 - m02 * m11) * inv
    i10 = c01 * inv
    i11 = (m00 * m22 - m02 * m20) * inv
    i12 = (m02 * m10 - m00 * m12) * inv
    i20 = c02 * inv
    i21 = (m01 * m20 - m00 * m21) * inv
    i22 = (m00 * m11 - m01 * m10) * inv
    out[o + 0], out[o + 1], out[o + 2] = i00, i01, i02
    out[o + 4], out[o + 5], out[o + 6] = i10, i11, i12
    out[o + 8], out[o + 9], out[o + 10] = i20, i21, i22
    out[o + 3] = -(i00 * m03 + i01 * m13 + i02 * m23)
    out[o + 7] = -(i10 * m03 + i11 * m13 + i12 * m23)
    out[o + 11] = -(i20 * m03 + i21 * m13 + i22 * m23)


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
        _inverse_affine(out[k], out[k], 12)


@nb.njit(cache=True, inline="always", error_model="numpy")
def xform_point(m, o, x, y, z):
    return (m[o] * x + m[o + 1] * y + m[o + 2] * z + m[o + 3],
            m[o + 4] * x + m[o + 5] * y + m[o + 6] * z + m[o + 7],
            m[o + 8] * x + m[o + 9] * y + m[o + 10] * z + m[o + 11])


@nb.njit(cache=True, inline="always", error_model="numpy")
def xform_vector(m, o, x, y, z):
    return (m[o] * x + m[o + 1] * y + m[o + 2] * z,
            m[o + 4] * x + m[o + 5] * y + m[o + 6] * z,
            m[o + 8] * x + m[o + 9] * y + m[o + 10] * z)


@nb.njit(cache=True, inline="always", error_model="numpy")
def xform_normal(m, x, y, z):
    """Normal through the delta: inverse transpose = transpose of the inverse (m[12:24]), renormalised."""
    nx = m[12] * x + m[16] * y + m[20] * z
    ny = m[13] * x + m[17] * y + m[21] * z
    nz = m[14] * x + m[18] * y + m[22] * z
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    if ln == 0.0:
        return x, y, z
    return nx / ln, ny / ln, nz / ln


@nb.njit(cache=True, error_model="numpy")
def scene_closest(bvh, blist, mats, nmov, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest hit over the static BVH and the moving objects at the time of ``mats``.

    Returns (t, prim, u, v, k): k = -1 for a static hit, else the moving
    object's slot (its delta is mats[k]); prim is the global triangle index.
    """
    t, prim, u, v = closest_hit(bvh, ox, oy, oz, dx, dy, dz, tmax)
    k_hit = -1
    for k in range(nmov):
        m = mats[k]
        lox, loy, loz = xform_point(m, 12, ox, oy, oz)
        ldx, ldy, ldz = xform_vector(m, 12, dx, dy, dz)
        lim = t if t < tmax else tmax
        t2, p2, u2, v2 = closest_hit(blist[k], lox, loy, loz, ldx, ldy, ldz, lim)
        if p2 >= 0 and t2 < t:
            t, prim, u, v, k_hit = t2, p2, u2, v2, k
    return t, prim, u, v, k_hit


@nb.njit(cache=True, error_model="numpy")
def scene_any(bvh, blist, mats, nmov, ox, oy, oz, dx, dy, dz, tmax):
    """True when the static scene or a moving object (at the time of ``mats``) blocks the segment."""
    if any_hit(bvh, ox, oy, oz, dx, dy, dz, tmax):
        return True
    for k in range(nmov):
        m = mats[k]
        lox, loy, loz = xform_point(m, 12, ox, oy, oz)
        ldx, ldy, ldz = xform_vector(m, 12, dx, dy, dz)
        if any_hit(blist[k], lox, loy, loz, ldx, ldy, ldz, tmax):
            return True
    return False
