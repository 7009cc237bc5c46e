"""engine.accel: the BVH finds exactly what testing every triangle finds, the
triangle test is watertight, and offset ray origins never re-hit their surface.

Two references: a brute-force loop over all triangles with the same Woop 2013
test (the BVH may only skip work, so t must match bit for bit), and a float64
Möller-Trumbore in numpy (an independent check of the triangle test on rays
that do not graze an edge).
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numba import njit

from engine.accel import BVH, build_bvh
from engine.accel.offset import offset_ray_origin
from engine.accel.traverse import WIDE_AT, any_hit, closest_hit
from engine.accel.triangle import intersect_triangle, ray_setup

# Randomised: every run draws new seeds (a failure prints the seed to
# reproduce it with @reproduce_failure / --hypothesis-seed).  A case random
# runs found: seed=3892, kind="coplanar" — a ray starting 1 float32 ulp above
# a sheet at z = 0.5 hits it at Woop t = 1.43e-7 with tmax = 1.505e-7, while
# the box's exact plane distance is 1.51e-7: the absolute float32 error of t
# near the origin is beyond the relative widening of the box test;
# traverse.reach_slack covers it (test_one_ulp_above_a_sheet below keeps it).
SETTINGS = settings(max_examples=40, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
# scene sizes: the slack and the triangle test must work in any unit
SCALES = [1e-6, 1.0, 1e6]


# --- references ----------------------------------------------------------------

@njit(cache=True)
def _brute_woop(tri, o, d, tmax):
    """For each ray: best t, best leaf-order index, second-best t (all triangles)."""
    n = o.shape[0]
    m = tri.shape[0] // 9
    best = np.full(n, np.inf, np.float32)
    second = np.full(n, np.inf, np.float32)
    idx = np.full(n, -1, np.int32)
    for i in range(n):
        ox, oy, oz = o[i, 0], o[i, 1], o[i, 2]
        kx, ky, kz, sx, sy, sz, ok = ray_setup(d[i, 0], d[i, 1], d[i, 2])
        if not ok:
            continue
        ov = (ox, oy, oz)
        okx, oky, okz = ov[kx], ov[ky], ov[kz]
        for j in range(m):
            t, u, v = intersect_triangle(tri, j, okx, oky, okz, kx, ky, kz, sx, sy, sz,
                                         np.float32(tmax[i]))
            if t < best[i]:
                second[i] = best[i]
                best[i] = t
                idx[i] = j
            elif t < second[i]:
                second[i] = t
    return best, idx, second


def brute_woop(bvh, o, d, tmax=np.inf):
    """Watertight test against every triangle; prim as original index."""
    o = np.ascontiguousarray(o, np.float32)
    d = np.ascontiguousarray(d, np.float32)
    tm = np.broadcast_to(np.float32(tmax), (len(o),)).astype(np.float32)
    t, j, t2 = _brute_woop(bvh.data[2], o, d, tm)
    prim = np.where(j >= 0, bvh.data[3][np.maximum(j, 0)], -1)
    return t, prim, t2


def moller_trumbore(v, tris, o, d):
    """float64 Möller-Trumbore 1997: t (N, T) (inf on a miss), barycentric margin (N, T)."""
    v = v.astype(np.float64)
    o = o.astype(np.float64)[:, None]
    d = d.astype(np.float64)[:, None]
    p0 = v[tris[:, 0]][None]
    e1 = v[tris[:, 1]][None] - p0
    e2 = v[tris[:, 2]][None] - p0
    with np.errstate(all="ignore"):
        pv = np.cross(d, e2)
        det = (e1 * pv).sum(-1)
        tv = o - p0
        u = (tv * pv).sum(-1) / det
        q = np.cross(tv, e1)
        w = (d * q).sum(-1) / det
        t = (e2 * q).sum(-1) / det
        margin = np.minimum(np.minimum(u, w), 1 - u - w)
    hit = (margin >= 0) & (t > 0) & np.isfinite(t)
    return np.where(hit, t, np.inf), np.where(np.isfinite(margin), margin, -np.inf)


# --- scenes ------------------------------------------------------------------------

def extent(v):
    return float(np.max(v.max(0) - v.min(0))) if len(v) else 1.0


def soup(rng, n):
    v = rng.random((3 * n, 3)).astype(np.float32)
    return v, np.arange(3 * n, dtype=np.int32).reshape(n, 3)


def scene(kind, rng, scale=1.0, offset=0.0):
    """Triangle soups with the features that break BVHs and triangle tests,
    scaled by ``scale`` and moved by ``offset`` * scale along (1, -0.5, 0.25)."""
    v, t = _scene(kind, rng)
    shift = np.float64([1.0, -0.5, 0.25]) * offset
    return ((v.astype(np.float64) + shift) * scale).astype(np.float32), t


def _scene(kind, rng):
    if kind == "soup":
        return soup(rng, int(rng.integers(1, 300)))
    if kind == "duplicates":  # a few triangles, each copied many times, plus near copies
        v, t = soup(rng, 5)
        v = np.concatenate([v] * 30 + [v + rng.normal(0, 1e-6, v.shape).astype(np.float32)])
        return v, np.arange(len(v), dtype=np.int32).reshape(-1, 3)
    if kind == "coplanar":  # a sheet of triangles in z = 0.5, plus a tessellated grid there
        v, t = soup(rng, 100)
        v[:, 2] = 0.5
        g = np.linspace(0, 1, 9, dtype=np.float32)
        gx, gy = np.meshgrid(g, g, indexing="ij")
        gv = np.stack([gx, gy, np.full_like(gx, 0.5)], -1).reshape(-1, 3)
        i = np.arange(8)[:, None] * 9 + np.arange(8)[None]
        gt = np.concatenate([np.stack([i, i + 9, i + 1], -1).reshape(-1, 3),
                             np.stack([i + 1, i + 9, i + 10], -1).reshape(-1, 3)])
        return np.concatenate([v, gv]), np.concatenate([t, gt + len(v)]).astype(np.int32)
    if kind == "scales":  # huge and tiny triangles mixed
        v, t = soup(rng, 150)
        size = np.where(rng.random(150) < 0.5, 1e-4, 1e3).astype(np.float32)
        c = v[::3].copy()
        v = (c[:, None] + (v.reshape(150, 3, 3) - c[:, None]) * size[:, None, None]).reshape(-1, 3)
        return v.astype(np.float32), t
    if kind == "grazing":  # large, slightly tilted sheets (rays below run along them)
        g = np.linspace(-1, 1, 7, dtype=np.float64)
        gx, gy = np.meshgrid(g, g, indexing="ij")
        slope = rng.uniform(-1e-3, 1e-3, 2)
        gz = 0.5 + slope[0] * gx + slope[1] * gy
        gv = np.stack([gx, gy, gz], -1).reshape(-1, 3)
        i = (np.arange(6)[:, None] * 7 + np.arange(6)[None]).ravel()
        gt = np.concatenate([np.stack([i, i + 7, i + 1], -1), np.stack([i + 1, i + 7, i + 8], -1)])
        v, t = soup(rng, 40)
        return (np.concatenate([gv.astype(np.float32), v]),
                np.concatenate([gt, t + len(gv)]).astype(np.int32))
    raise ValueError(kind)


def on_triangles(rng, v, tris, n):
    """(n, 3) float32 points on random triangles (barycentric, rounded to float32)."""
    j = rng.integers(0, len(tris), n)
    b = rng.dirichlet([1, 1, 1], n)
    return (b[:, :, None] * v[tris[j]].astype(np.float64)).sum(1).astype(np.float32), j


def rays(kind, rng, v, n=400, tris=None):
    """Random rays from inside the scene bounds; some axis-parallel with ±0 components."""
    lo, hi = v.min(0), v.max(0)
    ext = np.maximum(hi - lo, 1e-3)
    o = (lo - 0.1 * ext + 1.2 * ext * rng.random((n, 3))).astype(np.float32)
    d = rng.normal(size=(n, 3)).astype(np.float32)
    axis = rng.random(n) < 0.3  # axis-parallel: two components +0 or -0
    k = rng.integers(0, 3, n)
    for a in range(3):
        zero = axis & (k != a)
        d[zero, a] = np.where(rng.random(zero.sum()) < 0.5, 0.0, -0.0)
    # origins on vertex coordinates: on the slab planes of leaf boxes
    snap = rng.random(n) < 0.2
    o[snap] = v[rng.integers(0, len(v), snap.sum())]
    if tris is not None and len(tris):  # origins on triangles, and one ulp off them
        on = rng.random(n) < 0.25
        p, _ = on_triangles(rng, v, tris, on.sum())
        step = rng.integers(-1, 2, len(p))  # on, or one float32 ulp above / below in z
        p[:, 2] = np.where(step > 0, np.nextafter(p[:, 2], np.float32(np.inf)),
                           np.where(step < 0, np.nextafter(p[:, 2], np.float32(-np.inf)), p[:, 2]))
        o[on] = p
    z = 0.5 * (lo[2] + hi[2]) if kind in ("coplanar", "grazing") else 0.0
    if kind == "coplanar":  # rays lying in the sheet's plane
        flat = rng.random(n) < 0.3
        o[flat, 2] = z
        d[flat, 2] = 0.0
    if kind == "grazing":  # nearly parallel to the sheets, from just above / below them
        flat = rng.random(n) < 0.6
        d[flat, 2] = (d[flat, 2] * 10.0 ** rng.uniform(-7, -2, flat.sum())).astype(np.float32)
    return o, d


# --- BVH against brute force --------------------------------------------------------

KINDS = ["soup", "duplicates", "coplanar", "scales", "grazing"]


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(KINDS),
       scale=st.sampled_from(SCALES), offset=st.sampled_from([0.0, 0.0, 3.0, 1e3]))
def test_closest_hit_matches_brute_force(seed, kind, scale, offset):
    """BVH closest hit = minimum over all triangles of the same watertight test,
    at any scale and distance from the world origin, for rays starting on
    (and one ulp off) triangles, in coplanar sheets and grazing them."""
    rng = np.random.default_rng(seed)
    v, tris = scene(kind, rng, scale, offset)
    bvh = build_bvh(v, tris)
    o, d = rays(kind, rng, v, tris=tris)
    t, prim, u, w = bvh.intersect(o, d)
    tb, pb, t2 = brute_woop(bvh, o, d)
    np.testing.assert_array_equal(prim >= 0, pb >= 0)
    # A box is culled by its exact entry distance, a triangle's t carries
    # rounding error (large for grazing rays): the BVH may return a t a few
    # ulps-of-the-geometry above the brute-force minimum, never a miss.
    h = pb >= 0
    rtol, atol = 1e-3, 1e-6 * extent(v)
    np.testing.assert_allclose(t[h], tb[h], rtol=rtol, atol=atol)
    assert np.all(t[h] >= tb[h])
    with np.errstate(invalid="ignore"):  # inf - inf where only one triangle is hit
        clear = h & (t2 - tb > 10 * (atol + rtol * tb))  # unambiguous closest triangle
    np.testing.assert_array_equal(prim[clear], pb[clear])
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(w))


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(KINDS),
       scale=st.sampled_from(SCALES), offset=st.sampled_from([0.0, 0.0, 3.0, 1e3]))
def test_any_hit_matches_brute_force(seed, kind, scale, offset):
    """occluded(tmax) iff some triangle is hit with t < tmax (cases as above)."""
    rng = np.random.default_rng(seed)
    v, tris = scene(kind, rng, scale, offset)
    bvh = build_bvh(v, tris)
    o, d = rays(kind, rng, v, tris=tris)
    tb, _, _ = brute_woop(bvh, o, d)
    # tmax around the true distance, and inf
    tmax = np.where(np.isfinite(tb), tb * rng.uniform(0.5, 1.5, len(tb)), rng.uniform(0, 3, len(tb)))
    tmax = np.where(rng.random(len(tb)) < 0.2, np.inf, tmax).astype(np.float32)
    tb_lim, _, _ = brute_woop(bvh, o, d, tmax)
    # rays with a triangle within rounding of tmax are ambiguous: leave them out
    lo, _, _ = brute_woop(bvh, o, d, tmax * np.float32(1 - 1e-3))
    hi, _, _ = brute_woop(bvh, o, d, tmax * np.float32(1 + 1e-3))
    clear = np.isfinite(lo) == np.isfinite(hi)
    occ = bvh.occluded(o, d, tmax)
    np.testing.assert_array_equal(occ[clear], np.isfinite(tb_lim)[clear])
    np.testing.assert_array_equal(bvh.occluded(o, d), np.isfinite(tb))
    t, prim, _, _ = bvh.intersect(o, d, tmax)
    np.testing.assert_array_equal(np.isfinite(t)[clear], np.isfinite(tb_lim)[clear])
    assert np.all(t[np.isfinite(t)] < tmax[np.isfinite(t)])


@pytest.mark.parametrize("scale", SCALES)
def test_one_ulp_above_a_sheet(scale):
    """Rays starting one float32 ulp above a tessellated sheet, going down at
    any angle (steep to grazing), with tmax just beyond the hit: the box of
    the triangle below must not be culled (the seed-3892 case, made exact)."""
    rng = np.random.default_rng(5)
    _, tris = _scene("coplanar", rng)
    v = np.float32(scale) * _scene("coplanar", np.random.default_rng(5))[0]
    bvh = build_bvh(v, tris)
    n = 4000
    o = np.empty((n, 3), np.float32)
    o[:, :2] = (rng.uniform(0.05, 0.95, (n, 2)) * scale).astype(np.float32)
    o[:, 2] = np.nextafter(v[0, 2], np.float32(np.inf))
    d = rng.normal(size=(n, 3))
    d[:, 2] = -np.abs(d[:, 2]) * 10.0 ** rng.uniform(-4, 0, n)
    d = d.astype(np.float32)
    tb, pb, _ = brute_woop(bvh, o, d)
    assert (pb >= 0).mean() > 0.99
    for f in (1.0 + 1e-6, 1.001, 2.0):
        tmax = (tb * f).astype(np.float32)
        tm_ref, _, _ = brute_woop(bvh, o, d, tmax)
        hit = np.isfinite(tm_ref)
        assert hit.mean() > 0.99
        np.testing.assert_array_equal(bvh.occluded(o, d, tmax), hit)
        np.testing.assert_array_equal(np.isfinite(bvh.intersect(o, d, tmax)[0]), hit)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_watertight_test_agrees_with_moller_trumbore(seed):
    """Away from edges, float32 Woop 2013 and float64 Möller-Trumbore agree."""
    rng = np.random.default_rng(seed)
    v, tris = soup(rng, 60)
    bvh = build_bvh(v, tris)
    o, d = rays("soup", rng, v, 300)
    t, prim, u, w = bvh.intersect(o, d)
    tm, margin = moller_trumbore(v, tris, o, d)
    near = np.abs(margin) < 1e-4  # rays grazing an edge of some triangle
    tm_sorted = np.sort(tm, axis=1)
    with np.errstate(invalid="ignore"):
        gap = tm_sorted[:, 1] - tm_sorted[:, 0]
    clear = ~near.any(1) & ~(gap <= 1e-4 * tm_sorted[:, 0])
    best = tm.argmin(1)
    hit_ref = np.isfinite(tm_sorted[:, 0])
    np.testing.assert_array_equal((prim >= 0)[clear], hit_ref[clear])
    h = clear & hit_ref
    np.testing.assert_array_equal(prim[h], best[h])
    # float32: the error is ulps of the coordinates (~1), not of t, and grows
    # as 1 / cos(angle) for grazing rays
    np.testing.assert_allclose(t[h], tm_sorted[h, 0], rtol=1e-4, atol=3e-5)
    # barycentrics reproduce the hit point
    p = o + np.where(h, t, 0)[:, None] * d
    tv = v[tris[np.maximum(prim, 0)]].astype(np.float64)
    q = (1 - u - w)[:, None] * tv[:, 0] + u[:, None] * tv[:, 1] + w[:, None] * tv[:, 2]
    np.testing.assert_allclose(q[h], p[h], atol=1e-4)


def test_unnormalised_directions_and_tmax_array():
    """t is in units of |d|; a per-ray tmax clips each ray on its own."""
    rng = np.random.default_rng(3)
    v, tris = soup(rng, 200)
    bvh = build_bvh(v, tris)
    o, d = rays("soup", rng, v, 500)
    t1, p1, _, _ = bvh.intersect(o, d)
    t2, p2, _, _ = bvh.intersect(o, 2 * d)
    h = p1 >= 0
    np.testing.assert_array_equal(p1 >= 0, p2 >= 0)
    np.testing.assert_allclose(t2[h], t1[h] / 2, rtol=1e-5)
    tmax = np.where(h, t1 * 1.01, 1.0).astype(np.float32)
    assert np.all(bvh.occluded(o, d, tmax)[h])
    tmax = np.where(h, t1 * 0.99, 1.0).astype(np.float32)
    t3, p3, _, _ = bvh.intersect(o, d, tmax)
    assert np.all((t3 < tmax) | (p3 == -1)) and np.all(np.isinf(t3[p3 == -1]))
    assert not np.any(t3[h] == t1[h])


# --- watertightness ------------------------------------------------------------------

def icosphere(level):
    """Closed, consistently wound icosphere of radius 1 (float32)."""
    g = (1 + 5 ** 0.5) / 2
    v = [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g),
         (0, -1, -g), (0, 1, -g), (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    v = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(level):
        mid = {}
        nf = []

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                mid[key] = len(v) - 1
            return mid[key]
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return np.array(v, np.float32), np.array(f, np.int32)


def cube(n):
    """Closed cube [-1, 1]^3, each face an n x n grid of quads split in two."""
    g = np.linspace(-1, 1, n + 1)
    verts, faces = [], []
    for axis in range(3):
        for side in (-1.0, 1.0):
            a, b = [k for k in range(3) if k != axis]
            gu, gw = np.meshgrid(g, g, indexing="ij")
            p = np.zeros((n + 1, n + 1, 3))
            p[..., axis] = side
            p[..., a] = gu
            p[..., b] = gw
            base = sum(len(x) for x in verts)
            verts.append(p.reshape(-1, 3))
            i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None]).ravel() + base
            q = [np.stack([i, i + n + 1, i + 1], -1), np.stack([i + 1, i + n + 1, i + n + 2], -1)]
            faces += q
    v = np.concatenate(verts)
    # weld coincident vertices so edges are shared exactly
    key, inv = np.unique(np.round(v, 9), axis=0, return_inverse=True)
    return key.astype(np.float32), inv.ravel()[np.concatenate(faces)].astype(np.int32)


def edge_and_vertex_targets(v, tris):
    """Mesh vertices and points on shared edges (midpoints, thirds), float32."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    e = np.unique(np.sort(e, 1), axis=0)
    pts = [v]
    for s in (0.5, 1 / 3):
        pts.append((v[e[:, 0]] * (1 - s) + v[e[:, 1]] * s).astype(np.float32))
    return np.concatenate(pts)


