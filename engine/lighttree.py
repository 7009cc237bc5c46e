"""A light tree for next-event estimation with many lights (Conty & Kulla 2018).

A binary BVH over the *local* emitters of a LightSet (point / spot / area lights
and emissive triangles; sun lights and the world stay outside with their own
selection share, engine/lightsample.py).  Each node bounds its emitters by an
axis-aligned box, their total power ("energy", the weights of the power cdf),
and an orientation cone (axis, θo bounding the emitters' normals, θe their
emission spread about a normal), merged bottom-up as in Conty & Kulla's
Algorithm 1.  One emitter per leaf.

Traversal is stochastic: at an interior node the child is chosen with
probability proportional to its importance seen from the shading point p
(Conty & Kulla eq. 3, Cycles ``light_tree_node_importance``)::

    I = E · |cos θi'| · cos θ' / max(d², r²)

with d the distance from p to the box centre, r the radius of the box's
bounding sphere, θu = asin(r / d) the angle it subtends (π inside),
θ' = max(θ − θo − θu, 0) (0 importance where θ' ≥ θe: p is outside every
emitter's emission), θi' = max(θi − θu, 0) with θi the angle between the shading
normal n and the direction to the box (folded into [0, π/2]: the bound serves
reflection and transmission alike, so no emitter that can reach p is ever given
zero probability).  n = 0 drops that factor.  Both children of zero importance
fall back to their energies (and to ½ where those are zero too).

The probability of choosing a given emitter from p (``tree_pmf``) walks its
leaf's parent chain and multiplies the same branch probabilities: it is the
point-dependent selection MIS needs when a BSDF ray hits an emitter.

Node table ``tree`` (N, NODE_SIZE) float64, node 0 the root (ints stored as floats):

=============  ============================================================
N_LO, N_HI     3 + 3: box (world units)
N_E            energy (sum of the emitters' power weights)
N_AXIS         3: cone axis (unit)
N_THO, N_THE   θo, θe (radians)
N_LEFT/RIGHT   child nodes (−1: leaf)
N_PARENT       parent node (−1: the root)
N_KIND, N_IDX  leaf: the emitter (E_LIGHT: row of ltab, E_TRIANGLE: triangle)
N_C, N_R       3 + 1: box centre and bounding-sphere radius
=============  ============================================================
"""
import math

import numba as nb
import numpy as np

from ._jit import INLINE

N_LO, N_HI, N_E, N_AXIS, N_THO, N_THE = 0, 3, 6, 7, 10, 11
N_LEFT, N_RIGHT, N_PARENT, N_KIND, N_IDX = 12, 13, 14, 15, 16
N_C, N_R = 17, 20
NODE_SIZE = 21

TREE_MIN = 16      # below this many local emitters PATH keeps the power cdf (module doc of lightsample)


# ---------------------------------------------------------------- build
@nb.njit(cache=True)
def _cone_union(a, tha, the_a, b, thb, the_b):
    """The cone bounding two orientation cones (Conty & Kulla 2018, Algorithm 1):
    (ax, ay, az, θo, θe)."""
    if thb > tha:
        a, b = b, a
        tha, thb = thb, tha
    the = max(the_a, the_b)
    c = min(1.0, max(-1.0, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]))
    thd = math.acos(c)
    if min(thd + thb, math.pi) <= tha:
        return a[0], a[1], a[2], tha, the
    tho = 0.5 * (tha + thd + thb)
    if tho >= math.pi:
        return a[0], a[1], a[2], math.pi, the
    thr = tho - tha
    px, py, pz = b[0] - c * a[0], b[1] - c * a[1], b[2] - c * a[2]
    pl = math.sqrt(px * px + py * py + pz * pz)
    if pl < 1e-12:                      # opposite axes: no rotation plane
        return a[0], a[1], a[2], math.pi, the
    cr, sr = math.cos(thr), math.sin(thr)
    x, y, z = cr * a[0] + sr * px / pl, cr * a[1] + sr * py / pl, cr * a[2] + sr * pz / pl
    ln = math.sqrt(x * x + y * y + z * z)
    return x / ln, y / ln, z / ln, tho, the


