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

Area lights as patches: ``light_geometry`` turns Blender area lights into
triangles (square/rectangle: two; disk/ellipse: a 32-gon fan whose area is
exactly π/4 · size_x · size_y) wound so their front faces the light's −Z;
``make_patches(..., lights=)`` appends them after the scene's triangles
(``Patches.scene_triangles`` of them come from the scene, ``Patches.light``
names the light of every patch, −1 for scene patches).  They are not in the
BVH: the display never hits them (Cycles' lamps are invisible to the camera
by default) and they cast no shadows (Cycles' lamps are transparent to rays).

Substructuring (Cohen, Greenberg, Immel & Brock 1986): ``substructure_levels``
gives nested levels — coarse level n_c and element level m·n_c per triangle —
so that every element lies inside one coarse patch; ``parent_of`` maps
elements to their coarse patch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np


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
    node_weights: (rows, cols, weights) of the (nodes x patches) area-weight matrix in
      coordinate form, each node's weights summing to 1 (numpy only: scipy is not a
      runtime dependency).
    patch_size: the target size used, m.
    light (P,) int32: the area light a patch belongs to, −1 for scene patches.
    scene_triangles: triangles 0 .. scene_triangles−1 are the scene's; the
      rest (area lights) follow them.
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
    light: np.ndarray | None = None
    scene_triangles: int = -1

    @property
    def count(self):
        return self.area.shape[0]

    def node_values(self, values):
        """(nodes, C) area-weighted means of per-patch ``values`` (P, C)."""
        rows, cols, w = self.node_weights
        v = np.asarray(values, np.float64)
        flat = v.reshape(v.shape[0], int(np.prod(v.shape[1:], dtype=np.int64)))   # P may be 0
        out = np.zeros((self.node_count, flat.shape[1]))
        for c in range(flat.shape[1]):
            out[:, c] = np.bincount(rows, weights=w * flat[cols, c], minlength=self.node_count)
        return np.ascontiguousarray(out.reshape((self.node_count,) + v.shape[1:]))


#: The most patches a solve is allowed (every patch costs about PATCH_BYTES before its form
#: factors, which Matrix Memory bounds separately; the solve is O(P²) in any case).
MAX_PATCHES = 2_000_000
PATCH_BYTES = 400


def _size_for(scene, size, limit):
    """About the smallest patch size (3 digits where they fit) at which ``scene`` has at most
    ``limit`` patches."""
    def count(s):
        return int((triangle_levels(scene, s).astype(np.int64) ** 2).sum())
    lo, hi = size, size
    while count(hi) > limit:
        lo, hi = hi, hi * 2.0
    while hi / lo > 1.001:                  # bisection in log space: the count falls with the size
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if count(mid) > limit else (lo, mid)
    rounded = float(f"{hi * 1.001:.3g}")
    return rounded if count(rounded) <= limit else hi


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


class _Geom:
    """The triangles patches are cut from: a scene's, plus area-light polygons."""

    def __init__(self, scene, lights=None):
        self.vertices = scene.vertices.astype(np.float64)
        self.triangles = scene.triangles.astype(np.int64)
        self.material = scene.material.astype(np.int64)
        self.normals = scene.normals
        self.scene_triangles = scene.triangle_count
        self.light = np.full(scene.triangle_count, -1, np.int32)
        self._bounds = scene.bounds()
        if lights is not None and lights[1].shape[0]:
            lv, lt, lof = lights[:3]
            V = self.vertices.shape[0]
            self.vertices = np.concatenate([self.vertices, lv])
            self.triangles = np.concatenate([self.triangles, lt + V])
            m0 = int(scene.materials.count)
            self.material = np.concatenate([self.material, m0 + lof])   # never welds to the scene
            self.light = np.concatenate([self.light, lof.astype(np.int32)])
            if self.normals is not None:
                fn = self.face_normals()[self.scene_triangles:]
                self.normals = np.concatenate([self.normals.astype(np.float64),
                                               np.repeat(fn[:, None, :], 3, axis=1)])

    @property
    def triangle_count(self):
        return self.triangles.shape[0]

    def face_normals(self):
        v, t = self.vertices, self.triangles
        n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
        ln = np.linalg.norm(n, axis=1, keepdims=True)
        return n / np.where(ln > 0, ln, 1.0)

    def bounds(self):
        return self._bounds