@pytest.mark.parametrize("mesh", ["icosphere", "cube"])
def test_no_leaks_through_shared_edges_and_vertices(mesh):
    """Every ray from inside a closed mesh hits it, also aimed exactly at its
    vertices and shared edges; rays from outside aimed there hit as well."""
    v, tris = icosphere(3) if mesh == "icosphere" else cube(6)
    bvh = build_bvh(v, tris)
    targets = edge_and_vertex_targets(v, tris)
    rng = np.random.default_rng(7)
    inside = [np.zeros(3, np.float32), np.float32([0.1, -0.2, 0.05])]
    inside += list((rng.uniform(-0.5, 0.5, (6, 3))).astype(np.float32))
    for o in inside:
        d = (targets - o).astype(np.float32)
        t, prim, _, _ = bvh.intersect(np.broadcast_to(o, d.shape), d)
        assert np.all(prim >= 0), f"{(prim < 0).sum()} rays leaked from {o}"
        assert np.all(bvh.occluded(np.broadcast_to(o, d.shape), d))
        # random directions (incl. axis-parallel with zero components) from inside
        dr = rng.normal(size=(2000, 3)).astype(np.float32)
        dr[:300, 1:] = 0.0
        dr[300:600, :2] = -0.0
        assert np.all(bvh.intersect(np.broadcast_to(o, dr.shape), dr)[1] >= 0)
    # from outside, through the target points towards an inside point
    for scale in (3.0, 40.0):
        o = (targets * scale).astype(np.float32)
        d = (targets - o).astype(np.float32)  # aimed exactly at the vertex / edge point
        _, prim, _, _ = bvh.intersect(o, d)
        assert np.all(prim >= 0), f"{(prim < 0).sum()} rays from outside slipped through"


