"""Spectral PATH (options["spectral"]): engine.spectral's pieces and renders.

* Cauchy dispersion from (n_d, V_d) and the deviation of a prism per
  wavelength against Snell's law written out here;
* RGB → spectrum → RGB round trip, white → 1, constant spectrum → D65 white;
* spectral PATH of a non-dispersive grey box = RGB PATH within noise;
* a prism (V_d = 20) seen against a narrow white slit: the slit's image is
  spread into a band whose hue turns monotonically from red (least deviated)
  to blue.
"""
import math

import numpy as np
import pytest

from engine import color, spectral
from engine.demo import box, look_at, quad
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene
from engine.stattest import block_test


# ---------------------------------------------------------------- Cauchy / prism

def _snell_deviation(n, apex, theta_i):
    """Deviation angle of a ray through a prism of apex angle ``apex`` (rad),
    incidence theta_i on the first face (2D Snell at both faces)."""
    r1 = math.asin(math.sin(theta_i) / n)
    r2 = apex - r1
    theta_o = math.asin(n * math.sin(r2))
    return theta_i + theta_o - apex


@pytest.mark.parametrize("n_d, abbe", [(1.5168, 64.17), (1.62, 36.4), (1.5, 20.0)])
def test_cauchy_reproduces_nd_and_abbe(n_d, abbe):
    A, B = spectral.cauchy_coefficients(n_d, abbe)
    n = lambda lam: A + B / lam ** 2                                  # noqa: E731
    assert abs(n(587.56) - n_d) < 1e-12
    assert abs((n(587.56) - 1) / (n(486.13) - n(656.27)) - abbe) < 1e-9
    np.testing.assert_allclose(spectral.cauchy_ior([486.13, 587.56], n_d, abbe), [n(486.13), n_d])
    assert abs(spectral.abbe_number(n) - abbe) < 1e-9
    # normal dispersion: n decreases with λ
    lam = np.linspace(380, 720, 50)
    assert np.all(np.diff(spectral.cauchy_ior(lam, n_d, abbe)) < 0)


def test_prism_deviation_per_wavelength():
    apex, theta = math.radians(60.0), math.radians(50.0)
    lam = np.array([450.0, 500.0, 550.0, 600.0, 650.0])
    n = spectral.cauchy_ior(lam, 1.5, 20.0)
    dev = np.array([_snell_deviation(k, apex, theta) for k in n])
    assert np.all(np.diff(dev) < 0)                     # longer λ deviates less
    # against the kernel's refraction (bsdf.dielectric.dielectric_sample) at both faces
    from engine.bsdf.dielectric import dielectric_sample
    for k, d in zip(n, dev):
        # first face: local frame with n = +z, wo = towards the viewer
        wo = (math.sin(theta), 0.0, math.cos(theta))
        wi = dielectric_sample(*wo, k, 0.999999)[:3]      # u > R: refraction
        r1 = math.atan2(-wi[0], -wi[2])
        assert abs(math.sin(theta) - k * math.sin(r1)) < 1e-12
        r2 = apex - r1
        wo2 = (math.sin(r2), 0.0, math.cos(r2))           # inside, towards the second face
        wi2 = dielectric_sample(*wo2, 1.0 / k, 0.999999)[:3]
        theta_o = math.atan2(-wi2[0], -wi2[2])
        assert abs((theta + theta_o - apex) - d) < 1e-12


# ---------------------------------------------------------------- colour

