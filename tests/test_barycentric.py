"""Signed barycentric coordinates by areas (the slides' definition): α = 0 on an
edge, α < 0 outside, α + β + γ = 1 everywhere in the plane."""
import numpy as np
import pytest

from engine.shading import barycentric, barycentric_by_areas, inside_triangle


def _triangles(rng, n):
    a, b, c = rng.normal(size=(3, n, 3))
    return a, b, c


def test_zero_on_each_edge():
    rng = np.random.default_rng(1)
    a, b, c = _triangles(rng, 200)
    s = rng.uniform(size=(200, 1))
    corners = (a, b, c)
    for k in range(3):                              # the edge opposite corner k
        y, z = corners[(k + 1) % 3], corners[(k + 2) % 3]
        p = (1 - s) * y + s * z
        coords = np.array(barycentric_by_areas(p, a, b, c))
        np.testing.assert_allclose(coords[k], 0, atol=1e-9)
        np.testing.assert_allclose(coords[(k + 1) % 3], 1 - s[:, 0], atol=1e-9)
        np.testing.assert_allclose(coords[(k + 2) % 3], s[:, 0], atol=1e-9)
        assert inside_triangle(p, a, b, c, eps=1e-9).all()


def test_negative_outside_and_sum_one():
    rng = np.random.default_rng(2)
    a, b, c = _triangles(rng, 500)
    # in-plane points with known (possibly negative) weights
    wts = rng.uniform(-2, 3, size=(500, 3))
    wts[:, 2] = 1 - wts[:, 0] - wts[:, 1]
    p = wts[:, :1] * a + wts[:, 1:2] * b + wts[:, 2:] * c
    coords = np.array(barycentric_by_areas(p, a, b, c)).T
    np.testing.assert_allclose(coords, wts, atol=1e-8)
    np.testing.assert_allclose(coords.sum(1), 1, atol=1e-9)
    outside = (wts < 0).any(1)
    assert 50 < outside.sum() < 500                 # both kinds are in the sample
    np.testing.assert_array_equal(inside_triangle(p, a, b, c), ~outside)
    # the dot-product form (what the renderer uses) is the same signed quantity
    np.testing.assert_allclose(np.array(barycentric(p, a, b, c)).T, coords, atol=1e-8)


def test_point_beyond_one_edge_has_exactly_that_coordinate_negative():
    a, b, c = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    w, u, v = barycentric_by_areas(np.array([0.25, -0.5, 0]), a, b, c)   # below edge ab
    assert v == pytest.approx(-0.5) and u == pytest.approx(0.25) and w == pytest.approx(1.25)
    # an unsigned area formula gives |v| = 0.5 and a sum of 2: the sign is what we test
    assert w + u + v == pytest.approx(1)


def test_off_plane_point_is_projected_and_orientation_free():
    a, b, c = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    q = np.array([0.2, 0.3, 0.0])
    ref = barycentric_by_areas(q, a, b, c)
    np.testing.assert_allclose(barycentric_by_areas(q + [0, 0, 5.0], a, b, c), ref, atol=1e-12)
    # swapping two corners (flipping the normal) permutes the coordinates, signs kept
    w2, v2, u2 = barycentric_by_areas(q, a, c, b)
    np.testing.assert_allclose([w2, u2, v2], ref, atol=1e-12)


def test_degenerate_triangle_is_refused():
    a = np.array([0.0, 0, 0])
    with pytest.raises(ValueError, match="degenerate"):
        barycentric_by_areas(np.array([0.1, 0, 0]), a, np.array([1.0, 0, 0]), np.array([2.0, 0, 0]))
