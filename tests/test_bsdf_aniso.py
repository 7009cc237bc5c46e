"""Anisotropic GGX (Principled Anisotropic, Glossy / Anisotropic BSDF Anisotropy) in the engine.

* the anisotropic distribution is normalised (∫ D(h) cosθh dω = 1) and with α_x = α_y it
  is the isotropic lobe; an isotropic material's row and samples are bit-identical to
  before (MT_ASPECT = 0);
* sampled directions carry the evaluated pdf and weight, and follow the pdf (chi-square);
  no energy gain in a white furnace (single scattering);
* the lobe's long axis follows the tangent: rotating the tangent by 90° is exchanging
  α_x and α_y;
* the closures' roughness mapping is Cycles' (Principled aspect sqrt(1 − 0.9 a); Glossy
  r²(1 − a), r²/(1 − a)); the Tangent node, the Geometry node's Tangent and the rotation
  reach the row's tangent as Cycles' svm_node_tangent / primitive_tangent compute it.
The renders against Cycles are in blender_tests/test_shader_closures.py (block Z-test) and
the Tangent outputs in blender_tests/test_shader_nodes.py (per pixel).
"""
import math

import numpy as np
import pytest
from test_bsdf_coat import (_dir, _draw, _eval_many, check_no_energy_gain,   # shared helpers
                            check_directions_follow_pdf, check_sample_matches_eval)

from engine.bsdf import layout as L
from engine.bsdf.ggx import (ggx_aniso_D, ggx_aniso_reflect_eval, ggx_D, ggx_reflect_eval)
from engine.demo import quad
from engine.scene import Camera, Lights, Materials, Scene
from engine.shader import compile_graph, eval_rows, link, node
from engine.shader import closure as CL


def _row(base=(0.9, 0.7, 0.5), metallic=1.0, rough=0.4, aniso=0.0, tangent=(1.0, 0.0, 0.0), ms=1.0,
         glossy=False):
    """One Principled (or Glossy) closure of weight 1 with anisotropy ``aniso`` as a BSDF row; the
    tangent given in the local frame (n = +z), which is the world frame of these tests."""
    cl = np.zeros(CL.CL_SIZE)
    if glossy:
        CL.cl_glossy(cl, 1.0, base[0], base[1], base[2], rough, 0.0, 0.0, 0.0, ms)
        k = 1.0 / (1.0 - aniso) if aniso > 0 else 1.0 + aniso
    else:
        CL.cl_principled(cl, 1.0, base[0], base[1], base[2], metallic, rough, 1.5, 1.0, 0.0, 0.0, 0.0,
                         0.5, 0.0, 1.0, 1.0, 1.0, 0.0, ms, 0.0)
        k = math.sqrt(1.0 - 0.9 * aniso)
    if aniso != 0.0:
        CL.cl_aniso(cl, 1.0, k, *tangent)
    row = np.zeros((1, L.MT_SIZE))
    CL.finish(cl, row, 0)
    return row


@pytest.mark.parametrize("ax,ay", [(0.3, 0.3), (0.1, 0.5), (0.6, 0.05), (1.0, 0.2)])
def test_distribution_is_normalised(ax, ay):
    """Midpoint rule in (s, φ) with θ = (π/2) s², dense near the normal where a sharp lobe sits."""
    n = 800
    s_ = (np.arange(n) + 0.5) / n
    th = 0.5 * np.pi * s_ * s_
    ph = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    T, P = np.meshgrid(th, ph, indexing="ij")
    dw = (np.sin(T) * (np.pi * s_[:, None]) * (1.0 / n) * (np.pi / n))
    st = np.sin(T)
    D = np.array([ggx_aniso_D(x, y, z, ax, ay) for x, y, z in
                  zip((st * np.cos(P)).ravel(), (st * np.sin(P)).ravel(), np.cos(T).ravel())]).reshape(T.shape)
    assert (D * np.cos(T) * dw).sum() == pytest.approx(1.0, abs=1e-3)


