"""Normals and barycentrics for the shading techniques (flat, Gouraud, Phong).

* ``vertex_normals`` / ``corner_normals``: a vertex normal is the normalised
  mean of the adjacent face normals, weighted by face area ("area", the plain
  sum of unnormalised cross products) or by the corner angle ("angle", Thürmer
  & Wüthrich 1998, what Blender uses), computed per smoothing group: faces of
  different groups (or flat faces) never share a normal, which reproduces
  hard edges.  Blender's own split normals — exported into
  ``Scene.normals`` — are what ``shading=AUTO`` uses; ``corner_normals`` is
  for scenes without them and for forced smooth shading of flat meshes.
* ``barycentric``: the seed's area ratios, u = area(P, V0, V2) / area(V0, V1, V2)
  etc., in the efficient dot-product form (Ericson, Real-Time Collision
  Detection §3.4): no cross products, one division.  Convention as the BVH's
  hits: P = (1 − u − v) V0 + u V1 + v V2.  The u, v a BVH hit returns are
  already these barycentrics; this function is for tests and for callers with
  a point only.
* ``barycentric_by_areas``: the slides' definition with signed sub-triangle
  areas (α = 0 on an edge, α < 0 outside); ``inside_triangle`` tests with it.
"""
import math

import numba as nb
import numpy as np
from ._jit import INLINE


def face_normals_unnormalised(vertices, triangles):
    """(T,3) float64 cross products (V1 − V0) × (V2 − V0): length = 2 × area."""
    v = np.asarray(vertices, np.float64)
    t = np.asarray(triangles)
    return np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])


def _corner_angles(v, t):
    """(T,3) interior angle at each corner."""
    out = np.empty(t.shape, np.float64)
    for k in range(3):
        a = v[t[:, (k + 1) % 3]] - v[t[:, k]]
        b = v[t[:, (k + 2) % 3]] - v[t[:, k]]
        la = np.linalg.norm(a, axis=1)
        lb = np.linalg.norm(b, axis=1)
        c = np.einsum("ij,ij->i", a, b) / np.maximum(la * lb, 1e-300)
        out[:, k] = np.arccos(np.clip(c, -1.0, 1.0))
    return out


def _weighted_face_normals(v, t, weighting):
    fn = face_normals_unnormalised(v, t)
    if weighting == "area":
        return np.repeat(fn[:, None, :], 3, axis=1)
    if weighting == "angle":
        ln = np.linalg.norm(fn, axis=1, keepdims=True)
        unit = fn / np.where(ln > 0, ln, 1.0)
        return unit[:, None, :] * _corner_angles(v, t)[..., None]
    raise ValueError(f"weighting {weighting!r}: expected 'area' or 'angle'")


def _normalise(a, fallback):
    ln = np.linalg.norm(a, axis=-1, keepdims=True)
    ok = ln[..., 0] > 1e-30
    out = np.where(ok[..., None], a / np.where(ln > 0, ln, 1.0), fallback)
    return out


def vertex_normals(vertices, triangles, weighting="angle"):
    """(V,3) float64 unit vertex normals: weighted mean of the adjacent face
    normals over the whole mesh (one smoothing group).  Unused vertices get +Z."""
    v = np.asarray(vertices, np.float64)
    t = np.asarray(triangles, np.int64)
    w = _weighted_face_normals(v, t, weighting)
    acc = np.zeros((v.shape[0], 3), np.float64)
    for k in range(3):
        np.add.at(acc, t[:, k], w[:, k])
    return _normalise(acc, np.array([0.0, 0.0, 1.0]))


