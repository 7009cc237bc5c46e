"""Binned-SAH BVH construction (numba, iterative).

Top-down build in the manner of Wald 2007 ("On fast Construction of SAH-based
Bounding Volume Hierarchies"): at each node the triangle centroids are
binned into up to NBINS slabs along the axis of largest centroid extent (all
three axes with ONE_AXIS = False), the surface area heuristic is swept over
the bin boundaries, and the triangles are partitioned in place. Child boxes
come from the partition pass, so large nodes bin only a strided sample. Within
a subtree nodes are emitted depth first (the left child of an inner node is
the next node); the few nodes above the subtrees are numbered level by level.
Each node stores the boxes of its two children, so a traversal step reads
one 64-byte node and tests two boxes (layout in traverse.py). Mesh BVHs
also get a 4-wide copy collapsed from it (wide.py) for any-hit rays.

Work is kept on an explicit stack (no recursion). The nodes above T/128
triangles are built first, level by level, the nodes of one level in
parallel; the subtrees below them (at most T/128 triangles each) are then
built in parallel, one list per thread, and packed together. Identical
centroids, or a chain of lopsided splits reaching DEPTH_LIMIT, fall back to
splitting by count, which bounds the depth (the traversal stack has 128
entries).

The per-triangle loops (binning, partition, root bounds) and the SAH sweep
accumulate boxes in scalars, not in small arrays: arrays that may alias the
triangle bounds force a load and store per min / max (the partition pass took
about 1.5x as long that way). The partition is Hoare's (only pairs on the wrong sides are
swapped).
"""
import numpy as np
from numba import njit, prange
from .._jit import INLINE

NBINS = 16         # SAH bins per axis
MAX_LEAF = 8       # most triangles in a leaf (must fit the 4-bit count)
DEPTH_LIMIT = 64   # below this depth, split by count: bounds the depth (stack)
COST_NODE = 1.0    # SAH cost of a traversal step, relative to ...
COST_TRI = 1.0     # ... one ray/triangle test
PAR_MIN = 65536    # nodes binning at least this many triangles do it in parallel
ONE_AXIS = True    # SAH along the largest centroid extent only (Wald 2007 option)
BIN_SAMPLE = 8192  # nodes above 2x this bin a strided sample of about this size
_BIN_SHRINK = 1.0 - 1e-6
_INF32 = np.float32(np.inf)


@njit(cache=True, parallel=True)
def usable_triangles(verts, tris, keep):
    """keep[i]: triangle i has finite vertices and nonzero area (float64 cross)."""
    for i in prange(tris.shape[0]):
        a, b, c = tris[i, 0], tris[i, 1], tris[i, 2]
        finite = True
        for k in range(3):
            finite = finite and np.isfinite(verts[a, k]) and np.isfinite(verts[b, k]) \
                and np.isfinite(verts[c, k])
        e1x = np.float64(verts[b, 0]) - verts[a, 0]
        e1y = np.float64(verts[b, 1]) - verts[a, 1]
        e1z = np.float64(verts[b, 2]) - verts[a, 2]
        e2x = np.float64(verts[c, 0]) - verts[a, 0]
        e2y = np.float64(verts[c, 1]) - verts[a, 1]
        e2z = np.float64(verts[c, 2]) - verts[a, 2]
        cx = e1y * e2z - e1z * e2y
        cy = e1z * e2x - e1x * e2z
        cz = e1x * e2y - e1y * e2x
        keep[i] = finite and (cx != 0.0 or cy != 0.0 or cz != 0.0)


@njit(cache=True, parallel=True)
def prim_bounds(verts, tris, order, pb):
    """pb[6k:6k+6] = (min xyz, max xyz) of triangle order[k]."""
    for k in prange(order.shape[0]):
        i = order[k]
        for a in range(3):
            x0 = verts[tris[i, 0], a]
            x1 = verts[tris[i, 1], a]
            x2 = verts[tris[i, 2], a]
            pb[6 * k + a] = min(x0, min(x1, x2))
            pb[6 * k + 3 + a] = max(x0, max(x1, x2))