def test_equal_roughness_is_the_isotropic_lobe():
    rng = np.random.default_rng(4)
    for _ in range(200):
        h = rng.normal(size=3)
        h[2] = abs(h[2])
        h /= np.linalg.norm(h)
        a = rng.uniform(0.02, 1.0)
        assert ggx_aniso_D(*h, a, a) == pytest.approx(ggx_D(h[2], a), rel=1e-10)
        wo, wi = rng.normal(size=3), rng.normal(size=3)
        wo[2], wi[2] = abs(wo[2]), abs(wi[2])
        wo, wi = wo / np.linalg.norm(wo), wi / np.linalg.norm(wi)
        np.testing.assert_allclose(ggx_aniso_reflect_eval(*wo, *wi, a, a), ggx_reflect_eval(*wo, *wi, a),
                                   rtol=1e-10, atol=1e-300)


def test_isotropic_rows_are_unchanged():
    """No anisotropy: the row has MT_ASPECT = 0 and the tangent columns 0, whatever the tangent."""
    for glossy in (False, True):
        r = _row(glossy=glossy)
        assert r[0, L.MT_ASPECT] == 0.0 and not r[0, L.MT_TANG:L.MT_TANG + 3].any()


ANISO = [("principled_metal", dict(aniso=0.8, rough=0.4)),
         ("principled_layer", dict(aniso=0.6, rough=0.5, metallic=0.0)),
         ("glossy_pos", dict(aniso=0.7, rough=0.3, glossy=True)),
         ("glossy_neg", dict(aniso=-0.5, rough=0.45, glossy=True, tangent=(0.6, 0.8, 0.0)))]


@pytest.mark.parametrize("name,kw", ANISO, ids=[a[0] for a in ANISO])
@pytest.mark.parametrize("theta", [25.0, 70.0])
def test_sample_weight_and_pdf_match_eval(name, kw, theta):
    check_sample_matches_eval(_row(**kw), _dir(theta, 35.0), 4000, 13)


@pytest.mark.parametrize("name,kw", ANISO[::2], ids=[a[0] for a in ANISO[::2]])
def test_sampled_directions_follow_the_pdf(name, kw):
    check_directions_follow_pdf(_row(**kw), _dir(55.0, 30.0), 200_000, 9)


@pytest.mark.parametrize("aniso", [0.5, 1.0])
def test_white_furnace_no_energy_gain(aniso):
    check_no_energy_gain(_row(base=(1, 1, 1), rough=0.5, aniso=aniso, ms=0.0), (0.0, 45.0, 80.0, 89.0),
                         40_000, 5, aniso)


def test_the_long_axis_is_the_tangent():
    """In the local frame the tangent is x: Glossy a = 0.5 (α_x = r²/2, α_y = 2 r²) evaluated at
    (wo, wi) equals Glossy a = −0.5 (α_x = 2 r², α_y = r²/2) at (wo, wi) turned by 90° about n;
    and Principled Anisotropic 1 (α_x = r²/sqrt(0.1), the stretched axis) spreads a highlight along x."""
    a, b = _row(aniso=0.5, glossy=True, rough=0.5), _row(aniso=-0.5, glossy=True, rough=0.5)
    for th_o, ph_o, th_i, ph_i in ((40, 0, 40, 205), (20, 60, 70, 150), (0, 0, 35, 30)):
        f = _eval_many(a, _dir(th_o, ph_o), np.array([_dir(th_i, ph_i)]))[0]
        g = _eval_many(b, _dir(th_o, ph_o + 90), np.array([_dir(th_i, ph_i + 90)]))[0]
        np.testing.assert_allclose(f, g, rtol=1e-9)
    rx = _row(aniso=1.0)
    assert rx[0, L.MT_ASPECT] + 1.0 == pytest.approx(math.sqrt(0.1))
    fx = _eval_many(rx, _dir(0.0), np.array([_dir(35.0, 0.0)]))[0, 0]
    fy = _eval_many(rx, _dir(0.0), np.array([_dir(35.0, 90.0)]))[0, 0]
    assert fx > 3.0 * fy


