"""BSDF sampling agrees with its pdf (chi-square), sample weights with eval,
and the normalised lobes conserve energy.

Directions are binned by (hemisphere, log10(1 − |cos θ'|), φ') about an axis
(the normal, or the mirror direction for glossy lobes) so that narrow lobes
(roughness 0.05, Phong n = 1e4) still spread over many bins; expected counts
integrate the pdf over each bin (dω = ln10 · 10^t dt dφ).  Samples that
produce no direction fall in a "null" bin whose expectation is 1 − ∫pdf.
"""
import math

import numba as nb
import numpy as np
import pytest
from scipy import stats

from engine.bsdf import (LOBE_DELTA, bsdf_eval, bsdf_sample, make_frame, pack_materials)
from engine.bsdf.frame import fresnel_dielectric
from engine.scene import Materials

N_SAMPLES = 200_000
T_LO, T_BINS, PHI_BINS = -8.0, 24, 16
T_HI = math.log10(1.0)    # 1 − |c| ≤ 1 on each hemisphere


@nb.njit(cache=True)
def _draw(mt, m, front, wo, n, seed):
    np.random.seed(seed)
    out = np.zeros((n, 8))
    for k in range(n):
        x, y, z, wr, wg, wb, pdf, flags = bsdf_sample(mt, m, front, wo[0], wo[1], wo[2],
                                                      np.random.random(), np.random.random(),
                                                      np.random.random())
        out[k, 0], out[k, 1], out[k, 2] = x, y, z
        out[k, 3], out[k, 4], out[k, 5], out[k, 6], out[k, 7] = wr, wg, wb, pdf, flags
    return out


@nb.njit(cache=True)
def _pdf_many(mt, m, front, wo, dirs):
    out = np.zeros((dirs.shape[0], 4))
    for k in range(dirs.shape[0]):
        fr, fg, fb, p = bsdf_eval(mt, m, front, wo[0], wo[1], wo[2], dirs[k, 0], dirs[k, 1], dirs[k, 2])
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = fr, fg, fb, p
    return out


def _axis_frame(axis):
    a = np.asarray(axis, np.float64)
    a /= np.linalg.norm(a)
    tx, ty, tz, bx, by, bz = make_frame(*a)
    return np.array([tx, ty, tz]), np.array([bx, by, bz]), a


def _bin_index(dirs, axis):
    t_, b_, a = _axis_frame(axis)
    c = np.clip(dirs @ a, -1, 1)
    hemi = (c < 0).astype(int)
    t = np.log10(np.maximum(1 - np.abs(c), 1e-300))
    ti = np.clip(np.floor((t - T_LO) / (T_HI - T_LO) * T_BINS).astype(int) + 1, 0, T_BINS)  # 0: below T_LO
    phi = np.arctan2(dirs @ b_, dirs @ t_) % (2 * np.pi)
    pi_ = np.minimum((phi / (2 * np.pi) * PHI_BINS).astype(int), PHI_BINS - 1)
    return (hemi * (T_BINS + 1) + ti) * PHI_BINS + pi_


def _expected(mt, m, front, wo, axis, sub=12, sub_phi=48):
    """∫ pdf over every bin by the midpoint rule in (t, φ) (and in 1−|c| for bin 0)."""
    t_, b_, a = _axis_frame(axis)
    nb_ = 2 * (T_BINS + 1) * PHI_BINS
    exp = np.zeros(nb_)
    dphi = 2 * np.pi / PHI_BINS / sub_phi
    phis = (np.arange(PHI_BINS * sub_phi) + 0.5) * dphi
    dt = (T_HI - T_LO) / T_BINS / sub
    ts = T_LO + (np.arange(T_BINS * sub) + 0.5) * dt
    for hemi, sgn in ((0, 1.0), (1, -1.0)):
        # log part: 1 - |c| = 10^t
        omc = 10.0 ** ts
        c = sgn * (1 - omc)
        T, P = np.meshgrid(c, phis, indexing="ij")
        s = np.sqrt(np.maximum(0, 1 - T ** 2))
        d = (s * np.cos(P))[..., None] * t_ + (s * np.sin(P))[..., None] * b_ + T[..., None] * a
        p = _pdf_many(mt, m, front, wo, np.ascontiguousarray(d.reshape(-1, 3)))[:, 3].reshape(T.shape)
        w = p * (np.log(10) * omc)[:, None] * dt * dphi
        w = w.reshape(T_BINS, sub, PHI_BINS, sub_phi).sum(axis=(1, 3))
        base = hemi * (T_BINS + 1)
        exp.reshape(2, T_BINS + 1, PHI_BINS)[hemi, 1:, :] += w
        # the polar cap 1-|c| < 10^T_LO: midpoint rule in (1-|c|, phi)
        omc = (np.arange(4) + 0.5) / 4 * 10 ** T_LO
        T, P = np.meshgrid(sgn * (1 - omc), phis, indexing="ij")
        s = np.sqrt(np.maximum(0, 1 - T ** 2))
        d = (s * np.cos(P))[..., None] * t_ + (s * np.sin(P))[..., None] * b_ + T[..., None] * a
        p = _pdf_many(mt, m, front, wo, np.ascontiguousarray(d.reshape(-1, 3)))[:, 3].reshape(T.shape)
        cap = (p * (10 ** T_LO / 4) * dphi).reshape(4, PHI_BINS, sub_phi).sum(axis=(0, 2))
        exp.reshape(2, T_BINS + 1, PHI_BINS)[hemi, 0, :] += cap
    return exp