def light_geometry(lights, mask=None, segments=32):
    """Area lights as triangles: (vertices (V,3) float64, triangles (T,3)
    int64, light index per triangle (T,), area per light (L,)).

    ``mask`` (L,) bool selects the lights (default: every AREA light).  The
    frame is pack_radiosity_lights': half-extent axes u = X size_x/2,
    v = Y size_y/2 of the world matrix (object scale included); disks and
    ellipses become a ``segments``-gon fan scaled to the exact area
    π |u × v|.  Triangles face the emission direction (local −Z)."""
    from ..scene import AREA_DISK, AREA_ELLIPSE, LIGHT_AREA
    L = lights.count
    mask = (lights.kind == LIGHT_AREA) if mask is None else np.asarray(mask, bool) & (lights.kind == LIGHT_AREA)
    verts, tris, owner = [], [], []
    areas = np.zeros(L)
    nv = 0
    direction = lights.direction
    for i in np.flatnonzero(mask):
        m = lights.matrix[i, :3, :3]
        c = lights.matrix[i, :3, 3].astype(np.float64)
        sx = lights.size_x[i]
        sy = sx if lights.shape[i] in (0, AREA_DISK) else lights.size_y[i]
        u = m[:, 0] * sx * 0.5
        v = m[:, 1] * sy * 0.5
        if lights.shape[i] in (AREA_DISK, AREA_ELLIPSE):
            k = int(segments)
            scale = math.sqrt(math.pi / (0.5 * k * math.sin(2 * math.pi / k)))
            ang = 2 * math.pi * np.arange(k) / k
            ring = c + scale * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v)
            pv = np.concatenate([c[None, :], ring])
            pt = np.stack([np.zeros(k, np.int64), 1 + np.arange(k), 1 + (np.arange(k) + 1) % k], axis=1)
        else:
            pv = np.stack([c - u - v, c + u - v, c + u + v, c - u + v])
            pt = np.array([[0, 1, 2], [0, 2, 3]], np.int64)
        nrm = np.cross(pv[pt[:, 1]] - pv[pt[:, 0]], pv[pt[:, 2]] - pv[pt[:, 0]])
        a = 0.5 * np.linalg.norm(nrm, axis=1)
        if a.sum() <= 0:
            continue
        if np.sum(nrm.sum(axis=0) * direction[i]) < 0:
            pt = pt[:, [0, 2, 1]]
        areas[i] = float(a.sum())
        verts.append(pv)
        tris.append(pt + nv)
        owner.append(np.full(pt.shape[0], i, np.int64))
        nv += pv.shape[0]
    if not tris:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.int64), areas
    return np.concatenate(verts), np.concatenate(tris), np.concatenate(owner), areas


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
    return _components(T, a[ok].astype(np.int64), b[ok].astype(np.int64))


@nb.njit(cache=True)
def _components(n, a, b):
    """(n,) int32 connected-component labels 0, 1, ... (in order of each
    component's smallest member) of the undirected graph with edges (a_k, b_k):
    union-find with path halving."""
    parent = np.arange(n)
    for k in range(a.shape[0]):
        x, y = a[k], b[k]
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        while parent[y] != y:
            parent[y] = parent[parent[y]]
            y = parent[y]
        if x != y:
            if x < y:
                parent[y] = x
            else:
                parent[x] = y
    labels = np.empty(n, np.int32)
    nxt = 0
    for i in range(n):
        r = i
        while parent[r] != r:
            r = parent[r]
        parent[i] = r
        if r == i:
            labels[i] = nxt
            nxt += 1
        else:
            labels[i] = labels[r]
    return labels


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


