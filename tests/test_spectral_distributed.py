"""Spectral WHITTED / DISTRIBUTED (options["spectral"], engine/integrators/raytree.py)
and a white beam dispersed by a prism onto a screen (spectral PATH).

* a spectral DISTRIBUTED (and WHITTED) render of non-dispersive scenes agrees
  with the RGB render within noise (block Z-test);
* DISTRIBUTED looking through a prism (V_d = 20) at a white slit: every column's
  colour against the 2D Snell's-law trace per wavelength, hue red → blue;
* a beam of white light from a narrow source through a slit and a prism lands
  on a Lambert screen as a spectrum: red deviated least, violet most, each
  channel's centroid where Snell's law with the Cauchy dispersion puts it
  (PATH: the ray trees' shadow rays stop at glass, so they have no caustics);
* invalid options raise ValueError naming the option.
"""
import math

import numpy as np
import pytest

from engine import spectral
from engine.demo import demo_scene, look_at
from engine.render import RenderSettings, render
from engine.scene import AREA_DISK, CAMERA_ORTHO, Camera, Lights, Materials
from engine.stattest import block_test

from test_distributed import lambert_plane
from test_spectral import (Parts, _band_hues, _fresnel_t, _ray_line, _refract2,
                           check_dispersed_slit, face_normals, prism_scene, prism_triangles)


# ---------------------------------------------------------------- no dispersion = RGB

def _glass_demo():
    """The README demo (red / green walls, white lights) with a clear glass sphere."""
    sc = demo_scene(24, 18)
    m = sc.materials
    m.transmittance[3] = (0.9, 0.9, 0.9)
    m.mirror[3] = (0.1, 0.1, 0.1)
    m.ior[3] = 1.45
    return sc


def _orange_disk():
    """A Lambert grey plane under an orange disk light (the light's colour upsampled)."""
    mat = np.eye(4)
    mat[:3, 3] = (0.0, 0.0, 1.0)
    lt = Lights.make(["AREA"], power=[20.0], matrix=[mat], shape=[AREA_DISK], size_x=[0.8],
                     color=[(1.0, 0.55, 0.2)])
    return lambert_plane(lt, kd=0.6, W=8, scale=0.25)


@pytest.mark.parametrize("mode", ["DISTRIBUTED", "WHITTED"])
@pytest.mark.parametrize("build", [_glass_demo, _orange_disk], ids=["glass_demo", "orange_disk"])
def test_spectral_matches_rgb_without_dispersion(mode, build):
    # light meets at most one coloured factor (the rest grey) on every tree path,
    # where the linear upsampling's round trip is exact: same mean image
    sc = build()
    kw = dict(mode=mode, samples=48, options=dict(shadow_samples=4, fresnel=True))
    rgb = render(sc, RenderSettings(**kw, seed=1))
    kw["options"] = dict(kw["options"], spectral=True)
    spc = render(sc, RenderSettings(**kw, seed=2))
    assert np.all(np.isfinite(spc.image))
    res = block_test(spc.image, spc.passes["Variance"], rgb.image, rgb.passes["Variance"], k=2)
    assert res.passed, str(res)
    m_rgb, m_spc = rgb.image[..., :3].mean(axis=(0, 1)), spc.image[..., :3].mean(axis=(0, 1))
    np.testing.assert_allclose(m_spc, m_rgb, rtol=0.03)
    assert spc.stats["raytree"]["spectral"] == {"wavelengths": 3, "dispersive_materials": 0}
    assert "spectral" not in rgb.stats["raytree"]


# ---------------------------------------------------------------- prism seen through

def raytree_prism(**kw):
    """test_spectral.prism_scene with the classic coefficients the ray trees read:
    transmittance 1 (Fresnel-weighted), no kd."""
    sc, opts, info = prism_scene(**kw)
    sc.materials.transmittance[0] = (1.0, 1.0, 1.0)
    sc.materials.kd[:] = 0.0
    return sc, dict(opts, fresnel=True), info


def test_distributed_prism_disperses_white_slit(keep_images):
    # the same band, column by column, as spectral PATH: Snell's law per wavelength
    sc, opts, info = raytree_prism()
    sc0, opts0, _ = raytree_prism(dispersion=False)
    st = dict(mode="DISTRIBUTED", max_depth=8, filter="GAUSSIAN", filter_width=0.01)
    out = render(sc, RenderSettings(samples=256, options=opts, **st))
    keep_images("prism_distributed", out.image)
    assert out.stats["raytree"]["spectral"] == {"wavelengths": 3, "dispersive_materials": 1}
    assert any("dispersion" in s for s in out.stats["left_out"])
    _, _, pred = check_dispersed_slit(sc, info, out, render(sc0, RenderSettings(
        samples=16, options=opts0, **st)))
    # WHITTED's ideal refraction gives the same band (the prism needs no distributed rays)
    wh = render(sc, RenderSettings(samples=64, options=opts, **dict(st, mode="WHITTED")))
    _, _, colw = _band_hues(wh.image)
    se = np.sqrt(wh.passes["Variance"].mean(axis=0) / wh.image.shape[0])
    assert np.all(np.abs(colw - pred) < 5 * se + 0.03 * pred.max())