def _expected_mc(mt, m, front, wo, axis, n=6_000_000):
    """Bin integrals of the pdf by uniform-sphere Monte Carlo: for broad lobes
    with the integrable Jacobian singularity of rough refraction at grazing
    incidence, where the midpoint rule misses mass."""
    rng = np.random.default_rng(12345)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    p = _pdf_many(mt, m, front, wo, d)[:, 3]
    nb_ = 2 * (T_BINS + 1) * PHI_BINS
    return np.bincount(_bin_index(d, axis), weights=p, minlength=nb_) * 4 * np.pi / n


def chi2_test(mt, m, front, wo, axis, seed=1, mc=False):
    wo = np.asarray(wo, np.float64)
    wo /= np.linalg.norm(wo)
    s = _draw(mt, m, front, wo, N_SAMPLES, seed)
    ok = (s[:, 6] > 0) & ((s[:, 7].astype(int) & LOBE_DELTA) == 0)
    obs = np.bincount(_bin_index(s[ok, :3], axis), minlength=2 * (T_BINS + 1) * PHI_BINS).astype(float)
    exp = (_expected_mc if mc else _expected)(mt, m, front, wo, axis) * N_SAMPLES
    total = exp.sum()
    assert total <= N_SAMPLES * 1.01, total / N_SAMPLES      # pdf integrates to <= 1
    obs = np.append(obs, N_SAMPLES - ok.sum())
    exp = np.append(exp, max(N_SAMPLES - total, 0.0))
    # pool bins with small expectations (Cochran's rule) into one
    small = exp < 5
    o = np.append(obs[~small], obs[small].sum())
    e = np.append(exp[~small], exp[small].sum())
    if e[-1] < 5:
        o[-2] += o[-1]
        e[-2] += e[-1]
        o, e = o[:-1], e[:-1]
    e *= o.sum() / e.sum()
    chi2, p = stats.chisquare(o, e)
    return p, len(o), s, ok


def _mat(**kw):
    return pack_materials(Materials.make(1, **{k: [v] for k, v in kw.items()}))


def _mat_classic(model, n, ks=1.0, kd=0.0):
    return pack_materials(Materials.make(1, kd=[(kd,) * 3], ks=[(ks,) * 3], n=[n]), model)


def _dir(theta_deg, phi_deg=0.0):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def _mirror(wo):
    return np.array([-wo[0], -wo[1], wo[2]])


CASES = [
    ("lambert", dict(base_color=(0.5, 0.6, 0.7), specular=0.0), 30, "n"),
    ("principled_default", dict(), 40, "n"),
    ("principled_rough1", dict(roughness=1.0), 70, "n"),
    ("metal_r005_normal", dict(metallic=1.0, roughness=0.05), 0, "m"),
    ("metal_r005_grazing", dict(metallic=1.0, roughness=0.05), 80, "m"),
    ("metal_r03", dict(metallic=1.0, roughness=0.3, base_color=(0.9, 0.6, 0.3)), 45, "m"),
    ("metal_r1_normal", dict(metallic=1.0, roughness=1.0), 0, "n"),
    ("metal_r1_grazing", dict(metallic=1.0, roughness=1.0), 85, "n"),
    ("glass_r03_normal", dict(transmission=1.0, roughness=0.3), 0, "n"),
    ("glass_r03_60", dict(transmission=1.0, roughness=0.3), 60, "n"),
    ("glass_r1_grazing", dict(transmission=1.0, roughness=1.0), 80, "n"),
    ("glass_r005_normal", dict(transmission=1.0, roughness=0.05, ior=1.33), 0, "n"),
    ("mixed", dict(metallic=0.3, transmission=0.5, roughness=0.4, specular=1.0), 50, "n"),
    ("principled_ms", dict(roughness=0.7, multiscatter=1.0), 60, "n"),
    ("metal_ms_r05", dict(metallic=1.0, roughness=0.5, base_color=(0.9, 0.6, 0.3), multiscatter=1.0), 45, "m"),
    ("mixed_ms", dict(metallic=0.4, transmission=0.3, roughness=0.6, multiscatter=1.0), 30, "n"),
]