def test_white_upsamples_to_one_and_constant_spectrum_is_d65():
    for lam in (spectral.WAVELENGTHS, np.array([380.0, 451.3, 587.56, 719.9])):
        np.testing.assert_allclose(spectral.rgb_to_spectrum([1.0, 1.0, 1.0], lam), 1.0, atol=1e-12)
        np.testing.assert_allclose(spectral.rgb_to_spectrum([0.3, 0.3, 0.3], lam), 0.3, atol=1e-12)
    xyz = spectral.spectrum_to_xyz(np.ones(spectral.WAVELENGTHS.size))
    d65 = color.linear_rgb_to_xyz(np.ones(3))
    np.testing.assert_allclose(xyz, d65, atol=1e-12)
    xy = xyz[:2] / xyz.sum()
    np.testing.assert_allclose(xy, color.D65_WHITE_XY, atol=1e-6)
    np.testing.assert_allclose(spectral.spectrum_to_rgb(np.full(341, 2.5)), 2.5, atol=1e-12)
    # the integration range: XYZ integral of the 5 nm table vs colour-science's E (oracle)
    colour = pytest.importorskip("colour")
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    wl = np.arange(380, 721)
    ref = np.trapz(cmfs[wl], wl, axis=0)
    ref /= ref[1]
    np.testing.assert_allclose(spectral.WHITE_E_XYZ, ref, rtol=2e-3)


def test_upsampling_round_trip_and_range():
    rng = np.random.default_rng(1)
    rgb = rng.uniform(0, 1, (500, 3))
    s = spectral.rgb_to_spectrum(rgb)
    back = spectral.spectrum_to_rgb(s)
    # exact by construction (B = b A⁻¹); only float rounding of the 341-point sum
    np.testing.assert_allclose(back, rgb, atol=1e-10)
    # smooth, nearly bounded reflectances: in [-0.003, 1] for rgb in [0, 1]³
    assert s.min() > -0.003 and s.max() <= 1.0 + 1e-12
    assert np.abs(np.diff(spectral.BASIS, axis=0)).max() < 0.05     # no jumps on the 1 nm grid
    # the kernel helpers agree with numpy
    for lam in (380.0, 401.7, 555.55, 720.0):
        for c in rgb[:3]:
            assert abs(spectral.upsample(spectral.BASIS, lam, *c)
                       - spectral.rgb_to_spectrum(c, [lam])[0]) < 1e-12
    # hero set: rotation by Δ/4 inside [380, 720)
    lam = spectral.hero_wavelengths(rng.uniform(0, 1, 1000))
    assert lam.min() >= 380 and lam.max() < 720
    d = np.sort(lam, axis=1)
    np.testing.assert_allclose(np.diff(d, axis=1), 85.0, atol=1e-9)
    assert abs(spectral.wavelength(0.9, 2) - spectral.hero_wavelengths(0.9)[2]) < 1e-9
    # Monte Carlo: E[Δ · S(λ) rgb̄(λ)] for uniform λ is RGB(S), up to the product of two
    # 1 nm linear interpolants (quadratic between nodes) against the trapezoid sum: < 1e-4
    u = (np.arange(200000) + 0.5) / 200000
    lamu = 380 + 340 * u
    c = np.array([0.2, 0.7, 0.4])
    est = 340 * np.mean(spectral.rgb_to_spectrum(c, lamu)[:, None]
                        * np.stack([np.interp(lamu, spectral.WAVELENGTHS, spectral.RGB_BAR[:, i])
                                    for i in range(3)], axis=1), axis=0)
    np.testing.assert_allclose(est, c, atol=1e-4)


# ---------------------------------------------------------------- renders

def _grey_box(n=16):
    v, t = box([-1, -1, -1], [1, 1, 1])
    lv, lt = quad([-0.3, -0.3, 0.99], [0.3, -0.3, 0.99], [0.3, 0.3, 0.99], [-0.3, 0.3, 0.99])
    mats = Materials.make(2, base_color=[(0.6, 0.6, 0.6), (0, 0, 0)], specular=[0.0, 0.0],
                          emission=[(0, 0, 0), (8.0, 5.0, 2.5)])
    cam = Camera(width=n, height=n, matrix=look_at([0, -0.9, -0.2], [0.2, 1, 0.3], (0, 0, 1)),
                 lens_mm=18.0)
    return Scene(vertices=np.concatenate([v, lv]), triangles=np.concatenate([t, lt + len(v)]),
                 materials=mats, lights=Lights.empty(), camera=cam,
                 material=np.concatenate([np.zeros(len(t), np.int32), np.ones(len(lt), np.int32)]))


