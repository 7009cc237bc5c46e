"""Binned-SAH BVH construction (numba, iterative).

Top-down build in the manner of Wald 2007 ("On fast Construction of SAH-based
Bounding Volume Hierarchies"): at each node the triangle centroids are
binned into up to NBINS slabs along the axis of largest centroid extent (all
three axes with ONE_AXIS = False), the surface area heuristic is swept over
the bin boundaries, and the triangles are partitioned in place. Child boxes
come from the partition pass, so large nodes bin only a strided sample. Nodes
are emitted depth first (the left child of an inner node is the next node),
and each node stores the boxes of its two children, so a traversal step reads
one 64-byte node and tests two boxes (layout in traverse.py).

Work is kept on an explicit stack (no recursion). The top of the tree is
built first, binning its large nodes in parallel; the subtrees below it
(at most T/128 triangles each) are then built in parallel, one list per
thread, and packed together. Identical centroids, or a chain of lopsided
splits reaching DEPTH_LIMIT, fall back to splitting by count, which bounds
the depth (the traversal stack has 128 entries).
"""
import numpy as np
from numba import njit, prange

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


@njit(cache=True, inline="always")
def _bin_of(pb, i, axis, cmin, scale, nb):
    """Bin (0 .. nb-1) of the centroid of box i along axis; NaN/inf safe."""
    c = np.float32(0.5) * (pb[6 * i + axis] + pb[6 * i + 3 + axis])
    kf = (c - cmin) * scale
    if not (kf > 0.0):
        return 0
    if kf >= nb - 1:
        return nb - 1
    return int(kf)


@njit(cache=True, inline="always")
def _half_area(b):
    ex = max(b[3] - b[0], 0.0)
    ey = max(b[4] - b[1], 0.0)
    ez = max(b[5] - b[2], 0.0)
    return np.float64(ex) * ey + np.float64(ey) * ez + np.float64(ez) * ex


@njit(cache=True, inline="always")
def _grow(dst, doff, src, soff):
    for a in range(3):
        if src[soff + a] < dst[doff + a]:
            dst[doff + a] = src[soff + a]
        if src[soff + 3 + a] > dst[doff + 3 + a]:
            dst[doff + 3 + a] = src[soff + 3 + a]


@njit(cache=True, inline="always")
def _grow_centroid(dst, pb, i):
    for a in range(3):
        c = np.float32(0.5) * (pb[6 * i + a] + pb[6 * i + 3 + a])
        if c < dst[a]:
            dst[a] = c
        if c > dst[3 + a]:
            dst[3 + a] = c


@njit(cache=True, inline="always")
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