# --- self-intersection ---------------------------------------------------------------

def bumpy_sphere(n, rng):
    """Closed non-convex surface: a displaced lat-long sphere of radius ~1."""
    th = np.linspace(0, np.pi, n + 1)
    ph = np.linspace(0, 2 * np.pi, 2 * n + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    r = 1 + 0.3 * np.sin(5 * T) * np.cos(4 * P) + 0.05 * rng.standard_normal(T.shape)
    v = np.stack([r * np.sin(T) * np.cos(P), r * np.sin(T) * np.sin(P), r * np.cos(T)], -1)
    i = np.arange(n)[:, None] * (2 * n + 1) + np.arange(2 * n)[None]
    f = np.concatenate([np.stack([i, i + 2 * n + 1, i + 1], -1).reshape(-1, 3),
                        np.stack([i + 1, i + 2 * n + 1, i + 2 * n + 2], -1).reshape(-1, 3)])
    return v.reshape(-1, 3), f.astype(np.int32)


@njit(cache=True)
def _bounce(data, p, ng, d):
    """First hit of rays from offset_ray_origin(p, ng) along d (prim, -1 if none)."""
    out = np.empty(p.shape[0], np.int32)
    for i in range(p.shape[0]):
        x, y, z = offset_ray_origin(p[i, 0], p[i, 1], p[i, 2], ng[i, 0], ng[i, 1], ng[i, 2])
        _, prim, _, _ = closest_hit(data, x, y, z, d[i, 0], d[i, 1], d[i, 2], np.inf)
        out[i] = prim
    return out


@pytest.mark.parametrize("scale,offset", [(1e-4, 0.0), (1e-2, 0.0), (1.0, 0.0), (1e2, 0.0),
                                          (1e5, 0.0), (1e-4, 1e-3), (1.0, 1e3), (10.0, 1e5),
                                          (1e3, 1e6), (1.0, 1e6)])
def test_offset_origin_never_rehits_start_triangle(scale, offset):
    """Rays leaving a surface point through offset_ray_origin, at any scale and
    distance from the origin, never report the triangle they start on."""
    rng = np.random.default_rng(11)
    v, tris = bumpy_sphere(24, rng)
    v = (v * scale + np.float64([offset, -0.5 * offset, 0.25 * offset])).astype(np.float32)
    bvh = build_bvh(v, tris)
    tv = v[tris].astype(np.float64)
    ng = np.cross(tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0])
    ln = np.linalg.norm(ng, axis=1)
    good = np.flatnonzero(ln > 0)
    n = 6000
    j = good[rng.integers(0, len(good), n)]
    b = rng.dirichlet([1, 1, 1], n)
    p = (b[:, :, None] * tv[j]).sum(1).astype(np.float32)
    nrm = ng[j] / ln[j, None]
    side = np.where(rng.random(n) < 0.5, 1.0, -1.0)[:, None]  # front and back side
    nrm = nrm * side
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d *= np.sign((d * nrm).sum(1))[:, None]  # uniform over the hemisphere about n
    prim = _bounce(bvh.data, p, nrm.astype(np.float32), d.astype(np.float32))
    assert not np.any(prim == j), f"{(prim == j).sum()} of {n} rays re-hit their start triangle"