@nb.njit(cache=True)
def build_tree(lo, hi, energy, axis, tho, the, kind, idx):
    """The node table over M emitters: lo, hi (M, 3) boxes, energy (M,), axis (M, 3),
    tho, the (M,) cone angles, kind, idx (M,) int32 what each emitter is.
    Median split of the box centres along the widest axis (2M − 1 nodes)."""
    M = energy.shape[0]
    tree = np.zeros((2 * M - 1, NODE_SIZE))
    cen = 0.5 * (lo + hi)
    order = np.arange(M)
    # stack of (node, start, end) over ``order``; children are allocated as they are split
    st_node = np.zeros(2 * M, np.int64)
    st_a = np.zeros(2 * M, np.int64)
    st_b = np.zeros(2 * M, np.int64)
    sp = 1
    st_node[0], st_a[0], st_b[0] = 0, 0, M
    tree[0, N_PARENT] = -1.0
    nxt = 1
    post = np.zeros(2 * M - 1, np.int64)       # nodes in creation order, for the bottom-up pass
    npost = 0
    while sp > 0:
        sp -= 1
        node, a, b = st_node[sp], st_a[sp], st_b[sp]
        post[npost] = node
        npost += 1
        if b - a == 1:
            e = order[a]
            tree[node, N_LO:N_LO + 3] = lo[e]
            tree[node, N_HI:N_HI + 3] = hi[e]
            tree[node, N_E] = energy[e]
            tree[node, N_AXIS:N_AXIS + 3] = axis[e]
            tree[node, N_THO] = tho[e]
            tree[node, N_THE] = the[e]
            tree[node, N_LEFT] = -1.0
            tree[node, N_RIGHT] = -1.0
            tree[node, N_KIND] = kind[e]
            tree[node, N_IDX] = idx[e]
            continue
        sub = order[a:b]
        cl = cen[sub]
        ext = np.empty(3)
        for k in range(3):
            ext[k] = cl[:, k].max() - cl[:, k].min()
        ax = int(np.argmax(ext))
        srt = np.argsort(cl[:, ax], kind="mergesort")
        order[a:b] = sub[srt]
        m = (a + b) // 2
        left, right = nxt, nxt + 1
        nxt += 2
        tree[node, N_LEFT] = left
        tree[node, N_RIGHT] = right
        tree[node, N_KIND] = -1.0
        tree[left, N_PARENT] = node
        tree[right, N_PARENT] = node
        st_node[sp], st_a[sp], st_b[sp] = left, a, m
        sp += 1
        st_node[sp], st_a[sp], st_b[sp] = right, m, b
        sp += 1
    for j in range(npost - 1, -1, -1):          # children were created after their parent
        node = post[j]
        if tree[node, N_LEFT] >= 0.0:
            l, r = int(tree[node, N_LEFT]), int(tree[node, N_RIGHT])
            for k in range(3):
                tree[node, N_LO + k] = min(tree[l, N_LO + k], tree[r, N_LO + k])
                tree[node, N_HI + k] = max(tree[l, N_HI + k], tree[r, N_HI + k])
            tree[node, N_E] = tree[l, N_E] + tree[r, N_E]
            x, y, z, to, te = _cone_union(tree[l, N_AXIS:N_AXIS + 3].copy(), tree[l, N_THO], tree[l, N_THE],
                                          tree[r, N_AXIS:N_AXIS + 3].copy(), tree[r, N_THO], tree[r, N_THE])
            tree[node, N_AXIS], tree[node, N_AXIS + 1], tree[node, N_AXIS + 2] = x, y, z
            tree[node, N_THO], tree[node, N_THE] = to, te
        r2 = 0.0
        for k in range(3):
            c = 0.5 * (tree[node, N_LO + k] + tree[node, N_HI + k])
            tree[node, N_C + k] = c
            h = 0.5 * (tree[node, N_HI + k] - tree[node, N_LO + k])
            r2 += h * h
        tree[node, N_R] = math.sqrt(r2)
    return tree


