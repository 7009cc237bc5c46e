"""Principled's layering and multiple-scattering terms (engine/bsdf/albedo.py,
engine/bsdf/principled.py): the shipped GGX albedo tables are the integrals
they claim to be, the diffuse base is weighted by 1 − the specular layer's
albedo (Cycles' albedo scaling), and white furnaces conserve energy — with
Multiscatter GGX a white rough metal reflects (almost) everything."""
import math

import numba as nb
import numpy as np
import pytest

from engine.bsdf import bsdf_eval, bsdf_sample, pack_materials
from engine.bsdf import albedo as A
from engine.bsdf.frame import fresnel_dielectric
from engine.bsdf.ggx import ggx_reflect_eval
from engine.bsdf.layout import MT_MS
from engine.bsdf.principled import _probs
from engine.scene import Materials


@nb.njit(cache=True)
def _furnace(mt, wo, n, seed):
    """Mean and standard error of the sample weight (directional albedo), grey."""
    np.random.seed(seed)
    s = s2 = 0.0
    for _ in range(n):
        w = bsdf_sample(mt, 0, True, wo[0], wo[1], wo[2], np.random.random(), np.random.random(),
                        np.random.random())[3]
        s += w
        s2 += w * w
    m = s / n
    return m, math.sqrt(max(s2 / n - m * m, 0.0) / n)


@nb.njit(cache=True)
def _hemisphere_E(alpha, mu, n):
    """∫ f cosθi dωi of white single-scatter GGX, brute force (uniform in cosθi, φ)."""
    wox, woz = math.sqrt(1.0 - mu * mu), mu
    acc = 0.0
    for a in range(n):
        ct = (a + 0.5) / n
        st = math.sqrt(1.0 - ct * ct)
        for b in range(2 * n):
            ph = (b + 0.5) / (2 * n) * 2.0 * math.pi
            acc += ggx_reflect_eval(wox, 0.0, woz, st * math.cos(ph), st * math.sin(ph), ct, alpha)[0] * ct
    return acc * (1.0 / n) * (2.0 * math.pi / (2 * n))


def _mat(**kw):
    return pack_materials(Materials.make(1, **{k: [v] for k, v in kw.items()}))


def _dir(theta_deg):
    t = math.radians(theta_deg)
    return np.array([math.sin(t), 0.0, math.cos(t)])


def test_shipped_tables_are_the_integrals():
    assert A.TABLE_FILE.exists(), "run python -m engine.bsdf.albedo"
    fresh = A.compute_tables(n=64)
    np.testing.assert_allclose(fresh["E"], A.E_TAB, atol=2e-3)
    np.testing.assert_allclose(fresh["EAVG"], A.EAVG_TAB, atol=2e-3)
    np.testing.assert_allclose(fresh["S"], A.S_TAB, atol=2e-3)
    np.testing.assert_allclose(fresh["FAVG"], A.FAVG_TAB, atol=1e-9)
    for k in ("GLASS_E", "GLASS_E_INV"):
        np.testing.assert_allclose(fresh[k], getattr(A, k + "_TAB"), atol=6e-3)   # grazing: slow
    np.testing.assert_allclose(fresh["GLASS_EAVG"], A.GLASS_EAVG_TAB[0], atol=3e-3)
    np.testing.assert_allclose(fresh["GLASS_EAVG_INV"], A.GLASS_EAVG_INV_TAB[0], atol=3e-3)
    # an independent quadrature (over wi, not over visible normals) of E at table nodes
    for j, i in ((11, 31), (20, 20), (31, 31), (5, 16), (26, 14)):
        r, mu = i / 31, max(j / 31, 1e-4)
        assert abs(_hemisphere_E(r * r, mu, 1500) - A.E_TAB[j, i]) < 1e-3, (j, i)
    # the hemispherical average reflectance of glass (n = 1.5) is 0.092
    assert abs(A.fresnel_avg(1.5) - 0.0918) < 5e-4
    assert abs(A.ggx_E(0.0, 0.7) - 1.0) < 1e-6


def test_diffuse_base_is_albedo_scaled():
    """Cycles' layering: diffuse weight 1 − A(μ), A = F0 + (1 − F0) s the
    specular layer's albedo.  At roughness → 0 (table row 0) A(μ) is the
    smooth Fresnel F(μ): check at table nodes of μ and η."""
    z = 6 / 15
    ior = float(A.ior_of_z(z))
    for j in (3, 8, 12, 15):
        mu = j / 15
        wo = np.array([math.sqrt(1 - mu * mu), 0.0, mu])
        mt = _mat(roughness=1e-4, ior=ior, base_color=(1, 1, 1))
        fr = bsdf_eval(mt, 0, True, wo[0], wo[1], wo[2], 0.3, 0.0, math.sqrt(1 - 0.09))[0]
        assert abs(fr * math.pi - (1 - fresnel_dielectric(mu, ior))) < 1e-3, (mu, fr * math.pi)
    # rough: at grazing view the rough layer reflects far less than a smooth one
    mt = _mat(roughness=0.5, base_color=(1, 1, 1))
    mu = math.cos(math.radians(80.0))
    kdw = _probs(mt, 0, mu, mu)[6]    # (p_metal, p_glass, p_spec, p_diff, p_transparent, p_sheen, kdw, ...)
    assert kdw > 1 - fresnel_dielectric(mu, 1.5) + 0.1
    assert abs(kdw - (1 - (0.04 + 0.96 * A.spec_s(math.sqrt(0.25), mu, 1.5)))) < 1e-12