def test_spectral_matches_rgb_without_dispersion():
    sc = _grey_box()
    kw = dict(mode="PATH", samples=128, max_depth=6)
    rgb = render(sc, RenderSettings(**kw, seed=1))
    spc = render(sc, RenderSettings(**kw, seed=2, options=dict(spectral=True)))
    assert np.all(np.isfinite(spc.image))
    res = block_test(spc.image, spc.passes["Variance"], rgb.image, rgb.passes["Variance"], k=4)
    assert res.passed, str(res)
    m_rgb, m_spc = rgb.image[..., :3].mean(axis=(0, 1)), spc.image[..., :3].mean(axis=(0, 1))
    np.testing.assert_allclose(m_spc, m_rgb, rtol=0.03)
    # the light (8, 5, 2.5) keeps its colour: the spectral colour ratios match RGB
    np.testing.assert_allclose(m_spc / m_spc[1], m_rgb / m_rgb[1], rtol=0.03)


def test_spectral_counts_transparency_as_rgb_does():
    """Five Transparent BSDF sheets (colour 0.8) between the camera and a uniform world, max_depth
    1: the pass-throughs are not bounces (Cycles' transparent_max_bounces) in the spectral kernel as
    in the RGB one, so both see the world through all five (0.8^5 = 0.328); with three allowed
    transparent bounces both stop at the fourth sheet (black)."""
    from engine.shader import link, node
    vs, ts = [], []
    for k in range(5):
        v, t = quad([-2, -2, -k * 0.2], [2, -2, -k * 0.2], [2, 2, -k * 0.2], [-2, 2, -k * 0.2])
        ts.append(t + 4 * k)
        vs.append(v)
    sheet = {"nodes": {"t": node("BSDF_TRANSPARENT", Color=[0.8, 0.8, 0.8, 1.0])},
             "output": {"Surface": link("t", "BSDF")}}
    cam = Camera(width=8, height=8, kind=1, ortho_scale=2.0, matrix=look_at([0, 0, 3], [0, 0, 0], (0, 1, 0)))
    sc = Scene(vertices=np.concatenate(vs), triangles=np.concatenate(ts), materials=Materials.make(1),
               lights=Lights.empty(), camera=cam, shaders=[sheet], world=np.full(3, 1.0, np.float32))
    for tb, want in ((8, 0.8 ** 5), (3, 0.0)):
        kw = dict(mode="PATH", samples=8, max_depth=1, options=dict(transparent_bounces=tb))
        rgb = render(sc, RenderSettings(**kw))
        spc = render(sc, RenderSettings(**{**kw, "options": dict(transparent_bounces=tb, spectral=True)}))
        np.testing.assert_allclose(rgb.image[..., :3], want, atol=1e-6)
        # a grey sheet and a white world upsample flat: only the hero wavelengths' colour-matching
        # noise (4 per sample) is left in each pixel, the image mean is within a few %
        assert np.isfinite(spc.image).all()
        np.testing.assert_allclose(spc.image[..., :3].mean(axis=(0, 1)), want, rtol=0.05, atol=1e-6)


class Parts:
    """Triangles gathered part by part, one material index per part."""

    def __init__(self):
        self.verts, self.tris, self.mats = [], [], []

    def add(self, vs, ts, m):
        off = sum(len(x) for x in self.verts)
        self.verts.append(np.asarray(vs, np.float64))
        self.tris.append(np.asarray(ts, np.int32) + off)
        self.mats.append(np.full(len(ts), m, np.int32))

    def scene(self, **kw):
        return Scene(vertices=np.concatenate(self.verts), triangles=np.concatenate(self.tris),
                     material=np.concatenate(self.mats), lights=Lights.empty(), **kw)


