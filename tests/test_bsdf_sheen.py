"""Sheen lobes (engine/bsdf/sheen.py): the measured LTC tables read as Cycles
reads its own (bilinear over nodes i/31), the lobes' eval / pdf / sample
agree (chi-square of sampled directions against the eval pdf, sample weight =
f cos / pdf), the microfiber's directional albedo is its table value, the
Principled sheen layers over the lobes below, and nothing is NaN at grazing
angles or roughness 0 and 1."""
import math

import numba as nb
import numpy as np
import pytest

from engine.bsdf import layout as L
from engine.bsdf import pack_materials
from engine.bsdf.sheen import (SHEEN_A, SHEEN_ALBEDO, SHEEN_B, SHEEN_N, microfiber_eval,
                               microfiber_sample, sheen_avg_albedo, sheen_ltc, velvet_eval)
from engine.scene import Materials
from test_bsdf import _dir, _draw, _pdf_many, chi2_test


def _row(colour=(0.9, 0.8, 0.7), rough=0.5, kind=0, layer=0.0, **kw):
    """A node material's row with a sheen lobe: alone (no kw), or over a Principled row."""
    if kw:
        mt = pack_materials(Materials.make(1, **{k: [v] for k, v in kw.items()}))
    else:
        mt = pack_materials(Materials.make(1, base_color=[(0, 0, 0)], specular=[0.0]))
        mt[0, L.MT_WLAYER] = 0.0
        mt[0, L.MT_F0] = 0.0
    mt[0, L.MT_TYPE] = L.BSDF_PRINCIPLED
    mt[0, L.MT_SHEEN:L.MT_SHEEN + 3] = colour
    mt[0, L.MT_SHEEN_R] = rough
    mt[0, L.MT_SHEEN_KIND] = kind
    mt[0, L.MT_SHEEN_L] = layer
    return mt


def test_tables_are_finite_and_read_bilinearly_at_the_nodes():
    for t in (SHEEN_A, SHEEN_B, SHEEN_ALBEDO):
        assert t.shape == (SHEEN_N, SHEEN_N) and np.all(np.isfinite(t))
    assert np.all(SHEEN_ALBEDO <= 1.0 + 1e-3)
    for i, j in ((5, 7), (16, 16), (31, 31), (20, 31), (31, 3)):
        a, b, alb = sheen_ltc(i / 31.0, j / 31.0)
        if SHEEN_ALBEDO[i, j] >= 1e-5 and SHEEN_A[i, j] > 1e-5:
            assert (a, b, alb) == pytest.approx((SHEEN_A[i, j], SHEEN_B[i, j], SHEEN_ALBEDO[i, j]),
                                                rel=1e-12)
    # half way between nodes: the mean of the four neighbours
    i, j = 10, 20
    want = SHEEN_ALBEDO[i:i + 2, j:j + 2].mean()
    assert sheen_ltc((i + 0.5) / 31, (j + 0.5) / 31)[2] == pytest.approx(want, rel=1e-12)
    # roughness below Cycles' clamp 1e-3 reads as 1e-3; above 1 as 1
    assert sheen_ltc(0.5, 0.0) == sheen_ltc(0.5, 1e-3)
    assert sheen_ltc(0.5, 2.0) == sheen_ltc(0.5, 1.0)


@pytest.mark.parametrize("mu", [0.05, 0.4, 0.9])
@pytest.mark.parametrize("rough", [0.25, 0.6, 1.0])
def test_microfiber_lobe_is_a_normalised_pdf_with_albedo_from_the_table(mu, rough):
    a, b, alb = sheen_ltc(mu, rough)
    assert alb > 0.0
    wo = (math.sqrt(1 - mu * mu), 0.0, mu)
    # ∫ D over the hemisphere = 1 (Gauss–Legendre in cosθ, φ)
    g, w = np.polynomial.legendre.leggauss(200)
    c, wc = 0.5 * (g + 1), 0.5 * w
    ph, wp = np.pi * (g + 1), np.pi * w
    tot = 0.0
    for k in range(len(c)):
        s = math.sqrt(1 - c[k] ** 2)
        for q in range(len(ph)):
            _f, p = microfiber_eval(*wo, s * math.cos(ph[q]), s * math.sin(ph[q]), c[k], a, b)
            tot += p * wc[k] * wp[q]
    assert tot == pytest.approx(1.0, abs=2e-3)
    # the sampler's weight f cos / pdf is the albedo exactly
    for u in ((0.1, 0.2), (0.7, 0.9), (0.999, 0.5)):
        x, y, z, ok = microfiber_sample(*wo, a, b, *u)
        assert ok and z > 0 and abs(x * x + y * y + z * z - 1) < 1e-12
        f, p = microfiber_eval(*wo, x, y, z, a, b)
        assert f * z / p == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("kind,rough,theta", [(0, 0.5, 30), (0, 0.2, 75), (0, 1.0, 85), (1, 0.5, 40),
                                              (1, 0.1, 70)], ids=["mf05", "mf02", "mf1", "velvet05",
                                                                  "velvet01"])