@pytest.mark.parametrize("rough", [0.05, 0.2, 0.5, 0.8, 1.0])
def test_white_metal_multiscatter_furnace(rough):
    mt = _mat(metallic=1.0, roughness=rough, base_color=(1, 1, 1), multiscatter=1.0)
    assert mt[0, MT_MS] == 1.0
    single = _mat(metallic=1.0, roughness=rough, base_color=(1, 1, 1))
    for theta in (0.0, 30.0, 60.0, 80.0):
        a, se = _furnace(mt, _dir(theta), 100_000, 3)
        # ≤ 1 up to the noise and the tables' interpolation (Cycles reads the same grids)
        assert a <= 1 + 4 * se + 2e-3, (rough, theta, a, se)
        assert a >= 0.97, (rough, theta, a)
        a1, _ = _furnace(single, _dir(theta), 100_000, 3)
        assert a1 <= a + 4 * se


@pytest.mark.parametrize("ms", [0.0, 1.0])
@pytest.mark.parametrize("rough", [0.05, 0.3, 0.6, 1.0])
def test_white_principled_furnace(rough, ms):
    """White base, dielectric specular over Lambert: never more than 1; with
    multiple scattering nearly all of it (the base takes what the layer leaves)."""
    mt = _mat(roughness=rough, base_color=(1, 1, 1), multiscatter=ms)
    for theta in (0.0, 45.0, 80.0):
        a, se = _furnace(mt, _dir(theta), 100_000, 5)
        assert a <= 1 + 4 * se + 1e-3, (rough, ms, theta, a, se)
        if ms:
            assert a >= 0.97, (rough, theta, a)


def test_multiscatter_brightens_coloured_metal_like_kulla_conty():
    """A coloured rough metal gains more in the bright channel (saturation:
    F_ms ∝ F_ss E_avg / (1 − F_ss (1 − E_avg)))."""
    base = (0.9, 0.6, 0.3)
    wo = _dir(30.0)
    out = []
    for ms in (0.0, 1.0):
        mt = _mat(metallic=1.0, roughness=0.8, base_color=base, multiscatter=ms)
        s = [bsdf_sample(mt, 0, True, wo[0], wo[1], wo[2], u1, u2, 0.5)[3:6]
             for u1 in np.linspace(0.01, 0.99, 60) for u2 in np.linspace(0.01, 0.99, 60)]
        out.append(np.mean(s, axis=0))
    gain = out[1] / out[0]
    assert np.all(gain > 1.0) and gain[0] > gain[1] > gain[2]


@nb.njit(cache=True)
def _glass_furnace(mt, front, wo, eta2, n, seed):
    """Mean and standard error of the sample weight with refraction's radiance
    factor 1/η² undone (energy, not radiance), white glass."""
    np.random.seed(seed)
    s = s2 = 0.0
    for _ in range(n):
        r = bsdf_sample(mt, 0, front, wo[0], wo[1], wo[2], np.random.random(), np.random.random(),
                        np.random.random())
        w = r[3] * (eta2 if r[2] < 0.0 else 1.0)
        s += w
        s2 += w * w
    m = s / n
    return m, math.sqrt(max(s2 / n - m * m, 0.0) / n)


@pytest.mark.parametrize("front", [True, False], ids=["entering", "leaving"])
@pytest.mark.parametrize("i,j,z", [(6, 10, 6), (15, 4, 3), (10, 13, 9)])
def test_rough_glass_albedo_is_its_table_and_multiscatter_makes_it_one(front, i, j, z):
    """At table nodes (roughness i/15, μ = j/15, η = ior(z/15)): single-scatter
    glass conserves the table's energy E (the integral the table claims), and
    Multiscatter GGX (Cycles' default) scales it to 1: a white glass furnace."""
    ior = float(A.ior_of_z(z / 15))
    eta = ior if front else 1.0 / ior
    wo = _dir(math.degrees(math.acos(j / 15)))
    tab = A.GLASS_E_TAB if front else A.GLASS_E_INV_TAB
    E = tab[z, j, i]
    for ms, want in ((0.0, E), (1.0, 1.0)):
        mt = _mat(transmission=1.0, roughness=i / 15, ior=ior, base_color=(1, 1, 1), multiscatter=ms)
        mean, se = _glass_furnace(mt, front, wo, eta * eta, 400_000, 3)
        assert abs(mean - want) < 4 * se + 2e-3, (ms, mean, se, want, E)
    assert E < 0.999 or i == 0