def prism_triangles(pv):
    """(8, 3) triangles of a triangular prism with vertices pv (6, 3): 0..2 one
    end, 3..5 the other; wound so that every face's normal points outwards
    (front faces mean "entering")."""
    pt = [(0, 2, 1), (3, 4, 5)]
    for i in range(3):
        j = (i + 1) % 3
        pt += [(i, j, j + 3), (i, j + 3, i + 3)]
    pt = np.asarray(pt)
    cen = pv.mean(axis=0)
    for k, (i, j, l) in enumerate(pt):
        if np.dot(np.cross(pv[j] - pv[i], pv[l] - pv[i]), pv[i] - cen) < 0:
            pt[k] = (i, l, j)
    return pt


def face_normals(P):
    """Outward unit normals of the faces P0–P2 and P1–P2 of the 2D triangle P."""
    cen = sum(P) / 3

    def outward(p, q):
        e = q - p
        nn = np.array([e[1], -e[0]]) / np.linalg.norm(e)
        return nn if nn @ (p - cen) > 0 else -nn
    return outward(P[0], P[2]), outward(P[1], P[2])


def prism_scene(abbe=20.0, n_d=1.5, width=64, height=8, slit=0.04, apex_deg=60.0, dispersion=True):
    """A glass prism (apex ``apex_deg``, extruded along z) between the camera and
    a narrow white emissive slit, at minimum deviation for 550 nm; world black.

    2D layout in the x-y plane (prism frame: u along the base, v towards the
    apex; world y = u, x = v).  Returns (scene, options, info)."""
    a = 1.0
    al = math.radians(apex_deg)
    n550 = float(spectral.cauchy_ior(550.0, n_d, abbe))
    i_min = math.asin(n550 * math.sin(al / 2))                 # incidence at minimum deviation
    tilt = i_min - al / 2                                        # ray angle to the base
    h = a / math.tan(al / 2)
    P = [(-a, 0.0), (a, 0.0), (0.0, h)]                          # (u, v)
    w3 = lambda u, v, z: (v, u, z)                               # noqa: E731  (u, v) -> world
    zl, zh = -2.0, 2.0
    add = (parts := Parts()).add
    pv = np.asarray([w3(u, v, z) for z in (zl, zh) for (u, v) in P])   # 0..2 bottom, 3..5 top
    add(pv, prism_triangles(pv), 0)
    # camera: towards the middle of the entry face (from P0 to P2), 5 m back
    mid_in = np.array([(P[0][0] + P[2][0]) / 2, (P[0][1] + P[2][1]) / 2])
    d_in = np.array([math.cos(tilt), math.sin(tilt)])
    eye = mid_in - 5.0 * d_in
    mid_out = np.array([(P[1][0] + P[2][0]) / 2, (P[1][1] + P[2][1]) / 2])
    d_out = np.array([math.cos(tilt), -math.sin(tilt)])
    c = mid_out + 6.0 * d_out
    side = np.array([-d_out[1], d_out[0]]) * slit / 2
    q = [c - side, c + side]
    sv = [w3(q[0][0], q[0][1], -3.0), w3(q[1][0], q[1][1], -3.0),
          w3(q[1][0], q[1][1], 3.0), w3(q[0][0], q[0][1], 3.0)]
    add(sv, [(0, 1, 2), (0, 2, 3)], 1)
    cam = Camera(width=width, height=height, lens_mm=250.0,
                 matrix=look_at(w3(eye[0], eye[1], 0.0), w3(mid_in[0], mid_in[1], 0.0), (0, 0, 1)))
    m = Materials.make(2, base_color=[(1, 1, 1), (0, 0, 0)], roughness=[0.0, 0.5],
                       transmission=[1.0, 0.0], ior=[n_d, 1.5], specular=[0.5, 0.0],
                       emission=[(0, 0, 0), (20.0, 20.0, 20.0)])
    sc = parts.scene(materials=m, camera=cam)
    opts = dict(spectral=True)
    if dispersion:
        opts["dispersion"] = {0: abbe}
    return sc, opts, dict(eye=eye, d_in=d_in, d_out=d_out, slit_centre=c)


