"""Form factors F_ij: the fraction of the power leaving patch i (diffusely)
that arrives at patch j.  Two estimators:

* ray-cast area-to-area (Wallace, Elmquist & Haines 1989, with the exact
  differential-to-polygon factor in place of the point-to-disk kernel): far
  pairs take one point pair (x on i, y on j), a shadow ray through the BVH,
  and A_i F_ij ≈ (A_i F_x→j + A_j F_y→i) / 2 with F_x→j Lambert's contour
  integral over the whole of triangle j.  Near pairs (centroids closer than
  4 √max(A)) take it from each of k stratified points per side, clipped to
  the point's tangent plane, one shadow ray per point.  Because the
  point-to-triangle factor integrates over the receiver exactly, the factors
  from one point to all the patches of an enclosure sum to 1: rows lose only
  the sampling error of the point on the sender (and of visibility), never
  a kernel bias.  A_i F_ij is estimated once per unordered pair and both F_ij
  and F_ji are written, so reciprocity A_i F_ij = A_j F_ji holds exactly.
* the hemicube (Cohen & Greenberg 1985), in five steps: (1) put a unit
  hemicube on patch i's centroid, aligned with its normal; (2) project every
  patch onto its five faces (top res x res, four sides res x res/2),
  clipped to the near plane; (3) keep the nearest patch per pixel in a
  z-buffer (depth 1/z, affine in screen space); (4) give each pixel its
  delta form factor, top ΔA / (π (x² + y² + 1)²), side y ΔA / (π (x² + y² + 1)²);
  (5) sum the deltas per patch seen: F_ij.  With ``subdivide`` m > 1 the
  sender is first cut into m² congruent sub-triangles (midpoint subdivision)
  and steps 1–5 run at each one's centroid; F_ij is their mean (equal areas),
  which removes most of the error of a single centroid when j is close to i
  (the point-to-area factor varies across i there).  m = 1 is the centroid
  alone, computed exactly as before (same operations, same bits).

``normalize_rows`` keeps every row sum <= 1 (quadrature scatter can put a
row above one, and a row sum above one makes the iteration diverge for
ρ near 1); ``mode="all"`` balances every row to one, valid for closed
enclosures only (enclosure.prove_closed).  Both keep reciprocity: they scale
the symmetric matrix G_ij = A_i F_ij as d_i G_ij d_j (a symmetric diagonal
scaling, Sinkhorn & Knopp 1967 in its symmetric form), never a row alone, so
A_i F_ij = A_j F_ji and Σ_j F_ij = 1 hold at once.  Rounding F to float32
leaves rows 1 ± 1e-7, which ρ = 0.9999 would amplify 10⁴ times; the
remainder 1 − Σ_j≠i F_ij (float64) is put on the diagonal F_ii, where it is
symmetric by itself.
"""
import math

import numba as nb
import numpy as np

from ..accel.offset import spawn
from ..accel.traverse import any_hit
from ..sampling import mix32, rand
from .._jit import INLINE

NEAR_FACTOR = 4.0       # pairs closer than this many patch sizes get k samples


def sample_points(patches, k, seed=0):
    """(P, k, 3) float64 stratified points on every patch (jittered sqrt(k)
    grid on the unit square, mapped to the triangle by the square-root warp)."""
    m = max(1, int(round(math.sqrt(k))))
    k = m * m
    P = patches.count
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    u1 = (gx.reshape(-1)[None, :] + rng.random((P, k))) / m
    u2 = (gy.reshape(-1)[None, :] + rng.random((P, k))) / m
    su = np.sqrt(u1)
    b1 = su * (1.0 - u2)
    b2 = su * u2
    c = patches.corners
    pts = c[:, None, 0, :] + b1[..., None] * (c[:, None, 1, :] - c[:, None, 0, :]) \
        + b2[..., None] * (c[:, None, 2, :] - c[:, None, 0, :])
    return np.ascontiguousarray(pts)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _behind(corners, j, cx, cy, cz, nx, ny, nz):
    """True when all three corners of patch j lie on or behind the plane (c, n)."""
    for a in range(3):
        if (corners[j, a, 0] - cx) * nx + (corners[j, a, 1] - cy) * ny + \
                (corners[j, a, 2] - cz) * nz > 1e-9:
            return False
    return True


