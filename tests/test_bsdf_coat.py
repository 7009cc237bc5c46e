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
    check_directions_follow_pdf(_row(rough=0.6, coat=1.0, coat_rough=0.25), _dir(50.0), 200_000, 5)


def check_directions_follow_pdf(mt, wo, n, seed):
    """Chi-square of n sampled non-delta directions over 32 × 32 (cosθ, φ) cells against the
    evaluated pdf integrated over each cell (also used by test_bsdf_aniso.py)."""
    s = _draw(mt, wo, n, seed)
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
    left-out warning), a linked Coat Normal included."""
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
    # the constant row keeps no coat normal of its own: an unlinked Coat Normal is the hit's shading
    # normal, never the stand-in hit's the constant was folded at (a third-party cube's vertical
    # faces were 0.17x Cycles when it did)
    assert not row[L.MT_COATN:L.MT_COATN + 3].any()
    g["nodes"]["nm"] = node("NORMAL_MAP")
    g["nodes"]["p"]["inputs"]["Coat Normal"] = link("nm", "Normal")
    prog = compile_graph(g)
    assert not prog.left_out and not any("Coat Normal" in w for w in prog.warnings)


# ------------------------------------------------------------------ the coat's own normal
def _tilted(row, n):
    """``row`` with its coat's normal n (local frame, as PATH writes it per hit)."""
    r = row.copy()
    n = np.asarray(n, np.float64) / np.linalg.norm(n)
    r[0, L.MT_COATN:L.MT_COATN + 3] = n
    return r


@pytest.mark.parametrize("coat_rough", [0.15, 0.4])
@pytest.mark.parametrize("theta", [20.0, 65.0])
def test_own_coat_normal_samples_as_it_evaluates(coat_rough, theta):
    mt = _tilted(_row(rough=0.5, coat=1.0, coat_rough=coat_rough), (0.3, -0.2, 1.0))
    check_sample_matches_eval(mt, _dir(theta, 40.0), 5000, 17)


def test_own_coat_normal_directions_follow_the_pdf_and_conserve_energy():
    mt = _tilted(_row(rough=0.6, coat=1.0, coat_rough=0.25), (-0.25, 0.15, 1.0))
    check_directions_follow_pdf(mt, _dir(45.0, 10.0), 200_000, 8)
    w = _tilted(_row(base=(1, 1, 1), rough=0.5, coat=1.0, coat_rough=0.3), (0.2, 0.1, 1.0))
    check_no_energy_gain(w, (0.0, 45.0, 80.0), 40_000, 6, "tilted coat")


def test_coat_normal_along_the_shading_normal_is_no_own_normal():
    """n_c = (0, 0, 1) in the local frame evaluates as the row without one (to rounding)."""
    base = _row(rough=0.4, coat=1.0, coat_rough=0.2)
    same = _tilted(base, (0.0, 0.0, 1.0))
    rng = np.random.default_rng(3)
    wo = _dir(35.0)
    d = rng.normal(size=(300, 3))
    d[:, 2] = np.abs(d[:, 2])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    np.testing.assert_allclose(_eval_many(same, wo, d), _eval_many(base, wo, d), rtol=1e-9, atol=1e-14)


def test_coat_highlight_follows_its_own_normal():
    """A smooth coat whose normal is tilted by 10° mirrors wo about that normal, not about n;
    a rough one's peak moves with it."""
    mt = _tilted(_row(rough=0.5, coat=1.0, coat_rough=0.0), (math.sin(math.radians(10)), 0.0,
                                                                math.cos(math.radians(10))))
    wo = _dir(30.0, 0.0)
    s = _draw(mt, wo, 4000, 2)
    delta = (s[:, 7].astype(int) & LOBE_DELTA) != 0
    assert delta.any()
    nc = mt[0, L.MT_COATN:L.MT_COATN + 3]
    want = 2 * (wo @ nc) * nc - wo
    np.testing.assert_allclose(s[delta, :3], np.broadcast_to(want, (delta.sum(), 3)), atol=1e-12)


def _bumped_coat(coat_normal_linked):
    """A coated Principled whose Normal is a world-space Normal Map of a constant colour (a
    tilted normal); its Coat Normal unlinked or linked to the same map."""
    from engine.shader import link, node
    nodes = {"nm": node("NORMAL_MAP", space="WORLD", Color=[0.65, 0.45, 0.9, 1.0]),
             "p": node("BSDF_PRINCIPLED", **{"Coat Weight": 1.0, "Coat Roughness": 0.1,
                                             "Normal": link("nm", "Normal")})}
    if coat_normal_linked:
        nodes["p"]["inputs"]["Coat Normal"] = link("nm", "Normal")
    return {"nodes": nodes, "output": {"Surface": link("p", "BSDF")}}


def test_unlinked_coat_normal_is_the_shading_normal():
    """A base with a tilted Normal under an unlinked Coat Normal: the coat keeps the shading
    normal (Cycles' LINK_NORMAL default); Coat Normal linked to the same map: no own normal."""
    from engine.demo import quad
    from engine.scene import Camera, Lights, Materials, Scene
    from engine.shader import eval_rows
    v, t = quad([-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0])
    rows = {}
    for linked in (False, True):
        sc = Scene(vertices=v, triangles=t, materials=Materials.make(1), camera=Camera(width=4, height=4),
                   lights=Lights.empty(), shaders=[_bumped_coat(linked)])
        rows[linked] = eval_rows(sc.shader_table(), sc, np.zeros(3, np.int32), [0.1, 0.3, 0.2],
                                 [0.2, 0.1, 0.6])
    n = sc.face_normals()[0].astype(np.float64)
    np.testing.assert_allclose(rows[False][:, L.MT_COATN:L.MT_COATN + 3], np.broadcast_to(n, (3, 3)), atol=1e-6)
    assert not rows[True][:, L.MT_COATN:L.MT_COATN + 3].any()


def test_valid_specular_normal_lifts_the_mirror_direction_just_enough():
    """Cycles' ensure_valid_specular_reflection, as written in engine.bsdf.frame: a normal whose
    mirror direction of I falls below t = min(0.9 I·Ng, 0.01) is turned towards Ng until it is
    exactly t; one that is already valid is returned as given."""
    from engine.bsdf.frame import valid_specular_normal
    rng = np.random.default_rng(11)
    bent = 0
    for _ in range(2000):
        g = rng.normal(size=3)
        g /= np.linalg.norm(g)
        i = rng.normal(size=3)
        i -= min(i @ g, 0.0) * 2 * g                # the viewer above the surface
        i /= np.linalg.norm(i)
        n = g + rng.normal(size=3) * 0.8
        n /= np.linalg.norm(n)
        out = np.array(valid_specular_normal(*g, *i, *n))
        t = min(0.9 * (i @ g), 0.01)
        r0 = 2 * (n @ i) * n - i
        r1 = 2 * (out @ i) * out - i
        assert abs(np.linalg.norm(out) - 1) < 1e-9
        if r0 @ g >= t:
            assert np.array_equal(out, n)
        else:
            bent += 1
            assert r1 @ g == pytest.approx(t, abs=1e-6)
            # turned within the plane of n and g, towards g
            assert abs(np.cross(n, g) @ out) < 1e-9 and out @ g > n @ g
    assert bent > 100
