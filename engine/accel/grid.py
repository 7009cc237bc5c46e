"""Uniform grid with 3D-DDA traversal (Amanatides & Woo 1987, "A Fast Voxel
Traversal Algorithm for Ray Tracing", Eurographics).

Build: the mesh's box is cut into nx × ny × nz equal cells, about
``DENSITY`` · T of them shaped like cubes (Cleary & Wyvill 1988's choice of
cells ∝ triangles); every triangle is listed in each cell that its bounding
box, widened by ``PAD`` of a cell, overlaps (a cell list in CSR form).

Traversal: the ray is clipped to the grid box and walks the cells it pierces
in order of t, stepping along the axis whose next cell wall is nearest
(tMax / tDelta of the paper).  Triangles found in a cell may lie beyond it;
the walk stops once the next cell starts beyond the nearest hit so far, so
no nearer triangle in a later cell is missed.  The walk runs in float64 (its
cell index never disagrees with the geometry by more than PAD), the triangle
test in float32 with the BVH's Woop 2013 test; the stop distance is widened
by traverse.reach_slack, the float32 error of a triangle's t near the origin.

``data`` = (tri, prim_map, box (6,) float64 min/max xyz, cell (3,) float64
cell size, res (3,) int32, start (C+1,) int32, ids (R,) int32 leaf positions):
cell (ix, iy, iz) = ix + nx (iy + ny iz) lists ids[start[c]:start[c+1]].
"""
import numpy as np
from numba import njit

from .brute import any_in_range, test_range
from .traverse import _pick, reach_slack
from .triangle import F32_INF, F32_ZERO, ray_setup
from .._jit import INLINE

DENSITY = 2.0         # cells per triangle
MAX_RES = 512         # cells per axis at most
PAD = 1e-3            # triangle boxes are widened by this fraction of a cell


def grid_shape(lo, hi, n_tri):
    """(box lo, box hi, res) of the grid over [lo, hi] for n_tri triangles:
    cube-like cells, about DENSITY · n_tri of them, each axis 1 .. MAX_RES.
    The box is widened a little so that flat meshes get a nonzero thickness."""
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    ext = hi - lo
    big = max(float(ext.max()), 1e-30)
    margin = 1e-3 * big + 1e-6 * np.maximum(np.abs(lo), np.abs(hi))
    lo = lo - margin
    hi = hi + margin
    ext = hi - lo
    vol = float(np.prod(ext))
    k = (DENSITY * max(n_tri, 1) / vol) ** (1.0 / 3.0)
    res = np.clip(np.ceil(ext * k), 1, MAX_RES).astype(np.int32)
    return lo, hi, res