# ---------------------------------------------------------------- traversal
@nb.njit(cache=True, error_model="numpy")
def node_importance(tree, i, px, py, pz, nx, ny, nz):
    """Conty & Kulla's importance of node i seen from p with shading normal n (module doc)."""
    E = tree[i, N_E]
    if E <= 0.0:
        return 0.0
    vx, vy, vz = px - tree[i, N_C], py - tree[i, N_C + 1], pz - tree[i, N_C + 2]
    d2 = vx * vx + vy * vy + vz * vz
    r = tree[i, N_R]
    if d2 <= r * r:                           # inside the bounding sphere: every bound is 1
        return E / max(r * r, 1e-30)
    d = math.sqrt(d2)
    th_u = math.asin(min(1.0, r / d))
    f = 1.0
    tho, the = tree[i, N_THO], tree[i, N_THE]
    if tho + the < math.pi:                   # orientation bound (emitters facing away)
        c = (vx * tree[i, N_AXIS] + vy * tree[i, N_AXIS + 1] + vz * tree[i, N_AXIS + 2]) / d
        th = math.acos(min(1.0, max(-1.0, c)))
        thp = max(th - tho - th_u, 0.0)
        if thp >= the:
            return 0.0
        f = math.cos(thp)
    if nx != 0.0 or ny != 0.0 or nz != 0.0:   # |cos| bound at the shading point
        ci = abs(vx * nx + vy * ny + vz * nz) / d
        thi = math.acos(min(1.0, ci))
        f *= math.cos(max(thi - th_u, 0.0))
    return E * f / d2


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _prob_left(tree, i, px, py, pz, nx, ny, nz):
    """Probability of descending from interior node i to its left child."""
    l, r = int(tree[i, N_LEFT]), int(tree[i, N_RIGHT])
    il = node_importance(tree, l, px, py, pz, nx, ny, nz)
    ir = node_importance(tree, r, px, py, pz, nx, ny, nz)
    if il + ir > 0.0:
        return il / (il + ir)
    el, er = tree[l, N_E], tree[r, N_E]
    if el + er > 0.0:
        return el / (el + er)
    return 0.5


@nb.njit(cache=True, error_model="numpy")
def tree_sample(tree, px, py, pz, nx, ny, nz, u):
    """Choose a leaf from p: (kind, idx, leaf node, pmf); pmf 0: nothing chosen."""
    i = 0
    pmf = 1.0
    while tree[i, N_LEFT] >= 0.0:
        pl = _prob_left(tree, i, px, py, pz, nx, ny, nz)
        if u < pl:
            u = min(u / pl, 0.9999999999999999)
            pmf *= pl
            i = int(tree[i, N_LEFT])
        else:
            u = min((u - pl) / (1.0 - pl), 0.9999999999999999)
            pmf *= 1.0 - pl
            i = int(tree[i, N_RIGHT])
        if pmf <= 0.0:
            return -1, -1, -1, 0.0
    return int(tree[i, N_KIND]), int(tree[i, N_IDX]), i, pmf


@nb.njit(cache=True, error_model="numpy")
def tree_pmf(tree, leaf, px, py, pz, nx, ny, nz):
    """Probability that tree_sample from p chooses leaf node ``leaf``."""
    pmf = 1.0
    i = leaf
    while True:
        par = int(tree[i, N_PARENT])
        if par < 0:
            return pmf
        pl = _prob_left(tree, par, px, py, pz, nx, ny, nz)
        pmf *= pl if int(tree[par, N_LEFT]) == i else 1.0 - pl
        if pmf <= 0.0:
            return 0.0
        i = par


def leaves(tree):
    """(kinds, idx, node) of every leaf, numpy arrays."""
    lf = np.flatnonzero(tree[:, N_LEFT] < 0)
    return tree[lf, N_KIND].astype(np.int32), tree[lf, N_IDX].astype(np.int32), lf
