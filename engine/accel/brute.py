"""Brute force: every ray tests every triangle — the O(n·m) cost (m rays ×
n triangles) that the chapter's acceleration structures exist to avoid.

``data`` = (tri, prim_map), the same triangle layout as the BVH's
(triangle.py: 9 float32 per triangle; prim_map leaf position -> original
index).  The per-ray functions use the same watertight Woop 2013 test as the
BVH, so on the same ray and triangle they return bit-identical t, u, v; a
structure may only skip triangles, never change a hit (tests/test_accel_structures.py).
"""
import numpy as np
from numba import njit

from .triangle import F32_INF, F32_ZERO, intersect_triangle, ray_setup
from .traverse import _pick
from .._jit import INLINE


@njit(cache=True, inline=INLINE, error_model="numpy")
def test_range(tri, ids, lo, hi, okx, oky, okz, kx, ky, kz, sx, sy, sz, tbest, j_best, hu, hv):
    """Woop-test triangles ids[lo:hi] (leaf positions); the nearest of those
    hit with t < tbest replaces (tbest, j_best, hu, hv).  The grid and the
    octree call it on the triangle list of one cell."""
    for k in range(lo, hi):
        j = ids[k]
        t, u, v = intersect_triangle(tri, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, tbest)
        if t < tbest:
            tbest = t
            j_best = j
            hu = u
            hv = v
    return tbest, j_best, hu, hv


@njit(cache=True, inline=INLINE, error_model="numpy")
def any_in_range(tri, ids, lo, hi, okx, oky, okz, kx, ky, kz, sx, sy, sz, tlim):
    """True when one of triangles ids[lo:hi] is hit with 0 < t < tlim."""
    for k in range(lo, hi):
        t, u, v = intersect_triangle(tri, ids[k], okx, oky, okz, kx, ky, kz, sx, sy, sz, tlim)
        if t < tlim:
            return True
    return False


@njit(cache=True, error_model="numpy")
def closest_hit(data, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest triangle hit with 0 < t < tmax, testing all of them.

    Returns (t, prim, u, v) as traverse.closest_hit: t float32 (inf on a
    miss), prim the original triangle index (-1 on a miss); on a tie in t the
    lowest leaf position wins.
    """
    tri, pmap = data
    ox, oy, oz = np.float32(ox), np.float32(oy), np.float32(oz)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(np.float32(dx), np.float32(dy), np.float32(dz))
    if not ok:
        return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO
    okx, oky, okz = _pick(kx, ky, kz, ox, oy, oz)
    tbest = np.float32(tmax)
    j_best = -1
    hu = F32_ZERO
    hv = F32_ZERO
    for j in range(tri.shape[0] // 9):
        t, u, v = intersect_triangle(tri, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, tbest)
        if t < tbest:
            tbest = t
            j_best = j
            hu = u
            hv = v
    if j_best < 0:
        return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO
    return tbest, pmap[j_best], hu, hv


@njit(cache=True, error_model="numpy")
def any_hit(data, ox, oy, oz, dx, dy, dz, tmax):
    """True when some triangle is hit with 0 < t < tmax (the first one found ends it)."""
    tri, pmap = data
    ox, oy, oz = np.float32(ox), np.float32(oy), np.float32(oz)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(np.float32(dx), np.float32(dy), np.float32(dz))
    if not ok:
        return False
    okx, oky, okz = _pick(kx, ky, kz, ox, oy, oz)
    tlim = np.float32(tmax)
    for j in range(tri.shape[0] // 9):
        t, u, v = intersect_triangle(tri, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, tlim)
        if t < tlim:
            return True
    return False
