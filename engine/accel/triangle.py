"""Watertight ray/triangle intersection.

Woop, Benthin & Wald 2013, "Watertight Ray/Triangle Intersection", JCGT 2(1).
The ray is made the +z axis of a sheared frame (per-ray setup in
``ray_setup``); each triangle vertex is translated and sheared with the same
float32 operations, so an edge shared by two triangles gives bit-identical
edge functions of opposite sign in both and no ray slips between them. Edge
functions that come out exactly 0 are recomputed in double, as the paper does.

Triangles are stored as a flat float32 array, 9 values per triangle in leaf
order: v0.xyz, v1.xyz, v2.xyz.
"""
import numpy as np
from numba import njit
from .._jit import INLINE

F32_ZERO = np.float32(0.0)
F32_ONE = np.float32(1.0)
F32_INF = np.float32(np.inf)


@njit(cache=True, inline=INLINE, error_model="numpy")
def ray_setup(dx, dy, dz):
    """Woop 2013 per-ray constants for float32 direction d.

    Returns (kx, ky, kz, Sx, Sy, Sz, ok): kz is the dominant axis of d, kx, ky
    the others (swapped so the winding is kept), S the shear; ok is False for a
    zero or NaN direction (such a ray hits nothing).
    """
    ax = abs(dx)
    ay = abs(dy)
    az = abs(dz)
    if ax >= ay and ax >= az:
        kz = 0
        dkz = dx
    elif ay >= az:
        kz = 1
        dkz = dy
    else:
        kz = 2
        dkz = dz
    kx = kz + 1
    if kx == 3:
        kx = 0
    ky = kx + 1
    if ky == 3:
        ky = 0
    if dkz < F32_ZERO:
        kx, ky = ky, kx
    ok = abs(dkz) > F32_ZERO
    if not ok:
        dkz = F32_ONE
    if kx == 0:
        dkx = dx
    elif kx == 1:
        dkx = dy
    else:
        dkx = dz
    if ky == 0:
        dky = dx
    elif ky == 1:
        dky = dy
    else:
        dky = dz
    sz = F32_ONE / dkz
    return kx, ky, kz, np.float32(dkx / dkz), np.float32(dky / dkz), sz, ok


@njit(cache=True, inline=INLINE, error_model="numpy")
def intersect_triangle(tri, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, tbest):
    """Woop 2013 test of ray against triangle j of ``tri``.

    okx, oky, okz: the ray origin permuted to (kx, ky, kz). Returns (t, u, v):
    t > 0 and t < tbest on a hit, else t = inf; hit point = (1-u-v) v0 + u v1 + v v2.
    """
    b = 9 * j
    a_kx = tri[b + kx] - okx
    a_ky = tri[b + ky] - oky
    a_kz = tri[b + kz] - okz
    b_kx = tri[b + 3 + kx] - okx
    b_ky = tri[b + 3 + ky] - oky
    b_kz = tri[b + 3 + kz] - okz
    c_kx = tri[b + 6 + kx] - okx
    c_ky = tri[b + 6 + ky] - oky
    c_kz = tri[b + 6 + kz] - okz
    ax = a_kx - sx * a_kz
    ay = a_ky - sy * a_kz
    bx = b_kx - sx * b_kz
    by = b_ky - sy * b_kz
    cx = c_kx - sx * c_kz
    cy = c_ky - sy * c_kz
    eu = cx * by - cy * bx
    ev = ax * cy - ay * cx
    ew = bx * ay - by * ax
    if eu == F32_ZERO or ev == F32_ZERO or ew == F32_ZERO:
        # Woop 2013 sec. 3: decide edge hits in double precision.
        eu = np.float32(np.float64(cx) * np.float64(by) - np.float64(cy) * np.float64(bx))
        ev = np.float32(np.float64(ax) * np.float64(cy) - np.float64(ay) * np.float64(cx))
        ew = np.float32(np.float64(bx) * np.float64(ay) - np.float64(by) * np.float64(ax))
    if (eu < F32_ZERO or ev < F32_ZERO or ew < F32_ZERO) and \
            (eu > F32_ZERO or ev > F32_ZERO or ew > F32_ZERO):
        return F32_INF, F32_ZERO, F32_ZERO
    det = eu + ev + ew
    if det == F32_ZERO:
        return F32_INF, F32_ZERO, F32_ZERO
    az = sz * a_kz
    bz = sz * b_kz
    cz = sz * c_kz
    tt = eu * az + ev * bz + ew * cz
    rcp = F32_ONE / det
    t = tt * rcp
    if not (t > F32_ZERO and t < tbest):
        return F32_INF, F32_ZERO, F32_ZERO
    return t, ev * rcp, ew * rcp