def test_tangent_frame_follows_the_tangent():
    """The frame's x axis is the tangent's part orthogonal to n, the frame right-handed
    (Cycles' make_orthonormals_tangent); a tangent along n falls back to make_frame."""
    from engine.bsdf.frame import make_frame, tangent_frame
    rng = np.random.default_rng(7)
    for _ in range(100):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        u = rng.normal(size=3)
        t_b = np.array(tangent_frame(*n, *u)).reshape(2, 3)
        want = u - n * (n @ u)
        np.testing.assert_allclose(t_b[0], want / np.linalg.norm(want), atol=1e-12)
        np.testing.assert_allclose(np.cross(t_b[0], t_b[1]), n, atol=1e-12)
    n = np.array([0.0, 0.6, 0.8])
    assert tangent_frame(*n, *(2 * n)) == make_frame(*n)


# ------------------------------------------------------------------ nodes -> rows
def _plane(graph, attrs=None):
    v, t = quad([-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0])
    cam = Camera(width=4, height=4)
    return Scene(vertices=v, triangles=t, materials=Materials.make(1), camera=cam, lights=Lights.empty(), shaders=[graph],
                 attributes=attrs or {})


def _rows(graph, attrs=None, us=(0.2,), vs=(0.3,)):
    sc = _plane(graph, attrs)
    table = sc.shader_table()
    return eval_rows(table, sc, np.zeros(len(us), np.int32), us, vs), sc


def _glossy(aniso, rot=0.0, tangent=None, rough=0.5):
    nodes = {"g": node("BSDF_GLOSSY", Roughness=rough, Anisotropy=aniso, Rotation=rot)}
    if tangent is not None:
        nodes["t"] = node("COMBXYZ", X=tangent[0], Y=tangent[1], Z=tangent[2])
        nodes["tv"] = node("VECT_MATH", operation="ADD", Vector=link("t", "Vector"))
        nodes["g"]["inputs"]["Tangent"] = link("tv", "Vector")
    return {"nodes": nodes, "output": {"Surface": link("g", "BSDF")}}


def test_glossy_roughness_mapping_and_rotation():
    """Glossy Anisotropy a: α_x = r²(1 − a), α_y = r²/(1 − a) (k = 1/(1 − a)); a < 0 mirrors it;
    Rotation r turns the tangent about the normal by 2π r (Cycles' rotate_around_axis)."""
    for a in (0.4, -0.4):
        rows, _ = _rows(_glossy(a, tangent=(1.0, 0.0, 0.3)))
        k = 1.0 / (1.0 - a) if a > 0 else 1.0 + a
        assert rows[0, L.MT_ASPECT] + 1.0 == pytest.approx(k, rel=1e-6)      # float32 constants
        assert rows[0, L.MT_ALPHA] == pytest.approx(0.25)
        # the tangent is kept as given (the frame projects it onto the normal)
        np.testing.assert_allclose(rows[0, L.MT_TANG:L.MT_TANG + 3], np.array([1.0, 0.0, 0.3]) / math.hypot(1, .3),
                                   rtol=1e-6)
    rows, _ = _rows(_glossy(0.4, rot=0.125, tangent=(1.0, 0.0, 0.0)))
    np.testing.assert_allclose(rows[0, L.MT_TANG:L.MT_TANG + 3], [math.sqrt(.5), math.sqrt(.5), 0.0], atol=1e-6)
    rows, _ = _rows(_glossy(5e-5, tangent=(1.0, 0.0, 0.0)))      # |a| <= 1e-4: isotropic (Cycles)
    assert rows[0, L.MT_ASPECT] == 0.0