@njit(cache=True, parallel=True)
def gather_triangles(verts, tris, order, out):
    """out[9k:9k+9] = vertices of triangle order[k] (leaf order)."""
    for k in prange(order.shape[0]):
        i = order[k]
        for c in range(3):
            for a in range(3):
                out[9 * k + 3 * c + a] = verts[tris[i, c], a]


@njit(cache=True, inline=INLINE, error_model="numpy")
def _bin_of(pb, i, axis, cmin, scale, nb):
    """Bin (0 .. nb-1) of the centroid of box i along axis; NaN/inf safe."""
    c = np.float32(0.5) * (pb[6 * i + axis] + pb[6 * i + 3 + axis])
    kf = (c - cmin) * scale
    if not (kf > 0.0):
        return 0
    if kf >= nb - 1:
        return nb - 1
    return int(kf)


@njit(cache=True, inline=INLINE, error_model="numpy")
def _grow(dst, doff, src, soff):
    for a in range(3):
        if src[soff + a] < dst[doff + a]:
            dst[doff + a] = src[soff + a]
        if src[soff + 3 + a] > dst[doff + 3 + a]:
            dst[doff + 3 + a] = src[soff + 3 + a]


@njit(cache=True, inline=INLINE, error_model="numpy")
def _empty_box(b):
    for a in range(3):
        b[a] = _INF32
        b[3 + a] = -_INF32


@njit(cache=True)
def _bin_range(pb, s, e, stride, a0, a1, cmin, scale, nb, counts, bins):
    """Add triangles s, s+stride, ... < e to counts (3, NBINS) and bins (3, NBINS, 6).

    An axis with scale 0 (no centroid extent) collects everything in bin 0;
    the SAH sweep skips it.
    """
    for i in range(s, e, stride):
        b = 6 * i
        for a in range(a0, a1):
            k = _bin_of(pb, i, a, cmin[a], scale[a], nb)
            counts[a, k] += 1
            for q in range(3):
                lo = pb[b + q]
                hi = pb[b + 3 + q]
                if lo < bins[a, k, q]:
                    bins[a, k, q] = lo
                if hi > bins[a, k, 3 + q]:
                    bins[a, k, 3 + q] = hi


