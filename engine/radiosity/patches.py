"""Patches: the scene's triangles cut into a regular barycentric grid of
sub-triangles (the radiosity elements), and the shared grid nodes where the
display interpolates (Gouraud 1971 on the patch mesh).

A scene triangle (A, B, C) at level n holds n² patches.  Grid node (i, j),
i + j <= n, sits at A + i/n (B - A) + j/n (C - A); the BVH's barycentrics
(u, v) of a hit map to grid coordinates (u n, v n).  Row j of the grid holds
the "up" patches (i, j), (i+1, j), (i, j+1) at local index 2nj - j² + 2i and
the "down" patches (i+1, j), (i+1, j+1), (i, j+1) at 2nj - j² + 2i + 1, so a
hit finds its patch in O(1).  Local node (i, j) is j(n+1) - j(j-1)/2 + i.

Nodes are welded across triangles of the same *surface*: triangles that
share an edge, have the same material and meet at less than ``crease_deg``
(30° by default).  A node's value is the area-weighted mean of the patches
around it on that surface only, so light never bleeds across a crease or a
material boundary (Cohen & Wallace 1993, §8.2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass
class Patches:
    """The radiosity elements of a scene.

    corners (P,3,3) float64 world positions (counter-clockwise = front).
    centroid (P,3), normal (P,3) unit, area (P,) m², material (P,) int32,
    tri (P,) int32 source scene triangle.
    tri_level (T,) int32 subdivision level n (n² patches), tri_patch0 (T,)
      int64 first patch of each triangle, tri_node0 (T,) int64 first entry of
      the triangle's local nodes in node_map.
    node_map (sum (n+1)(n+2)/2,) int32 local node -> welded node id.
    node_count: welded nodes.  surface (T,) int32 surface group of a triangle.
    node_weights: (nodes x patches) scipy CSR, rows summing to 1 (area weights).
    patch_size: the target size used, m.
    """
    corners: np.ndarray
    centroid: np.ndarray
    normal: np.ndarray
    area: np.ndarray
    material: np.ndarray
    tri: np.ndarray
    tri_level: np.ndarray
    tri_patch0: np.ndarray
    tri_node0: np.ndarray
    node_map: np.ndarray
    node_count: int
    surface: np.ndarray
    node_weights: object
    patch_size: float

    @property
    def count(self):
        return self.area.shape[0]

    def node_values(self, values):
        """(nodes, C) area-weighted means of per-patch ``values`` (P, C)."""
        return np.ascontiguousarray(self.node_weights @ np.asarray(values, np.float64))


def default_patch_size(scene):
    """A tenth of the scene's largest extent (a few thousand patches for a room)."""
    lo, hi = scene.bounds()
    ext = float(np.max(hi - lo))
    return ext / 10.0 if ext > 0 else 1.0


def _weld(points, tol):
    """Integer id per point, equal for points within ~tol (quantised positions)."""
    q = np.round(points / tol).astype(np.int64)
    _, inv = np.unique(q, axis=0, return_inverse=True)
    return inv.reshape(-1)


def surface_groups(scene, crease_deg=30.0):
    """(T,) int32 surface id: union of edge-adjacent triangles with equal
    material whose face normals differ by less than ``crease_deg``."""
    T = scene.triangle_count
    if T == 0:
        return np.zeros(0, np.int32)
    lo, hi = scene.bounds()
    tol = max(float(np.max(hi - lo)), 1e-9) * 1e-7
    vid = _weld(scene.vertices.astype(np.float64), tol)
    tv = vid[scene.triangles]                               # (T,3) welded vertex ids
    e = np.concatenate([tv[:, [0, 1]], tv[:, [1, 2]], tv[:, [2, 0]]])
    e.sort(axis=1)
    owner = np.tile(np.arange(T), 3)
    order = np.lexsort((e[:, 1], e[:, 0]))
    e, owner = e[order], owner[order]
    same = np.all(e[1:] == e[:-1], axis=1)
    a, b = owner[:-1][same], owner[1:][same]
    fn = scene.face_normals().astype(np.float64)
    ok = (scene.material[a] == scene.material[b]) & \
         (np.sum(fn[a] * fn[b], axis=1) > math.cos(math.radians(crease_deg)))
    g = sp.coo_matrix((np.ones(int(ok.sum())), (a[ok], b[ok])), shape=(T, T))
    _, labels = sp.csgraph.connected_components(g, directed=False)
    return labels.astype(np.int32)


def triangle_levels(scene, patch_size):
    """(T,) int32 level n per triangle: patches of area about patch_size²/2
    and edges no longer than about 1.5 patch_size."""
    v = scene.vertices.astype(np.float64)
    t = scene.triangles
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    longest = np.max([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                      np.linalg.norm(a - c, axis=1)], axis=0)
    n = np.maximum(np.ceil(np.sqrt(2.0 * area) / patch_size), np.ceil(longest / (1.5 * patch_size)))
    return np.clip(n, 1, 4096).astype(np.int32)


def _template(n):
    """Local grid of level n: patch node triples (n²,3) of local node ids,
    node (i, j) coordinates ((n+1)(n+2)/2, 2)."""
    nodes = [(i, j) for j in range(n + 1) for i in range(n + 1 - j)]
    nid = {ij: k for k, ij in enumerate(nodes)}
    tris = []
    for j in range(n):
        for i in range(n - j):
            tris.append((nid[(i, j)], nid[(i + 1, j)], nid[(i, j + 1)]))
            if i + j <= n - 2:
                tris.append((nid[(i + 1, j)], nid[(i + 1, j + 1)], nid[(i, j + 1)]))
    return np.array(tris, np.int64).reshape(-1, 3), np.array(nodes, np.float64).reshape(-1, 2)


