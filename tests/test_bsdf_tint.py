"""The Principled BSDF's Specular Tint (engine/bsdf/principled.py, engine/shader/closure.py).

Cycles 4.x/5.x give Specular Tint t two meanings: on the dielectric specular layer the
Fresnel is F0·t at normal incidence and still white at grazing (the generalised Schlick
model interpolating between F0·t and 1 with the real dielectric curve's factor), and on
the metal it is the F82 tint: F(μ) = Schlick(F0, μ) − b μ (1 − μ)^6, b chosen so that F at
cosθ = 1/7 is Schlick's value times min(t, 1).  The formulas are written out here
independently of the engine; rows are built as node materials build them (cl_principled
+ finish), so the closure accumulator is tested with the BSDF.  Against Cycles itself:
blender_tests/test_shader_closures.py (principled_specular_tint*, principled_metal_tint).
"""
import math

import numpy as np
import pytest
from test_bsdf_coat import _dir, _draw, check_no_energy_gain, check_sample_matches_eval   # shared helpers

from engine.bsdf import LOBE_DELTA
from engine.bsdf import layout as L
from engine.bsdf.frame import fresnel_dielectric
from engine.shader import closure as CL


def _row(base=(0.5, 0.5, 0.5), metallic=0.0, rough=0.4, ior=1.5, spec=0.5, tint=None):
    cl = np.zeros(CL.CL_SIZE)
    kw = {} if tint is None else dict(tint_r=tint[0], tint_g=tint[1], tint_b=tint[2])
    CL.cl_principled(cl, 1.0, base[0], base[1], base[2], metallic, rough, ior, 1.0, 0.0, 0.0, 0.0,
                     spec, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0, 0.0, **kw)
    row = np.zeros((1, L.MT_SIZE))
    CL.finish(cl, row, 0)
    return row


def _schlick(f0, mu):
    return f0 + (1.0 - f0) * (1.0 - mu) ** 5


def _f82_tint(f0, tint, mu):
    """Cycles' F82-tint metal Fresnel, solved here from its definition: F(1/7) = tint · Schlick(1/7)."""
    m = 1.0 / 7.0
    b = (_schlick(f0, m) - tint * _schlick(f0, m)) / (m * (1.0 - m) ** 6)
    return min(max(_schlick(f0, mu) - b * mu * (1.0 - mu) ** 6, 0.0), 1.0)


def _tinted_dielectric(f0, tint, eta, mu):
    """The layer's generalised-Schlick Fresnel: lerp(F0·t, 1, (F(μ) − F0)/(1 − F0))."""
    f0t = min(max(f0 * tint, 0.0), 1.0)
    s = min(max((fresnel_dielectric(mu, eta) - f0) / (1.0 - f0), 0.0), 1.0)
    return f0t + (1.0 - f0t) * s


TINTED = [
    ("layer_rough", dict(rough=0.4, tint=(1.0, 0.3, 0.05))),
    ("layer_bright_tint", dict(rough=0.25, base=(0.2, 0.6, 0.3), tint=(2.5, 1.0, 0.0))),
    ("metal_rough", dict(metallic=1.0, rough=0.35, base=(0.95, 0.9, 0.85), tint=(1.0, 0.45, 0.15))),
    ("half_metal", dict(metallic=0.5, rough=0.5, base=(0.8, 0.4, 0.2), tint=(0.2, 0.9, 1.0))),
]


@pytest.mark.parametrize("name,kw", TINTED, ids=[c[0] for c in TINTED])
@pytest.mark.parametrize("theta", [30.0, 78.0])
def test_sample_weight_and_pdf_match_eval(name, kw, theta):
    check_sample_matches_eval(_row(**kw), _dir(theta), 4000, 7)


def test_white_tint_is_bit_identical_to_no_tint():
    """Specular Tint (1, 1, 1), Cycles' default, changes nothing, bit for bit."""
    for kw in (dict(rough=0.4), dict(rough=0.0), dict(metallic=1.0, rough=0.3, base=(0.9, 0.6, 0.3))):
        a, b = _row(**kw), _row(tint=(1.0, 1.0, 1.0), **kw)
        assert np.array_equal(a, b)
        wo = _dir(40.0)
        assert np.array_equal(_draw(a, wo, 500, 3), _draw(b, wo, 500, 3))


