"""The Principled BSDF's Coat layer (engine/bsdf/principled.py, engine/shader/closure.py).

Rows are built the way node materials build them (cl_principled + finish), so the
closure accumulator is tested with the BSDF: eval / pdf / sample agree, the coat
never creates energy, is finite at grazing and at coat roughness 0 and 1, vanishes
exactly at Coat IOR 1, and Coat Weight 0 is bit-identical to no coat.  The layering
factor is checked against Cycles' formulas written out here independently
(closure_layering_weight with the coat's albedo estimate, tint^(1/cosθt) mixed by
the weight).
"""
import math

import numba as nb
import numpy as np
import pytest
from scipy import stats

from engine.bsdf import layout as L
from engine.bsdf import LOBE_DELTA, bsdf_eval, bsdf_sample
from engine.bsdf.frame import fresnel_dielectric
from engine.bsdf.principled import coat_albedo
from engine.shader import closure as CL


def _row(base=(0.8, 0.2, 0.1), metallic=0.0, rough=0.5, ior=1.5, trans=0.0, ms=1.0,
         estr=0.0, **coat):
    """One Principled BSDF (weight 1) as a node material's BSDF row; coat: the
    cl_principled keywords coat, coat_rough, coat_ior, ctr, ctg, ctb."""
    cl = np.zeros(CL.CL_SIZE)
    CL.cl_principled(cl, 1.0, base[0], base[1], base[2], metallic, rough, ior, 1.0, 0.0, 0.0, 0.0,
                     0.5, trans, 1.0, 1.0, 1.0, estr, ms, 0.0, **coat)
    row = np.zeros((1, L.MT_SIZE))
    CL.finish(cl, row, 0)
    return row


@nb.njit(cache=True)
def _draw(mt, wo, n, seed):
    np.random.seed(seed)
    out = np.zeros((n, 8))
    for k in range(n):
        x, y, z, wr, wg, wb, pdf, flags = bsdf_sample(mt, 0, True, wo[0], wo[1], wo[2], np.random.random(),
                                                      np.random.random(), np.random.random())
        out[k, 0], out[k, 1], out[k, 2] = x, y, z
        out[k, 3], out[k, 4], out[k, 5], out[k, 6], out[k, 7] = wr, wg, wb, pdf, flags
    return out


@nb.njit(cache=True)
def _eval_many(mt, wo, dirs):
    out = np.zeros((dirs.shape[0], 4))
    for k in range(dirs.shape[0]):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = bsdf_eval(mt, 0, True, wo[0], wo[1], wo[2],
                                                               dirs[k, 0], dirs[k, 1], dirs[k, 2])
    return out


def _dir(theta_deg, phi_deg=20.0):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


COATED = [
    ("clear_r003", dict(coat=1.0, coat_rough=0.03)),
    ("clear_r03", dict(coat=1.0, coat_rough=0.3)),
    ("half_tinted", dict(coat=0.5, coat_rough=0.2, coat_ior=1.8, ctr=0.9, ctg=0.4, ctb=0.2)),
]


@pytest.mark.parametrize("name,coat", COATED, ids=[c[0] for c in COATED])
@pytest.mark.parametrize("theta", [30.0, 75.0])
def test_sample_weight_and_pdf_match_eval(name, coat, theta):
    check_sample_matches_eval(_row(**coat), _dir(theta), 5000, 11)


def check_sample_matches_eval(mt, wo, n, seed):
    """Sampled directions' pdf is the evaluated pdf, and their weight f cosθ / pdf (also
    used by test_bsdf_tint.py)."""
    s = _draw(mt, wo, n, seed)
    ok = s[:, 6] > 0
    assert ok.mean() > 0.9
    ev = _eval_many(mt, wo, np.ascontiguousarray(s[ok, :3]))
    np.testing.assert_allclose(ev[:, 3], s[ok, 6], rtol=1e-9)
    for c in range(3):
        np.testing.assert_allclose(ev[:, c] * np.abs(s[ok, 2]) / ev[:, 3], s[ok, 3 + c], rtol=1e-9)