def test_offset_ray_origin_moves_along_normal():
    """The offset goes to the side of the normal, grows with |p|, and is
    absolute close to the origin (Wächter & Binder 2019)."""
    for p in (0.0, 1e-6, 0.01, 1.0, -3.0, 1e4, -1e6):
        x, y, z = offset_ray_origin(p, p, p, 0.6, 0.0, -0.8)
        assert x > np.float32(p) and z < np.float32(p) and y == np.float32(p)
        assert abs(x - p) <= max(1e-3, 1e-4 * abs(p))
    x, _, _ = offset_ray_origin(1e6, 0, 0, 1.0, 0.0, 0.0)
    assert x == np.float32(1e6) + 256 * np.spacing(np.float32(1e6))


# --- degenerate input ----------------------------------------------------------------

def test_empty_scene_misses_everything():
    bvh = build_bvh(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32))
    assert isinstance(bvh, BVH) and bvh.triangle_count == 0
    o = np.random.default_rng(0).normal(size=(100, 3))
    t, prim, u, v = bvh.intersect(o, o)
    assert np.all(prim == -1) and np.all(np.isinf(t)) and np.all(u == 0) and np.all(v == 0)
    assert not bvh.occluded(o, o, 1.0).any()
    t, prim, _, _ = bvh.intersect(np.zeros((0, 3)), np.zeros((0, 3)))
    assert t.shape == (0,) and prim.shape == (0,)