@pytest.mark.parametrize("mu", [1.0, 0.6, 1.0 / 7.0, 0.05])
def test_mirror_metal_is_the_f82_tint_model(mu):
    """A smooth metal's reflection weight is the F82-tint Fresnel; at cosθ = 1/7 it is
    Schlick's value times the tint."""
    base, tint = (0.95, 0.7, 0.3), (0.2, 0.8, 1.0)
    mt = _row(metallic=1.0, rough=0.0, base=base, tint=tint)
    wo = np.array([math.sqrt(1.0 - mu * mu), 0.0, mu])
    s = _draw(mt, wo, 4, 1)
    assert np.all(s[:, 7].astype(int) & LOBE_DELTA)
    want = [_f82_tint(base[c], tint[c], mu) for c in range(3)]
    np.testing.assert_allclose(s[0, 3:6], want, rtol=1e-12, atol=1e-15)
    if mu == 1.0 / 7.0:
        np.testing.assert_allclose(s[0, 3:6], [tint[c] * _schlick(base[c], mu) for c in range(3)], rtol=1e-9)


@pytest.mark.parametrize("mu", [1.0, 0.5, 0.1])
@pytest.mark.parametrize("spec", [0.5, 0.9])
def test_smooth_tinted_layer_is_generalised_schlick(mu, spec):
    """A smooth dielectric over a black base: its only lobe is the ideal reflection, whose
    weight is the tinted Fresnel — F0·t at normal incidence, rising to white at grazing."""
    tint = (0.2, 0.6, 1.7)
    mt = _row(base=(0.0, 0.0, 0.0), rough=0.0, spec=spec, tint=tint)
    f0, eta = mt[0, L.MT_F0], mt[0, L.MT_ETA]
    wo = np.array([math.sqrt(1.0 - mu * mu), 0.0, mu])
    s = _draw(mt, wo, 4, 1)
    assert np.all(s[:, 7].astype(int) & LOBE_DELTA)
    np.testing.assert_allclose(s[0, 3:6], [_tinted_dielectric(f0, t, eta, mu) for t in tint], rtol=1e-12)
    if mu == 1.0:
        np.testing.assert_allclose(s[0, 3:6], [min(f0 * t, 1.0) for t in tint], rtol=1e-9)


@pytest.mark.parametrize("tint", [(1.0, 0.3, 0.0), (4.0, 4.0, 4.0), (0.0, 0.0, 0.0)])
@pytest.mark.parametrize("metallic", [0.0, 1.0])
def test_white_furnace_no_energy_gain(tint, metallic):
    """White base, any tint (above 1 too: F0·t is clamped to 1 as in Cycles): the sampled
    albedo never exceeds 1 and stays finite up to grazing."""
    check_no_energy_gain(_row(base=(1.0, 1.0, 1.0), metallic=metallic, rough=0.3, tint=tint),
                         (0.0, 45.0, 80.0, 89.5), 30_000, 5, (tint, metallic))


def test_base_is_layered_by_the_largest_channel_of_the_tinted_albedo():
    """Cycles' closure_layering_weight dims the base by 1 − max over channels of the layer's
    albedo, not per channel: with red untinted, a tint (1, 0, 0) leaves the diffuse as under
    a white layer, so red is unchanged and green / blue lose exactly the reflection the tint
    removed; with every channel tinted down, the base gets more light in all three."""
    wo = _dir(20.0)
    n = 60_000
    base = dict(rough=0.3, base=(0.5, 0.5, 0.5))
    white = _draw(_row(**base), wo, n, 9)[:, 3:6]
    red = _draw(_row(tint=(1.0, 0.0, 0.0), **base), wo, n, 9)[:, 3:6]
    dark = _draw(_row(tint=(0.0, 0.0, 0.0), **base), wo, n, 9)[:, 3:6]
    se = white.std(axis=0) / math.sqrt(n)
    w, r, d = white.mean(axis=0), red.mean(axis=0), dark.mean(axis=0)
    assert abs(r[0] - w[0]) < 5 * se[0] + 2e-3
    # the white layer's albedo estimate at this angle is ~4-5 %: green / blue lose most of it
    # (a black tint keeps only the grazing part of the Fresnel interpolation)
    assert w[1] - r[1] > 0.01 and w[2] - r[2] > 0.01
    # all channels tinted black: the base under it is dimmed less, and it is grey (0.5) so
    # it returns half of what the layer gave up
    assert np.all(d > r[1:].min() + 0.005)