def flipped_triangles(scene):
    """(T,) bool: triangles whose shading normals (their corners' mean) point
    against the winding's face normal; their patches face the other way."""
    if scene.normals is None or not scene.triangle_count:
        return np.zeros(scene.triangle_count, bool)
    fn = scene.face_normals().astype(np.float64)
    return np.sum(fn * scene.normals.astype(np.float64).mean(axis=1), axis=1) < 0


def make_patches(scene, patch_size=None, levels=None, crease_deg=30.0, lights=None):
    """Cut every scene triangle into patches (module docstring).

    patch_size: target size in metres (default ``default_patch_size``).
    levels: optional (T,) int levels overriding the size rule (adaptive
    refinement passes them in; T counts the light triangles too).
    lights: optional ``light_geometry(...)`` result, appended as patches.
    Returns ``Patches``.
    """
    if patch_size is None or patch_size <= 0:
        patch_size = default_patch_size(scene)
    scene = _Geom(scene, lights)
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
    if P > MAX_PATCHES:                  # before any per-patch array exists (issue 23)
        suggest = _size_for(scene, patch_size, MAX_PATCHES)
        raise ValueError(f"radiosity: patch_size {patch_size:g} m cuts the scene into {P:,} patches "
                         f"(about {P * PATCH_BYTES / 2 ** 30:.1f} GiB before form factors), above "
                         f"MAX_PATCHES = {MAX_PATCHES:,}; use a patch size of {suggest:.3g} m or more"
                         + (", or area_lights='direct' for a large area light" if lights is not None else ""))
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
        flip = flipped_triangles(scene)[tri_of]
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
    wts = np.repeat(area, 3).astype(np.float64)
    s = np.bincount(rows, weights=wts, minlength=n_nodes)
    w = (rows.astype(np.int64), cols.astype(np.int64), wts / np.where(s > 0, s, 1.0)[rows])
    light = scene.light[tri_of]
    material = np.where(light >= 0, 0, scene.material[tri_of]).astype(np.int32)
    return Patches(corners=corners, centroid=corners.mean(axis=1), normal=normal, area=area,
                   material=material, tri=tri_of,
                   tri_level=lev, tri_patch0=tri_patch0, tri_node0=tri_node0,
                   node_map=node_map, node_count=n_nodes, surface=surface,
                   node_weights=w, patch_size=float(patch_size),
                   light=light.astype(np.int32), scene_triangles=int(scene.scene_triangles))


def substructure_levels(levels, k):
    """Nested levels for substructuring: (coarse (T,), elements (T,)) with
    coarse = ceil(n / k) and elements = coarse · ceil(n / coarse) >= n, so a
    coarse patch holds about k² elements (never fewer than the size rule asks)."""
    n = np.maximum(np.asarray(levels, np.int64), 1)
    k = max(1, int(k))
    nc = -(-n // k)
    m = -(-n // nc)
    return nc.astype(np.int32), (nc * m).astype(np.int32)


def parent_of(elements, coarse):
    """(P,) int64 coarse patch holding each element (nested levels: every
    triangle's element level is a multiple of its coarse level)."""
    nf = elements.tri_level.astype(np.int64)
    nc = coarse.tri_level.astype(np.int64)
    if nf.shape != nc.shape or np.any(nf % nc):
        raise ValueError("parent_of: element levels must be multiples of the coarse levels")
    out = np.empty(elements.count, np.int64)
    for f, c in set(zip(nf.tolist(), nc.tolist())):
        ts = np.flatnonzero((nf == f) & (nc == c))
        ptri, pij = _template(int(f))
        g = pij[ptri].mean(axis=1) / (f // c)              # element centroid, coarse grid units
        I = np.floor(g[:, 0]).astype(np.int64)
        J = np.floor(g[:, 1]).astype(np.int64)
        down = (g[:, 0] - I) + (g[:, 1] - J) > 1.0
        local = 2 * c * J - J * J + 2 * I + down
        rows = (elements.tri_patch0[ts][:, None] + np.arange(f * f)[None, :]).reshape(-1)
        out[rows] = (coarse.tri_patch0[ts][:, None] + local[None, :]).reshape(-1)
    return out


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