@pytest.mark.parametrize("name,kw,theta,axis", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("front", [True, False], ids=["front", "back"])
def test_chi2_principled(name, kw, theta, axis, front):
    mt = _mat(**kw)
    wo = _dir(theta, 20.0)
    ax = _mirror(wo) if axis == "m" else np.array([0, 0, 1.0])
    p, nbins, s, ok = chi2_test(mt, 0, front, wo, ax, mc=name == "glass_r1_grazing")
    assert nbins > 3 or kw.get("roughness", 0.5) <= 0.05
    assert p > 1e-4, (name, p, nbins)


@pytest.mark.parametrize("model", ["PHONG", "BLINN_PHONG"])
@pytest.mark.parametrize("n", [1.0, 10.0, 100.0, 1e4])
@pytest.mark.parametrize("theta", [0.0, 75.0])
def test_chi2_classic_lobes(model, n, theta):
    mt = _mat_classic(model, n, ks=0.6, kd=0.3)
    wo = _dir(theta)
    p, nbins, s, ok = chi2_test(mt, 0, True, wo, _mirror(wo))
    assert p > 1e-4, (model, n, theta, p)


@pytest.mark.parametrize("kw,theta", [(dict(roughness=0.5), 30), (dict(metallic=1, roughness=0.2), 60),
                                      (dict(transmission=1, roughness=0.4), 50),
                                      (dict(metallic=0.5, roughness=0.6, multiscatter=1), 40)])
def test_sample_weight_matches_eval(kw, theta):
    mt = _mat(**kw)
    wo = _dir(theta)
    s = _draw(mt, 0, True, wo, 5000, 7)
    ok = (s[:, 6] > 0)
    ev = _pdf_many(mt, 0, True, wo, np.ascontiguousarray(s[ok, :3]))
    np.testing.assert_allclose(ev[:, 3], s[ok, 6], rtol=1e-9)
    np.testing.assert_allclose(ev[:, 0] * np.abs(s[ok, 2]) / ev[:, 3], s[ok, 3], rtol=1e-9)


def _albedo(mt, wo, n=100_000):
    s = _draw(mt, 0, True, wo, n, 3)
    w = s[:, 3]
    return w.mean(), w.std() / math.sqrt(n)


@pytest.mark.parametrize("model", ["PHONG", "BLINN_PHONG"])
@pytest.mark.parametrize("n", [1.0, 3.0, 10.0, 100.0, 1e3, 1e4])
def test_normalised_lobes_conserve_energy(model, n):
    mt = _mat_classic(model, n)
    for theta in (0.0, 30.0, 60.0, 85.0):
        a, se = _albedo(mt, _dir(theta))
        assert a <= 1 + 4 * se + 1e-9, (model, n, theta, a)
    if model == "BLINN_PHONG":      # Giesen's normalisation is exact at normal incidence
        a, se = _albedo(mt, _dir(0.0))
        assert abs(a - 1) < 4 * se + 0.01 or n < 2, (n, a)
    else:                            # modified Phong: albedo 1 at normal incidence for large n
        a, se = _albedo(mt, _dir(0.0))
        if n >= 100:
            assert a > 0.97


@pytest.mark.parametrize("rough", [0.05, 0.2, 0.5, 1.0])
def test_ggx_conserves_energy(rough):
    mt = _mat(metallic=1.0, roughness=rough, base_color=(1, 1, 1))
    for theta in (0.0, 45.0, 80.0, 89.0):
        a, se = _albedo(mt, _dir(theta))
        assert a <= 1 + 4 * se, (rough, theta, a)
        assert a > (0.9 if rough <= 0.2 else 0.25)   # single scattering loses some energy
    mt = _mat(transmission=1.0, roughness=rough)
    for theta in (0.0, 60.0):
        s = _draw(mt, 0, True, _dir(theta), 50_000, 5)
        w = s[:, 3] * np.where(s[:, 2] < 0, 1.5 ** 2, 1.0)    # undo the 1/eta^2 radiance scaling
        assert w.mean() <= 1 + 4 * w.std() / math.sqrt(len(w))


def test_smooth_dielectric_fresnel_and_tir():
    mt = _mat(transmission=1.0, roughness=0.0, ior=1.5)
    for theta in (0.0, 50.0, 80.0):
        wo = _dir(theta)
        s = _draw(mt, 0, True, wo, 20000, 11)
        refl = np.mean(s[:, 2] > 0)
        F = fresnel_dielectric(math.cos(math.radians(theta)), 1.5)
        assert abs(refl - F) < 4 * math.sqrt(F * (1 - F) / 20000) + 1e-9, (theta, refl, F)
        t = s[s[:, 2] < 0]
        # Snell: sin θt = sin θo / eta
        np.testing.assert_allclose(np.hypot(t[:, 0], t[:, 1]), math.sin(math.radians(theta)) / 1.5,
                                   rtol=1e-9)
        assert np.all((s[:, 7].astype(int) & LOBE_DELTA) != 0)
    # From inside beyond the critical angle (41.8 deg): total internal reflection.
    s = _draw(mt, 0, False, _dir(50.0), 1000, 12)
    assert np.all(s[:, 2] > 0)
    np.testing.assert_allclose(s[:, 3], 1.0)


def test_mirror_metal_is_schlick():
    mt = _mat(metallic=1.0, roughness=0.0, base_color=(0.9, 0.5, 0.1))
    wo = _dir(60.0)
    s = _draw(mt, 0, True, wo, 10, 1)
    np.testing.assert_allclose(s[:, :3], np.tile(_mirror(wo), (10, 1)), atol=1e-12)
    w5 = (1 - 0.5) ** 5
    np.testing.assert_allclose(s[0, 3:6], [0.9 + 0.1 * w5, 0.5 + 0.5 * w5, 0.1 + 0.9 * w5])


def test_specular_level_zero_is_lambert():
    mt = pack_materials(Materials.make(1, base_color=[(0.7, 0.7, 0.7)], specular=[0.0], roughness=[0.3]))
    assert mt[0, 0] == 0     # BSDF_LAMBERT
    mt2 = _mat(base_color=(0.7, 0.7, 0.7), specular=0.0, roughness=0.3, metallic=1e-12)
    ev = _pdf_many(mt2, 0, True, _dir(30), np.array([_dir(50, 90)]))
    np.testing.assert_allclose(ev[0, :3], 0.7 * (1 - 1e-12) / math.pi, rtol=1e-6)


def _translucent(colour=(0.8, 0.7, 0.4), **kw):
    """A Principled row plus the Translucent BSDF's diffuse transmission column;
    with no kw, the Translucent BSDF alone (no layer)."""
    from engine.bsdf import layout as L
    mt = _mat(**kw) if kw else _mat(base_color=(0, 0, 0), specular=0.0)
    if not kw:
        mt[0, L.MT_WLAYER] = 0.0
        mt[0, L.MT_F0] = 0.0
    mt[0, L.MT_TYPE] = L.BSDF_PRINCIPLED
    mt[0, L.MT_TRANSL:L.MT_TRANSL + 3] = colour
    return mt


@pytest.mark.parametrize("kw,theta", [({}, 30), (dict(roughness=0.4), 50), (dict(metallic=0.3, roughness=0.3), 70)])
@pytest.mark.parametrize("front", [True, False], ids=["front", "back"])
def test_translucent_lobe_sampling_agrees_with_its_pdf(kw, theta, front):
    mt = _translucent(**kw)
    wo = _dir(theta, 20.0)
    p, nbins, s, ok = chi2_test(mt, 0, front, wo, np.array([0, 0, 1.0]))
    assert nbins > 3 and p > 1e-4, (kw, p, nbins)
    d = _draw(mt, 0, front, wo, 5000, 11)
    ok = d[:, 6] > 0
    ev = _pdf_many(mt, 0, front, wo, np.ascontiguousarray(d[ok, :3]))
    np.testing.assert_allclose(ev[:, 3], d[ok, 6], rtol=1e-9)
    np.testing.assert_allclose(ev[:, 0] * np.abs(d[ok, 2]) / ev[:, 3], d[ok, 3], rtol=1e-9)
    assert np.any(d[ok, 2] < 0) and (not kw or np.any(d[ok, 2] > 0))


def test_translucent_alone_sends_its_colour_to_the_other_side():
    # Cycles' bsdf_translucent: f = colour / π below the surface, nothing above;
    # its directional albedo is the colour at every angle, and it is a diffuse
    # transmission (flags DIFFUSE | TRANSMIT: a transmission bounce, as in Cycles)
    from engine.bsdf import LOBE_DIFFUSE, LOBE_TRANSMIT
    mt = _translucent()
    for theta in (0.0, 45.0, 85.0):
        s = _draw(mt, 0, True, _dir(theta), 20000, 5)
        assert np.all(s[:, 2] < 0)
        assert np.all(s[:, 7].astype(int) == (LOBE_DIFFUSE | LOBE_TRANSMIT))
        np.testing.assert_allclose(s[:, 3:6].mean(axis=0), [0.8, 0.7, 0.4], rtol=1e-12)
    up = _pdf_many(mt, 0, True, _dir(30.0), np.array([_dir(10.0)]))
    assert np.all(up == 0.0)
    down = _pdf_many(mt, 0, True, _dir(30.0), np.array([-_dir(10.0)]))
    np.testing.assert_allclose(down[0, :3], np.array([0.8, 0.7, 0.4]) / math.pi, rtol=1e-12)


def _oren_nayar_row(colour, sigma):
    """The Diffuse BSDF with roughness σ as a node material's row: a bare diffuse lobe."""
    from engine.bsdf import layout as L
    mt = _mat(base_color=(0, 0, 0), specular=0.0)
    mt[0, L.MT_WLAYER] = 0.0
    mt[0, L.MT_F0] = 0.0
    mt[0, L.MT_TYPE] = L.BSDF_PRINCIPLED
    mt[0, L.MT_DIFF:L.MT_DIFF + 3] = colour
    mt[0, L.MT_DWT] = 1.0
    mt[0, L.MT_ONR] = sigma
    return mt


@pytest.mark.parametrize("sigma", [0.3, 1.0])
def test_oren_nayar_is_reciprocal_and_white_conserves_energy(sigma):
    """Cycles' Oren–Nayar (Fujii's improved model + OpenPBR's multiple-scattering
    term) is symmetric in wo, wi, and a white one reflects (almost) all light at
    every angle — the term exists to restore the energy the single-scatter
    model loses (22 % at σ = 1, normal incidence)."""
    mt = _oren_nayar_row((1.0, 1.0, 1.0), sigma)
    rng = np.random.default_rng(4)
    d = rng.normal(size=(200, 3))
    d[:, 2] = np.abs(d[:, 2])
    d /= np.linalg.norm(d, axis=1)[:, None]
    for k in range(0, 200, 2):
        a = _pdf_many(mt, 0, True, d[k], d[k + 1:k + 2])[0, 0]
        b = _pdf_many(mt, 0, True, d[k + 1], d[k:k + 1])[0, 0]
        assert a == pytest.approx(b, rel=1e-12)
    for theta in (0.0, 45.0, 80.0):
        s = _draw(mt, 0, True, _dir(theta), 100_000, 9)
        mean = s[:, 3].mean()
        assert abs(mean - 1.0) < 0.015, (theta, mean)
    # without the multiple-scattering term (it goes as colour²: gone at colour 1e-9) the
    # same lobe loses energy: at normal incidence its albedo is A·π = π / (π + (π/2 − 2/3) σ)
    mt_ss = _oren_nayar_row((1e-9, 1e-9, 1e-9), sigma)
    s = _draw(mt_ss, 0, True, _dir(0.0), 100_000, 9)
    want = math.pi / (math.pi + (math.pi / 2 - 2 / 3) * sigma)
    assert abs(s[:, 3].mean() * 1e9 - want) < 5e-3 and want < 0.93


@pytest.mark.parametrize("front", [True, False], ids=["front", "back"])
def test_oren_nayar_sampling_agrees_with_its_pdf(front):
    mt = _oren_nayar_row((0.8, 0.5, 0.2), 0.7)
    wo = _dir(60.0, 20.0)
    p, nbins, s, ok = chi2_test(mt, 0, front, wo, np.array([0, 0, 1.0]))
    assert nbins > 3 and p > 1e-4, (p, nbins)
    d = _draw(mt, 0, front, wo, 5000, 13)
    ok = d[:, 6] > 0
    ev = _pdf_many(mt, 0, front, wo, np.ascontiguousarray(d[ok, :3]))
    np.testing.assert_allclose(ev[:, 0] * np.abs(d[ok, 2]) / ev[:, 3], d[ok, 3], rtol=1e-9)