def test_sheen_sampling_agrees_with_its_pdf(kind, rough, theta):
    mt = _row(rough=rough, kind=kind)
    wo = _dir(theta, 20.0)
    # a low roughness at grazing view is a thin lobe along the horizon, where the midpoint
    # rule of the bin integrals is coarse: uniform-sphere Monte Carlo expectations there
    p, nbins, s, ok = chi2_test(mt, 0, True, wo, np.array([0, 0, 1.0]), mc=rough < 0.3 and theta > 60)
    assert nbins > 20 and p > 1e-4, (p, nbins)
    d = _draw(mt, 0, True, wo, 4000, 21)
    ok = d[:, 6] > 0
    assert ok.mean() > 0.99
    ev = _pdf_many(mt, 0, True, wo, np.ascontiguousarray(d[ok, :3]))
    np.testing.assert_allclose(ev[:, 3], d[ok, 6], rtol=1e-9)
    # (velvet weights down to 1e-17 near the horizon: an absolute floor far below the O(1) weights)
    np.testing.assert_allclose(ev[:, 0] * np.abs(d[ok, 2]) / ev[:, 3], d[ok, 3], rtol=1e-9, atol=1e-12)
    from engine.bsdf import LOBE_DIFFUSE
    assert np.all(d[ok, 7].astype(int) == LOBE_DIFFUSE)


@pytest.mark.parametrize("theta", [20.0, 60.0, 85.0])
def test_microfiber_directional_albedo_is_the_table_value(theta):
    mt = _row(colour=(1.0, 0.5, 0.25), rough=0.7)
    s = _draw(mt, 0, True, _dir(theta), 20000, 3)
    alb = sheen_ltc(math.cos(math.radians(theta)), 0.7)[2]
    np.testing.assert_allclose(s[:, 3:6].mean(axis=0), alb * np.array([1.0, 0.5, 0.25]), rtol=1e-9)


def test_principled_sheen_layers_over_the_lobes_below():
    """Cycles' closure_layering_weight: the lobes under a Principled sheen are scaled by
    1 − max(Sheen Weight · Tint) · albedo(μ); the sheen itself adds colour · albedo."""
    base = dict(base_color=(0.2, 0.6, 0.3), roughness=0.5)
    plain = pack_materials(Materials.make(1, **{k: [v] for k, v in base.items()}))
    tint = (0.9, 0.5, 0.2)
    mt = _row(colour=tint, rough=0.5, layer=0.9, **base)
    wo = _dir(50.0)
    alb = sheen_ltc(wo[2], 0.5)[2]
    n = 200_000
    a = _draw(plain, 0, True, wo, n, 5)[:, 3:6].mean(axis=0)
    b = _draw(mt, 0, True, wo, n, 5)[:, 3:6]
    want = a * (1 - 0.9 * alb) + alb * np.array(tint)
    se = b.std(axis=0) / math.sqrt(n)
    assert np.all(np.abs(b.mean(axis=0) - want) < 5 * se + 1e-4), (b.mean(axis=0), want, se)
    p, nbins, *_ = chi2_test(mt, 0, True, wo, np.array([0, 0, 1.0]))
    assert p > 1e-4


@pytest.mark.parametrize("kind", [0, 1])
def test_no_nan_at_grazing_angles_and_extreme_roughness(kind):
    for rough in (0.0, 1e-4, 1e-3, 0.03, 0.5, 1.0, 1.5):
        mt = _row(rough=rough, kind=kind)
        for mu in (0.0, 1e-9, 1e-4, 0.02, 0.5, 1.0 - 1e-12, 1.0):
            wo = np.array([math.sqrt(max(0.0, 1 - mu * mu)), 0.0, mu])
            if mu == 0.0:
                wo = np.array([1.0, 0.0, 0.0])
            d = _draw(mt, 0, True, wo, 300, 2)
            assert np.all(np.isfinite(d)), (rough, mu)
            dirs = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.999, 0.0, math.sqrt(1 - 0.999 ** 2)],
                             [-1.0, 0.0, 1e-9], [0.6, 0.0, 0.8], [0.0, 0.0, -1.0]])
            dirs /= np.linalg.norm(dirs, axis=1)[:, None]
            ev = _pdf_many(mt, 0, True, wo, dirs)
            assert np.all(np.isfinite(ev)) and np.all(ev >= 0), (rough, mu, ev)
    for mu in (0.0, 1e-6, 0.5, 1.0):
        for r in (0.0, 1.0):
            a, b, alb = sheen_ltc(mu, r)
            assert all(math.isfinite(v) for v in (a, b, alb)) and a > 0 and alb >= 0
    assert np.isfinite(sheen_avg_albedo(0.0)) and np.isfinite(sheen_avg_albedo(1.0))
    assert velvet_eval(0.6, 0.0, 0.8, -0.6, 0.0, 0.8, 0.0)[0] >= 0.0