@njit(cache=True, error_model="numpy")
def fill_cells(pb, box, cell, res, start, ids, count_only):
    """Cell lists from padded triangle boxes pb (6T,) float32.  With
    count_only, start[c+1] counts the triangles of cell c; otherwise ids is
    filled at the running offsets start (which it advances)."""
    nx, ny, nz = res[0], res[1], res[2]
    for k in range(pb.shape[0] // 6):
        i0 = np.zeros(3, np.int64)
        i1 = np.zeros(3, np.int64)
        for a in range(3):
            pad = PAD * cell[a]
            f0 = (np.float64(pb[6 * k + a]) - pad - box[a]) / cell[a]
            f1 = (np.float64(pb[6 * k + 3 + a]) + pad - box[a]) / cell[a]
            i0[a] = min(max(int(np.floor(f0)), 0), res[a] - 1)
            i1[a] = min(max(int(np.floor(f1)), 0), res[a] - 1)
        for iz in range(i0[2], i1[2] + 1):
            for iy in range(i0[1], i1[1] + 1):
                for ix in range(i0[0], i1[0] + 1):
                    c = ix + nx * (iy + ny * iz)
                    if count_only:
                        start[c + 1] += 1
                    else:
                        ids[start[c]] = k
                        start[c] += 1
    return nz


@njit(cache=True, inline=INLINE, error_model="numpy")
def _clip(box, ox, oy, oz, dx, dy, dz):
    """float64 [t0, t1] of the ray inside the grid box from t = 0 on (t0 > t1: it misses)."""
    t0 = 0.0
    t1 = np.inf
    for a in range(3):
        o = np.float64(ox if a == 0 else (oy if a == 1 else oz))
        d = np.float64(dx if a == 0 else (dy if a == 1 else dz))
        if d == 0.0:
            if o < box[a] or o > box[3 + a]:
                t1 = -1.0
        else:
            ta = (box[a] - o) / d
            tb = (box[3 + a] - o) / d
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
    return t0, t1


@njit(cache=True, inline=INLINE, error_model="numpy")
def _axis(lo, size, n, o, d, t0):
    """One axis of the walk (float64): the cell index at t0, the step (-1, 0,
    1), the t of the next cell wall and the t between walls (Amanatides & Woo)."""
    o = np.float64(o)
    d = np.float64(d)
    i = min(max(int(np.floor((o + t0 * d - lo) / size)), 0), n - 1)
    if d > 0.0:
        return i, 1, (lo + (i + 1) * size - o) / d, size / d
    if d < 0.0:
        return i, -1, (lo + i * size - o) / d, -size / d
    return i, 0, np.inf, np.inf


@njit(cache=True, error_model="numpy")
def closest_hit(data, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest triangle hit with 0 < t < tmax, walking the grid's cells in
    order (module doc).  Returns (t, prim, u, v) as traverse.closest_hit."""
    tri, pmap, box, cell, res, start, ids = data
    ox, oy, oz = np.float32(ox), np.float32(oy), np.float32(oz)
    dx, dy, dz = np.float32(dx), np.float32(dy), np.float32(dz)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(dx, dy, dz)
    if not ok:
        return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO
    okx, oky, okz = _pick(kx, ky, kz, ox, oy, oz)
    slack = reach_slack(box[0], box[1], box[2], box[3], box[4], box[5], ox, oy, oz, dx, dy, dz)
    tbest = np.float32(tmax)
    j_best = -1
    hu = F32_ZERO
    hv = F32_ZERO
    t0, t1 = _clip(box, ox, oy, oz, dx, dy, dz)
    if t0 <= t1 and t0 <= np.float64(tbest) + slack:
        nx, ny, nz = res[0], res[1], res[2]
        ix, sx_, tx, ddx = _axis(box[0], cell[0], nx, ox, dx, t0)
        iy, sy_, ty, ddy = _axis(box[1], cell[1], ny, oy, dy, t0)
        iz, sz_, tz, ddz = _axis(box[2], cell[2], nz, oz, dz, t0)
        while True:
            c = ix + nx * (iy + ny * iz)
            tbest, j_best, hu, hv = test_range(tri, ids, start[c], start[c + 1], okx, oky, okz,
                                               kx, ky, kz, sx, sy, sz, tbest, j_best, hu, hv)
            # the next cell starts at min(tx, ty, tz): step along that axis
            if tx <= ty and tx <= tz:
                if tx > np.float64(tbest) + slack:
                    break
                ix += sx_
                tx += ddx
                if ix < 0 or ix >= nx:
                    break
            elif ty <= tz:
                if ty > np.float64(tbest) + slack:
                    break
                iy += sy_
                ty += ddy
                if iy < 0 or iy >= ny:
                    break
            else:
                if tz > np.float64(tbest) + slack:
                    break
                iz += sz_
                tz += ddz
                if iz < 0 or iz >= nz:
                    break
    if j_best < 0:
        return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO
    return tbest, pmap[j_best], hu, hv


@njit(cache=True, error_model="numpy")
def any_hit(data, ox, oy, oz, dx, dy, dz, tmax):
    """True when some triangle is hit with 0 < t < tmax (cells in order, the first hit ends it)."""
    tri, pmap, box, cell, res, start, ids = data
    ox, oy, oz = np.float32(ox), np.float32(oy), np.float32(oz)
    dx, dy, dz = np.float32(dx), np.float32(dy), np.float32(dz)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(dx, dy, dz)
    if not ok:
        return False
    okx, oky, okz = _pick(kx, ky, kz, ox, oy, oz)
    slack = reach_slack(box[0], box[1], box[2], box[3], box[4], box[5], ox, oy, oz, dx, dy, dz)
    tlim = np.float32(tmax)
    t0, t1 = _clip(box, ox, oy, oz, dx, dy, dz)
    if not (t0 <= t1 and t0 <= np.float64(tlim) + slack):
        return False
    stop = np.float64(tlim) + slack
    nx, ny, nz = res[0], res[1], res[2]
    ix, sx_, tx, ddx = _axis(box[0], cell[0], nx, ox, dx, t0)
    iy, sy_, ty, ddy = _axis(box[1], cell[1], ny, oy, dy, t0)
    iz, sz_, tz, ddz = _axis(box[2], cell[2], nz, oz, dz, t0)
    while True:
        c = ix + nx * (iy + ny * iz)
        if any_in_range(tri, ids, start[c], start[c + 1], okx, oky, okz, kx, ky, kz, sx, sy, sz, tlim):
            return True
        if tx <= ty and tx <= tz:
            if tx > stop:
                return False
            ix += sx_
            tx += ddx
            if ix < 0 or ix >= nx:
                return False
        elif ty <= tz:
            if ty > stop:
                return False
            iy += sy_
            ty += ddy
            if iy < 0 or iy >= ny:
                return False
        else:
            if tz > stop:
                return False
            iz += sz_
            tz += ddz
            if iz < 0 or iz >= nz:
                return False
