"""Collapse of the binned-SAH binary tree into a 4-wide BVH (BVH4).

As Embree's BVH4 builders and Ylitie, Karras & Laine 2017 ("Efficient
Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs") do: each
wide node starts from one binary node's two children and repeatedly opens
the inner child of largest surface area (replacing it by its two children)
until it has WIDTH children or only leaves are left.  Leaves (at most
build.MAX_LEAF triangles) are kept as they are.

Any-hit rays walk it (traverse.any_hit: one <4 x float> slab test per node;
1.2-1.8x the binary walk in same-process CPU-time medians on a shared
2-core machine).  Closest-hit rays keep the binary tree: a 4-wide closest
walk with a branchless nearest-first sorting network (git 3ef56fa) measured
0.6-1.0x the binary walk on that machine, inconclusive under its load.

Layout (in ``BVH.data`` nf / ni from word wb = ni[traverse.WIDE_AT] on,
after the binary tree, 128-byte aligned; NODE_WORDS = 32 entries = 128
bytes per node, k below counted from wb):

- node 0 is a header: nf[0:6] the root box (min xyz, max xyz), which the
  traversal's culling slack reads (traverse.py);
- node k >= 1 (the root is node 1): structure of arrays over its 4 children,
  nf[32k + 0:4] min x, [4:8] min y, [8:12] min z, [12:16] max x, [16:20]
  max y, [20:24] max z, so the slab test of all four children reads
  contiguous floats; ni[32k + 24:28] the child references: r >= 1 an inner
  node, r < -1 a leaf with ~r = start << 4 | count (as in build.py), r = -1
  an empty slot with an inverted box (+inf min, -inf max), which no ray enters.
"""
import numpy as np
from numba import njit

WIDTH = 4
NODE_WORDS = 32
REF_OFFSET = 24   # ni[32k + 24 + c]: reference of child c
_INF32 = np.float32(np.inf)


@njit(cache=True)
def _half_area(bf, o):
    ex = max(bf[o + 3] - bf[o], 0.0)
    ey = max(bf[o + 4] - bf[o + 1], 0.0)
    ez = max(bf[o + 5] - bf[o + 2], 0.0)
    return np.float64(ex) * ey + np.float64(ey) * ez + np.float64(ez) * ex


@njit(cache=True)
def collapse(bf, bi, wf, wi):
    """Write the 4-wide tree of binary tree (bf, bi) (build.py layout, root 0)
    into (wf, wi) (module layout; at least binary nodes + 2 nodes). Returns the
    number of wide nodes, header included."""
    for a in range(3):
        wf[a] = min(bf[a], bf[6 + a])
        wf[3 + a] = max(bf[3 + a], bf[9 + a])
    st_b = np.empty(1024, np.int64)   # DFS: <= 3 per level, depth < 128
    st_w = np.empty(1024, np.int64)
    cref = np.empty(WIDTH, np.int64)
    coff = np.empty(WIDTH, np.int64)
    st_b[0] = 0
    st_w[0] = 1
    sp = 1
    n_wide = 2
    while sp > 0:
        sp -= 1
        k = st_b[sp]
        w = st_w[sp]
        cref[0] = bi[16 * k + 12]
        coff[0] = 16 * k
        cref[1] = bi[16 * k + 13]
        coff[1] = 16 * k + 6
        m = 2
        while m < WIDTH:      # open the inner child of largest area
            best = -1
            best_area = -1.0
            for c in range(m):
                if cref[c] >= 0:
                    area = _half_area(bf, coff[c])
                    if area > best_area:
                        best_area = area
                        best = c
            if best < 0:
                break
            r = cref[best]
            cref[best] = bi[16 * r + 12]
            coff[best] = 16 * r
            cref[m] = bi[16 * r + 13]
            coff[m] = 16 * r + 6
            m += 1
        base = NODE_WORDS * w
        for c in range(WIDTH):
            if c < m and cref[c] != -1:
                for a in range(3):
                    wf[base + 4 * a + c] = bf[coff[c] + a]
                    wf[base + 12 + 4 * a + c] = bf[coff[c] + 3 + a]
                if cref[c] >= 0:
                    wi[base + REF_OFFSET + c] = n_wide
                    st_b[sp] = cref[c]
                    st_w[sp] = n_wide
                    sp += 1
                    n_wide += 1
                else:
                    wi[base + REF_OFFSET + c] = cref[c]
            else:
                for a in range(3):
                    wf[base + 4 * a + c] = _INF32
                    wf[base + 12 + 4 * a + c] = -_INF32
                wi[base + REF_OFFSET + c] = -1
    return n_wide
