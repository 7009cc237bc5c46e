"""BVH traversal: closest hit and any hit, per ray (njit device functions) and
in batches (parallel over chunks of rays).

``data`` is ``BVH.data`` = (nf, ni, tri, prim_map):

- nf (float32) and ni (int32) are two views of one 64-byte-aligned buffer.
  From word 0: the binary tree, node k at entries 16k .. 16k+15 (one cache
  line): [0:6] box of child 0 (min xyz, max xyz), [6:12] box of child 1,
  ni[12], ni[13] the child references. A reference r >= 0 is an inner node;
  r < 0 is a leaf holding triangles start .. start+count-1 of ``tri``, with
  ~r = start << 4 | count (an empty child has r = -1 and an inverted box).
  Closest hit walks it.  From word ni[WIDE_AT] (in the root's spare word):
  the same tree collapsed to 4-wide nodes (wide.py), which any hit walks
  with one <4 x float> slab test per node (intrinsics.slab4).  The instance
  level (instance.py) has binary trees only and walks them with
  ``visit_node`` / ``pop_within``.
- tri (9 * T,) float32: triangle vertices in leaf order (see triangle.py).
- prim_map (T,) int32: leaf-order position -> original triangle index.

Boxes use the robust slab test of Ize 2013 ("Robust BVH Ray Traversal",
JCGT 2(2)): the exit distance is widened by (1 + 2 gamma_3), here a slightly
larger factor that also covers folding it into the reciprocal direction, so
float32 rounding never culls a box the ray truly enters. A 0 * inf = NaN
(origin on a slab plane, direction parallel to it) is ignored, which keeps the
test conservative. Children are visited nearest entry first; popped subtrees
whose entry lies beyond the current closest hit are skipped.

Near the ray origin the relative widening is not enough: the watertight
triangle test computes t from vertices translated by the origin, so its
absolute error is about eps |v_k - o_k| / |d_k| (k the dominant axis of d,
v the triangle's vertices), and a triangle on a box face can report t just
below tmax while the box's exact entry distance lies just above it (a ray
starting one ulp above a sheet: tests/test_accel.py).  Boxes are therefore
culled against tmax (1 + 2 gamma) + ``reach_slack``: 8 eps times the
farthest reach from the origin to the BVH's root box over |d|_inf, never
against tmax itself; the triangle test still decides t < tmax exactly.  The
slack is translation and scale invariant (a scene at 1e-6 or 1e6, or far
from the world origin, gets the same culling in its own units).
"""
import numpy as np
from numba import njit, prange

from .intrinsics import slab4, stack_f32, stack_i32
from .triangle import F32_INF, F32_ONE, F32_ZERO, intersect_triangle, ray_setup
from .._jit import INLINE

_EPS32 = 2.0 ** -24
_GAMMA4 = 4 * _EPS32 / (1 - 4 * _EPS32)
# Ize 2013 uses 1 + 2 gamma_3 on t_far; gamma_4 absorbs the extra rounding of
# multiplying it into 1/d once per ray instead of into every t_far.
ROBUST_FAR = np.float32(np.nextafter(np.float32(1 + 2 * _GAMMA4), np.float32(2)))
NO_REF = -1          # empty child / "pop the stack"
_SLACK = np.float32(8 * _EPS32)
CHUNK = 256          # rays per parallel work item in the batch kernels
WIDE_AT = 14         # ni[WIDE_AT]: where the 4-wide copy of the tree starts (bvh.py)


@njit(cache=True, inline=INLINE, error_model="numpy")
def _slab(nf, b, ox, oy, oz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, tbest):
    """(te, hit): the ray's entry distance into the box at nf[b:b+6] less
    slack, and whether the box meets [-slack, tbest] to within slack, i.e.
    te <= exit (module doc).  A subtree is culled once te > the cull distance."""
    tn = -slack
    tf = tbest
    t0 = (nf[b + nx] - ox) * ix
    t1 = (nf[b + 3 - nx] - ox) * fx
    if t0 > tn:
        tn = t0
    if t1 < tf:
        tf = t1
    t0 = (nf[b + 1 + ny] - oy) * iy
    t1 = (nf[b + 4 - ny] - oy) * fy
    if t0 > tn:
        tn = t0
    if t1 < tf:
        tf = t1
    t0 = (nf[b + 2 + nz] - oz) * iz
    t1 = (nf[b + 5 - nz] - oz) * fz
    if t0 > tn:
        tn = t0
    if t1 < tf:
        tf = t1
    te = tn - slack
    return te, te <= tf