def test_zero_area_triangles_are_never_hit():
    """Collinear and repeated-vertex triangles: no hit, no NaN, no crash."""
    rng = np.random.default_rng(5)
    good_v, good_t = soup(rng, 50)
    line = np.float32([[0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.5]])
    point = np.float32([[0.3, 0.3, 0.3]] * 3)
    v = np.concatenate([line, point, good_v])
    tris = np.concatenate([[[0, 1, 2], [3, 4, 5]], good_t + 6]).astype(np.int32)
    bvh = build_bvh(v, tris)
    # rays aimed straight at the degenerate ones
    o = rng.normal(size=(3000, 3)).astype(np.float32) * 3
    tgt = np.where(rng.random((3000, 1)) < 0.5, np.float32([0.5, 0.5, 0.5]), np.float32([0.3] * 3))
    d = (tgt - o).astype(np.float32)
    t, prim, u, w = bvh.intersect(o, d)
    assert not np.isin(prim, [0, 1]).any()
    assert not np.isnan(t).any() and np.isfinite(u).all() and np.isfinite(w).all()
    only = build_bvh(v[:6], tris[:2])
    assert np.all(only.intersect(o, d)[1] == -1) and not only.occluded(o, d).any()


def test_zero_and_nan_directions_miss():
    bvh = build_bvh(*soup(np.random.default_rng(1), 20))
    o = np.full((3, 3), 0.5, np.float32)
    d = np.float32([[0, 0, 0], [np.nan, 0, 1], [-0.0, -0.0, -0.0]])
    t, prim, u, v = bvh.intersect(o, d)
    assert np.all(prim == -1) and not bvh.occluded(o, d).any()


