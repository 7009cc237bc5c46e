"""Octree: the box of the mesh split at its centre into eight octants,
recursively, until a cell holds at most ``LEAF_MAX`` triangles, reaches
``MAX_DEPTH``, or no octant would hold fewer triangles than its parent (a
cluster of coincident triangles cannot be separated; Glassner 1984's space
subdivision, the structure the chapter names).

Build: breadth first, in numba.  A triangle is listed in every leaf its
bounding box, widened by ``PAD`` of the root box, overlaps.

Traversal: a stack of cells, the children a ray enters pushed farthest first
so the nearest is walked next; a popped cell whose entry lies beyond the
nearest hit so far is skipped.  The box test is the BVH's robust slab test
(traverse._slab, Ize 2013, culled against tmax (1 + 2 gamma) +
traverse.reach_slack), the triangle test its Woop 2013 test.

``data`` = (tri, prim_map, boxes (6N,) float32 min/max xyz per cell,
child (N,) int32: the first of 8 consecutive children or -1 for a leaf,
start (N+1,) int32, ids (R,) int32 leaf positions): leaf k lists
ids[start[k]:start[k+1]].
"""
import numpy as np
from numba import njit

from .brute import any_in_range, test_range
from .intrinsics import stack_f32, stack_i32
from .traverse import _cull, _pick, _slab, reach_slack, ROBUST_FAR
from .triangle import F32_INF, F32_ONE, F32_ZERO, ray_setup
from .._jit import INLINE

LEAF_MAX = 8      # triangles a leaf may hold before it is split
MAX_DEPTH = 12    # levels below the root at most (stack: <= 7 per level + 1)
PAD = 1e-5        # triangle boxes are widened by this fraction of the root box


@njit(cache=True, error_model="numpy")
def build_cells(pb, root):
    """Octree over padded triangle boxes pb (6T,) float32 inside ``root``
    (6,) float64.  Returns (boxes, child, start, ids) (module doc)."""
    n_tri = pb.shape[0] // 6
    boxes = [root[a] for a in range(6)]
    child = [-1]
    depth = [0]
    seg_lo = [0]           # the current level's triangle lists, per node
    seg_hi = [n_tri]
    level = [0]
    refs = np.arange(n_tri).astype(np.int32)
    leaf_of = [0]          # node -> row of start (leaves only), filled at the end
    leaf_ids = [np.int32(0)]
    leaf_ids.clear()
    leaf_start = [0]
    leaf_node = [0]
    leaf_node.clear()
    while len(level):
        nxt_level = [0]
        nxt_level.clear()
        nxt_lo = [0]
        nxt_lo.clear()
        nxt_hi = [0]
        nxt_hi.clear()
        nxt_refs = [np.int32(0)]
        nxt_refs.clear()
        for q in range(len(level)):
            node = level[q]
            lo, hi = seg_lo[q], seg_hi[q]
            n = hi - lo
            split = n > LEAF_MAX and depth[node] < MAX_DEPTH
            if split:
                b = 6 * node
                cx = 0.5 * (boxes[b] + boxes[b + 3])
                cy = 0.5 * (boxes[b + 1] + boxes[b + 4])
                cz = 0.5 * (boxes[b + 2] + boxes[b + 5])
                first = len(child)
                counts_max = 0
                base = len(nxt_refs)
                for o in range(8):
                    x0 = boxes[b] if (o & 1) == 0 else cx
                    x1 = cx if (o & 1) == 0 else boxes[b + 3]
                    y0 = boxes[b + 1] if (o & 2) == 0 else cy
                    y1 = cy if (o & 2) == 0 else boxes[b + 4]
                    z0 = boxes[b + 2] if (o & 4) == 0 else cz
                    z1 = cz if (o & 4) == 0 else boxes[b + 5]
                    s0 = len(nxt_refs)
                    for r in range(lo, hi):
                        k = refs[r]
                        if pb[6 * k] <= x1 and pb[6 * k + 3] >= x0 and \
                                pb[6 * k + 1] <= y1 and pb[6 * k + 4] >= y0 and \
                                pb[6 * k + 2] <= z1 and pb[6 * k + 5] >= z0:
                            nxt_refs.append(refs[r])
                    counts_max = max(counts_max, len(nxt_refs) - s0)
                    nxt_lo.append(s0)
                    nxt_hi.append(len(nxt_refs))
                    nxt_level.append(first + o)
                    boxes.extend([x0, y0, z0, x1, y1, z1])
                    child.append(-1)
                    depth.append(depth[node] + 1)
                if counts_max >= n:          # no octant separates anything: keep a leaf
                    for _ in range(8):
                        nxt_lo.pop()
                        nxt_hi.pop()
                        nxt_level.pop()
                        child.pop()
                        depth.pop()
                        for _a in range(6):
                            boxes.pop()
                    while len(nxt_refs) > base:
                        nxt_refs.pop()
                    split = False
                else:
                    child[node] = first
            if not split:
                leaf_node.append(node)
                for r in range(lo, hi):
                    leaf_ids.append(refs[r])
                leaf_start.append(len(leaf_ids))
        level = nxt_level
        seg_lo = nxt_lo
        seg_hi = nxt_hi
        refs = np.empty(len(nxt_refs), np.int32)
        for r in range(len(nxt_refs)):
            refs[r] = nxt_refs[r]
    n_nodes = len(child)
    out_boxes = np.empty(6 * n_nodes, np.float32)
    for i in range(6 * n_nodes):
        out_boxes[i] = boxes[i]
    out_child = np.empty(n_nodes, np.int32)
    for i in range(n_nodes):
        out_child[i] = child[i]
    # per node: its row in start (leaves), so start has N + 1 rows in node order
    start = np.zeros(n_nodes + 1, np.int32)
    counts = np.zeros(n_nodes, np.int32)
    for li in range(len(leaf_node)):
        counts[leaf_node[li]] = leaf_start[li + 1] - leaf_start[li]
    for i in range(n_nodes):
        start[i + 1] = start[i] + counts[i]
    ids = np.empty(start[n_nodes], np.int32)
    for li in range(len(leaf_node)):
        node = leaf_node[li]
        for r in range(leaf_start[li + 1] - leaf_start[li]):
            ids[start[node] + r] = leaf_ids[leaf_start[li] + r]
    return out_boxes, out_child, start, ids


