"""engine.accel.structures: brute force, the uniform grid, the octree and the
BVH find the same hits.

All four run the same watertight Woop 2013 test on the same float32
triangles, so a structure may only skip triangles: the closest t must agree
bit for bit, the barycentrics with it, and the triangle too unless another
one is hit at exactly the same t (then that one, tested alone, must give the
same t).  Any hit must agree with "closest t < tmax".  The scenes and rays are
tests/test_accel.py's hard cases (coplanar sheets, rays in their plane,
grazing rays, origins on and one ulp off triangles, huge and tiny triangles,
scenes far from the origin); every run draws new seeds.
"""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from engine.accel.structures import KINDS, build_structure
from test_accel import KINDS as SCENE_KINDS, SCALES, SETTINGS, rays, scene


def _check_same_hits(v, tris, o, d, tmax):
    built = {k: build_structure(k, v, tris) for k in KINDS}
    ref_t, ref_p, ref_u, ref_v = built["brute"].intersect(o, d, tmax)
    for k in KINDS[1:]:
        t, p, u, w = built[k].intersect(o, d, tmax)
        np.testing.assert_array_equal(t, ref_t, err_msg=f"{k}: closest t differs from brute force")
        assert ((p < 0) == (ref_p < 0)).all(), k
        same = p == ref_p
        np.testing.assert_array_equal(u[same], ref_u[same], err_msg=k)
        np.testing.assert_array_equal(w[same], ref_v[same], err_msg=k)
        for i in np.flatnonzero(~same):                  # a tie: the other triangle alone gives the same t
            alone = build_structure("brute", v, tris[p[i]:p[i] + 1])
            ti, pi, _, _ = alone.intersect(o[i:i + 1], d[i:i + 1], tmax)
            assert pi[0] == 0 and ti[0] == ref_t[i], (k, i, ti[0], ref_t[i])
        occ = built[k].occluded(o, d, tmax)
        np.testing.assert_array_equal(occ, ref_t < np.float32(tmax), err_msg=f"{k}: any hit")
    np.testing.assert_array_equal(built["brute"].occluded(o, d, tmax), ref_t < np.float32(tmax))
    return ref_t


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(SCENE_KINDS),
       scale=st.sampled_from(SCALES), offset=st.sampled_from([0.0, 3.0, 1e3]),
       limited=st.booleans())
def test_all_structures_find_the_same_closest_hit(seed, kind, scale, offset, limited):
    """Brute force = grid = octree = BVH on random meshes and rays, at any
    scale and distance from the world origin, with and without a finite tmax."""
    rng = np.random.default_rng(seed)
    v, tris = scene(kind, rng, scale, offset)
    o, d = rays(kind, rng, v, 300, tris)
    tmax = np.float32(scale * rng.uniform(0.05, 1.0)) if limited else np.float32(np.inf)
    t = _check_same_hits(v, tris, o, d, tmax)
    assert np.isfinite(t).sum() > 0 or not limited     # the rays do hit something


def test_same_hits_on_a_closed_mesh():
    """A tessellated sphere seen from outside and from inside (every ray from
    within 0.9 radii of the centre hits): the structures agree, and they do hit."""
    from engine.demo import uv_sphere
    rng = np.random.default_rng(7)
    v, tris, _ = uv_sphere((0.3, -0.2, 0.1), 1.0, 40, 20)
    inner = rng.normal(size=(500, 3))
    inner *= 0.9 * rng.random((500, 1)) / np.linalg.norm(inner, axis=1, keepdims=True)
    o = np.concatenate([rng.normal(size=(500, 3)) * 3, (0.3, -0.2, 0.1) + inner])
    d = np.concatenate([-o[:500] + rng.normal(size=(500, 3)), rng.normal(size=(500, 3))])
    t = _check_same_hits(v.astype(np.float32), tris, o.astype(np.float32), d.astype(np.float32), np.inf)
    assert np.isfinite(t[500:]).all()
    assert np.isfinite(t[:500]).mean() > 0.3


def test_empty_and_degenerate_meshes():
    """No triangles, or only zero-area ones: nothing is hit by any structure."""
    o = np.zeros((4, 3), np.float32)
    d = np.eye(3, dtype=np.float32)[[0, 1, 2, 0]]
    for v, tris in [(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32)),
                    (np.array([[1, 0, 0], [2, 0, 0], [3, 0, 0]], np.float32), np.array([[0, 1, 2]], np.int32))]:
        for k in KINDS:
            s = build_structure(k, v, tris)
            t, p, _, _ = s.intersect(o, d)
            assert np.isinf(t).all() and (p == -1).all(), k
            assert not s.occluded(o, d).any(), k


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="kind 'kd'"):
        build_structure("kd", np.zeros((3, 3)), np.zeros((1, 3), np.int32))
    with pytest.raises(ValueError, match=r"triangles\[1\]"):
        build_structure("grid", np.eye(3), np.array([[0, 1, 2], [0, 1, 3]]))


# The cost exponents (brute force ~ n, the hierarchies far flatter) are timings: they are
# measured by bench/accel_structures.py (bench/results/accel_structures.json), not asserted here.