def _band_hues(img, rel=0.1):
    """(columns, hues) of the bright columns of a row-averaged image."""
    col = img[..., :3].mean(axis=0)
    v = col.max(axis=1)
    on = np.nonzero(v > rel * v.max())[0]
    hsv = color.rgb_to_hsv(np.clip(col[on], 0, None))
    return on, hsv[:, 0], col


def _refract2(d, n_out, eta):
    """2D vector Snell: unit d through a surface of outward normal n_out, η = n_behind/n_front
    (entering when d·n_out < 0).  None on total internal reflection."""
    c = -float(d @ n_out)
    nrm = n_out if c > 0 else -n_out
    c = abs(c)
    k = 1.0 - (1.0 - c * c) / (eta * eta)
    if k < 0:
        return None
    return d / eta + (c / eta - math.sqrt(k)) * nrm


def _fresnel_t(d, d_t, n_out, eta):
    """Unpolarised Fresnel transmittance (Hecht) for d refracted to d_t, η = n_t / n_i."""
    ci, ct = abs(float(d @ n_out)), abs(float(d_t @ n_out))
    rs = (ci - eta * ct) / (ci + eta * ct)
    rp = (eta * ci - ct) / (eta * ci + ct)
    return 1.0 - 0.5 * (rs * rs + rp * rp)


def _ray_line(o, d, a, b):
    """Ray parameter t and segment parameter s of o + t d meeting the line a..b."""
    M = np.array([d, a - b]).T
    t, s = np.linalg.solve(M, a - o)
    return t, s


def _prism_prediction(sc, info, lam, n_d=1.5, abbe=20.0, slit=0.04, apex_deg=60.0):
    """(W, 3) RGB per pixel column of the prism scene traced in 2D with Snell's law at
    both faces (pixel centres, middle row), ∫ 20 · T_Fresnel · [ray(λ) meets the slit] rgb̄(λ) dλ
    (the η² radiance factors cancel in and out; paths with internal reflections are left out)."""
    cam = sc.camera
    W = cam.width
    m = cam.matrix
    f, r = -m[:3, 2], m[:3, 0]
    a = 1.0
    al = math.radians(apex_deg)
    h = a / math.tan(al / 2)
    P = [np.array(p) for p in [(-a, 0.0), (a, 0.0), (0.0, h)]]
    n1, n2 = face_normals(P)
    do = info["d_out"]
    sl0 = info["slit_centre"] - np.array([-do[1], do[0]]) * 1.0
    sl1 = info["slit_centre"] + np.array([-do[1], do[0]]) * 1.0
    rgbbar = np.stack([np.interp(lam, spectral.WAVELENGTHS, spectral.RGB_BAR[:, i]) for i in range(3)], 1)
    dl = lam[1] - lam[0]
    nl = spectral.cauchy_ior(lam, n_d, abbe)
    out = np.zeros((W, 3))
    for x in range(W):
        sx = (x + 0.5 - W / 2) * (36.0 / W) / 250.0
        dw = f + r * sx
        d = np.array([dw[1], dw[0]]) / np.linalg.norm(dw[:2])     # world (x, y) -> (u, v)
        o = info["eye"]
        t1, _ = _ray_line(o, d, P[0], P[2])
        p1 = o + t1 * d
        for k, n in enumerate(nl):
            d1 = _refract2(d, n1, n)
            t2, s2 = _ray_line(p1, d1, P[1], P[2])
            if not 0 <= s2 <= 1:
                continue
            d2 = _refract2(d1, n2, 1.0 / n)
            if d2 is None:
                continue
            t3, s3 = _ray_line(p1 + t2 * d1, d2, sl0, sl1)
            off = (s3 - 0.5) * 2.0                                   # metres from the slit centre
            if t3 > 0 and abs(off) <= slit / 2:
                T = _fresnel_t(d, d1, n1, n) * _fresnel_t(d1, d2, n2, 1.0 / n)
                out[x] += 20.0 * T * rgbbar[k] * dl
    return out