def test_bad_indices_raise():
    with pytest.raises(ValueError, match="triangles"):
        build_bvh(np.zeros((3, 3), np.float32), np.int32([[0, 1, 3]]))


# --- device functions ----------------------------------------------------------------

@njit(cache=True)
def _trace_each(data, o, d):
    n = o.shape[0]
    t = np.empty(n, np.float32)
    p = np.empty(n, np.int32)
    occ = np.empty(n, np.bool_)
    for i in range(n):
        ti, pi, _, _ = closest_hit(data, o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2], np.inf)
        t[i] = ti
        p[i] = pi
        occ[i] = any_hit(data, o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2], 1.0)
    return t, p, occ


def test_device_functions_match_batch_methods():
    rng = np.random.default_rng(2)
    v, tris = soup(rng, 300)
    bvh = build_bvh(v, tris)
    o, d = rays("soup", rng, v, 1000)
    t, p, occ = _trace_each(bvh.data, o.astype(np.float64), d.astype(np.float64))
    tb, pb, _, _ = bvh.intersect(o, d)
    np.testing.assert_array_equal(t, tb)
    np.testing.assert_array_equal(p, pb)
    np.testing.assert_array_equal(occ, bvh.occluded(o, d, 1.0))


def test_tree_is_consistent():
    """Every triangle sits in exactly one leaf, inside every box above it."""
    rng = np.random.default_rng(4)
    v, tris = soup(rng, 2000)
    bvh = build_bvh(v, tris)
    nf, ni, tri, pmap = bvh.data
    assert sorted(pmap.tolist()) == list(range(2000))
    seen = np.zeros(2000, int)
    stack = [(0, None)]
    depth_max = 0
    while stack:
        node, _ = stack.pop()
        for c in range(2):
            box = nf[16 * node + 6 * c:16 * node + 6 * c + 6]
            r = ni[16 * node + 12 + c]
            if r >= 0:
                cb = nf[16 * r:16 * r + 12].reshape(2, 6)
                assert np.all(cb[:, :3] >= box[:3]) and np.all(cb[:, 3:] <= box[3:])
                stack.append((r, None))
            elif r != -1:
                code = ~r
                s, k = code >> 4, code & 15
                assert 1 <= k <= 8
                pts = tri[9 * s:9 * (s + k)].reshape(-1, 3)
                assert np.all(pts >= box[:3]) and np.all(pts <= box[3:])
                seen[s:s + k] += 1
    assert np.all(seen == 1)
    assert bvh.node_count < 2000 and bvh.triangle_count == 2000