def corner_normals(vertices, triangles, groups=None, weighting="angle"):
    """(T,3,3) float64 unit per-corner normals by smoothing group.

    groups (T,) int: faces with the same group id share vertex normals; a
    negative group is a flat face (its corners get the face normal).
    None = one group for all faces.
    """
    v = np.asarray(vertices, np.float64)
    t = np.asarray(triangles, np.int64)
    T = t.shape[0]
    if T == 0:
        return np.zeros((0, 3, 3), np.float64)
    g = np.zeros(T, np.int64) if groups is None else np.asarray(groups, np.int64)
    w = _weighted_face_normals(v, t, weighting)
    fn = face_normals_unnormalised(v, t)
    fn = _normalise(fn, np.array([0.0, 0.0, 1.0]))
    smooth = g >= 0
    # key per (vertex, group): group ids are compressed to 0..G-1 first.
    _, gid = np.unique(np.where(smooth, g, -1), return_inverse=True)
    keys = t * (int(gid.max()) + 1) + gid[:, None]            # (T,3)
    uk, inv = np.unique(keys[smooth].reshape(-1), return_inverse=True)
    acc = np.zeros((uk.shape[0], 3), np.float64)
    np.add.at(acc, inv, w[smooth].reshape(-1, 3))
    out = np.repeat(fn[:, None, :], 3, axis=1)
    sm = _normalise(acc[inv].reshape(-1, 3, 3), fn[smooth][:, None, :])
    out[smooth] = sm
    return out


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def barycentric_scalar(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """(u, v) with P = (1−u−v) A + u B + v C for P in the triangle's plane
    (area ratios in Ericson's dot-product form; P off the plane is projected)."""
    e0x, e0y, e0z = bx - ax, by - ay, bz - az
    e1x, e1y, e1z = cx - ax, cy - ay, cz - az
    e2x, e2y, e2z = px - ax, py - ay, pz - az
    d00 = e0x * e0x + e0y * e0y + e0z * e0z
    d01 = e0x * e1x + e0y * e1y + e0z * e1z
    d11 = e1x * e1x + e1y * e1y + e1z * e1z
    d20 = e2x * e0x + e2y * e0y + e2z * e0z
    d21 = e2x * e1x + e2y * e1y + e2z * e1z
    den = d00 * d11 - d01 * d01
    if den == 0.0:
        return 0.0, 0.0
    inv = 1.0 / den
    return (d11 * d20 - d01 * d21) * inv, (d00 * d21 - d01 * d20) * inv


def barycentric(p, a, b, c):
    """Vectorised area-ratio barycentrics: p, a, b, c (..., 3) -> (w, u, v)
    with p = w a + u b + v c and w + u + v = 1 (w = 1 − u − v)."""
    p, a, b, c = (np.asarray(x, np.float64) for x in (p, a, b, c))
    e0, e1, e2 = b - a, c - a, p - a
    d00 = np.sum(e0 * e0, -1)
    d01 = np.sum(e0 * e1, -1)
    d11 = np.sum(e1 * e1, -1)
    d20 = np.sum(e2 * e0, -1)
    d21 = np.sum(e2 * e1, -1)
    den = d00 * d11 - d01 * d01
    inv = np.where(den != 0, 1.0 / np.where(den != 0, den, 1.0), 0.0)
    u = (d11 * d20 - d01 * d21) * inv
    v = (d00 * d21 - d01 * d20) * inv
    return 1.0 - u - v, u, v


def barycentric_by_areas(p, a, b, c):
    """The seed's literal form, three sub-triangle areas over the whole, with
    SIGNED areas as on the slides: p, a, b, c (..., 3) -> (w, u, v), p = w a + u b + v c.

    Each sub-triangle's area is signed by its orientation against the whole
    triangle's normal n = (b − a) × (c − a): area(x, y, z) = ½ ((y − x) × (z − x)) · n̂.
    So a coordinate is 0 on the opposite edge (its sub-triangle is degenerate),
    negative where p lies beyond that edge, and w + u + v = 1 for every p in the
    plane — p is inside exactly when all three are ≥ 0.  Unsigned areas (the
    norm of the cross product) would give |α| and a sum > 1 outside.  A point
    off the plane is measured by its projection.  A degenerate triangle raises
    ``ValueError``.
    """
    p, a, b, c = (np.asarray(x, np.float64) for x in (p, a, b, c))
    n = np.cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=-1, keepdims=True)
    if np.any(ln == 0):
        bad = np.flatnonzero(ln.reshape(-1) == 0)
        raise ValueError(f"barycentric_by_areas: triangle {int(bad[0])} is degenerate (zero area)")
    n = n / ln

    def area(x, y, z):
        return 0.5 * np.sum(np.cross(y - x, z - x) * n, axis=-1)
    A = area(a, b, c)
    return area(p, b, c) / A, area(a, p, c) / A, area(a, b, p) / A


def inside_triangle(p, a, b, c, eps=0.0):
    """(...,) bool: p in the closed triangle (every signed area coordinate ≥ −eps)."""
    w, u, v = barycentric_by_areas(p, a, b, c)
    return (w >= -eps) & (u >= -eps) & (v >= -eps)


def shading_corner_normals(scene, shading="AUTO", smooth_flat=False, weighting="angle"):
    """(T,3,3) float32 corner normals the LOCAL shading techniques interpolate.

    Smooth faces use the scene's (Blender's split) corner normals when it has
    them, else angle-weighted vertex normals per object; flat faces use the
    face normal — or, with ``smooth_flat`` (forced GOURAUD/PHONG), vertex
    normals averaged per object over its flat faces.
    """
    T = scene.triangle_count
    out = scene.shading_normals().astype(np.float64)
    if T == 0:
        return out.astype(np.float32)
    need = np.zeros(T, np.bool_)
    if scene.normals is None:
        need |= scene.smooth
    if smooth_flat and shading in ("GOURAUD", "PHONG"):
        need |= ~scene.smooth
    if need.any():
        # one smoothing group per (object, smooth flag) among the faces that need it
        groups = np.where(need, scene.object_index.astype(np.int64) * 2 + scene.smooth, -1)
        cn = corner_normals(scene.vertices, scene.triangles, groups, weighting)
        out[need] = cn[need]
    return np.ascontiguousarray(out.astype(np.float32))