def check_dispersed_slit(sc, info, out, out0):
    """The prism scene's band (``out``, with dispersion) against Snell's law, and
    the same slit without dispersion (``out0``) white and narrow; returns the band."""
    assert np.all(np.isfinite(out.image))
    cols, hue, col = _band_hues(out.image)
    assert len(cols) >= 8, cols
    assert np.all(np.diff(cols) == 1), cols                       # one contiguous band
    # hue turns monotonically from red (~0°) through green to blue (~240°)
    h = np.degrees(np.unwrap(np.radians(hue)))
    assert np.all(np.diff(h) > -10.0), h
    assert h[-1] - h[0] > 180, h
    # red is the less deviated end: the camera's pixel rays turn away from the
    # slit direction (d_out) with increasing column, so red comes first
    m = sc.camera.matrix
    W = sc.camera.width
    sx = (np.arange(W) + 0.5 - W / 2) * (36.0 / W) / 250.0
    dw = -m[:3, 2][None] + m[:3, 0][None] * sx[:, None]
    dw /= np.linalg.norm(dw, axis=1, keepdims=True)
    dev = np.degrees(np.arccos(dw @ np.array([info["d_out"][1], info["d_out"][0], 0.0])))
    assert np.all(np.diff(dev) > 0)
    assert hue[0] < 30 or hue[0] > 330, hue
    # every column against the 2D Snell's-law trace (pixel centres): the rendered
    # colours match the prediction within noise + the 2D-vs-3D and 1 nm table error
    lam = np.arange(380.0, 720.0, 0.25) + 0.125
    pred = _prism_prediction(sc, info, lam)
    se = np.sqrt(out.passes["Variance"].mean(axis=0) / out.image.shape[0])
    assert np.all(np.abs(col - pred) < 5 * se + 0.02 * pred.max()), np.c_[col, pred]
    z = (col - pred)[cols] / np.sqrt(se[cols] ** 2 + (0.01 * pred.max()) ** 2)
    assert np.mean(z * z) < 3.0, z
    # without dispersion the same slit is white and narrow
    cols0, _, col0 = _band_hues(out0.image)
    assert len(cols0) <= 3, (cols0, cols)
    s0 = col0[cols0].sum(axis=0)
    assert np.all(np.abs(s0 / s0.mean() - 1) < 0.05), s0
    return cols, col, pred


def test_prism_disperses_white_slit(keep_images):
    sc, opts, info = prism_scene()
    st = dict(mode="PATH", max_depth=8, filter="GAUSSIAN", filter_width=0.01)
    out = render(sc, RenderSettings(samples=256, options=opts, **st))
    keep_images("prism", out.image)
    sc0, opts0, _ = prism_scene(dispersion=False)
    check_dispersed_slit(sc, info, out, render(sc0, RenderSettings(samples=64, options=opts0, **st)))


def test_dispersion_option_forms():
    m = Materials.make(3, transmission=[1.0, 0.0, 0.5], ior=[1.5, 1.4, 1.7], specular=[0.5, 0.5, 1.0])
    t = spectral.dispersion_table(m, 30.0)                    # scalar: every transmissive material
    assert t[0, 1] > 0 and t[1, 1] == 0 and t[2, 1] > 0
    np.testing.assert_allclose(t[:, 2], [1.0, 1.0, 2.0])
    eta, f0 = spectral.eta_at(t[0, 0], t[0, 1], t[0, 2], 587.56)   # specular 0.5: η = n_d
    assert abs(eta - 1.5) < 1e-9 and abs(f0 - 0.04) < 1e-12
    t = spectral.dispersion_table(m, {1: 50})
    assert t[0, 1] == 0 and t[1, 1] > 0 and t[2, 1] == 0
    assert np.all(spectral.dispersion_table(m, None) == 0)
    with pytest.raises(ValueError):
        spectral.dispersion_table(m, {5: 20})
    with pytest.raises(ValueError):
        spectral.dispersion_table(m, -3.0)