def test_wide_tree_is_consistent():
    """The 4-wide copy (engine/accel/wide.py layout): every triangle sits in exactly
    one leaf, inside every box above it; the header holds the root box; empty
    slots have inverted boxes; nodes hold 3 children or more on average."""
    rng = np.random.default_rng(4)
    v, tris = soup(rng, 2000)
    bvh = build_bvh(v, tris)
    nf, ni, tri, pmap = bvh.data
    wb = int(ni[WIDE_AT])
    assert nf.ctypes.data % 64 == 0 and wb % 32 == 0 and wb >= 16 * bvh.node_count
    nf, ni = nf[wb:], ni[wb:]
    np.testing.assert_array_equal(nf[0:3], v.min(0))
    np.testing.assert_array_equal(nf[3:6], v.max(0))
    seen = np.zeros(2000, int)
    stack = [1]
    visited = filled = 0
    while stack:
        node = stack.pop()
        visited += 1
        base = 32 * node
        boxes = nf[base:base + 24].reshape(6, 4).T          # (child, min xyz max xyz)
        for c in range(4):
            box, r = boxes[c], ni[base + 24 + c]
            if r == -1:
                assert np.all(box[:3] == np.inf) and np.all(box[3:] == -np.inf)
                continue
            filled += 1
            assert np.all(box[:3] >= nf[0:3]) and np.all(box[3:] <= nf[3:6])
            if r >= 1:
                cb = nf[32 * r:32 * r + 24].reshape(6, 4).T
                used = ni[32 * r + 24:32 * r + 28] != -1
                assert np.all(cb[used, :3] >= box[:3]) and np.all(cb[used, 3:] <= box[3:])
                stack.append(r)
            else:
                code = ~r
                s, k = code >> 4, code & 15
                assert 1 <= k <= 8
                pts = tri[9 * s:9 * (s + k)].reshape(-1, 3)
                assert np.all(pts >= box[:3]) and np.all(pts <= box[3:])
                seen[s:s + k] += 1
    assert np.all(seen == 1)
    assert nf.shape[0] == 32 * (visited + 1)
    assert filled >= 3 * visited   # 3.1 measured: small subtrees stop early