@njit(cache=True, inline=INLINE, error_model="numpy")
def reach_slack(x0, y0, z0, x1, y1, z1, ox, oy, oz, dx, dy, dz):
    """Absolute widening of box culling distances for the float32 error of
    triangle distances: 8 eps times the farthest reach from the origin to
    the box [x0, x1] x [y0, y1] x [z0, z1] (the BVH's root box), per unit of
    |d|_inf (module doc).  Translation and scale invariant."""
    r = max(max(abs(x0 - ox), abs(x1 - ox)),
            max(max(abs(y0 - oy), abs(y1 - oy)), max(abs(z0 - oz), abs(z1 - oz))))
    return _SLACK * r / max(abs(dx), max(abs(dy), abs(dz)))


@njit(cache=True, inline=INLINE, error_model="numpy")
def origin_slack(nf, ox, oy, oz, dx, dy, dz):
    """reach_slack of a binary tree (the instance level): its root box is the
    union of the root node's two child boxes."""
    return reach_slack(min(nf[0], nf[6]), min(nf[1], nf[7]), min(nf[2], nf[8]),
                       max(nf[3], nf[9]), max(nf[4], nf[10]), max(nf[5], nf[11]),
                       ox, oy, oz, dx, dy, dz)


@njit(cache=True, inline=INLINE, error_model="numpy")
def _cull(t, slack):
    """The distance boxes are culled against when the nearest allowed hit is t."""
    return t * ROBUST_FAR + slack


@njit(cache=True, inline=INLINE, error_model="numpy")
def _pick(kx, ky, kz, x, y, z):
    """Components of (x, y, z) in the order (kx, ky, kz)."""
    a = x if kx == 0 else (y if kx == 1 else z)
    b = x if ky == 0 else (y if ky == 1 else z)
    c = x if kz == 0 else (y if kz == 1 else z)
    return a, b, c


@njit(cache=True, inline=INLINE, error_model="numpy")
def box_setup(dx, dy, dz):
    """Per-ray slab-test constants for a float32 direction: the reciprocal
    direction, its copy widened by ROBUST_FAR (Ize 2013) and, per axis, the
    offset (0 or 3) of the near slab in a box's six floats.

    box_setup / visit_node / pop_within serve the instance-level walks
    (engine/accel/instance.py); closest_hit and any_hit keep the same steps
    written out, which measured ~7 % faster for closest_hit."""
    ix = F32_ONE / dx
    iy = F32_ONE / dy
    iz = F32_ONE / dz
    return (ix, iy, iz, ix * ROBUST_FAR, iy * ROBUST_FAR, iz * ROBUST_FAR,
            0 if ix >= F32_ZERO else 3, 0 if iy >= F32_ZERO else 3, 0 if iz >= F32_ZERO else 3)


@njit(cache=True, inline=INLINE, error_model="numpy")
def visit_node(nf, ni, node, ox, oy, oz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, tc):
    """The children of inner node ``node`` the ray enters within [-slack, tc],
    nearest first: (first, second, entry of second); NO_REF where there is none."""
    b = node << 4
    tn0, h0 = _slab(nf, b, ox, oy, oz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, tc)
    tn1, h1 = _slab(nf, b + 6, ox, oy, oz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, tc)
    r0 = ni[b + 12]
    r1 = ni[b + 13]
    if h0 and h1:
        if tn1 < tn0:
            return r1, r0, tn0
        return r0, r1, tn1
    if h0:
        return r0, np.int32(NO_REF), tn0
    if h1:
        return r1, np.int32(NO_REF), tn1
    return np.int32(NO_REF), np.int32(NO_REF), tn0