@njit(cache=True, parallel=True)
def _bin_parallel(pb, s, e, stride, a0, a1, cmin, scale, nb, counts, bins):
    """_bin_range over chunks in parallel, then reduced into counts, bins."""
    nch = 16
    step = ((e - s + nch - 1) // nch + stride - 1) // stride * stride
    pc = np.zeros((nch, 3, NBINS), np.int64)
    pbins = np.empty((nch, 3, NBINS, 6), np.float32)
    for c in prange(nch):
        for a in range(3):
            for k in range(NBINS):
                _empty_box(pbins[c, a, k])
        _bin_range(pb, s + c * step, min(e, s + (c + 1) * step), stride, a0, a1,
                   cmin, scale, nb, pc[c], pbins[c])
    for c in range(nch):
        for a in range(3):
            for k in range(nb):
                counts[a, k] += pc[c, a, k]
                _grow(bins[a, k], 0, pbins[c, a, k], 0)


@njit(cache=True, inline=INLINE, error_model="numpy")
def _half_area_at(b, o):
    ex = max(b[o + 3] - b[o], 0.0)
    ey = max(b[o + 4] - b[o + 1], 0.0)
    ez = max(b[o + 5] - b[o + 2], 0.0)
    return np.float64(ex) * ey + np.float64(ey) * ez + np.float64(ez) * ex


@njit(cache=True, inline=INLINE, error_model="numpy")
def _empty_at(b, o):
    for a in range(3):
        b[o + a] = _INF32
        b[o + 3 + a] = -_INF32


@njit(cache=True, inline=INLINE, error_model="numpy")
def _grow_centroid_at(dst, doff, pb, i):
    for a in range(3):
        c = np.float32(0.5) * (pb[6 * i + a] + pb[6 * i + 3 + a])
        if c < dst[doff + a]:
            dst[doff + a] = c
        if c > dst[doff + 3 + a]:
            dst[doff + 3 + a] = c


@njit(cache=True, inline=INLINE, error_model="numpy")
def _swap_prim(pb, order, i, j):
    for q in range(6):
        tmp = pb[6 * i + q]
        pb[6 * i + q] = pb[6 * j + q]
        pb[6 * j + q] = tmp
    ti = order[i]
    order[i] = order[j]
    order[j] = ti


@njit(cache=True)
def _partition(pb, order, s, e, a, cm, sc, nb, best_bin, ch):
    """Partition s..e-1 by centroid bin <= best_bin (Hoare, swapping only pairs
    that are both misplaced); return mid. ch[0:24] = (left box, right box,
    left centroid box, right centroid box), accumulated in scalars (registers)."""
    inf = _INF32
    lx0, ly0, lz0, lx1, ly1, lz1 = inf, inf, inf, -inf, -inf, -inf
    rx0, ry0, rz0, rx1, ry1, rz1 = inf, inf, inf, -inf, -inf, -inf
    lcx0, lcy0, lcz0, lcx1, lcy1, lcz1 = inf, inf, inf, -inf, -inf, -inf
    rcx0, rcy0, rcz0, rcx1, rcy1, rcz1 = inf, inf, inf, -inf, -inf, -inf
    half = np.float32(0.5)
    i = s
    j = e - 1
    while True:
        while i <= j:
            b = 6 * i
            if _bin_of(pb, i, a, cm, sc, nb) > best_bin:
                break
            x0, y0, z0 = pb[b], pb[b + 1], pb[b + 2]
            x1, y1, z1 = pb[b + 3], pb[b + 4], pb[b + 5]
            lx0 = min(lx0, x0); ly0 = min(ly0, y0); lz0 = min(lz0, z0)
            lx1 = max(lx1, x1); ly1 = max(ly1, y1); lz1 = max(lz1, z1)
            cx, cy, cz = half * (x0 + x1), half * (y0 + y1), half * (z0 + z1)
            lcx0 = min(lcx0, cx); lcy0 = min(lcy0, cy); lcz0 = min(lcz0, cz)
            lcx1 = max(lcx1, cx); lcy1 = max(lcy1, cy); lcz1 = max(lcz1, cz)
            i += 1
        while i < j:
            b = 6 * j
            if _bin_of(pb, j, a, cm, sc, nb) <= best_bin:
                break
            x0, y0, z0 = pb[b], pb[b + 1], pb[b + 2]
            x1, y1, z1 = pb[b + 3], pb[b + 4], pb[b + 5]
            rx0 = min(rx0, x0); ry0 = min(ry0, y0); rz0 = min(rz0, z0)
            rx1 = max(rx1, x1); ry1 = max(ry1, y1); rz1 = max(rz1, z1)
            cx, cy, cz = half * (x0 + x1), half * (y0 + y1), half * (z0 + z1)
            rcx0 = min(rcx0, cx); rcy0 = min(rcy0, cy); rcz0 = min(rcz0, cz)
            rcx1 = max(rcx1, cx); rcy1 = max(rcy1, cy); rcz1 = max(rcz1, cz)
            j -= 1
        if i > j:
            break
        # i goes right; if i < j, j goes left: swap them first
        if i < j:
            _swap_prim(pb, order, i, j)
            b = 6 * i
            x0, y0, z0 = pb[b], pb[b + 1], pb[b + 2]
            x1, y1, z1 = pb[b + 3], pb[b + 4], pb[b + 5]
            lx0 = min(lx0, x0); ly0 = min(ly0, y0); lz0 = min(lz0, z0)
            lx1 = max(lx1, x1); ly1 = max(ly1, y1); lz1 = max(lz1, z1)
            cx, cy, cz = half * (x0 + x1), half * (y0 + y1), half * (z0 + z1)
            lcx0 = min(lcx0, cx); lcy0 = min(lcy0, cy); lcz0 = min(lcz0, cz)
            lcx1 = max(lcx1, cx); lcy1 = max(lcy1, cy); lcz1 = max(lcz1, cz)
            i += 1
        b = 6 * j
        x0, y0, z0 = pb[b], pb[b + 1], pb[b + 2]
        x1, y1, z1 = pb[b + 3], pb[b + 4], pb[b + 5]
        rx0 = min(rx0, x0); ry0 = min(ry0, y0); rz0 = min(rz0, z0)
        rx1 = max(rx1, x1); ry1 = max(ry1, y1); rz1 = max(rz1, z1)
        cx, cy, cz = half * (x0 + x1), half * (y0 + y1), half * (z0 + z1)
        rcx0 = min(rcx0, cx); rcy0 = min(rcy0, cy); rcz0 = min(rcz0, cz)
        rcx1 = max(rcx1, cx); rcy1 = max(rcy1, cy); rcz1 = max(rcz1, cz)
        j -= 1
    ch[0], ch[1], ch[2], ch[3], ch[4], ch[5] = lx0, ly0, lz0, lx1, ly1, lz1
    ch[6], ch[7], ch[8], ch[9], ch[10], ch[11] = rx0, ry0, rz0, rx1, ry1, rz1
    ch[12], ch[13], ch[14], ch[15], ch[16], ch[17] = lcx0, lcy0, lcz0, lcx1, lcy1, lcz1
    ch[18], ch[19], ch[20], ch[21], ch[22], ch[23] = rcx0, rcy0, rcz0, rcx1, rcy1, rcz1
    return i


@njit(cache=True, inline=INLINE, error_model="numpy")
def _flush_bin(counts, bins, a, k, c, x0, y0, z0, x1, y1, z1):
    counts[a * NBINS + k] += c
    o = 6 * (a * NBINS + k)
    bins[o] = min(bins[o], x0)
    bins[o + 1] = min(bins[o + 1], y0)
    bins[o + 2] = min(bins[o + 2], z0)
    bins[o + 3] = max(bins[o + 3], x1)
    bins[o + 4] = max(bins[o + 4], y1)
    bins[o + 5] = max(bins[o + 5], z1)


@njit(cache=True)
def _bin_flat(pb, s, e, stride, a0, a1, cmin, scale, nb, counts, bins):
    """_bin_range on flat counts (3 NBINS) / bins (3 NBINS 6).

    Neighbouring triangles tend to share a bin: a run of them is accumulated
    in scalars and added to the bin when the bin changes.
    """
    inf = _INF32
    for a in range(a0, a1):
        cm = cmin[a]
        sc = scale[a]
        cur = -1
        c = 0
        x0, y0, z0, x1, y1, z1 = inf, inf, inf, -inf, -inf, -inf
        for i in range(s, e, stride):
            b = 6 * i
            k = _bin_of(pb, i, a, cm, sc, nb)
            if k != cur:
                if c > 0:
                    _flush_bin(counts, bins, a, cur, c, x0, y0, z0, x1, y1, z1)
                cur = k
                c = 0
                x0, y0, z0, x1, y1, z1 = inf, inf, inf, -inf, -inf, -inf
            c += 1
            x0 = min(x0, pb[b])
            y0 = min(y0, pb[b + 1])
            z0 = min(z0, pb[b + 2])
            x1 = max(x1, pb[b + 3])
            y1 = max(y1, pb[b + 4])
            z1 = max(z1, pb[b + 5])
        if c > 0:
            _flush_bin(counts, bins, a, cur, c, x0, y0, z0, x1, y1, z1)


@njit(cache=True, inline=INLINE, error_model="numpy")
def _area6(x0, y0, z0, x1, y1, z1):
    ex = max(x1 - x0, 0.0)
    ey = max(y1 - y0, 0.0)
    ez = max(z1 - z0, 0.0)
    return np.float64(ex) * ey + np.float64(ey) * ez + np.float64(ez) * ex


@njit(cache=True)
def _sah_sweep(counts, bins, a, nb, larea, lcount, best_cost):
    """SAH over the nb - 1 bin boundaries of axis a; the boxes grow in scalars.

    Returns (cost, boundary) of the best split cheaper than best_cost, or
    (best_cost, -1) if none is.
    """
    inf = _INF32
    x0, y0, z0, x1, y1, z1 = inf, inf, inf, -inf, -inf, -inf
    c = 0
    for k in range(nb - 1):
        o = 6 * (a * NBINS + k)
        x0 = min(x0, bins[o]); y0 = min(y0, bins[o + 1]); z0 = min(z0, bins[o + 2])
        x1 = max(x1, bins[o + 3]); y1 = max(y1, bins[o + 4]); z1 = max(z1, bins[o + 5])
        c += counts[a * NBINS + k]
        larea[k] = _area6(x0, y0, z0, x1, y1, z1)
        lcount[k] = c
    x0, y0, z0, x1, y1, z1 = inf, inf, inf, -inf, -inf, -inf
    c = 0
    best = -1
    for k in range(nb - 1, 0, -1):
        o = 6 * (a * NBINS + k)
        x0 = min(x0, bins[o]); y0 = min(y0, bins[o + 1]); z0 = min(z0, bins[o + 2])
        x1 = max(x1, bins[o + 3]); y1 = max(y1, bins[o + 4]); z1 = max(z1, bins[o + 5])
        c += counts[a * NBINS + k]
        lc = lcount[k - 1]
        if c > 0 and lc > 0:
            cost = larea[k - 1] * lc + _area6(x0, y0, z0, x1, y1, z1) * c
            if cost < best_cost:
                best_cost = cost
                best = k - 1
    return best_cost, best


@njit(cache=True)
def _build_range(pb, order, buf_f, buf_i, task_i, task_f, node_base, defer, dq_i, dq_f):
    """Build the subtree of one task; return (inner nodes written, tasks deferred).

    task_i = (start, end, slot, depth), task_f = (box, centroid box) 12 floats.
    slot: where in buf_i the reference to this subtree goes (-1: the root).
    Inner nodes are numbered from node_base, depth first. Tasks with at most
    ``defer`` triangles (defer > 0) are not built but appended to dq_i / dq_f.
    All scratch is flat and indexed by scalars (no per-node views or slices).
    """
    cap = 2 * DEPTH_LIMIT + 64
    ts_s = np.empty(cap, np.int64)
    ts_e = np.empty(cap, np.int64)
    ts_slot = np.empty(cap, np.int64)
    ts_depth = np.empty(cap, np.int64)
    ts_f = np.empty(cap * 12, np.float32)   # (box, centroid box) per entry
    counts = np.zeros(3 * NBINS, np.int64)
    bins = np.empty(3 * NBINS * 6, np.float32)
    counts3 = np.zeros((3, NBINS), np.int64)
    bins3 = np.empty((3, NBINS, 6), np.float32)
    cmin = np.empty(3, np.float32)
    scale = np.empty(3, np.float32)
    valid = np.zeros(3, np.bool_)
    nd = np.empty(12, np.float32)   # box, centroid box of the current node
    ch = np.empty(24, np.float32)   # lbox, rbox, lcb, rcb
    larea = np.empty(NBINS, np.float64)
    lcount = np.empty(NBINS, np.int64)

    ts_s[0] = task_i[0]
    ts_e[0] = task_i[1]
    ts_slot[0] = task_i[2]
    ts_depth[0] = task_i[3]
    for q in range(12):
        ts_f[q] = task_f[q]
    tsp = 1
    n_nodes = 0
    n_def = 0

    while tsp > 0:
        tsp -= 1
        s = ts_s[tsp]
        e = ts_e[tsp]
        slot = ts_slot[tsp]
        depth = ts_depth[tsp]
        for q in range(12):
            nd[q] = ts_f[12 * tsp + q]
        n = e - s
        if n <= defer and slot >= 0:
            dq_i[n_def, 0] = s
            dq_i[n_def, 1] = e
            dq_i[n_def, 2] = slot
            dq_i[n_def, 3] = depth
            for q in range(12):
                dq_f[n_def, q] = nd[q]
            n_def += 1
            continue
        area = _half_area_at(nd, 0)

        # --- SAH over binned centroids
        best_axis = -1
        best_bin = 0
        best_cost = np.inf
        nb = min(NBINS, n)  # small nodes: fewer bins, the per-node overhead dominates
        if n > 1 and depth < DEPTH_LIMIT:
            any_valid = False
            for a in range(3):
                ext = nd[9 + a] - nd[6 + a]
                valid[a] = ext > 0
                cmin[a] = nd[6 + a]
                scale[a] = np.float32(nb * _BIN_SHRINK / ext) if ext > 0 else 0
                any_valid = any_valid or valid[a]
            a0, a1 = 0, 3
            if ONE_AXIS and any_valid:  # bin only the axis of largest centroid extent
                a0 = 0
                for a in range(1, 3):
                    if nd[9 + a] - nd[6 + a] > nd[9 + a0] - nd[6 + a0]:
                        a0 = a
                a1 = a0 + 1
                for a in range(3):
                    valid[a] = a == a0
            if any_valid:
                for a in range(a0, a1):
                    for k in range(nb):
                        counts[a * NBINS + k] = 0
                        _empty_at(bins, 6 * (a * NBINS + k))
                # the bins only steer the SAH (child boxes come from the
                # partition), so large nodes bin a strided sample
                stride = n // BIN_SAMPLE if n >= 2 * BIN_SAMPLE else 1
                if n >= PAR_MIN * stride:
                    for a in range(3):
                        for k in range(NBINS):
                            counts3[a, k] = 0
                            _empty_box(bins3[a, k])
                    _bin_parallel(pb, s, e, stride, a0, a1, cmin, scale, nb, counts3, bins3)
                    for a in range(3):
                        for k in range(nb):
                            counts[a * NBINS + k] = counts3[a, k]
                            for q in range(6):
                                bins[6 * (a * NBINS + k) + q] = bins3[a, k, q]
                else:
                    _bin_flat(pb, s, e, stride, a0, a1, cmin, scale, nb, counts, bins)
                for a in range(a0, a1):
                    if not valid[a]:
                        continue
                    cost, k = _sah_sweep(counts, bins, a, nb, larea, lcount, best_cost)
                    if k >= 0:
                        best_cost = cost
                        best_axis = a
                        best_bin = k

        leaf_cost = COST_TRI * n * area
        split_cost = COST_NODE * area + COST_TRI * best_cost
        make_leaf = n <= MAX_LEAF and (best_axis < 0 or leaf_cost <= split_cost)

        if make_leaf:
            code = ~((s << 4) | n)
            if slot >= 0:
                buf_i[slot] = code
            else:  # the root is always an inner node: leaf + empty child
                for q in range(6):
                    buf_f[q] = nd[q]
                _empty_at(buf_f, 6)
                buf_i[12] = code
                buf_i[13] = -1
                n_nodes = 1
            continue

        # --- partition (ch: lbox 0, rbox 6, lcb 12, rcb 18)
        if best_axis >= 0:
            a = best_axis
            mid = _partition(pb, order, s, e, a, cmin[a], scale[a], nb, best_bin, ch)
        else:  # identical centroids or too deep: split by count
            for q in range(4):
                _empty_at(ch, 6 * q)
            mid = s + n // 2
            for i in range(s, mid):
                _grow(ch, 0, pb, 6 * i)
                _grow_centroid_at(ch, 12, pb, i)
            for i in range(mid, e):
                _grow(ch, 6, pb, 6 * i)
                _grow_centroid_at(ch, 18, pb, i)

        k = node_base + n_nodes
        n_nodes += 1
        if slot >= 0:
            buf_i[slot] = k
        base = 16 * k
        for q in range(12):
            buf_f[base + q] = ch[q]
        # push right, then left: the left child is popped next and gets k + 1
        for q in range(2):
            o = 12 * tsp
            if q == 0:
                ts_s[tsp] = mid
                ts_e[tsp] = e
                for r in range(6):
                    ts_f[o + r] = ch[6 + r]
                    ts_f[o + 6 + r] = ch[18 + r]
            else:
                ts_s[tsp] = s
                ts_e[tsp] = mid
                for r in range(6):
                    ts_f[o + r] = ch[r]
                    ts_f[o + 6 + r] = ch[12 + r]
            ts_slot[tsp] = base + 13 - q
            ts_depth[tsp] = depth + 1
            tsp += 1
    return n_nodes, n_def


@njit(cache=True, parallel=True)
def _build_deferred(pb, order, buf_f, buf_i, dq_i, dq_f, base, used, owner, n_threads):
    """Build the deferred subtrees, thread w taking those with owner == w."""
    dummy_i = np.empty((1, 4), np.int64)
    dummy_f = np.empty((1, 12), np.float32)
    for w in prange(n_threads):
        for q in range(dq_i.shape[0]):
            if owner[q] == w:
                used[q], _ = _build_range(pb, order, buf_f, buf_i, dq_i[q], dq_f[q],
                                          base[q], 0, dummy_i, dummy_f)


@njit(cache=True)
def _compact(buf_f, buf_i, dq_i, base, used, dst0):
    """Move the deferred subtrees' nodes down to close the gaps between them."""
    dst = dst0
    for q in range(dq_i.shape[0]):
        delta = base[q] - dst
        if used[q] > 0:
            slot = dq_i[q, 2]
            buf_i[slot] -= delta
            for k in range(used[q]):
                src = 16 * (base[q] + k)
                d = 16 * (dst + k)
                for c in range(16):
                    buf_i[d + c] = buf_i[src + c]
                for c in range(12, 14):
                    if buf_i[d + c] >= 0:
                        buf_i[d + c] -= delta
        dst += used[q]
    return dst


@njit(cache=True, parallel=True)
def _build_level(pb, order, buf_f, buf_i, lv_i, lv_f, base, out_i, out_f):
    """One inner node per task of a level (tasks in parallel): task t becomes
    node base + t and its two children go to out_i / out_f[2t], [2t+1]."""
    for t in prange(lv_i.shape[0]):
        n = lv_i[t, 1] - lv_i[t, 0]
        _build_range(pb, order, buf_f, buf_i, lv_i[t], lv_f[t], base + t, n - 1,
                     out_i[2 * t:2 * t + 2], out_f[2 * t:2 * t + 2])


def build_tree(pb, order, buf_f, buf_i, n_threads):
    """Build the BVH over triangles with bounds pb (6T,), permuting pb and order.

    buf_f / buf_i: float32 / int32 views of the node buffer (16 per node, at
    least max(T, 1) nodes). The nodes above ``defer`` triangles are built
    level by level, the nodes of a level in parallel (one node each); the
    subtrees below are then built in parallel, then packed. Returns the number
    of inner nodes.
    """
    n_tri = order.shape[0]
    if n_tri == 0:
        buf_f[0:12] = np.tile(np.float32([np.inf] * 3 + [-np.inf] * 3), 2)  # empty children
        buf_i[12:14] = -1
        return 1
    task_i = np.array([[0, n_tri, -1, 0]], np.int64)
    task_f = root_bounds(pb).reshape(1, 12)
    defer = max(n_tri // 128, 2048) if n_tri >= 16384 else 0
    if defer == 0:
        n_top, _ = _build_range(pb, order, buf_f, buf_i, task_i[0], task_f[0], 0, 0,
                                np.empty((1, 4), np.int64), np.empty((1, 12), np.float32))
        return int(n_top)
    dq_i_parts, dq_f_parts = [], []
    n_top = 0
    lv_i, lv_f = task_i, task_f
    while lv_i.shape[0]:
        out_i = np.empty((2 * lv_i.shape[0], 4), np.int64)
        out_f = np.empty((2 * lv_i.shape[0], 12), np.float32)
        _build_level(pb, order, buf_f, buf_i, lv_i, lv_f, n_top, out_i, out_f)
        n_top += lv_i.shape[0]
        small = out_i[:, 1] - out_i[:, 0] <= defer
        dq_i_parts.append(out_i[small])
        dq_f_parts.append(out_f[small])
        lv_i, lv_f = out_i[~small], out_f[~small]
    dq_i = np.concatenate(dq_i_parts)
    dq_f = np.concatenate(dq_f_parts)
    n_def = dq_i.shape[0]
    sizes = dq_i[:, 1] - dq_i[:, 0]
    base = n_top + np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    # longest-processing-time-first assignment of subtrees to threads
    owner = np.empty(n_def, np.int64)
    load = np.zeros(n_threads)
    for q in np.argsort(-sizes, kind="stable"):
        w = int(np.argmin(load))
        owner[q] = w
        load[w] += sizes[q]
    used = np.zeros(n_def, np.int64)
    _build_deferred(pb, order, buf_f, buf_i, dq_i, dq_f, base, used, owner, n_threads)
    return int(_compact(buf_f, buf_i, dq_i, base, used, n_top))


@njit(cache=True, parallel=True)
def root_bounds(pb):
    """(box, centroid box) of all triangles, 12 floats (parallel over chunks)."""
    n = pb.shape[0] // 6
    nch = 16
    part = np.empty((nch, 12), np.float32)
    half = np.float32(0.5)
    for c in prange(nch):
        inf = _INF32
        x0, y0, z0, x1, y1, z1 = inf, inf, inf, -inf, -inf, -inf
        cx0, cy0, cz0, cx1, cy1, cz1 = inf, inf, inf, -inf, -inf, -inf
        for i in range(c * n // nch, (c + 1) * n // nch):
            b = 6 * i
            ax0, ay0, az0 = pb[b], pb[b + 1], pb[b + 2]
            ax1, ay1, az1 = pb[b + 3], pb[b + 4], pb[b + 5]
            x0 = min(x0, ax0); y0 = min(y0, ay0); z0 = min(z0, az0)
            x1 = max(x1, ax1); y1 = max(y1, ay1); z1 = max(z1, az1)
            cx, cy, cz = half * (ax0 + ax1), half * (ay0 + ay1), half * (az0 + az1)
            cx0 = min(cx0, cx); cy0 = min(cy0, cy); cz0 = min(cz0, cz)
            cx1 = max(cx1, cx); cy1 = max(cy1, cy); cz1 = max(cz1, cz)
        part[c, 0], part[c, 1], part[c, 2] = x0, y0, z0
        part[c, 3], part[c, 4], part[c, 5] = x1, y1, z1
        part[c, 6], part[c, 7], part[c, 8] = cx0, cy0, cz0
        part[c, 9], part[c, 10], part[c, 11] = cx1, cy1, cz1
    out = np.empty(12, np.float32)
    _empty_box(out[0:6])
    _empty_box(out[6:12])
    for c in range(nch):
        _grow(out, 0, part[c], 0)
        _grow(out, 6, part[c], 6)
    return out