# ---------------------------------------------------------------- beam onto a screen

def beam_scene(abbe=8.0, n_d=1.5, side=0.4, apex_deg=60.0, slit=0.1, alpha=0.045, d_src=3.0,
               d_screen=2.0, W=32, H=16, scale=1.0, dispersion=True, zs=0.5):
    """A white emissive strip (angular width ``alpha`` rad seen from the slit, long
    along z), a black wall with a slit of width ``slit`` m, a glass prism (apex
    ``apex_deg``, extruded along z) at minimum deviation for 550 nm, and a Lambert
    screen ``d_screen`` m beyond it across the 550 nm ray, seen by an orthographic
    camera; world black.  2D layout in the x-y plane.  Returns (scene, options, info)."""
    al = math.radians(apex_deg)
    n550 = float(spectral.cauchy_ior(550.0, n_d, abbe))
    P = [np.array(p) for p in [(-side / 2, 0.0), (side / 2, 0.0), (0.0, side / 2 / math.tan(al / 2))]]
    i_min = math.asin(n550 * math.sin(al / 2))
    ang = i_min - al / 2                                   # beam angle above the base
    d_in = np.array([math.cos(ang), math.sin(ang)])
    entry = (P[0] + P[2]) / 2
    n1, n2 = face_normals(P)

    def exit_ray(n):
        """(exit point, direction, Fresnel transmittance) of the central ray for index n."""
        d1 = _refract2(d_in, n1, n)
        t2, _ = _ray_line(entry, d1, P[1], P[2])
        d2 = _refract2(d1, n2, 1.0 / n)
        return entry + t2 * d1, d2, _fresnel_t(d_in, d1, n1, n) * _fresnel_t(d1, d2, n2, 1.0 / n)
    p_out, d_out, _ = exit_ray(n550)
    add = (parts := Parts()).add


    def strip(a, b, z0, z1, m):                 # a quad over the 2D segment a..b, z in [z0, z1]
        add([(a[0], a[1], z0), (b[0], b[1], z0), (b[0], b[1], z1), (a[0], a[1], z1)],
            [(0, 1, 2), (0, 2, 3)], m)
    # prism (material 0), extruded along z
    pv = np.array([(p[0], p[1], z) for z in (-1.0, 1.0) for p in P])
    add(pv, prism_triangles(pv), 0)
    # black wall across the beam with a slit (material 1), 0.15 m before the entry face
    perp = np.array([-d_in[1], d_in[0]])
    wc = entry - 0.15 * d_in
    strip(wc + perp * slit / 2, wc + perp * 5.0, -5, 5, 1)
    strip(wc - perp * 5.0, wc - perp * slit / 2, -5, 5, 1)
    strip(wc - perp * slit / 2, wc + perp * slit / 2, zs * 0.9, 5, 1)    # slit length: ±0.9 zs
    strip(wc - perp * slit / 2, wc + perp * slit / 2, -5, -zs * 0.9, 1)
    # white source strip (material 2) of angular width alpha, d_src before the wall
    sc_ = wc - d_src * d_in
    w = alpha * d_src
    strip(sc_ - perp * w / 2, sc_ + perp * w / 2, -zs * 2, zs * 2, 2)
    # Lambert screen (material 3) across the 550 nm exit ray, d_screen beyond the exit point
    scr = p_out + d_screen * d_out
    sp = np.array([-d_out[1], d_out[0]])
    strip(scr - sp * 1.0, scr + sp * 1.0, -1, 1, 3)
    m = Materials.make(4, base_color=[(1, 1, 1), (0, 0, 0), (0, 0, 0), (0.8, 0.8, 0.8)],
                       roughness=[0.0, 1.0, 1.0, 1.0], transmission=[1.0, 0, 0, 0],
                       ior=[n_d, 1.5, 1.5, 1.5], specular=[0.5, 0.0, 0.0, 0.0],
                       emission=[(0, 0, 0), (0, 0, 0), (200, 200, 200), (0, 0, 0)])
    eye = scr - 1.0 * d_out
    cam = Camera(width=W, height=H, kind=CAMERA_ORTHO, ortho_scale=scale, clip_start=0.0,
                 clip_end=10.0, matrix=look_at((eye[0], eye[1], 0.0), (scr[0], scr[1], 0.0), (0, 0, 1)))
    sc = parts.scene(materials=m, camera=cam)
    opts = dict(spectral=True)
    if dispersion:
        opts["dispersion"] = {0: abbe}
    return sc, opts, dict(exit_ray=exit_ray, scr=scr, d_ref=d_out)


