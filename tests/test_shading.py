"""engine.shading: vertex / corner normals by smoothing group and barycentrics."""
import numpy as np

from engine.shading import (barycentric, barycentric_by_areas, barycentric_scalar, corner_normals,
                            shading_corner_normals, vertex_normals)


def test_barycentric_matches_area_ratios_and_reconstructs():
    rng = np.random.default_rng(0)
    a, b, c = rng.normal(size=(3, 50, 3))
    wts = rng.dirichlet([1, 1, 1], 50)
    p = wts[:, :1] * a + wts[:, 1:2] * b + wts[:, 2:] * c
    w, u, v = barycentric(p, a, b, c)
    np.testing.assert_allclose(np.c_[w, u, v], wts, atol=1e-9)
    np.testing.assert_allclose(np.array(barycentric_by_areas(p, a, b, c)).T, np.c_[w, u, v], atol=1e-9)
    su, sv = barycentric_scalar(*p[0], *a[0], *b[0], *c[0])
    np.testing.assert_allclose([su, sv], [u[0], v[0]], atol=1e-12)


def test_barycentric_agrees_with_bvh_hits():
    """The BVH's (u, v) are the same barycentrics (P = (1-u-v) V0 + u V1 + v V2)."""
    from engine.accel import build_bvh
    V = np.array([[0, 0, 0], [2, 0, 0.5], [0.3, 1.5, -0.2]], np.float32)
    bvh = build_bvh(V, np.array([[0, 1, 2]], np.int32))
    wts = np.random.default_rng(3).dirichlet([1, 1, 1], 200) * 0.98 + 0.02 / 3
    P = wts @ V.astype(np.float64)
    n = np.cross(V[1] - V[0], V[2] - V[0]).astype(np.float64)
    n /= np.linalg.norm(n)
    tt, prim, u, v = bvh.intersect(P + n, np.broadcast_to(-n, P.shape).copy())
    assert (prim == 0).all()
    w2, u2, v2 = barycentric(P, *V.astype(np.float64))
    np.testing.assert_allclose(np.c_[u, v], np.c_[u2, v2], atol=1e-5)


def cube():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    t = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    return v, t


def test_vertex_normals_angle_weighted_cube_corner_is_diagonal():
    v, t = cube()
    n = vertex_normals(v, t, "angle")
    np.testing.assert_allclose(n[6], np.ones(3) / np.sqrt(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1)
    np.testing.assert_allclose(n[0], -np.ones(3) / np.sqrt(3), atol=1e-12)
    # area weighting is biased by the triangulation: at vertex 0 the bottom (z = 0) and
    # the y = 0 side each put two triangles (area 1/2 each), the x = 0 side only one,
    # so the area mean is (−1/2, −1, −1) normalised = (−1, −2, −2) / 3, not the diagonal
    na = vertex_normals(v, t, "area")
    np.testing.assert_allclose(na[0], np.array([-1, -2, -2]) / 3, atol=1e-12)
    assert np.abs(na[0] + np.ones(3) / np.sqrt(3)).max() > 0.1


def test_area_weighting_is_area_weighted():
    # a fan of two faces at vertex 0: the big one dominates the area mean
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 10.0]])
    t = np.array([[0, 1, 2], [0, 3, 1]])
    n = vertex_normals(v, t, "area")[0]
    big = np.cross(v[3], v[1]); big = big / np.linalg.norm(big)
    small = np.array([0, 0, 1.0])
    want = 10 * big + small
    np.testing.assert_allclose(n, want / np.linalg.norm(want), atol=1e-12)


def test_smoothing_groups_keep_hard_edges():
    v, t = cube()
    groups = np.arange(12) // 2          # one group per cube side -> every corner gets its face normal
    cn = corner_normals(v, t, groups)
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    np.testing.assert_allclose(cn, np.repeat(fn[:, None], 3, 1), atol=1e-12)
    flat = corner_normals(v, t, -np.ones(12))
    np.testing.assert_allclose(flat, cn)
    one = corner_normals(v, t)            # one group: the corners are shared and rounded
    # corner 0 of triangle 2 is vertex 4 = (0, 0, 1): the top, y = 0 and x = 0 sides meet
    # there with 90° of corner angle each, so its shared normal is the corner diagonal
    np.testing.assert_allclose(one[2, 0], np.array([-1, -1, 1]) / np.sqrt(3), atol=1e-12)
    np.testing.assert_allclose(one[2, 0], vertex_normals(v, t, "angle")[4], atol=1e-12)
    assert np.abs(np.einsum("tkj,tj->tk", one, fn)).max() < 0.99


def test_shading_corner_normals_from_scene():
    from engine.scene import Camera, Lights, Materials, Scene
    v, t = cube()
    sc = Scene(vertices=v.astype(np.float32), triangles=t.astype(np.int32), materials=Materials.make(),
               lights=Lights.empty(), camera=Camera(width=4, height=4),
               smooth=np.r_[np.ones(6, bool), np.zeros(6, bool)])
    cn = shading_corner_normals(sc, "AUTO")
    fn = sc.face_normals()
    np.testing.assert_allclose(cn[6:], np.repeat(fn[6:, None], 3, 1), atol=1e-6)   # flat faces
    assert np.abs(cn[:6] - np.repeat(fn[:6, None], 3, 1)).max() > 0.1               # smoothed
    cs = shading_corner_normals(sc, "PHONG", smooth_flat=True)
    assert np.abs(cs[6:] - np.repeat(fn[6:, None], 3, 1)).max() > 0.1
    np.testing.assert_allclose(np.linalg.norm(cs, axis=-1), 1, atol=1e-6)