def test_sheen_nodes_and_principled_sheen_fill_the_row():
    from engine.shader import build_table, compile_graph, link, node

    def row(nodes, out):
        g = {"nodes": nodes, "output": {"Surface": out}}
        prog = compile_graph(g)
        assert not any("heen" in w for w in prog.warnings), prog.warnings
        table, _ = build_table([g], 1)
        return table.const_rows[0]

    r = row({"s": node("BSDF_SHEEN", Color=[0.9, 0.5, 0.2, 1], Roughness=0.3,
                       params={"distribution": "ASHIKHMIN"})}, link("s", "BSDF"))
    assert r[L.MT_SHEEN:L.MT_SHEEN + 3] == pytest.approx([0.9, 0.5, 0.2])
    assert (r[L.MT_SHEEN_R], r[L.MT_SHEEN_KIND], r[L.MT_SHEEN_L]) == pytest.approx((0.3, 1.0, 0.0))
    assert r[L.MT_TYPE] == L.BSDF_PRINCIPLED
    r = row({"s": node("BSDF_VELVET", Color=[0.5, 0.5, 0.5, 1], Sigma=0.7)}, link("s", "BSDF"))
    assert (r[L.MT_SHEEN_R], r[L.MT_SHEEN_KIND]) == pytest.approx((0.7, 1.0))
    r = row({"s": node("BSDF_SHEEN", Color=[0.5, 0.5, 0.5, 1], Roughness=0.6),
             "d": node("BSDF_DIFFUSE", Color=[0.2, 0.2, 0.2, 1]),
             "m": node("MIX_SHADER", Fac=0.25, Shader=link("d", "BSDF"), Shader_001=link("s", "BSDF"))},
            link("m", "Shader"))
    assert r[L.MT_SHEEN:L.MT_SHEEN + 3] == pytest.approx([0.125] * 3)
    assert (r[L.MT_SHEEN_R], r[L.MT_SHEEN_KIND], r[L.MT_SHEEN_L]) == pytest.approx((0.6, 0.0, 0.0))
    with pytest.raises(ValueError, match="distribution"):
        compile_graph({"nodes": {"s": node("BSDF_SHEEN", params={"distribution": "BOGUS"})},
                       "output": {"Surface": link("s", "BSDF")}})
    r = row({"p": node("BSDF_PRINCIPLED", **{"Base Color": [0.1, 0.3, 0.6, 1], "Sheen Weight": 0.8,
                                            "Sheen Roughness": 0.4, "Sheen Tint": [1.0, 0.5, 0.25, 1]})},
            link("p", "BSDF"))
    assert r[L.MT_SHEEN:L.MT_SHEEN + 3] == pytest.approx([0.8, 0.4, 0.2])
    assert (r[L.MT_SHEEN_R], r[L.MT_SHEEN_KIND], r[L.MT_SHEEN_L]) == pytest.approx((0.4, 0.0, 0.8))
    assert r[L.MT_WLAYER] == pytest.approx(1.0)
    # the classic modes: the sheen's mean albedo joins kd, the layer below is dimmed by it
    from engine.shader.closure import CT_KD, CT_SIZE, classic_row
    out = np.zeros((1, CT_SIZE))
    classic_row(r[None, :].copy(), 0, out, 0)
    abar = sheen_avg_albedo(0.4)
    want = (1 - 0.8 * abar) * np.array([0.1, 0.3, 0.6]) + abar * np.array([0.8, 0.4, 0.2])
    assert out[0, CT_KD:CT_KD + 3] == pytest.approx(want, rel=1e-6)     # float32 registers


@pytest.mark.slow
def test_spectral_path_renders_a_sheen_as_rgb_path_does():
    """The spectral PATH kernel shares the BSDF row: a Principled sheen over a coloured base
    under a uniform world agrees with RGB PATH (block test) and has no NaN."""
    from engine.demo import look_at, quad
    from engine.render import RenderSettings, render
    from engine.scene import Camera, Lights, Scene
    from engine.shader import link, node
    from engine.stattest import block_test
    v, t = quad([-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0])
    g = {"nodes": {"p": node("BSDF_PRINCIPLED", **{"Base Color": [0.1, 0.3, 0.6, 1], "Sheen Weight": 1.0,
                                                  "Sheen Roughness": 0.5,
                                                  "Sheen Tint": [1.0, 0.5, 0.2, 1]})},
         "output": {"Surface": link("p", "BSDF")}}
    cam = Camera(width=12, height=12, matrix=look_at([0, -3.0, 1.2], [0, 0, 0], (0, 0, 1)), lens_mm=50.0)
    sc = Scene(vertices=v, triangles=t, materials=Materials.make(1), camera=cam, lights=Lights.empty(),
               shaders=[g], world=np.full(3, 1.0, np.float32))
    kw = dict(mode="PATH", samples=256, max_depth=2)
    rgb = render(sc, RenderSettings(**kw, seed=1))
    spc = render(sc, RenderSettings(**kw, seed=2, options=dict(spectral=True)))
    assert np.all(np.isfinite(spc.image)) and np.all(np.isfinite(rgb.image))
    res = block_test(spc.image, spc.passes["Variance"], rgb.image, rgb.passes["Variance"], k=4)
    assert res.passed, str(res)
