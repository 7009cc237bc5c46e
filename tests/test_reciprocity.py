"""Helmholtz reciprocity f(wi, wo) = f(wo, wi) of the BSDFs (local frame, n = +z).

Exact (to float tolerance, over random pairs of directions in the upper
hemisphere): Lambert, the energy-normalised Phong lobe (the mirror of wo
about n against wi is symmetric: wi · reflect(wo) = wo · reflect(wi)), the
Blinn-Phong lobe (H is symmetric), single-scatter GGX with Schlick or
dielectric Fresnel (wo·h = wi·h), and the classic material mixes.

Not reciprocal, as in Cycles: the Principled dielectric.  Its diffuse base is
scaled by 1 − A(cos θo), the specular layer's albedo seen from wo only
(Cycles' ``closure_layering_weight``), and multiscatter GGX's compensation
factor depends on wo only; swapping wo and wi changes f.  The measured
asymmetry is asserted to be present and bounded, and documented in
docs/chapter.md.
"""
import numpy as np
import pytest

from engine.bsdf import bsdf_eval, pack_materials
from engine.bsdf.ggx import ggx_reflect_eval
from engine.bsdf.lambert import lambert_eval
from engine.bsdf.phong import blinn_eval, phong_eval
from engine.bsdf.frame import fresnel_dielectric
from engine.materials.models import BLINN_PHONG, PHONG, classic_factors
from engine.figures.local import principled_asymmetry
from engine.scene import Materials


def _pairs(seed, n=400):
    """n pairs (wo, wi) of unit directions with z > 0.02, clustered partly near
    the mirror configuration so the specular lobes are not all ~0."""
    rng = np.random.default_rng(seed)
    def hemi(k):
        d = rng.normal(size=(k, 3))
        d[:, 2] = np.abs(d[:, 2]) + 0.05
        return d / np.linalg.norm(d, axis=1, keepdims=True)
    wo = hemi(n)
    wi = hemi(n)
    near = np.c_[-wo[: n // 2, :2], wo[: n // 2, 2:]] + rng.normal(scale=0.15, size=(n // 2, 3))
    near[:, 2] = np.abs(near[:, 2]) + 0.02
    wi[: n // 2] = near / np.linalg.norm(near, axis=1, keepdims=True)
    return wo, wi


def _both(f, wo, wi):
    a = np.array([f(*o, *i) for o, i in zip(wo, wi)])
    b = np.array([f(*i, *o) for o, i in zip(wo, wi)])
    return a, b


def _assert_reciprocal(a, b):
    assert np.isfinite(a).all() and (np.abs(a) > 1e-3).sum() > 50   # not vacuous: lobes were hit
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("n", [1.0, 10.0, 100.0])
def test_phong_and_blinn_lobes_are_reciprocal(n):
    wo, wi = _pairs(1)
    _assert_reciprocal(*_both(lambda *d: phong_eval(*d, n)[0], wo, wi))
    _assert_reciprocal(*_both(lambda *d: blinn_eval(*d, n)[0], wo, wi))


def test_lambert_is_reciprocal():
    wo, wi = _pairs(2)
    _assert_reciprocal(*_both(lambda ox, oy, oz, ix, iy, iz: lambert_eval(oz, iz)[0], wo, wi))


@pytest.mark.parametrize("alpha", [0.05, 0.3, 0.8])
def test_ggx_reflection_with_fresnel_is_reciprocal(alpha):
    wo, wi = _pairs(3)
    def f(ox, oy, oz, ix, iy, iz):
        fr, _pdf, oh = ggx_reflect_eval(ox, oy, oz, ix, iy, iz, alpha)
        return fr * fresnel_dielectric(oh, 1.5)
    _assert_reciprocal(*_both(f, wo, wi))


def test_classic_specular_factors_are_symmetric_in_l_and_v():
    """(R·V)^n with R = reflect(L) and (N·H)^n: the geometric factors of the
    LOCAL mode's Phong and Blinn-Phong are symmetric in L and V."""
    wo, wi = _pairs(4)
    for model in (PHONG, BLINN_PHONG):
        spec = lambda lx, ly, lz, vx, vy, vz: classic_factors(model, 20.0, lx, ly, lz, 0.0, 0.0, 1.0,
                                                              vx, vy, vz)[1]
        _assert_reciprocal(*_both(spec, wo, wi))


def _material_f(mat, model):
    mt = pack_materials(mat, model)
    return lambda *d: np.array(bsdf_eval(mt, 0, True, *d)[:3])


@pytest.mark.parametrize("model", ["PHONG", "BLINN_PHONG"])
def test_classic_material_mixes_are_reciprocal(model):
    mat = Materials.make(kd=[(0.5, 0.3, 0.2)], ks=[(0.4, 0.4, 0.5)], n=[30.0])
    wo, wi = _pairs(5)
    a, b = _both(_material_f(mat, model), wo, wi)
    _assert_reciprocal(a, b)


def test_single_scatter_metal_is_reciprocal():
    mat = Materials.make(base_color=[(0.9, 0.6, 0.3)], metallic=[1.0], roughness=[0.4], multiscatter=[0.0])
    wo, wi = _pairs(6)
    _assert_reciprocal(*_both(_material_f(mat, "PRINCIPLED"), wo, wi))


def test_principled_dielectric_is_not_reciprocal_as_in_cycles():
    worst, median = principled_asymmetry()
    # the diffuse base under the albedo-scaled specular layer depends on cos θo only:
    # present (well above float noise) and bounded by the layer's albedo range
    assert 0.02 < worst < 0.5, worst
    assert median > 1e-4
    worst_ms, _ = principled_asymmetry(multiscatter=1.0)
    assert 0.02 < worst_ms < 0.5, worst_ms