@njit(cache=True, inline=INLINE, error_model="numpy")
def _setup(boxes, ox, oy, oz, dx, dy, dz):
    """Per-ray slab constants (traverse.box_setup) and the reach slack of the root box."""
    ix = F32_ONE / dx
    iy = F32_ONE / dy
    iz = F32_ONE / dz
    slack = reach_slack(boxes[0], boxes[1], boxes[2], boxes[3], boxes[4], boxes[5],
                        ox, oy, oz, dx, dy, dz)
    return (ix, iy, iz, ix * ROBUST_FAR, iy * ROBUST_FAR, iz * ROBUST_FAR,
            0 if ix >= F32_ZERO else 3, 0 if iy >= F32_ZERO else 3,
            0 if iz >= F32_ZERO else 3, np.float32(slack))


@njit(cache=True, error_model="numpy")
def closest_hit(data, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest triangle hit with 0 < t < tmax, walking the cells nearest
    first (module doc).  Returns (t, prim, u, v) as traverse.closest_hit."""
    tri, pmap, boxes, child, start, ids = data
    ox, oy, oz = np.float32(ox), np.float32(oy), np.float32(oz)
    dx, dy, dz = np.float32(dx), np.float32(dy), np.float32(dz)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(dx, dy, dz)
    if not ok:
        return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO
    okx, oky, okz = _pick(kx, ky, kz, ox, oy, oz)
    ix, iy, iz, fx, fy, fz, nx, ny, nz, slack = _setup(boxes, ox, oy, oz, dx, dy, dz)
    tbest = np.float32(tmax)
    j_best = -1
    hu = F32_ZERO
    hv = F32_ZERO
    st_ref = stack_i32()
    st_t = stack_f32()
    te, h = _slab(boxes, 0, ox, oy, oz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, _cull(tbest, slack))
    sp = 0
    if h:
        st_ref[0] = 0
        st_t[0] = te
        sp = 1
    ch_t = stack_f32()
    ch_r = stack_i32()
    while sp > 0:
        sp -= 1
        node = st_ref[sp]
        tc = _cull(tbest, slack)
        if st_t[sp] > tc:
            continue
        first = child[node]
        if first < 0:
            tbest, j_best, hu, hv = test_range(tri, ids, start[node], start[node + 1], okx, oky, okz,
                                               kx, ky, kz, sx, sy, sz, tbest, j_best, hu, hv)
            continue
        m = 0                                   # children entered, sorted by entry (insertion)
        for o in range(8):
            te, h = _slab(boxes, 6 * (first + o), ox, oy, oz, ix, iy, iz, fx, fy, fz,
                          nx, ny, nz, slack, tc)
            if h:
                p = m
                while p > 0 and ch_t[p - 1] < te:
                    ch_t[p] = ch_t[p - 1]
                    ch_r[p] = ch_r[p - 1]
                    p -= 1
                ch_t[p] = te
                ch_r[p] = first + o
                m += 1
        for p in range(m):                      # farthest first: the nearest is popped next
            st_ref[sp] = ch_r[p]
            st_t[sp] = ch_t[p]
            sp += 1
    if j_best < 0:
        return F32_INF, np.int32(-1), F32_ZERO, F32_ZERO
    return tbest, pmap[j_best], hu, hv


@njit(cache=True, error_model="numpy")
def any_hit(data, ox, oy, oz, dx, dy, dz, tmax):
    """True when some triangle is hit with 0 < t < tmax (the first hit ends the walk)."""
    tri, pmap, boxes, child, start, ids = data
    ox, oy, oz = np.float32(ox), np.float32(oy), np.float32(oz)
    dx, dy, dz = np.float32(dx), np.float32(dy), np.float32(dz)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(dx, dy, dz)
    if not ok:
        return False
    okx, oky, okz = _pick(kx, ky, kz, ox, oy, oz)
    ix, iy, iz, fx, fy, fz, nx, ny, nz, slack = _setup(boxes, ox, oy, oz, dx, dy, dz)
    tlim = np.float32(tmax)
    tc = _cull(tlim, slack)
    st_ref = stack_i32()
    te, h = _slab(boxes, 0, ox, oy, oz, ix, iy, iz, fx, fy, fz, nx, ny, nz, slack, tc)
    if not h:
        return False
    st_ref[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = st_ref[sp]
        first = child[node]
        if first < 0:
            if any_in_range(tri, ids, start[node], start[node + 1], okx, oky, okz,
                            kx, ky, kz, sx, sy, sz, tlim):
                return True
            continue
        for o in range(8):
            te, h = _slab(boxes, 6 * (first + o), ox, oy, oz, ix, iy, iz, fx, fy, fz,
                          nx, ny, nz, slack, tc)
            if h:
                st_ref[sp] = first + o
                sp += 1
    return False