def test_sampled_directions_follow_the_pdf():
    """Chi-square of the sampled directions of a rough coat over a rough base
    against the pdf integrated over (cosθ, φ) cells: the coat lobe's sampling and
    its pdf in the mixture agree."""
    mt = _row(rough=0.6, coat=1.0, coat_rough=0.25)
    wo = _dir(50.0)
    n = 200_000
    s = _draw(mt, wo, n, 5)
    ok = (s[:, 6] > 0) & ((s[:, 7].astype(int) & LOBE_DELTA) == 0)
    nz, nphi = 32, 32
    zi = np.minimum((s[ok, 2] * nz).astype(int), nz - 1)
    phi = np.arctan2(s[ok, 1], s[ok, 0]) % (2 * np.pi)
    pi_ = np.minimum((phi / (2 * np.pi) * nphi).astype(int), nphi - 1)
    obs = np.bincount(zi * nphi + pi_, minlength=nz * nphi).astype(float)
    sub = 16      # midpoint rule in (z, φ): dω = dz dφ
    z = (np.arange(nz * sub) + 0.5) / (nz * sub)
    p = (np.arange(nphi * sub) + 0.5) / (nphi * sub) * 2 * np.pi
    Z, P = np.meshgrid(z, p, indexing="ij")
    r = np.sqrt(1 - Z * Z)
    d = np.stack([r * np.cos(P), r * np.sin(P), Z], -1).reshape(-1, 3)
    pdf = _eval_many(mt, wo, np.ascontiguousarray(d))[:, 3].reshape(Z.shape)
    exp = (pdf * (1.0 / (nz * sub)) * (2 * np.pi / (nphi * sub))).reshape(nz, sub, nphi, sub).sum(axis=(1, 3))
    exp = exp.reshape(-1) * n
    assert exp.sum() <= n * 1.01
    keep = exp >= 5
    o, e = obs[keep], exp[keep]
    e *= o.sum() / e.sum()
    assert keep.sum() > 200
    assert stats.chisquare(o, e)[1] > 1e-4