def make_patches(scene, patch_size=None, levels=None, crease_deg=30.0):
    """Cut every scene triangle into patches (module docstring).

    patch_size: target size in metres (default ``default_patch_size``).
    levels: optional (T,) int levels overriding the size rule (adaptive
    refinement passes them in).  Returns ``Patches``.
    """
    if patch_size is None or patch_size <= 0:
        patch_size = default_patch_size(scene)
    T = scene.triangle_count
    lev = triangle_levels(scene, patch_size) if levels is None else \
        np.clip(np.asarray(levels, np.int64), 1, 4096).astype(np.int32)
    if lev.shape[0] != T:
        raise ValueError(f"levels: has {lev.shape[0]} entries for {T} triangles")
    surface = surface_groups(scene, crease_deg)
    npatch = lev.astype(np.int64) ** 2
    nnode = (lev.astype(np.int64) + 1) * (lev + 2) // 2
    tri_patch0 = np.concatenate([[0], np.cumsum(npatch)[:-1]]).astype(np.int64) if T else np.zeros(0, np.int64)
    tri_node0 = np.concatenate([[0], np.cumsum(nnode)[:-1]]).astype(np.int64) if T else np.zeros(0, np.int64)
    P, N = int(npatch.sum()), int(nnode.sum())
    v = scene.vertices.astype(np.float64)
    corners = np.empty((P, 3, 3))
    tri_of = np.empty(P, np.int32)
    node_pos = np.empty((N, 3))
    node_surf = np.empty(N, np.int64)
    patch_nodes = np.empty((P, 3), np.int64)        # local-node rows into node_pos
    for n in np.unique(lev):
        ts = np.flatnonzero(lev == n)
        ptri, pij = _template(int(n))
        A = v[scene.triangles[ts, 0]]
        eb = v[scene.triangles[ts, 1]] - A
        ec = v[scene.triangles[ts, 2]] - A
        pos = A[:, None, :] + (pij[None, :, 0:1] * eb[:, None, :] + pij[None, :, 1:2] * ec[:, None, :]) / n
        nrow = tri_node0[ts][:, None] + np.arange(pij.shape[0])[None, :]
        node_pos[nrow.reshape(-1)] = pos.reshape(-1, 3)
        node_surf[nrow.reshape(-1)] = np.repeat(surface[ts], pij.shape[0])
        prow = (tri_patch0[ts][:, None] + np.arange(ptri.shape[0])[None, :]).reshape(-1)
        pn = (tri_node0[ts][:, None, None] + ptri[None, :, :]).reshape(-1, 3)
        patch_nodes[prow] = pn
        corners[prow] = node_pos[pn]
        tri_of[prow] = np.repeat(ts, ptri.shape[0])
    # Orient patches by the shading normals where a mesh winds against them
    # (Cycles shades both sides; one-sided patches must face where the normals do).
    if scene.normals is not None and T:
        fn = scene.face_normals().astype(np.float64)
        flip_t = np.sum(fn * scene.normals.astype(np.float64).mean(axis=1), axis=1) < 0
        flip = flip_t[tri_of]
        corners[flip] = corners[flip][:, [0, 2, 1]]
        patch_nodes[flip] = patch_nodes[flip][:, [0, 2, 1]]
    cr = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    ln = np.linalg.norm(cr, axis=1)
    area = 0.5 * ln
    normal = cr / np.where(ln > 0, ln, 1.0)[:, None]
    # Weld nodes per surface: quantised positions, keyed with the surface id.
    lo, hi = scene.bounds()
    tol = max(float(np.max(hi - lo)), 1e-9) * 1e-6
    key = np.concatenate([node_surf[:, None], np.round(node_pos / tol).astype(np.int64)], axis=1)
    _, node_map = np.unique(key, axis=0, return_inverse=True)
    node_map = node_map.reshape(-1).astype(np.int32)
    n_nodes = int(node_map.max()) + 1 if N else 0
    rows = node_map[patch_nodes].reshape(-1)
    cols = np.repeat(np.arange(P), 3)
    w = sp.csr_matrix((np.repeat(area, 3), (rows, cols)), shape=(n_nodes, P))
    s = np.asarray(w.sum(axis=1)).reshape(-1)
    w = sp.diags(1.0 / np.where(s > 0, s, 1.0)) @ w
    return Patches(corners=corners, centroid=corners.mean(axis=1), normal=normal, area=area,
                   material=scene.material[tri_of].astype(np.int32), tri=tri_of,
                   tri_level=lev, tri_patch0=tri_patch0, tri_node0=tri_node0,
                   node_map=node_map, node_count=n_nodes, surface=surface,
                   node_weights=w.tocsr(), patch_size=float(patch_size))


def refine_levels(patches, node_vals, threshold=0.15, max_level=256):
    """Adaptive refinement: double the level of triangles whose node values
    vary by more than ``threshold`` of the surface's mean (a radiosity
    gradient too steep for the grid).  Returns (levels (T,), changed count)."""
    lev = patches.tri_level.astype(np.int64).copy()
    lum = node_vals.sum(axis=1)
    ref = max(float(np.mean(lum)), 1e-30)
    changed = 0
    for t in range(lev.shape[0]):
        n = int(lev[t])
        k = (n + 1) * (n + 2) // 2
        vals = lum[patches.node_map[patches.tri_node0[t]:patches.tri_node0[t] + k]]
        if vals.max() - vals.min() > threshold * max(ref, float(vals.mean())) and n * 2 <= max_level:
            lev[t] = 2 * n
            changed += 1
    return lev, changed
