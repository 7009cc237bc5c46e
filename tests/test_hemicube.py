"""The hemicube's sender subdivision and averaging (Cohen & Greenberg 1985,
steps 1 and 5; engine/radiosity/formfactors.py): at close range a hemicube
at the sender's centroid misses how the point-to-area factor varies across
the sender; averaging hemicubes at the centres of m² sub-triangles
converges to the area-to-area form factor.  m = 1 is today's hemicube, bit
for bit, in the form factors and in a render."""
import numpy as np
import pytest

from engine.demo import quad
from engine.radiosity import formfactors as ff
from engine.radiosity.patches import make_patches
from test_radiosity import _between, _scene, parallel_rectangles, perpendicular_rectangles


def _squares(kind, gap=0.25):
    """Two unit squares (two triangles each, one patch per triangle): facing
    each other at distance ``gap``, or at 90° sharing an edge."""
    a = quad([0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0])               # normal +z
    if kind == "parallel":
        b = quad([0, 0, gap], [0, 1, gap], [1, 1, gap], [1, 0, gap])   # normal -z
        exact = parallel_rectangles(1 / gap, 1 / gap)
    else:
        b = quad([0, 0, 0], [0, 0, 1], [1, 0, 1], [1, 0, 0])           # y = 0, normal +y
        exact = perpendicular_rectangles(1.0, 1.0)
    s = _scene([a, b])
    p = make_patches(s, 10.0)
    assert p.count == 4
    return p, exact


@pytest.mark.parametrize("kind", ["parallel", "perpendicular"])
def test_subdivided_sender_converges_to_the_analytic_form_factor(kind):
    p, exact = _squares(kind)
    a, b = np.array([0, 1]), np.array([2, 3])
    err = {m: abs(_between(p, ff.hemicube_matrix(p, 256, subdivide=m), a, b) - exact) / exact
           for m in (1, 2, 4, 8)}
    # measured: parallel (gap 1/4) 24 %, 8.6 %, 2.1 %, 0.46 %; perpendicular 3.1 %, 0.59 %, 0.17 %, 0.03 %
    assert err[1] > 0.02, err                       # one centroid is off by more than 2 % at this range
    assert err[1] > err[2] > err[4] > err[8], err   # more sub-points, closer
    assert err[8] < min(0.01, err[1] / 5), err


def test_sub_centroids_tile_the_triangle():
    """The m² sub-triangle centres average to the centroid and lie inside."""
    c = np.array([[[0.0, 0, 0], [2, 0, 0], [0, 1, 0]], [[1.0, 1, 1], [1, 3, 1], [4, 1, 2]]])
    for m in (1, 2, 3, 5):
        s = ff.sub_centroids(c, m)
        assert s.shape == (2, m * m, 3)
        np.testing.assert_allclose(s.mean(1), c.mean(1), atol=1e-12)
        assert len({tuple(np.round(x, 9)) for x in s[0]}) == m * m          # distinct points


def test_one_sub_point_at_the_centroid_is_the_old_hemicube_bit_for_bit():
    """The averaging path with the centroid as its only sub-point (weight 1/1)
    gives exactly the matrix of the centroid path that subdivide = 1 (the
    option's default) takes, and HemicubeRows the same rows."""
    p, _ = _squares("parallel", 0.5)
    res = 64
    top, side = ff.hemicube_deltas(res)
    F0 = ff.hemicube_matrix(p, res)
    F1 = np.zeros_like(F0)
    ff._hemicube_rows(p.corners, p.centroid, p.normal, res, top, side, ff._near(p),
                      np.arange(p.count, dtype=np.int64), F1, np.ascontiguousarray(p.centroid[:, None, :]))
    assert np.array_equal(F0, F1)
    rows = ff.HemicubeRows(p, res, 1)
    out = np.empty(p.count)
    for i in range(p.count):
        assert np.array_equal(rows(i, out).astype(np.float32), F0[i])
    assert not np.array_equal(ff.hemicube_matrix(p, res, subdivide=2), F0)


def test_default_render_is_unchanged_and_the_option_reaches_the_solver():
    """RADIOSITY with the hemicube: no option and hemicube_subdivide = 1 render
    the same image bit for bit; 3 changes it (the option is read)."""
    from engine.render import RenderSettings, render
    from engine.scene import Camera, Materials
    from engine.demo import look_at
    from test_radiosity import _scene as mk
    box = [quad([0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]),
           quad([0, 0, 0.6], [0, 1, 0.6], [1, 1, 0.6], [1, 0, 0.6]),
           quad([0, 0, 0], [0, 0, 0.6], [1, 0, 0.6], [1, 0, 0])]
    mats = Materials.make(kd=[(0.7, 0.7, 0.7)], emission=[(1.0, 1.0, 1.0)])
    cam = Camera(width=16, height=12, matrix=look_at([0.5, 2.5, 0.3], [0.5, 0.5, 0.3]))
    s = mk(box, materials=mats, camera=cam)
    img = {}
    for key, extra in (("none", {}), ("one", {"hemicube_subdivide": 1}), ("three", {"hemicube_subdivide": 3})):
        st = RenderSettings(mode="RADIOSITY", samples=1, options=dict(ff_method="hemicube", hemicube_res=32,
                                                                     patch_size=0.25, cache=False, **extra))
        img[key] = render(s, st).image
    assert np.array_equal(img["none"], img["one"])
    assert not np.array_equal(img["none"], img["three"])


def test_bad_subdivide_is_named():
    p, _ = _squares("parallel")
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="hemicube_subdivide"):
            ff.hemicube_matrix(p, 16, subdivide=bad)