def _beam_prediction(sc, info, lam, n_d=1.5, abbe=8.0):
    """Pixel column (float) where the beam's central ray of wavelength lam (nm) meets
    the screen (2D Snell at both faces), and its Fresnel transmittance."""
    cam = sc.camera
    W = cam.width
    right = np.asarray(cam.matrix)[:2, 0]
    right = right / np.linalg.norm(right)
    scr, d_ref = info["scr"], info["d_ref"]
    cols, T = [], []
    for n in spectral.cauchy_ior(lam, n_d, abbe):
        p_out, d_out, t = info["exit_ray"](float(n))
        s = float((scr - p_out) @ d_ref) / float(d_out @ d_ref)
        X = p_out + s * d_out
        cols.append(W / 2 - 0.5 + float((X - scr) @ right) / (cam.ortho_scale / W))
        T.append(t)
    return np.array(cols), np.array(T)


def test_white_beam_through_prism_paints_a_spectrum_on_a_screen(keep_images):
    sc, opts, info = beam_scene()
    st = dict(mode="PATH", max_depth=8, samples=2048)
    out = render(sc, RenderSettings(options=opts, **st))
    keep_images("beam_spectrum", out.image)
    img = out.image[..., :3]
    assert np.all(np.isfinite(img))
    col = img.mean(axis=0)                              # (W, 3): rows differ only in z
    x = np.arange(col.shape[0], dtype=np.float64)
    c = (col * x[:, None]).sum(axis=0) / col.sum(axis=0)
    # red deviated least, violet most: the channel centroids are ordered along the
    # deviation (the columns grow with the deviation: Snell's prediction below)
    lam = np.arange(380.0, 720.0, 1.0) + 0.5
    pc, T = _beam_prediction(sc, info, lam)
    assert np.all(np.diff(pc) < 0)                      # longer λ, smaller column: less deviated
    # each channel's centroid where Snell's law with the Cauchy dispersion puts it:
    # Σ rgb̄_c(λ) T(λ) column(λ) / Σ rgb̄_c(λ) T(λ) (the beam's own width blurs
    # symmetrically; rays leaving the plane refract a little more: ~0.4 column here)
    rb = np.stack([np.interp(lam, spectral.WAVELENGTHS, spectral.RGB_BAR[:, i]) for i in range(3)], 1)
    w = rb * T[:, None]
    pred = (w * pc[:, None]).sum(axis=0) / w.sum(axis=0)
    assert np.all(np.abs(c - pred) < 2.0), (c, pred)
    assert c[2] - c[0] > 0.6 * (pred[2] - pred[0]) > 2.0, (c, pred)
    # the spread band against the white, narrow one without dispersion
    sc0, opts0, _ = beam_scene(dispersion=False)
    out0 = render(sc0, RenderSettings(options=opts0, **dict(st, samples=256)))
    col0 = out0.image[..., :3].mean(axis=0)
    c0 = (col0 * x[:, None]).sum(axis=0) / col0.sum(axis=0)
    assert np.ptp(c0) < 0.5, c0                         # no colour separation
    wid = lambda p: np.sum(p.sum(axis=1) > 0.05 * p.sum(axis=1).max())   # noqa: E731
    assert wid(col) - wid(col0) > 0.3 * np.ptp(pc), (wid(col), wid(col0), np.ptp(pc))


# ---------------------------------------------------------------- options

@pytest.mark.parametrize("mode", ["DISTRIBUTED", "WHITTED", "PATH"])
@pytest.mark.parametrize("opts, word", [
    (dict(dispersion=40.0), "dispersion"),                       # dispersion without spectral
    (dict(spectral=True, dispersion=0.0), "dispersion"),
    (dict(spectral=True, dispersion=-20.0), "dispersion"),
    (dict(spectral=True, dispersion={0: 0}), "dispersion"),
    (dict(spectral=True, dispersion=float("nan")), "dispersion"),
    (dict(spectral=True, dispersion="flint"), "dispersion"),
    (dict(spectral="yes"), "spectral"),
])
def test_bad_spectral_options_raise(mode, opts, word):
    sc, _, _ = raytree_prism(width=4, height=2)
    with pytest.raises(ValueError, match=word):
        render(sc, RenderSettings(mode=mode, samples=1, options=opts))