@nb.njit(cache=True)
def point_polygon_ff(corners, j, px, py, pz, nx, ny, nz):
    """Exact form factor from a differential area at p (unit normal n) to the
    part of triangle j in front of p's tangent plane, unoccluded: Lambert's
    contour integral (1/2π) Σ_e β_e n·γ_e over the edges of the clipped polygon."""
    vx = np.empty(4)
    vy = np.empty(4)
    vz = np.empty(4)
    m = 0
    for a in range(3):
        b = (a + 1) % 3
        ax, ay, az = corners[j, a, 0] - px, corners[j, a, 1] - py, corners[j, a, 2] - pz
        bx, by, bz = corners[j, b, 0] - px, corners[j, b, 1] - py, corners[j, b, 2] - pz
        da = ax * nx + ay * ny + az * nz
        db = bx * nx + by * ny + bz * nz
        if da > 0.0:
            vx[m], vy[m], vz[m] = ax, ay, az
            m += 1
        if (da > 0.0) != (db > 0.0):
            t = da / (da - db)
            vx[m], vy[m], vz[m] = ax + t * (bx - ax), ay + t * (by - ay), az + t * (bz - az)
            m += 1
    if m < 3:
        return 0.0
    acc = 0.0
    for a in range(m):
        b = (a + 1) % m
        ax, ay, az = vx[a], vy[a], vz[a]
        bx, by, bz = vx[b], vy[b], vz[b]
        la = math.sqrt(ax * ax + ay * ay + az * az)
        lb = math.sqrt(bx * bx + by * by + bz * bz)
        if la == 0.0 or lb == 0.0:
            continue
        cx = ay * bz - az * by
        cy = az * bx - ax * bz
        cz = ax * by - ay * bx
        lc = math.sqrt(cx * cx + cy * cy + cz * cz)
        if lc == 0.0:
            continue
        ang = math.atan2(lc, ax * bx + ay * by + az * bz)
        acc += ang * (cx * nx + cy * ny + cz * nz) / lc
    return abs(acc) / (2.0 * math.pi)


@nb.njit(cache=True)
def pair_factor(bvh, pts, nrm, area, cen, corners, i, j):
    """A_i F_ij (= A_j F_ji) for one patch pair (module doc)."""
    i = np.int64(i)
    j = np.int64(j)
    if _behind(corners, j, cen[i, 0], cen[i, 1], cen[i, 2], nrm[i, 0], nrm[i, 1], nrm[i, 2]):
        return 0.0
    if _behind(corners, i, cen[j, 0], cen[j, 1], cen[j, 2], nrm[j, 0], nrm[j, 1], nrm[j, 2]):
        return 0.0
    k = pts.shape[1]
    dx = cen[j, 0] - cen[i, 0]
    dy = cen[j, 1] - cen[i, 1]
    dz = cen[j, 2] - cen[i, 2]
    amax = max(area[i], area[j])
    shift = np.int64(mix32(np.uint32((i * 7919 + j) & 0xFFFFFFFF))) % np.int64(k)
    if dx * dx + dy * dy + dz * dz < NEAR_FACTOR * NEAR_FACTOR * amax:
        # near pair: exact point-to-triangle factors from k points on each side,
        # visibility from one shadow ray per point (to a point of the other patch)
        acc = 0.0
        for side in range(2):
            a = i if side == 0 else j
            b = j if side == 0 else i
            sub = 0.0
            for s in range(k):
                xx, xy, xz = pts[a, s, 0], pts[a, s, 1], pts[a, s, 2]
                f = point_polygon_ff(corners, b, xx, xy, xz, nrm[a, 0], nrm[a, 1], nrm[a, 2])
                if f <= 0.0:
                    continue
                sb = np.int64((s + shift) % k)
                yx, yy, yz = pts[b, sb, 0], pts[b, sb, 1], pts[b, sb, 2]
                ox, oy, oz = spawn(bvh, xx, xy, xz, nrm[a, 0], nrm[a, 1], nrm[a, 2])
                ex, ey, ez = spawn(bvh, yx, yy, yz, nrm[b, 0], nrm[b, 1], nrm[b, 2])
                if any_hit(bvh, ox, oy, oz, ex - ox, ey - oy, ez - oz, 1.0):
                    continue
                sub += f
            acc += area[a] * sub / k
        return 0.5 * acc
    # far pair: one point pair, the exact point-to-triangle factor from each
    # end, averaged (A_i F_x→j + A_j F_y→i) / 2, one shadow ray x → y.  The
    # factor from x integrates over all of j, so Σ_j F_x→j = 1 for a point of an
    # enclosure: no energy is lost to the kernel.  (The point-to-disk kernel
    # cosθi cosθj / (π r² + Ā) used before is biased low by Ā / (π r²), 2 % at
    # the near/far boundary: in a closed cube rows summed to 0.945 .. 1.)
    si = np.int64(shift)
    sj = np.int64((shift + 1) % k)
    xx, xy, xz = pts[i, si, 0], pts[i, si, 1], pts[i, si, 2]
    yx, yy, yz = pts[j, sj, 0], pts[j, sj, 1], pts[j, sj, 2]
    fi = point_triangle_ff(corners, j, xx, xy, xz, nrm[i, 0], nrm[i, 1], nrm[i, 2])
    fj = point_triangle_ff(corners, i, yx, yy, yz, nrm[j, 0], nrm[j, 1], nrm[j, 2])
    if fi <= 0.0 and fj <= 0.0:
        return 0.0
    ox, oy, oz = spawn(bvh, xx, xy, xz, nrm[i, 0], nrm[i, 1], nrm[i, 2])
    ex, ey, ez = spawn(bvh, yx, yy, yz, nrm[j, 0], nrm[j, 1], nrm[j, 2])
    if any_hit(bvh, ox, oy, oz, ex - ox, ey - oy, ez - oz, 1.0):
        return 0.0
    return 0.5 * (area[i] * fi + area[j] * fj)