@njit(cache=True)
def _build_range(pb, order, buf_f, buf_i, task_i, task_f, node_base, defer, dq_i, dq_f):
    """Build the subtree of one task; return (inner nodes written, tasks deferred).

    task_i = (start, end, slot, depth), task_f = (box, centroid box) 12 floats.
    slot: where in buf_i the reference to this subtree goes (-1: the root).
    Inner nodes are numbered from node_base, depth first. Tasks with at most
    ``defer`` triangles (defer > 0) are not built but appended to dq_i / dq_f.
    """
    cap = 2 * DEPTH_LIMIT + 64
    ts_s = np.empty(cap, np.int64)
    ts_e = np.empty(cap, np.int64)
    ts_slot = np.empty(cap, np.int64)
    ts_depth = np.empty(cap, np.int64)
    ts_box = np.empty((cap, 6), np.float32)
    ts_cb = np.empty((cap, 6), np.float32)
    counts = np.zeros((3, NBINS), np.int64)
    bins = np.empty((3, NBINS, 6), np.float32)
    cmin = np.empty(3, np.float32)
    scale = np.empty(3, np.float32)
    valid = np.zeros(3, np.bool_)
    box = np.empty(6, np.float32)
    cb = np.empty(6, np.float32)
    lbox = np.empty(6, np.float32)
    rbox = np.empty(6, np.float32)
    lcb = np.empty(6, np.float32)
    rcb = np.empty(6, np.float32)
    acc = np.empty(6, np.float32)
    larea = np.empty(NBINS, np.float64)
    lcount = np.empty(NBINS, np.int64)

    ts_s[0] = task_i[0]
    ts_e[0] = task_i[1]
    ts_slot[0] = task_i[2]
    ts_depth[0] = task_i[3]
    ts_box[0] = task_f[0:6]
    ts_cb[0] = task_f[6:12]
    tsp = 1
    n_nodes = 0
    n_def = 0

    while tsp > 0:
        tsp -= 1
        s = ts_s[tsp]
        e = ts_e[tsp]
        slot = ts_slot[tsp]
        depth = ts_depth[tsp]
        box[:] = ts_box[tsp]
        cb[:] = ts_cb[tsp]
        n = e - s
        if n <= defer and slot >= 0:
            dq_i[n_def, 0] = s
            dq_i[n_def, 1] = e
            dq_i[n_def, 2] = slot
            dq_i[n_def, 3] = depth
            dq_f[n_def, 0:6] = box
            dq_f[n_def, 6:12] = cb
            n_def += 1
            continue
        area = _half_area(box)

        # --- SAH over binned centroids
        best_axis = -1
        best_bin = 0
        best_cost = np.inf
        nb = min(NBINS, n)  # small nodes: fewer bins, the per-node overhead dominates
        if n > 1 and depth < DEPTH_LIMIT:
            any_valid = False
            for a in range(3):
                ext = cb[3 + a] - cb[a]
                valid[a] = ext > 0
                cmin[a] = cb[a]
                scale[a] = np.float32(nb * _BIN_SHRINK / ext) if ext > 0 else 0
                any_valid = any_valid or valid[a]
            a0, a1 = 0, 3
            if ONE_AXIS and any_valid:  # bin only the axis of largest centroid extent
                a0 = 0
                for a in range(1, 3):
                    if cb[3 + a] - cb[a] > cb[3 + a0] - cb[a0]:
                        a0 = a
                a1 = a0 + 1
                for a in range(3):
                    valid[a] = a == a0
            if any_valid:
                for a in range(3):
                    for k in range(nb):
                        counts[a, k] = 0
                        _empty_box(bins[a, k])
                # the bins only steer the SAH (child boxes come from the
                # partition), so large nodes bin a strided sample
                stride = n // BIN_SAMPLE if n >= 2 * BIN_SAMPLE else 1
                if n >= PAR_MIN * stride:
                    _bin_parallel(pb, s, e, stride, a0, a1, cmin, scale, nb, counts, bins)
                else:
                    _bin_range(pb, s, e, stride, a0, a1, cmin, scale, nb, counts, bins)
                for a in range(3):
                    if not valid[a]:
                        continue
                    _empty_box(acc)
                    c = 0
                    for k in range(nb - 1):
                        _grow(acc, 0, bins[a, k], 0)
                        c += counts[a, k]
                        larea[k] = _half_area(acc)
                        lcount[k] = c
                    _empty_box(acc)
                    c = 0
                    for k in range(nb - 1, 0, -1):
                        _grow(acc, 0, bins[a, k], 0)
                        c += counts[a, k]
                        lc = lcount[k - 1]
                        if c > 0 and lc > 0:
                            cost = larea[k - 1] * lc + _half_area(acc) * c
                            if cost < best_cost:
                                best_cost = cost
                                best_axis = a
                                best_bin = k - 1

        leaf_cost = COST_TRI * n * area
        split_cost = COST_NODE * area + COST_TRI * best_cost
        make_leaf = n <= MAX_LEAF and (best_axis < 0 or leaf_cost <= split_cost)

        if make_leaf:
            code = ~((s << 4) | n)
            if slot >= 0:
                buf_i[slot] = code
            else:  # the root is always an inner node: leaf + empty child
                buf_f[0:6] = box
                _empty_box(buf_f[6:12])
                buf_i[12] = code
                buf_i[13] = -1
                n_nodes = 1
            continue
            continue

        # --- partition
        _empty_box(lbox)
        _empty_box(rbox)
        _empty_box(lcb)
        _empty_box(rcb)
        if best_axis >= 0:
            a = best_axis
            i = s
            j = e - 1
            while i <= j:
                if _bin_of(pb, i, a, cmin[a], scale[a], nb) <= best_bin:
                    _grow(lbox, 0, pb, 6 * i)
                    _grow_centroid(lcb, pb, i)
                    i += 1
                else:
                    for q in range(6):
                        tmp = pb[6 * i + q]
                        pb[6 * i + q] = pb[6 * j + q]
                        pb[6 * j + q] = tmp
                    ti = order[i]
                    order[i] = order[j]
                    order[j] = ti
                    _grow(rbox, 0, pb, 6 * j)
                    _grow_centroid(rcb, pb, j)
                    j -= 1
            mid = i
        else:  # identical centroids or too deep: split by count
            mid = s + n // 2
            for i in range(s, mid):
                _grow(lbox, 0, pb, 6 * i)
                _grow_centroid(lcb, pb, i)
            for i in range(mid, e):
                _grow(rbox, 0, pb, 6 * i)
                _grow_centroid(rcb, pb, i)

        k = node_base + n_nodes
        n_nodes += 1
        if slot >= 0:
            buf_i[slot] = k
        base = 16 * k
        buf_f[base:base + 6] = lbox
        buf_f[base + 6:base + 12] = rbox
        # push right, then left: the left child is popped next and gets k + 1
        for q in range(2):
            if q == 0:
                ts_s[tsp] = mid
                ts_e[tsp] = e
                ts_box[tsp] = rbox
                ts_cb[tsp] = rcb
            else:
                ts_s[tsp] = s
                ts_e[tsp] = mid
                ts_box[tsp] = lbox
                ts_cb[tsp] = lcb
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


