"""engine.materials.models: the seed's Phong / Blinn-Phong formulas, extremes,
coefficient normalisation and the energy-normalised lobes."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from engine.materials.models import (BLINN_PHONG, PHONG, blinn_phong_lobe, blinn_phong_norm,
                                     blinn_phong_norm_approx, classic_factors, classic_shade,
                                     directional_albedo, normalize_coefficients, phong_lobe,
                                     phong_lobe_norm, pow_pos)


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def test_phong_formula():
    N = np.array([0, 0, 1.0])
    L = unit([0.3, -0.4, 0.8])
    V = unit([-0.2, 0.5, 0.9])
    ka, kd, ks = np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.4, 0.3]), np.array([0.3, 0.3, 0.2])
    ia, ii = np.array([0.5, 0.5, 1.0]), np.array([2.0, 1.0, 3.0])
    R = 2 * (L @ N) * N - L
    want = ka * ia + ii * (kd * (L @ N) + ks * max(R @ V, 0) ** 12)
    np.testing.assert_allclose(classic_shade(PHONG, ka, kd, ks, 12.0, ia, ii, L, N, V), want)
    H = unit(L + V)
    want = ka * ia + ii * (kd * (L @ N) + ks * (H @ N) ** 12)
    np.testing.assert_allclose(classic_shade(BLINN_PHONG, ka, kd, ks, 12.0, ia, ii, L, N, V), want)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1),
       st.floats(-1, 1), st.sampled_from([0.0, 1.0, 7.5, 100.0, 1e6]), st.sampled_from([PHONG, BLINN_PHONG]))
def test_factors_bounded_and_finite(a, b, c, d, e, f, n, model):
    L = np.array([a, b, c])
    V = np.array([d, e, f])
    if np.linalg.norm(L) < 1e-3 or np.linalg.norm(V) < 1e-3:
        return
    L, V = unit(L), unit(V)
    dfac, sfac = classic_factors(model, n, *L, 0.0, 0.0, 1.0, *V)
    assert 0.0 <= dfac <= 1.0 and 0.0 <= sfac <= 1.0
    if L[2] <= 0:
        assert dfac == 0.0 and sfac == 0.0          # light behind: nothing, diffuse or specular


def test_extreme_exponents_and_mirror_direction():
    L = unit([0.3, 0.0, 1.0])
    R = np.array([-L[0], 0, L[2]])
    for model in (PHONG, BLINN_PHONG):
        assert classic_factors(model, 0.0, *L, 0, 0, 1, *unit([1, 1, 0.1]))[1] == 1.0
        assert classic_factors(model, 1e6, *L, 0, 0, 1, *R)[1] == pytest.approx(1.0, abs=1e-6)
        off = unit(R + [0.1, 0, 0])
        assert classic_factors(model, 1e6, *L, 0, 0, 1, *off)[1] == 0.0
    assert pow_pos(-0.5, 3.0) == 0.0 and pow_pos(1.0000001, 1e6) == 1.0 and pow_pos(0.0, 0.0) == 1.0


def test_normalize_coefficients():
    ka, kd, ks = normalize_coefficients([0.5, 0, 1], [0.5, 0, 1], [1, 0, 2])
    np.testing.assert_allclose(ka + kd + ks, [1, 0, 1])
    np.testing.assert_allclose(kd, [0.25, 0, 0.25])


@pytest.mark.parametrize("n", [0.0, 1.0, 4.0, 10.0, 64.0, 1000.0])
def test_lobes_directional_albedo_at_most_one(n):
    """Both energy-normalised lobes: albedo exactly 1 at normal incidence, less elsewhere."""
    for model in ("PHONG", "BLINN_PHONG"):
        a = [directional_albedo(model, n, t) for t in np.linspace(0, 1.5, 5)]
        assert a[0] == pytest.approx(1.0, abs=2e-3)
        assert max(a) <= 1.0 + 2e-3
        if n > 0:
            assert all(x > y for x, y in zip(a, a[1:]))   # maximal at normal incidence


@pytest.mark.parametrize("n", [1.0, 10.0, 100.0])
def test_quadrature_against_brute_force(n):
    """The lobe-frame quadrature agrees with a plain (theta, phi) midpoint sum."""
    k = 600
    th = (np.arange(k) + 0.5) / k * np.pi / 2
    ph = (np.arange(2 * k) + 0.5) / (2 * k) * 2 * np.pi
    T, P = np.meshgrid(th, ph, indexing="ij")
    l = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1)
    dw = np.sin(T) * (np.pi / 2 / k) * (np.pi / k)
    tv = 0.6
    v = np.array([math.sin(tv), 0, math.cos(tv)])
    h = l + v
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    brute_b = blinn_phong_norm(n) * np.sum(np.clip(h[..., 2], 0, 1) ** n * l[..., 2] * dw)
    r = np.array([-v[0], 0, v[2]])
    brute_p = phong_lobe_norm(n) * np.sum(np.clip(l @ r, 0, 1) ** n * l[..., 2] * dw)
    assert directional_albedo("BLINN_PHONG", n, tv) == pytest.approx(brute_b, rel=2e-3)
    assert directional_albedo("PHONG", n, tv) == pytest.approx(brute_p, rel=2e-3)


def test_n_plus_8_over_8pi_is_not_energy_conserving():
    for n in (1.0, 10.0, 50.0):
        assert blinn_phong_norm_approx(n) > blinn_phong_norm(n)
        assert directional_albedo("BLINN_PHONG", n, 0.0, norm=blinn_phong_norm_approx(n)) > 1.02
    # the exact factor tends to (n+6)/(8 pi) for large n, below (n+8)/(8 pi)
    assert blinn_phong_norm(1e4) == pytest.approx((1e4 + 6) / (8 * math.pi), rel=1e-6)


def test_lobe_values():
    assert phong_lobe(10.0, 1.0) == pytest.approx(12 / (2 * math.pi))
    assert blinn_phong_lobe(0.0, 0.3) == pytest.approx(1 / math.pi)     # n = 0: Lambert
    assert phong_lobe(1e6, 0.5) == 0.0 and np.isfinite(blinn_phong_lobe(1e6, 1.0))