@nb.njit(cache=True, parallel=True)
def _raycast_rows(bvh, pts, nrm, area, cen, corners, rows, F):
    """Pairs (i, j > i) for every i in ``rows``; writes F[i, j] and F[j, i]."""
    P = area.shape[0]
    for r in nb.prange(rows.shape[0]):
        i = rows[r]
        F[i, i] = 0.0
        for j in range(i + 1, P):
            f = pair_factor(bvh, pts, nrm, area, cen, corners, i, j)
            F[i, j] = f / area[i]
            F[j, i] = f / area[j]


def balanced_row_blocks(P, block):
    """Row blocks for the upper-triangle kernels: rows r and P-1-r travel
    together so every block holds about the same number of pairs."""
    order = np.empty(P, np.int64)
    order[0::2] = np.arange((P + 1) // 2)
    order[1::2] = P - 1 - np.arange(P // 2)
    block = max(2, block // 2 * 2)
    return [order[k:k + block] for k in range(0, P, block)]


@nb.njit(cache=True, parallel=True)
def _raycast_row(bvh, pts, nrm, area, cen, corners, i, out):
    P = area.shape[0]
    for j in nb.prange(P):
        if j == i:
            out[j] = 0.0
        else:
            out[j] = pair_factor(bvh, pts, nrm, area, cen, corners, i, j) / area[i]


def raycast_matrix(bvh, patches, pts, progress=None, cancel=None, block=None):
    """(P, P) float32 form factors F[i, j] = F_ij by ray casting.

    Works through row blocks so ``progress(fraction)`` is called and
    ``cancel()`` checked between them; a cancel returns None."""
    P = patches.count
    F = np.zeros((P, P), np.float32)
    blocks = balanced_row_blocks(P, block or max(64, P // 50)) if P else []
    for b, rows in enumerate(blocks):
        _raycast_rows(bvh.data, pts, patches.normal, patches.area, patches.centroid,
                      patches.corners, rows, F)
        if progress is not None:
            progress((b + 1) / len(blocks))
        if cancel is not None and cancel():
            return None
    return F


def raycast_row(bvh, patches, pts, i, out=None):
    """(P,) float64 row F_i· by ray casting (O(P) memory)."""
    out = np.empty(patches.count) if out is None else out
    _raycast_row(bvh.data, pts, patches.normal, patches.area, patches.centroid,
                 patches.corners, int(i), out)
    return out


# ------------------------------------------------------------------ hemicube
def hemicube_deltas(res):
    """(top (res,res), side (res//2, res)) delta form factors; they sum to ~1
    over the top plus four sides."""
    h = 2.0 / res
    c = -1.0 + (np.arange(res) + 0.5) * h
    X, Y = np.meshgrid(c, c, indexing="xy")
    top = h * h / (math.pi * (X * X + Y * Y + 1.0) ** 2)
    cy = (np.arange(res // 2) + 0.5) * h
    SX, SY = np.meshgrid(c, cy, indexing="xy")
    side = SY * h * h / (math.pi * (SX * SX + SY * SY + 1.0) ** 2)
    # the midpoint rule sums the deltas to 1 − O(1/res²), not 1: every row of
    # an enclosure (every pixel covered) would lose that much.  Scale to 1.
    total = top.sum() + 4.0 * side.sum()
    return top / total, side / total


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _raster_tri(ax, ay, az, bx, by, bz, cx, cy, cz, res, rows, y0, idbuf, zbuf, pid):
    """Rasterise a screen triangle (sx, sy, 1/z per vertex) into the face
    buffers (rows x res pixels; pixel row r covers sy = y0 + (r + 0.5) 2/res)."""
    h = 2.0 / res
    area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    if area == 0.0:
        return
    if area < 0.0:
        bx, by, bz, cx, cy, cz = cx, cy, cz, bx, by, bz
        area = -area
    px0 = max(0, int(math.floor((min(ax, min(bx, cx)) + 1.0) / h - 0.5)))
    px1 = min(res - 1, int(math.ceil((max(ax, max(bx, cx)) + 1.0) / h - 0.5)))
    py0 = max(0, int(math.floor((min(ay, min(by, cy)) - y0) / h - 0.5)))
    py1 = min(rows - 1, int(math.ceil((max(ay, max(by, cy)) - y0) / h - 0.5)))
    inv = 1.0 / area
    for r in range(py0, py1 + 1):
        sy = y0 + (r + 0.5) * h
        for q in range(px0, px1 + 1):
            sx = -1.0 + (q + 0.5) * h
            w0 = (bx - sx) * (cy - sy) - (by - sy) * (cx - sx)
            w1 = (cx - sx) * (ay - sy) - (cy - sy) * (ax - sx)
            w2 = (ax - sx) * (by - sy) - (ay - sy) * (bx - sx)
            if w0 < 0.0 or w1 < 0.0 or w2 < 0.0:
                continue
            iz = (w0 * az + w1 * bz + w2 * cz) * inv
            if iz > zbuf[r, q]:
                zbuf[r, q] = iz
                idbuf[r, q] = pid


@nb.njit(cache=True)
def _project_face(corners, j, ox, oy, oz, R, U, Fw, zn, res, rows, y0, idbuf, zbuf):
    """Clip patch j (camera frame R, U, Fw at o) to z > zn and rasterise it."""
    xs = np.empty(3)
    ys = np.empty(3)
    zs = np.empty(3)
    for a in range(3):
        px = corners[j, a, 0] - ox
        py = corners[j, a, 1] - oy
        pz = corners[j, a, 2] - oz
        xs[a] = R[0] * px + R[1] * py + R[2] * pz
        ys[a] = U[0] * px + U[1] * py + U[2] * pz
        zs[a] = Fw[0] * px + Fw[1] * py + Fw[2] * pz
    # Frustum rejection: all behind the near plane, or all beyond one side.
    if zs[0] <= zn and zs[1] <= zn and zs[2] <= zn:
        return
    if xs[0] > zs[0] and xs[1] > zs[1] and xs[2] > zs[2]:
        return
    if xs[0] < -zs[0] and xs[1] < -zs[1] and xs[2] < -zs[2]:
        return
    if ys[0] > zs[0] and ys[1] > zs[1] and ys[2] > zs[2]:
        return
    if ys[0] < y0 * zs[0] and ys[1] < y0 * zs[1] and ys[2] < y0 * zs[2]:
        return
    # Sutherland–Hodgman against z = zn: up to 4 vertices.
    cx = np.empty(4)
    cy = np.empty(4)
    cz = np.empty(4)
    m = 0
    for a in range(3):
        b = (a + 1) % 3
        ina = zs[a] > zn
        inb = zs[b] > zn
        if ina:
            cx[m] = xs[a]
            cy[m] = ys[a]
            cz[m] = zs[a]
            m += 1
        if ina != inb:
            t = (zn - zs[a]) / (zs[b] - zs[a])
            cx[m] = xs[a] + t * (xs[b] - xs[a])
            cy[m] = ys[a] + t * (ys[b] - ys[a])
            cz[m] = zn
            m += 1
    for a in range(m):
        cx[a] = cx[a] / cz[a]
        cy[a] = cy[a] / cz[a]
        cz[a] = 1.0 / cz[a]
    for a in range(1, m - 1):
        _raster_tri(cx[0], cy[0], cz[0], cx[a], cy[a], cz[a], cx[a + 1], cy[a + 1], cz[a + 1],
                    res, rows, y0, idbuf, zbuf, j)


@nb.njit(cache=True)
def _frame(nx, ny, nz):
    """Two unit tangents completing n to a right-handed frame (Frisvad / Duff 2017)."""
    sign = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    t = np.array([1.0 + sign * nx * nx * a, sign * b, -sign * nx])
    s = np.array([b, sign + ny * ny * a, -ny])
    return t, s


def sub_centroids(corners, m):
    """(P, m², 3) float64 centroids of the m² congruent sub-triangles that
    cutting each triangle's edges into m parts makes (all of area A / m²)."""
    c = np.asarray(corners, np.float64)
    a, e1, e2 = c[:, 0], c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
    uv = []
    for r in range(m):                 # upright sub-triangles (r, s), (r+1, s), (r, s+1)
        for q in range(m - r):
            uv.append(((3 * r + 1) / (3 * m), (3 * q + 1) / (3 * m)))
    for r in range(m - 1):             # inverted ones (r+1, s), (r, s+1), (r+1, s+1)
        for q in range(m - 1 - r):
            uv.append(((3 * r + 2) / (3 * m), (3 * q + 2) / (3 * m)))
    uv = np.array(uv)
    return np.ascontiguousarray(a[:, None] + uv[None, :, 0, None] * e1[:, None] + uv[None, :, 1, None] * e2[:, None])


@nb.njit(cache=True)
def face_ids(corners, i, n, t, s, ox, oy, oz, f, res, zn, idbuf, zbuf):
    """Steps 2–3 for face f of the hemicube at o (frame t, s, n on patch i):
    0 the top, 1 .. 4 the sides facing +t, −t, +s, −s.  Fills idbuf[:rows]
    with the nearest patch per pixel (−1: none) and returns rows (res for the
    top, res / 2 for a side, whose row 0 is at the horizon)."""
    if f == 0:
        R, U, Fw, rows = t, s, n, res
        y0 = -1.0
    else:
        # sides: forward = ±t, ±s; up = n; right = up x forward keeps handedness
        if f == 1:
            Fw = t
        elif f == 2:
            Fw = -t
        elif f == 3:
            Fw = s
        else:
            Fw = -s
        U = n
        R = np.array([U[1] * Fw[2] - U[2] * Fw[1], U[2] * Fw[0] - U[0] * Fw[2],
                      U[0] * Fw[1] - U[1] * Fw[0]])
        rows = res // 2
        y0 = 0.0
    for r in range(rows):
        for q in range(res):
            idbuf[r, q] = -1
            zbuf[r, q] = 0.0
    for j in range(corners.shape[0]):
        if j == i:
            continue
        _project_face(corners, j, ox, oy, oz, R, U, Fw, zn, res, rows, y0, idbuf, zbuf)
    return rows


@nb.njit(cache=True)
def _hemicube_at(corners, i, n, t, s, ox, oy, oz, res, top, side, zn, w, out, idbuf, zbuf):
    """Steps 1–5 with the hemicube at o (frame t, s, n on patch i): adds w
    times each pixel's delta form factor to out[patch seen]."""
    for f in range(5):
        rows = face_ids(corners, i, n, t, s, ox, oy, oz, f, res, zn, idbuf, zbuf)
        for r in range(rows):
            for q in range(res):
                pid = idbuf[r, q]
                if pid >= 0:
                    out[pid] += w * (top[r, q] if f == 0 else side[r, q])


def hemicube_item_buffer(patches, i, res=64):
    """The item buffer of patch i's hemicube at its centroid (steps 1–3), for
    viewing: (faces, deltas) with faces[f] the (rows, res) int32 patch ids
    of face f (face_ids: top, then the sides facing +t, −t, +s, −s; −1 where
    nothing is seen) and deltas[f] their delta form factors; Σ deltas over
    the pixels showing j is the hemicube's F_ij (hemicube_matrix's row i)."""
    res = max(2, int(res) // 2 * 2)
    top, side = hemicube_deltas(res)
    n = np.ascontiguousarray(patches.normal[i], np.float64)
    t, s = _frame(n[0], n[1], n[2])
    o = patches.centroid[i]
    idbuf = np.empty((res, res), np.int32)
    zbuf = np.empty((res, res))
    faces, deltas = [], []
    for f in range(5):
        rows = face_ids(patches.corners, int(i), n, t, s, o[0], o[1], o[2], f, res, _near(patches), idbuf, zbuf)
        faces.append(idbuf[:rows].copy())
        deltas.append(top if f == 0 else side)
    return faces, deltas


@nb.njit(cache=True)
def hemicube_row_kernel(corners, cen, nrm, i, res, top, side, zn, out, idbuf, zbuf, sub=None):
    """F_i· by the hemicube (module doc); out (P,) is overwritten.
    idbuf/zbuf: (res, res) scratch buffers.  sub: None (the hemicube at the
    centroid cen[i]) or (P, k, 3) sub-triangle centroids (sub_centroids):
    the mean over the k hemicubes placed there."""
    P = corners.shape[0]
    for j in range(P):
        out[j] = 0.0
    n = np.array([nrm[i, 0], nrm[i, 1], nrm[i, 2]])
    t, s = _frame(n[0], n[1], n[2])
    if sub is None:
        _hemicube_at(corners, i, n, t, s, cen[i, 0], cen[i, 1], cen[i, 2], res, top, side, zn, 1.0,
                     out, idbuf, zbuf)
    else:
        k = sub.shape[1]
        for a in range(k):
            _hemicube_at(corners, i, n, t, s, sub[i, a, 0], sub[i, a, 1], sub[i, a, 2], res, top, side,
                         zn, 1.0 / k, out, idbuf, zbuf)


@nb.njit(cache=True, parallel=True)
def _hemicube_rows(corners, cen, nrm, res, top, side, zn, rows, F, sub=None):
    P = corners.shape[0]
    for r in nb.prange(rows.shape[0]):
        i = rows[r]
        row = np.empty(P)
        idbuf = np.empty((res, res), np.int32)
        zbuf = np.empty((res, res))
        hemicube_row_kernel(corners, cen, nrm, i, res, top, side, zn, row, idbuf, zbuf, sub)
        for j in range(P):
            F[i, j] = row[j]


def _sub(patches, subdivide):
    """sub_centroids for subdivide m > 1, None (the centroid) for m = 1;
    ValueError for m < 1."""
    m = int(subdivide)
    if m != subdivide or m < 1:
        raise ValueError(f"hemicube_subdivide: {subdivide!r} is not an integer >= 1")
    return None if m == 1 else sub_centroids(patches.corners, m)


def _near(patches):
    return 1e-6 * max(float(np.sqrt(patches.area.max())) if patches.count else 1.0, 1e-9)


def hemicube_matrix(patches, res=128, progress=None, cancel=None, block=None, subdivide=1):
    """(P, P) float32 form factors by the hemicube at resolution ``res``, with
    the sender cut into ``subdivide``² sub-triangles (module doc; row blocks,
    progress and cancel as ``raycast_matrix``)."""
    sub = _sub(patches, subdivide)
    res = max(2, int(res) // 2 * 2)
    top, side = hemicube_deltas(res)
    P = patches.count
    F = np.zeros((P, P), np.float32)
    block = block or max(64, P // 50)
    starts = list(range(0, P, block))
    for b, r0 in enumerate(starts):
        rows = np.arange(r0, min(P, r0 + block), dtype=np.int64)
        _hemicube_rows(patches.corners, patches.centroid, patches.normal, res, top, side,
                       _near(patches), rows, F, sub)
        if progress is not None:
            progress((b + 1) / len(starts))
        if cancel is not None and cancel():
            return None
    return F


class HemicubeRows:
    """Row-at-a-time hemicube for the O(P) progressive solver."""

    def __init__(self, patches, res=128, subdivide=1):
        self.p = patches
        self.sub = _sub(patches, subdivide)
        self.res = max(2, int(res) // 2 * 2)
        self.top, self.side = hemicube_deltas(self.res)
        self.idbuf = np.empty((self.res, self.res), np.int32)
        self.zbuf = np.empty((self.res, self.res))
        self.zn = _near(patches)

    def __call__(self, i, out):
        p = self.p
        hemicube_row_kernel(p.corners, p.centroid, p.normal, int(i), self.res, self.top,
                            self.side, self.zn, out, self.idbuf, self.zbuf, self.sub)
        return out


# ------------------------------------------------------------- conditioning
@nb.njit(cache=True, parallel=True)
def _row_sums(F, d, out):
    """out[i] = Σ_j F_ij d_j (float64 accumulation)."""
    P = F.shape[0]
    for i in nb.prange(P):
        acc = 0.0
        for j in range(P):
            acc += F[i, j] * d[j]
        out[i] = acc


@nb.njit(cache=True, parallel=True)
def _scale_pairs(F, d, use_min):
    """F_ij *= d_i d_j (use_min False: G = A F stays symmetric) or F_ij *= min(d_i, d_j)
    (True: rows with d < 1 come to at most 1, pairs symmetric)."""
    P = F.shape[0]
    for i in nb.prange(P):
        di = d[i]
        for j in range(P):
            F[i, j] = F[i, j] * (min(di, d[j]) if use_min else di * d[j])


@nb.njit(cache=True, parallel=True)
def _diagonal_remainder(F, active):
    """F_ii = 1 − Σ_j≠i F_ij (float64) on active rows: unit rows despite float32."""
    P = F.shape[0]
    for i in nb.prange(P):
        if not active[i]:
            continue
        acc = 0.0
        for j in range(P):
            if j != i:
                acc += F[i, j]
        F[i, i] = 1.0 - acc


def balance_rows(F, tol=1e-12, max_iter=200, hidden=0.5):
    """Every row of an enclosure to sum 1 with reciprocity kept (module doc).

    Symmetric Sinkhorn: d ← sqrt(d / (F d)) until |d_i (F d)_i − 1| < tol.
    Rows whose estimated sum is below ``hidden`` (patches under furniture,
    seeing the back of a face) are not rows of the enclosure: they keep d = 1.
    Then the float32 remainder goes to the diagonal.  In place; returns
    (rows balanced, iterations, largest |row sum − 1| before)."""
    P = F.shape[0]
    s = np.empty(P)
    _row_sums(F, np.ones(P), s)
    active = s >= hidden
    before = float(np.max(np.abs(s[active] - 1.0))) if active.any() else 0.0
    d = np.ones(P)
    it = 0
    for it in range(1, max_iter + 1):
        _row_sums(F, d, s)
        r = d * s
        err = float(np.max(np.abs(r[active] - 1.0))) if active.any() else 0.0
        if err < tol:
            break
        d[active] = np.sqrt(d[active] / np.maximum(s[active], 1e-300))
    _scale_pairs(F, d, False)
    _diagonal_remainder(F, active)
    return int(active.sum()), it, before


def normalize_rows(F, mode="over"):
    """mode "over" → rows summing above 1 brought to 1, "all" → every row of
    an enclosure balanced to 1 (``balance_rows``), "none".  Reciprocity kept
    by either (module doc).  Returns the number of rows that were above 1
    ("over") or balanced ("all").  In place."""
    if mode == "none":
        return 0
    if mode == "all":
        return balance_rows(F)[0]
    P = F.shape[0]
    s = np.empty(P)
    _row_sums(F, np.ones(P), s)
    sel = s > 1.0
    if sel.any():
        c = np.ones(P)
        c[sel] = 1.0 / s[sel]
        _scale_pairs(F, c, True)
    return int(sel.sum())


def symmetrize(F, area):
    """Enforce reciprocity: A_i F_ij and A_j F_ji both become their mean. In place."""
    a = area.astype(np.float64)
    G = F * a[:, None]
    G = 0.5 * (G + G.T)
    F[:] = (G / a[:, None]).astype(F.dtype)
    return F


def reciprocity_error(F, area):
    """max |A_i F_ij − A_j F_ji| / max(A_i F_ij) over the matrix."""
    G = F.astype(np.float64) * area[:, None]
    m = float(np.abs(G).max()) if G.size else 0.0
    return float(np.abs(G - G.T).max()) / m if m > 0 else 0.0


@nb.njit(cache=True, parallel=True)
def _reciprocity_rows(F, area, out):
    P = F.shape[0]
    for i in nb.prange(P):
        err = 0.0
        tot = 0.0
        for j in range(P):
            g = area[i] * F[i, j]
            h = area[j] * F[j, i]
            err += abs(g - h)
            tot += abs(g)
        out[i, 0] = err
        out[i, 1] = tot


def reciprocity_stats(F, area, rows=None):
    """{"max": max_i Σ_j |A_i F_ij − A_j F_ji| / Σ_j A_i F_ij (per row, relative),
    "total": Σ_ij |…| / Σ_ij A_i F_ij} over ``rows`` (default all), without a
    P x P float64 copy."""
    out = np.zeros((F.shape[0], 2))
    _reciprocity_rows(F, np.ascontiguousarray(area, np.float64), out)
    if rows is not None:
        out = out[rows]
    ok = out[:, 1] > 0
    if not ok.any():
        return {"max": 0.0, "total": 0.0}
    return {"max": float(np.max(out[ok, 0] / out[ok, 1])),
            "total": float(out[:, 0].sum() / out[:, 1].sum())}


# ------------------------------------------------------ substructuring rows
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _edge_term(ax, ay, az, bx, by, bz, nx, ny, nz):
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lb = math.sqrt(bx * bx + by * by + bz * bz)
    if la == 0.0 or lb == 0.0:
        return 0.0
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    lc = math.sqrt(cx * cx + cy * cy + cz * cz)
    if lc == 0.0:
        return 0.0
    return math.atan2(lc, ax * bx + ay * by + az * bz) * (cx * nx + cy * ny + cz * nz) / lc


@nb.njit(cache=True)
def point_triangle_ff(corners, c, px, py, pz, nx, ny, nz):
    """``point_polygon_ff`` without allocation when triangle c lies wholly in
    front of p's tangent plane (the common case); clipped cases fall back."""
    ax, ay, az = corners[c, 0, 0] - px, corners[c, 0, 1] - py, corners[c, 0, 2] - pz
    bx, by, bz = corners[c, 1, 0] - px, corners[c, 1, 1] - py, corners[c, 1, 2] - pz
    cx, cy, cz = corners[c, 2, 0] - px, corners[c, 2, 1] - py, corners[c, 2, 2] - pz
    da = ax * nx + ay * ny + az * nz
    db = bx * nx + by * ny + bz * nz
    dc = cx * nx + cy * ny + cz * nz
    if da <= 0.0 and db <= 0.0 and dc <= 0.0:
        return 0.0
    if da > 0.0 and db > 0.0 and dc > 0.0:
        acc = _edge_term(ax, ay, az, bx, by, bz, nx, ny, nz)
        acc += _edge_term(bx, by, bz, cx, cy, cz, nx, ny, nz)
        acc += _edge_term(cx, cy, cz, ax, ay, az, nx, ny, nz)
        return abs(acc) / (2.0 * math.pi)
    return point_polygon_ff(corners, c, px, py, pz, nx, ny, nz)


@nb.njit(cache=True, parallel=True)
def _coarse_row(bvh, ccorn, ccen, cnrm, carea, c, pts, ecen, enrm, parent, elight, shot, out):
    """out[j] = F_jc, element j to coarse patch c: the exact unoccluded point-
    to-triangle factor at j's centroid (at its k sample points when j is near
    c) × one shadow ray per point to a random point of c.  Area-light
    elements (elight >= 0) receive nothing."""
    P = ecen.shape[0]
    k = pts.shape[1]
    near2 = NEAR_FACTOR * NEAR_FACTOR * carea[c]
    cx, cy, cz = ccen[c, 0], ccen[c, 1], ccen[c, 2]
    mx, my, mz = cnrm[c, 0], cnrm[c, 1], cnrm[c, 2]
    ax, ay, az = ccorn[c, 0, 0], ccorn[c, 0, 1], ccorn[c, 0, 2]
    ux, uy, uz = ccorn[c, 1, 0] - ax, ccorn[c, 1, 1] - ay, ccorn[c, 1, 2] - az
    vx, vy, vz = ccorn[c, 2, 0] - ax, ccorn[c, 2, 1] - ay, ccorn[c, 2, 2] - az
    skey = mix32(np.uint32(shot & 0xFFFFFFFF) ^ np.uint32(0x68E31DA4))
    for j in nb.prange(P):
        out[j] = 0.0
        if parent[j] == c or elight[j] >= 0:
            continue
        dx, dy, dz = ecen[j, 0] - cx, ecen[j, 1] - cy, ecen[j, 2] - cz
        nx, ny, nz = enrm[j, 0], enrm[j, 1], enrm[j, 2]
        near = dx * dx + dy * dy + dz * dz < near2
        npt = k if near else 1
        acc = 0.0
        key = mix32(np.uint32(j & 0xFFFFFFFF) ^ skey)
        for s in range(npt):
            if near:
                px, py, pz = pts[j, s, 0], pts[j, s, 1], pts[j, s, 2]
            else:
                px, py, pz = ecen[j, 0], ecen[j, 1], ecen[j, 2]
            if (px - cx) * mx + (py - cy) * my + (pz - cz) * mz <= 0.0:
                continue                     # behind the one-sided shooter
            f = point_triangle_ff(ccorn, c, px, py, pz, nx, ny, nz)
            if f <= 0.0:
                continue
            r1 = math.sqrt(rand(key, s, 0))
            r2 = rand(key, s, 1)
            b1 = r1 * (1.0 - r2)
            b2 = r1 * r2
            qx = ax + b1 * ux + b2 * vx
            qy = ay + b1 * uy + b2 * vy
            qz = az + b1 * uz + b2 * vz
            ox, oy, oz = spawn(bvh, px, py, pz, nx, ny, nz)
            ex, ey, ez = spawn(bvh, qx, qy, qz, mx, my, mz)
            if any_hit(bvh, ox, oy, oz, ex - ox, ey - oy, ez - oz, 1.0):
                continue
            acc += f
        out[j] = acc / npt


class CoarseRows:
    """Element-to-patch rows F_jc for substructured progressive refinement:
    ``rows(c, out)`` fills out (P,) for coarse patch c.  Shooters on an area
    light take the light's factors ``light_ff`` (P, n) (emission.
    light_patch_factors) split by area: F_jc = F_jL A_c / A_L."""

    def __init__(self, bvh, elements, pts, coarse, parent, light_ff=None, light_ids=None):
        self.bvh = bvh
        self.e = elements
        self.c = coarse
        self.pts = pts
        self.parent = np.ascontiguousarray(parent, np.int64)
        self.light_ff = light_ff
        self.col = {}
        if light_ff is not None and coarse.light is not None:
            lid = list(np.asarray(light_ids).tolist())
            sel = coarse.light >= 0
            A = np.bincount(coarse.light[sel], weights=coarse.area[sel],
                            minlength=int(coarse.light.max()) + 1)
            self.col = {int(L): (lid.index(int(L)), float(A[L])) for L in np.unique(coarse.light[sel])}
        self.elight = np.ascontiguousarray(elements.light if elements.light is not None
                                           else np.full(elements.count, -1), np.int32)
        self.shots = 0

    def __call__(self, c, out):
        L = int(self.c.light[c]) if self.c.light is not None else -1
        if L >= 0 and L in self.col:
            k, AL = self.col[L]
            np.multiply(self.light_ff[:, k], self.c.area[c] / AL, out=out)
            out[self.parent == c] = 0.0
        else:
            e, cc = self.e, self.c
            _coarse_row(self.bvh.data, cc.corners, cc.centroid, cc.normal, cc.area, int(c), self.pts,
                        e.centroid, e.normal, self.parent, self.elight, self.shots, out)
        self.shots += 1
        return out
