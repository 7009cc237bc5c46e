"""When is a scene an enclosure?  The proof behind "rows sum to 1".

In an enclosure every direction leaving the front of every patch ends on the
front of another patch, so each form-factor row sums to exactly 1 (the
summation rule, Cohen & Wallace 1993 §4.2).  A row estimated below 1 is then
energy lost: with B = E / (1 − ρ·rowsum), a 0.7 % leak is an 87 % error at
ρ = 0.999.  Where this module proves the scene closed, the stored matrix is
balanced to unit rows (formfactors.balance_rows); elsewhere rows keep the
estimator's values (at most 1).

``prove_closed(vertices, triangles)`` returns (closed, why): closed when

1. the surface is watertight and consistently oriented: after welding
   vertices by position, every directed edge (a, b) is matched by exactly one
   (b, a) — each edge is shared by two triangles wound against each other;
2. every connected component with inward normals (negative signed volume,
   Σ (a × b)·c / 6 < 0) is convex, and there is at least one;
3. every component with outward normals (furniture) lies inside the bounding
   box of such a convex inward shell — and a convex shell contains its
   bounding box's intersection with itself, so the furniture's box must also
   be inside the shell: all its bounding-box corners behind every plane.

Then every front-facing direction is caught by a front face: from inside a
convex inward shell a ray hits the shell (or furniture first, whose outer
side faces it).  The test is sufficient, not necessary (a closed L-shaped
room is not proved: its rows keep the estimator's accuracy).
"""
from __future__ import annotations

import hashlib

import numba as nb
import numpy as np

# the convexity test is O(vertices x faces) per inward component: beyond this many
# faces a component is not proved convex (its rows keep the estimator's values)
CONVEX_MAX_FACES = 20000


def _weld(vertices):
    v = np.asarray(vertices, np.float64)
    if v.shape[0] == 0:
        return np.zeros(0, np.int64)
    ext = max(float(np.ptp(v, axis=0).max()), 1e-30)
    q = np.round((v - v.min(axis=0)) / (ext * 1e-7))
    _, weld = np.unique(q, axis=0, return_inverse=True)
    return weld.reshape(-1)


@nb.njit(cache=True)
def _union_find(t, nv):
    parent = np.arange(nv)
    for i in range(t.shape[0]):
        r = t[i, 0]
        while parent[r] != r:
            r = parent[r]
        for k in (1, 2):
            q = t[i, k]
            while parent[q] != q:
                parent[q] = parent[parent[q]]
                q = parent[q]
            if q != r:
                parent[q] = r
    for a in range(nv):
        r = a
        while parent[r] != r:
            r = parent[r]
        parent[a] = r
    return parent


def _components(t, nv):
    """Connected components of triangles sharing a welded vertex (union-find)."""
    roots = _union_find(np.ascontiguousarray(t, np.int64), nv)
    _, comp = np.unique(roots[t[:, 0]], return_inverse=True)
    return comp


def _planes_of(v, tri):
    """(n (T,3), d (T,)): the triangles' planes n·x = d (unit n, zero-area dropped)."""
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    n = np.cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=1)
    keep = ln > 0
    n = n[keep] / ln[keep, None]
    return n, np.einsum("ij,ij->i", n, a[keep])


_PROOFS: dict = {}          # content digest -> (closed, why); a few scenes
_PROOFS_MAX = 8


def prove_closed(vertices, triangles):
    """(closed: bool, why: str) — module doc.  Proofs are remembered by the
    content of the two arrays (a digest costs far less than the weld's sort), so
    a render that asks twice — AUTO's bounce-limit check, then the radiosity
    solve — proves once."""
    va = np.ascontiguousarray(vertices)
    ta = np.ascontiguousarray(triangles)
    h = hashlib.blake2b(digest_size=16)
    for a in (va, ta):
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.data)
    key = h.digest()
    hit = _PROOFS.get(key)
    if hit is None:
        hit = _prove_closed(va, ta)
        if len(_PROOFS) >= _PROOFS_MAX:
            _PROOFS.pop(next(iter(_PROOFS)))
        _PROOFS[key] = hit
    return hit


def _prove_closed(vertices, triangles):
    v = np.asarray(vertices, np.float64)
    tri = np.asarray(triangles, np.int64)
    if tri.shape[0] == 0:
        return False, "no triangles"
    w = _weld(v)
    t = w[tri]
    nondeg = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])
    t, tri = t[nondeg], tri[nondeg]
    nv = int(w.max()) + 1
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    key = e[:, 0] * nv + e[:, 1]
    rkey = e[:, 1] * nv + e[:, 0]
    uk, cnt = np.unique(key, return_counts=True)
    if np.any(cnt != 1):
        return False, "an edge is used twice in the same direction (not consistently oriented)"
    if not np.all(np.isin(rkey, uk)):
        return False, "an open edge (not watertight)"
    comp = _components(t, nv)
    tol = 1e-6 * max(float(np.ptp(v, axis=0).max()), 1e-30)
    shells, furniture = [], []
    for c in range(int(comp.max()) + 1):
        sel = tri[comp == c]
        a, b, cc = v[sel[:, 0]], v[sel[:, 1]], v[sel[:, 2]]
        vol = float(np.einsum("ij,ij->i", np.cross(a, b), cc).sum()) / 6.0
        pts = v[np.unique(sel)]
        if vol < 0:
            if sel.shape[0] > CONVEX_MAX_FACES:
                return False, (f"component {c} faces inwards with {sel.shape[0]} faces, more than "
                               f"{CONVEX_MAX_FACES} to test for convexity")
            n, d = _planes_of(v, sel)
            # inward normals of a convex shell: every vertex on or in front of every plane
            for k in range(0, n.shape[0], 1024):       # chunks of planes: bounded memory
                if np.any(pts @ n[k:k + 1024].T - d[None, k:k + 1024] < -tol):
                    return False, f"component {c} faces inwards but is not convex"
            shells.append((n, d))
        else:
            furniture.append(pts)
    if not shells:
        return False, "no component faces inwards (nothing encloses the patches)"
    for pts in furniture:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        box = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        if not any(np.all(box @ n.T - d[None, :] >= -tol) for n, d in shells):
            return False, "an outward-facing component is not inside a convex inward shell"
    return True, (f"watertight and oriented; {len(shells)} convex inward shell(s), "
                  f"{len(furniture)} outward component(s) inside")