def test_classic_row_ks_is_tinted():
    """LOCAL / WHITTED / RADIOSITY: ks of the layer is F0 · tint (a mirror when smooth)."""
    tint = (1.0, 0.5, 0.25)
    rough = _row(rough=0.4, tint=tint)
    smooth = _row(rough=0.0, tint=tint)
    f0 = rough[0, L.MT_F0]
    out = np.zeros((2, CL.CT_SIZE))
    CL.classic_row(rough, 0, out, 0)
    CL.classic_row(smooth, 0, out, 1)
    np.testing.assert_allclose(out[0, CL.CT_KS:CL.CT_KS + 3], [f0 * t for t in tint], rtol=1e-12)
    np.testing.assert_allclose(out[1, CL.CT_MIRROR:CL.CT_MIRROR + 3], [f0 * t for t in tint], rtol=1e-12)


def test_a_tint_is_modelled_on_every_part():
    """A node material's Specular Tint is modelled on the layer, the metal and the glass part:
    no warning, an empty left_out."""
    from engine.shader.build import material, principled
    from engine.shader.compiler import compile_graph
    tint = (0.3, 0.6, 1.0)
    for kw in (dict(), dict(metallic=1.0), dict(transmission_weight=1.0)):
        p = compile_graph(material(principled(specular_tint=tint, **kw)), name="Paint")
        assert p.left_out == set() and not any("Specular Tint" in w for w in p.warnings)


def _glass(rough=0.3, tint=None, base=(1.0, 1.0, 1.0), ior=1.5):
    cl = np.zeros(CL.CL_SIZE)
    kw = {} if tint is None else dict(tint_r=tint[0], tint_g=tint[1], tint_b=tint[2])
    CL.cl_principled(cl, 1.0, base[0], base[1], base[2], 0.0, rough, ior, 1.0, 0.0, 0.0, 0.0,
                     0.5, 1.0, 1.0, 1.0, 1.0, 0.0, 1.0, 0.0, **kw)
    row = np.zeros((1, L.MT_SIZE))
    CL.finish(cl, row, 0)
    return row


GLASS_TINT = (1.0, 0.35, 0.05)


@pytest.mark.parametrize("rough", [0.0, 0.3])
@pytest.mark.parametrize("theta", [20.0, 70.0])
def test_glass_tint_sample_weight_and_pdf_match_eval(rough, theta):
    """The tinted glass samples as it evaluates (rough); a smooth one picks the same directions
    as the white glass, its reflection weighted by F_c / F and its refraction by
    (1 − F_c)/(1 − F), F_c = lerp(F0 · tint, 1, s) (Cycles' generalised Schlick)."""
    wo = _dir(theta)
    mt = _glass(rough, GLASS_TINT)
    if rough > 0.0:
        check_sample_matches_eval(mt, wo, 4000, 21)
        return
    white = _glass(rough)
    s, sw = _draw(mt, wo, 3000, 4), _draw(white, wo, 3000, 4)
    np.testing.assert_array_equal(s[:, :3], sw[:, :3])
    F = fresnel_dielectric(wo[2], 1.5)
    f0 = 0.04
    sf = (F - f0) / (1 - f0)
    refl = s[:, 2] > 0
    assert 0 < refl.sum() < len(refl)
    for c, t in enumerate(GLASS_TINT):
        fc = f0 * t + (1 - f0 * t) * sf
        np.testing.assert_allclose(s[refl, 3 + c], sw[refl, 3 + c] * fc / F, rtol=1e-9)
        np.testing.assert_allclose(s[~refl, 3 + c], sw[~refl, 3 + c] * (1 - fc) / (1 - F), rtol=1e-9)


def test_glass_tint_white_is_bit_identical_and_conserves_energy():
    a, b = _glass(0.3), _glass(0.3, (1.0, 1.0, 1.0))
    assert np.array_equal(a, b)
    # reflection + refraction of a tinted, non-absorbing glass: no channel above 1
    check_no_energy_gain(_glass(0.3, (0.0, 0.5, 3.0)), (0.0, 45.0, 80.0, 89.0), 40_000, 3, "glass tint")


def test_classic_glass_mirror_is_tinted():
    mt = _glass(0.0, GLASS_TINT)
    out = np.zeros((1, CL.CT_SIZE))
    CL.classic_row(mt, 0, out, 0)
    f0 = mt[0, L.MT_F0]
    np.testing.assert_allclose(out[0, CL.CT_MIRROR:CL.CT_MIRROR + 3], [f0 * t for t in GLASS_TINT], rtol=1e-12)