@njit(cache=True, inline=INLINE, error_model="numpy")
def pop_within(st_ref, st_t, sp, tc):
    """Pop the traversal stack down to the first subtree entered before tc:
    (its reference or NO_REF when the stack runs empty, the new stack size)."""
    while sp > 0:
        sp -= 1
        if st_t[sp] <= tc:
            return st_ref[sp], sp
    return np.int32(NO_REF), sp


@njit(cache=True, error_model="numpy")
def closest_hit(data, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest triangle hit with 0 < t < tmax (closest_hit_inline, as a call)."""
    return closest_hit_inline(data, ox, oy, oz, dx, dy, dz, tmax)


@njit(cache=True, error_model="numpy")
def any_hit(data, ox, oy, oz, dx, dy, dz, tmax):
    """True when some triangle is hit with 0 < t < tmax (any_hit_inline, as a call)."""
    return any_hit_inline(data, ox, oy, oz, dx, dy, dz, tmax)


@njit(cache=True, inline=INLINE, error_model="numpy")
def wide_slack(nf, wb, ox, oy, oz, dx, dy, dz):
    """reach_slack of the 4-wide tree at nf[wb:]: its root box is in its header (wide.py)."""
    return reach_slack(nf[wb], nf[wb + 1], nf[wb + 2], nf[wb + 3], nf[wb + 4], nf[wb + 5],
                       ox, oy, oz, dx, dy, dz)


# The traversals are written once, inline: callers that reach the BVH through
# a bigger tuple (engine/accel/instance.py) inline them so that no array of
# the tuple is handed to a call — NRT reference counts on shared arrays cost
# as much as the traversal of a small scene when paid on every ray.
@njit(cache=True, inline=INLINE, error_model="numpy")
def closest_hit_inline(data, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest triangle hit with 0 < t < tmax along o + t d.

    Scalars in (any float type; traced in float32). Returns (t, prim, u, v):
    t float32 (inf on a miss), prim int32 original triangle index (-1 on a
    miss), u, v float32 barycentrics (hit = (1-u-v) v0 + u v1 + v v2).
    """
    nf, ni, tri, pmap = data
    ox = np.float32(ox)
    oy = np.float32(oy)
    oz = np.float32(oz)
    dx = np.float32(dx)
    dy = np.float32(dy)
    dz = np.float32(dz)
    tbest = np.float32(tmax)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(dx, dy, dz)
    if not ok:
        return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO
    okx, oky, okz = _pick(kx, ky, kz, ox, oy, oz)
    slack = origin_slack(nf, ox, oy, oz, dx, dy, dz)
    ix = F32_ONE / dx
    iy = F32_ONE / dy
    iz = F32_ONE / dz
    fx = ix * ROBUST_FAR
    fy = iy * ROBUST_FAR
    fz = iz * ROBUST_FAR
    nx = 0 if ix >= F32_ZERO else 3
    ny = 0 if iy >= F32_ZERO else 3
    nz = 0 if iz >= F32_ZERO else 3
    st_ref = stack_i32()
    st_t = stack_f32()
    sp = 0
    hit_j = -1
    hu = F32_ZERO
    hv = F32_ZERO
    node = 0
    while True:
        b = node << 4
        tc = _cull(tbest, slack)
        tn0, h0 = _slab(nf, b, ox, oy, oz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, tc)
        tn1, h1 = _slab(nf, b + 6, ox, oy, oz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, tc)
        r0 = ni[b + 12]
        r1 = ni[b + 13]
        if h0 and h1:
            if tn1 < tn0:
                r0, r1 = r1, r0
                tn1 = tn0
            st_ref[sp] = r1
            st_t[sp] = tn1
            sp += 1
            cur = r0
        elif h0:
            cur = r0
        elif h1:
            cur = r1
        else:
            cur = NO_REF
        while cur < 0:
            if cur != NO_REF:
                code = ~cur
                start = code >> 4
                for j in range(start, start + (code & 15)):
                    t, u, v = intersect_triangle(tri, j, okx, oky, okz, kx, ky, kz,
                                                 sx, sy, sz, tbest)
                    if t < tbest:
                        tbest = t
                        hit_j = j
                        hu = u
                        hv = v
            cur = NO_REF
            while sp > 0:
                sp -= 1
                if st_t[sp] <= _cull(tbest, slack):
                    cur = st_ref[sp]
                    break
            if cur == NO_REF:
                if hit_j < 0:
                    return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO
                return tbest, pmap[hit_j], hu, hv
        node = cur


@njit(cache=True, inline=INLINE, error_model="numpy")
def any_hit_inline(data, ox, oy, oz, dx, dy, dz, tmax):
    """True when some triangle is hit with 0 < t < tmax along o + t d.

    Walks the 4-wide tree (wide.py, at nf[wb:], wb = ni[WIDE_AT]): one
    <4 x float> slab test per node, children in node order, the first hit
    ends it."""
    nf, ni, tri, pmap = data
    ox = np.float32(ox)
    oy = np.float32(oy)
    oz = np.float32(oz)
    dx = np.float32(dx)
    dy = np.float32(dy)
    dz = np.float32(dz)
    tlim = np.float32(tmax)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(dx, dy, dz)
    if not ok:
        return False
    okx, oky, okz = _pick(kx, ky, kz, ox, oy, oz)
    wb = ni[WIDE_AT]
    slack = wide_slack(nf, wb, ox, oy, oz, dx, dy, dz)
    ix = F32_ONE / dx
    iy = F32_ONE / dy
    iz = F32_ONE / dz
    fx = ix * ROBUST_FAR
    fy = iy * ROBUST_FAR
    fz = iz * ROBUST_FAR
    nxo = 0 if ix >= F32_ZERO else 12
    nyo = 4 if iy >= F32_ZERO else 16
    nzo = 8 if iz >= F32_ZERO else 20
    st_ref = stack_i32()
    sp = 0
    node = 1
    tc = _cull(tlim, slack)
    while True:
        b = wb + (node << 5)
        mask, _, _, _, _ = slab4(nf, b, ox, oy, oz, ix, iy, iz, fx, fy, fz, nxo, nyo, nzo, slack, tc)
        h0 = (mask & 1) != 0
        h1 = (mask & 2) != 0
        h2 = (mask & 4) != 0
        h3 = (mask & 8) != 0
        if h3:
            st_ref[sp] = ni[b + 27]
            sp += 1
        if h2:
            st_ref[sp] = ni[b + 26]
            sp += 1
        if h1:
            st_ref[sp] = ni[b + 25]
            sp += 1
        if h0:
            st_ref[sp] = ni[b + 24]
            sp += 1
        while True:
            if sp == 0:
                return False
            sp -= 1
            cur = st_ref[sp]
            if cur >= 0:
                node = cur
                break
            code = ~cur
            start = code >> 4
            for j in range(start, start + (code & 15)):
                t, u, v = intersect_triangle(tri, j, okx, oky, okz, kx, ky, kz,
                                             sx, sy, sz, tlim)
                if t < tlim:
                    return True


@njit(cache=True, parallel=True, error_model="numpy")
def intersect_batch(data, o, d, tmax, t_out, prim_out, u_out, v_out):
    """closest_hit for rays o[i] + t d[i], t < tmax[i]; writes the (N,) outputs."""
    n = o.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    for c in prange(nchunks):
        end = min(n, (c + 1) * CHUNK)
        for i in range(c * CHUNK, end):
            t, p, u, v = closest_hit(data, o[i, 0], o[i, 1], o[i, 2],
                                     d[i, 0], d[i, 1], d[i, 2], tmax[i])
            t_out[i] = t
            prim_out[i] = p
            u_out[i] = u
            v_out[i] = v


@njit(cache=True, parallel=True, error_model="numpy")
def occluded_batch(data, o, d, tmax, out):
    """any_hit for rays o[i] + t d[i], t < tmax[i]; writes out (N,) bool."""
    n = o.shape[0]
    nchunks = (n + CHUNK - 1) // CHUNK
    for c in prange(nchunks):
        end = min(n, (c + 1) * CHUNK)
        for i in range(c * CHUNK, end):
            out[i] = any_hit(data, o[i, 0], o[i, 1], o[i, 2],
                             d[i, 0], d[i, 1], d[i, 2], tmax[i])