def build_tree(pb, order, buf_f, buf_i, n_threads):
    """Build the BVH over triangles with bounds pb (6T,), permuting pb and order.

    buf_f / buf_i: float32 / int32 views of the node buffer (16 per node, at
    least max(T, 1) nodes). The top of the tree is built serially (binning
    large nodes in parallel); the subtrees below it are built in parallel,
    then packed. Returns the number of inner nodes.
    """
    n_tri = order.shape[0]
    if n_tri == 0:
        buf_f[0:12] = np.tile(np.float32([np.inf] * 3 + [-np.inf] * 3), 2)  # empty children
        buf_i[12:14] = -1
        return 1
    task_i = np.array([0, n_tri, -1, 0], np.int64)
    task_f = root_bounds(pb)
    defer = max(n_tri // 128, 2048) if n_tri >= 16384 else 0
    # each top node has more than ``defer`` triangles; a chain of them down to
    # the depth limit can defer one sibling per level
    cap = 2 * (n_tri // defer + 1) * (DEPTH_LIMIT + 1) if defer else 1
    dq_i = np.empty((cap, 4), np.int64)
    dq_f = np.empty((dq_i.shape[0], 12), np.float32)
    n_top, n_def = _build_range(pb, order, buf_f, buf_i, task_i, task_f, 0, defer, dq_i, dq_f)
    if n_def == 0:
        return int(n_top)
    dq_i = dq_i[:n_def]
    dq_f = dq_f[:n_def]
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


@njit(cache=True)
def root_bounds(pb):
    """(box, centroid box) of all triangles, 12 floats."""
    out = np.empty(12, np.float32)
    _empty_box(out[0:6])
    _empty_box(out[6:12])
    for i in range(pb.shape[0] // 6):
        _grow(out, 0, pb, 6 * i)
        _grow_centroid(out[6:12], pb, i)
    return out