@pytest.mark.parametrize("coat_rough", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("base", ["white_diffuse", "white_metal"])
def test_white_furnace_no_energy_gain(coat_rough, base):
    kw = dict(base=(1, 1, 1), rough=0.5) if base == "white_diffuse" else dict(base=(1, 1, 1), metallic=1.0,
                                                                                rough=0.3)
    check_no_energy_gain(_row(coat=1.0, coat_rough=coat_rough, **kw), (0.0, 45.0, 80.0, 89.0), 40_000, 3,
                         (base, coat_rough))


def check_no_energy_gain(mt, thetas, n, seed, what):
    """At each view angle the sampled albedo (mean throughput weight) of every channel is
    finite and at most 1 within 4 standard errors (also used by test_bsdf_tint.py)."""
    for theta in thetas:
        s = _draw(mt, _dir(theta), n, seed)
        for c in range(3):
            w = s[:, 3 + c]
            assert np.isfinite(w).all()
            a, se = w.mean(), w.std() / math.sqrt(len(w))
            assert a <= 1.0 + 4 * se + 1e-3, (what, theta, a, se)


@pytest.mark.parametrize("coat_rough", [0.0, 1.0])
@pytest.mark.parametrize("tint", [(1.0, 1.0, 1.0), (0.0, 0.5, 1.0)])
def test_finite_at_grazing_and_extreme_roughness(coat_rough, tint):
    mt = _row(rough=0.0, coat=1.0, coat_rough=coat_rough, ctr=tint[0], ctg=tint[1], ctb=tint[2])
    for mu in (1e-9, 1e-6, 1e-3, 1.0):
        wo = np.array([math.sqrt(1 - mu * mu), 0.0, mu])
        s = _draw(mt, wo, 2000, 9)
        assert np.isfinite(s).all()
        ev = _eval_many(mt, wo, np.ascontiguousarray(np.array([[0.0, 0.0, 1.0], [-wo[0], 0.0, mu],
                                                               [0.6, 0.0, 0.8], [0.0, 1.0, 1e-9]])))
        assert np.isfinite(ev).all()


def test_ior_one_coat_vanishes_exactly():
    ref = _row(rough=0.4)
    mt = _row(rough=0.4, coat=1.0, coat_rough=0.2, coat_ior=1.0)
    assert mt[0, L.MT_COAT] == 1.0 and mt[0, L.MT_COAT_ETA] == 1.0
    for theta in (10.0, 60.0, 85.0):
        wo = _dir(theta)
        a, b = _draw(ref, wo, 3000, 4), _draw(mt, wo, 3000, 4)
        np.testing.assert_array_equal(a, b)


def test_weight_zero_is_bit_identical_to_no_coat():
    ref = _row(rough=0.4)
    for coat in (0.0, 1e-6, -1.0):
        mt = _row(rough=0.4, coat=coat, coat_rough=0.8, coat_ior=2.0, ctr=0.1, ctg=0.2, ctb=0.3)
        np.testing.assert_array_equal(mt, ref)


def _f0(eta):
    return ((eta - 1) / (eta + 1)) ** 2


def test_layering_factor_is_cycles_formula():
    """Away from the coat's highlight the eval is the base's × Cycles' factor
    clamp(1 − c A(μ)) · mix(1, tint^(1/cosθt), c), A the coat's albedo estimate;
    A itself: F0 at a smooth coat at normal incidence, F(μ) near it."""
    base = (0.8, 0.3, 0.1)
    c, eta, tint = 0.7, 1.6, (0.9, 0.5, 0.2)
    wo = _dir(60.0, 0.0)
    wi = np.array([[-0.3, 0.5, math.sqrt(1 - 0.34)]])
    ref = _eval_many(_row(base=base, rough=0.5), wo, wi)[0]
    mt = _row(base=base, rough=0.5, coat=c, coat_rough=0.0, coat_ior=eta, ctr=tint[0], ctg=tint[1],
              ctb=tint[2])
    got = _eval_many(mt, wo, wi)[0]
    mu = wo[2]
    A = coat_albedo(0.0, eta, mu)[0]
    cos_t = math.sqrt(1 - (1 - mu * mu) / eta ** 2)
    for k in range(3):
        g = (1 - c * A) * (1 - c + c * tint[k] ** (1 / cos_t))
        assert got[k] == pytest.approx(ref[k] * g, rel=1e-6, abs=1e-9)      # a delta coat: not in eval
    a0 = coat_albedo(0.0, eta, 1.0)[0]
    assert a0 == pytest.approx(_f0(eta), abs=2e-3)
    assert coat_albedo(0.0, eta, 0.5)[0] == pytest.approx(fresnel_dielectric(0.5, eta), abs=5e-3)


def test_smooth_coat_is_a_fresnel_mirror():
    """A delta coat (roughness 0) over black: the sampled mirror direction
    carries c F(μ) and nothing else reflects."""
    mt = _row(base=(0, 0, 0), rough=0.5, ior=1.0, coat=0.8, coat_rough=0.0, coat_ior=1.5)
    mu = 0.5
    wo = np.array([math.sqrt(1 - mu * mu), 0.0, mu])
    s = _draw(mt, wo, 4000, 2)
    d = (s[:, 7].astype(int) & LOBE_DELTA) != 0
    assert d.any()
    tot = s[:, 3].mean()     # albedo estimate of the whole BSDF: c F(μ)
    assert tot == pytest.approx(0.8 * fresnel_dielectric(mu, 1.5), rel=1e-9)


def test_classic_row_adds_the_coat_specular():
    """Classic modes: a smooth coat is a mirror of c F0(η_c) and scales the rest."""
    out = np.zeros((1, CL.CT_SIZE))
    ref = np.zeros((1, CL.CT_SIZE))
    base = (0.8, 0.3, 0.1)
    CL.classic_row(_row(base=base, rough=0.5), 0, ref, 0)
    CL.classic_row(_row(base=base, rough=0.5, coat=1.0, coat_rough=0.01, coat_ior=1.5, ctr=0.5), 0, out, 0)
    f0 = _f0(1.5)
    np.testing.assert_allclose(out[0, CL.CT_MIRROR:CL.CT_MIRROR + 3], ref[0, CL.CT_MIRROR:CL.CT_MIRROR + 3]
                               * (1 - f0) + f0, rtol=1e-12)
    g = (1 - f0) * np.array([0.5, 1.0, 1.0])
    np.testing.assert_allclose(out[0, CL.CT_KD:CL.CT_KD + 3], ref[0, CL.CT_KD:CL.CT_KD + 3] * g, rtol=1e-12)
    np.testing.assert_allclose(out[0, CL.CT_KS:CL.CT_KS + 3], ref[0, CL.CT_KS:CL.CT_KS + 3] * g, rtol=1e-12)
    # a rough coat goes to ks and pulls the exponent towards its own
    CL.classic_row(_row(base=base, rough=0.5, coat=1.0, coat_rough=0.3), 0, out, 0)
    assert out[0, CL.CT_KS] == pytest.approx(ref[0, CL.CT_KS] * (1 - f0) + f0)
    assert out[0, CL.CT_N] > ref[0, CL.CT_N]


def test_emission_is_attenuated_by_the_coat_at_normal_incidence():
    ref = _row(estr=2.0)
    mt = _row(estr=2.0, coat=1.0, coat_rough=0.0, ctr=0.5)
    A = coat_albedo(0.0, 1.5, 1.0)[0]
    np.testing.assert_allclose(mt[0, L.MT_EMIT:L.MT_EMIT + 3],
                               ref[0, L.MT_EMIT:L.MT_EMIT + 3] * (1 - A) * np.array([0.5, 1, 1]), rtol=1e-12)


def test_node_principled_coat_inputs_reach_the_row():
    """A node-material Principled BSDF's Coat sockets set the coat columns (no
    left-out warning any more); a linked Coat Normal warns that the base Normal
    shades the coat."""
    from engine.shader import build_table, compile_graph, link, node
    g = {"nodes": {"p": node("BSDF_PRINCIPLED", **{"Base Color": [0.5, 0.2, 0.1, 1.0], "Coat Weight": 0.7,
                                                   "Coat Roughness": 0.2, "Coat IOR": 1.8,
                                                   "Coat Tint": [0.9, 0.5, 0.25, 1.0]})},
         "output": {"Surface": link("p", "BSDF")}}
    prog = compile_graph(g)
    assert not prog.left_out and not prog.warnings
    table, _ = build_table([g], 1)
    row = table.const_rows[0]
    assert row[L.MT_COAT] == pytest.approx(0.7)
    assert row[L.MT_COAT_ALPHA] == pytest.approx(0.04)
    assert row[L.MT_COAT_ETA] == pytest.approx(1.8)
    assert row[L.MT_COAT_TINT:L.MT_COAT_TINT + 3] == pytest.approx([0.9, 0.5, 0.25])
    g["nodes"]["nm"] = node("NORMAL_MAP")
    g["nodes"]["p"]["inputs"]["Coat Normal"] = link("nm", "Normal")
    prog = compile_graph(g)
    assert any("Coat Normal" in w for w in prog.warnings)


@pytest.mark.slow
def test_spectral_path_renders_the_coat_as_rgb_path():
    """Spectral PATH shares the BSDF row: a box of coated, tinted walls (node
    material) lit by a warm area light renders as RGB PATH does (block test;
    the tint's power of an upsampled spectrum differs from the RGB power by
    far less than the 3 % allowed on the mean)."""
    from engine.demo import box, look_at, quad
    from engine.render import RenderSettings, render
    from engine.scene import Camera, Lights, Materials, Scene
    from engine.shader.build import material, principled
    from engine.stattest import block_test
    v, t = box([-1, -1, -1], [1, 1, 1])
    lv, lt = quad([-0.3, -0.3, 0.99], [0.3, -0.3, 0.99], [0.3, 0.3, 0.99], [-0.3, 0.3, 0.99])
    walls = material(principled(base_color=(0.5, 0.55, 0.6), roughness=0.5, coat_weight=1.0,
                                coat_roughness=0.2, coat_tint=(0.9, 0.8, 0.6)))
    lamp = material(principled(base_color=(0, 0, 0), specular_ior_level=0.0,
                               emission_color=(1.0, 0.625, 0.3125), emission_strength=8.0))
    n = 16
    cam = Camera(width=n, height=n, matrix=look_at([0, -0.9, -0.2], [0.2, 1, 0.3], (0, 0, 1)), lens_mm=18.0)
    sc = Scene(vertices=np.concatenate([v, lv]), triangles=np.concatenate([t, lt + len(v)]),
               materials=Materials.make(2), lights=Lights.empty(), camera=cam, shaders=[walls, lamp],
               material=np.concatenate([np.zeros(len(t), np.int32), np.ones(len(lt), np.int32)]))
    kw = dict(mode="PATH", samples=128, max_depth=4)
    rgb = render(sc, RenderSettings(**kw, seed=1))
    spc = render(sc, RenderSettings(**kw, seed=2, options=dict(spectral=True)))
    assert np.all(np.isfinite(spc.image))
    res = block_test(spc.image, spc.passes["Variance"], rgb.image, rgb.passes["Variance"], k=4)
    assert res.passed, str(res)
    np.testing.assert_allclose(spc.image[..., :3].mean(axis=(0, 1)), rgb.image[..., :3].mean(axis=(0, 1)),
                               rtol=0.03)


def test_emission_ratio_is_the_view_dependent_part():
    """PATH's factor on a coated emitter seen at cosθ = μ: g(μ) / g(1), exactly 1
    at normal incidence and without a coat; for next-event estimation (Cycles 5.0.1
    evaluates a light's shader without closures) the tint part alone over g(1)."""
    from engine.bsdf.principled import coat_emission_ratio
    c, eta, tint = 1.0, 1.5, (1.0, 0.6, 0.4)
    mt = _row(estr=2.0, coat=c, coat_rough=0.03, coat_ior=eta, ctr=tint[0], ctg=tint[1], ctb=tint[2])
    assert coat_emission_ratio(mt, 0, 1.0, True) == (1.0, 1.0, 1.0)
    assert coat_emission_ratio(_row(estr=2.0), 0, 0.3, True) == (1.0, 1.0, 1.0)
    assert coat_emission_ratio(_row(estr=2.0), 0, 0.3, False) == (1.0, 1.0, 1.0)

    def g(mu, k, layered=True):
        A = coat_albedo(0.03 ** 2, eta, mu)[0] if layered else 0.0
        ct = math.sqrt(1 - (1 - mu * mu) / eta ** 2)
        return (1 - c * A) * (1 - c + c * tint[k] ** (1 / ct))
    for mu in (1.0, 0.9, 0.3, 0.05):
        got = coat_emission_ratio(mt, 0, mu, True)
        nee = coat_emission_ratio(mt, 0, mu, False)
        for k in range(3):
            assert got[k] == pytest.approx(g(mu, k) / g(1.0, k), rel=1e-12)
            assert got[k] <= 1.0
            assert nee[k] == pytest.approx(g(mu, k, False) / g(1.0, k), rel=1e-12)
    assert all(np.isfinite(coat_emission_ratio(mt, 0, 0.0, True)))


def test_light_path_tricks_drop_the_coat_reflection_and_blur_it():
    """Reflective caustics off on a diffuse ray: Cycles builds no coat closure (no
    reflection, no layering, its emission unattenuated by the coat's albedo) but keeps
    the tint; Filter Glossy blurs the coat like every GGX lobe."""
    from engine.integrators.path import C_NO_REFLECT, _light_path_row
    from engine.shader.hit import RAY_DIFFUSE
    tint = 0.6
    mt = _row(estr=2.0, coat=1.0, coat_rough=0.1, ctr=tint)
    ref = _row(estr=2.0)
    scratch = np.zeros((1, L.MT_SIZE))
    out, i = _light_path_row(mt, 0, scratch, RAY_DIFFUSE, 1.0, C_NO_REFLECT, 0.0)
    assert out[i, L.MT_COAT_ETA] == 1.0
    assert coat_albedo(out[i, L.MT_COAT_ALPHA], out[i, L.MT_COAT_ETA], 0.5)[0] == 0.0
    np.testing.assert_allclose(out[i, L.MT_EMIT:L.MT_EMIT + 3], ref[0, L.MT_EMIT:L.MT_EMIT + 3] * [tint, 1, 1],
                               rtol=1e-12)
    out, i = _light_path_row(mt, 0, scratch, 0, 1e-3, 0, 1.0)       # filter glossy 1, min pdf 1e-3
    assert out[i, L.MT_COAT_ALPHA] == pytest.approx(0.5 * math.sqrt(1 - 1e-3))


def test_radiosity_albedo_is_under_the_coat():
    """Radiosity's diffuse albedo of a coated node material: the base's, × (1 − c F0(η_c))
    · (1 − c + c t) (the classic factor), for a constant material (derive_material_rows)."""
    from engine.demo import quad
    from engine.scene import Camera, Lights, Materials, Scene
    from engine.shader.build import material, principled
    v, t = quad([-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0])
    cam = Camera(width=4, height=4)

    def base_of(**kw):
        sc = Scene(vertices=v, triangles=t, materials=Materials.make(1), lights=Lights.empty(), camera=cam,
                   shaders=[material(principled(base_color=(0.8, 0.3, 0.1), roughness=0.5, **kw))],
                   material=np.zeros(len(t), np.int32))
        sc.shader_table()
        return sc.materials.base_color[0].copy()
    ref = base_of()
    got = base_of(coat_weight=0.8, coat_ior=1.5, coat_tint=(0.5, 1.0, 1.0))
    g = (1 - 0.8 * _f0(1.5)) * np.array([1 - 0.8 + 0.8 * 0.5, 1.0, 1.0])
    np.testing.assert_allclose(got, ref * g, rtol=1e-6)      # Materials store float32