def test_default_tangent_is_radial_about_generated_z():
    """An unlinked Tangent is the Geometry node's: (−(g_y − ½), g_x − ½, 0) projected onto the
    normal; the Tangent node's radial X / Y / Z and its UV map read their attributes."""
    rng = np.random.default_rng(2)
    gen = rng.uniform(0.0, 1.0, (2, 3, 3)).astype(np.float32)     # per-corner Generated
    tang = rng.normal(size=(2, 3, 4)).astype(np.float32)
    tang[..., 3] = 1.0
    attrs = {"generated": gen, "tangent:": tang, "uv:": rng.uniform(size=(2, 3, 2)).astype(np.float32)}
    u, v = 0.2, 0.3
    g = gen[0, 0] * (1 - u - v) + gen[0, 1] * u + gen[0, 2] * v
    rows, sc = _rows(_glossy(0.5), attrs, (u,), (v,))
    n = sc.face_normals()[0].astype(np.float64)

    def project(t):
        c = np.cross(t, n)
        c /= np.linalg.norm(c)
        t = np.cross(n, c)
        return t / np.linalg.norm(t)
    want = project(np.array([-(g[1] - .5), g[0] - .5, 0.0]))
    np.testing.assert_allclose(rows[0, L.MT_TANG:L.MT_TANG + 3], want, atol=1e-6)
    radial = {"X": [0.0, -(g[2] - .5), g[1] - .5], "Y": [-(g[2] - .5), 0.0, g[0] - .5]}
    for axis, t in radial.items():
        gr = _glossy(0.5)
        gr["nodes"]["t"] = node("TANGENT", direction_type="RADIAL", axis=axis)
        gr["nodes"]["g"]["inputs"]["Tangent"] = link("t", "Tangent")
        rows, _ = _rows(gr, attrs, (u,), (v,))
        np.testing.assert_allclose(rows[0, L.MT_TANG:L.MT_TANG + 3], project(np.array(t)), atol=1e-6)
    gr = _glossy(0.5)
    gr["nodes"]["t"] = node("TANGENT", direction_type="UV_MAP", uv_map="")
    gr["nodes"]["g"]["inputs"]["Tangent"] = link("t", "Tangent")
    rows, _ = _rows(gr, attrs, (u,), (v,))
    t = tang[0, 0, :3] * (1 - u - v) + tang[0, 1, :3] * u + tang[0, 2, :3] * v
    np.testing.assert_allclose(rows[0, L.MT_TANG:L.MT_TANG + 3], project(t.astype(np.float64)), atol=1e-5)


def test_isotropic_closure_compiles_without_a_tangent():
    """A constant zero anisotropy leaves the tangent input constant: the material stays folded."""
    for g in (_glossy(0.0), {"nodes": {"p": node("BSDF_PRINCIPLED", Roughness=0.3)},
                             "output": {"Surface": link("p", "BSDF")}}):
        assert compile_graph(g).constant
    assert not compile_graph(_glossy(0.5)).constant
    p = compile_graph({"nodes": {"p": node("BSDF_PRINCIPLED", Anisotropic=0.5)},
                       "output": {"Surface": link("p", "BSDF")}})
    assert not p.constant and not any("Anisotropic" in w for w in p.warnings)


def test_classic_modes_say_they_shade_anisotropy_isotropically():
    from engine.render import RenderSettings, render
    sc = _plane(_glossy(0.5))
    sc.world = np.full(3, 1.0, np.float32)
    out = render(sc, RenderSettings(mode="LOCAL", samples=1))
    assert any(m.startswith("anisotropy: LOCAL") for m in out.stats["left_out"])
    assert np.isfinite(out.image).all()
    out = render(_plane(_glossy(0.0)), RenderSettings(mode="LOCAL", samples=1))
    assert not any(m.startswith("anisotropy") for m in out.stats["left_out"])
