"""Blender's Sky Texture (engine/sky.py) and the world sampling its sun (engine/world.py):
finite radiance for every setting a user can type (sun below the horizon, altitude
0 and 100 km, no air / aerosol / ozone, a sun of 0 or 90°), Cycles' sun axes, the
world pdf with its sun cone integrating to 1 and matching what is drawn, the
one-sample estimator of a floor's irradiance free of fireflies (and the map alone,
sun point-sampled at cell centres, not), and PATH's floor under the sky against a
quadrature of the sky radiance computed here independently."""
import math

import numpy as np
import pytest

from engine import sky
from engine.render import RenderSettings, render
from engine.shader.hit import RAY_DIFFUSE
from engine.world import W_SUN, eval_world, world_pdf, world_sample

from test_world import _var, _z, plane_scene

RHO = 0.5                    # plane_scene's floor albedo


def sky_world(strength=1.0, **params):
    return {"nodes": {"sky": {"type": "TEX_SKY", "params": params, "inputs": {}},
                      "bg": {"type": "BACKGROUND", "params": {},
                             "inputs": {"Color": ["sky", "Color"], "Strength": strength}}},
            "output": {"Surface": ["bg", "Background"]}}


def sphere_dirs(n=64):
    th = math.pi * (np.arange(n) + 0.5) / n
    ph = 2 * math.pi * (np.arange(2 * n) + 0.5) / (2 * n)
    st = np.sin(th)[:, None]
    return np.stack([st * np.cos(ph)[None], st * np.sin(ph)[None],
                     np.broadcast_to(np.cos(th)[:, None], (n, 2 * n))], axis=-1).reshape(-1, 3)


def eval_table(t, dirs, no_sun=False):
    return np.array([sky.sky_eval(t, 0, *d, no_sun) for d in dirs])


# ---------------------------------------------------------------- the model
SETTINGS = [dict(sun_elevation=-0.3), dict(sun_elevation=0.0), dict(sun_elevation=math.pi / 2),
            dict(sun_elevation=3.0, sun_rotation=-7.0), dict(altitude=0.0), dict(altitude=100000.0),
            dict(air_density=0.0, aerosol_density=0.0, ozone_density=0.0),
            dict(sun_size=0.0), dict(sun_size=math.pi / 2, sun_intensity=1000.0)]


@pytest.mark.parametrize("kind", ["MULTIPLE_SCATTERING", "SINGLE_SCATTERING"])
@pytest.mark.parametrize("setting", SETTINGS[:4] + SETTINGS[6:8], ids=str)
def test_scattering_sky_is_finite_and_non_negative(kind, setting):
    t = sky.sky_table(dict(sky_type=kind, **setting))
    assert np.isfinite(t).all()
    d = sphere_dirs(24)
    sd = sky.sun_direction(setting.get("sun_elevation", 0.2617993950843811), setting.get("sun_rotation", 0.0))
    L = eval_table(t, np.vstack([d, sd[None]]))
    assert np.isfinite(L).all() and (L >= 0).all()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["MULTIPLE_SCATTERING", "SINGLE_SCATTERING"])
@pytest.mark.parametrize("setting", [SETTINGS[4], SETTINGS[5], SETTINGS[8]], ids=str)
def test_scattering_sky_extremes_are_finite(kind, setting):
    test_scattering_sky_is_finite_and_non_negative(kind, setting)


def test_preetham_is_finite_for_any_sun_direction():
    for sd in [(0, 0, 1), (0, 0, -1), (1, 0, 0), (0.3, 0.6, 0.55), (0, 0, 0)]:
        for T in (1.0, 2.2, 10.0):
            t = sky.sky_table(dict(sky_type="PREETHAM", sun_direction=sd, turbidity=T))
            L = eval_table(t, sphere_dirs(16))
            assert np.isfinite(L).all() and (L >= 0).all(), (sd, T)


def test_sun_axes_are_cycles():
    """sun_rotation 0 puts the sun towards +Y; rotation turns it towards +X; an elevation
    beyond 90° wraps over the zenith (SkyTextureNode::simplify_settings)."""
    np.testing.assert_allclose(sky.sun_direction(0.0, 0.0), [0, 1, 0], atol=1e-7)
    np.testing.assert_allclose(sky.sun_direction(0.0, math.pi / 2), [1, 0, 0], atol=1e-7)
    np.testing.assert_allclose(sky.sun_direction(math.pi / 2, 0.0), [0, 0, 1], atol=1e-6)
    np.testing.assert_allclose(sky.sun_direction(math.radians(120), 0.0),
                               [0, -math.cos(math.radians(60)), math.sin(math.radians(60))], atol=1e-6)
    # the disc is where the direction says, its centre brighter than its limb (0.4 x)
    t = sky.sky_table(dict(sky_type="MULTIPLE_SCATTERING", sun_elevation=0.5, sun_rotation=1.0))
    s = sky.sun_direction(0.5, 1.0)
    centre = eval_table(t, [s])[0]
    assert centre.min() > 1e5
    assert eval_table(t, [s], no_sun=True)[0].max() < 1e3


def test_no_sun_disc_and_hosek_left_out():
    t = sky.sky_table(dict(sky_type="MULTIPLE_SCATTERING", sun_disc=False))
    assert sky.sun_of(dict(sky_type="MULTIPLE_SCATTERING", sun_disc=False)) is None
    assert eval_table(t, [sky.sun_direction(0.2617993950843811, 0.0)])[0].max() < 1e3
    sc = plane_scene(sky_world(sky_type="HOSEK_WILKIE"), res=64)
    assert any("HOSEK_WILKIE" in w for w in sc.warnings)


# ---------------------------------------------------------------- sampling the sun
@pytest.fixture(scope="module")
def lit():
    sc = plane_scene(sky_world(sky_type="MULTIPLE_SCATTERING", sun_elevation=0.6, sun_rotation=0.4),
                     res=256)
    w, info = sc.world_light()
    return sc, w, info


def test_world_pdf_with_the_sun_integrates_to_one(lit):
    """∫ pdf dω = 1 by importance sampling from q = ½ uniform sphere + ½ uniform cone of
    twice the sun's radius (independent of world_sample)."""
    _sc, w, info = lit
    assert 0.3 < info["sun"]["probability"] < 0.99
    s = np.array(info["sun"]["direction"])
    half = 2 * info["sun"]["half_angle"]
    rng = np.random.default_rng(3)
    n = 200000
    u = rng.random((n, 3))
    z = 1 - 2 * u[:, 0]
    r = np.sqrt(1 - z * z)
    d_uni = np.stack([r * np.cos(2 * math.pi * u[:, 1]), r * np.sin(2 * math.pi * u[:, 1]), z], -1)
    cz = 1 - u[:, 0] * (1 - math.cos(half))
    sz = np.sqrt(1 - cz * cz)
    a = np.cross(s, [1.0, 0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(s, a)
    ph = 2 * math.pi * u[:, 1]
    d_cone = (sz * np.cos(ph))[:, None] * a + (sz * np.sin(ph))[:, None] * b + cz[:, None] * s
    d = np.where((u[:, 2] < 0.5)[:, None], d_uni, d_cone)
    in_cone = d @ s >= math.cos(half)
    q = 0.5 / (4 * math.pi) + 0.5 * in_cone / (2 * math.pi * (1 - math.cos(half)))
    p = np.array([world_pdf(w, *x) for x in d])
    est = p / q
    total, err = est.mean(), est.std() / math.sqrt(n)
    assert abs(total - 1) < max(4 * err, 2e-3), (total, err)
    # what world_sample draws lands in the cone as often as its selection says
    k = 0
    for u1, u2 in rng.random((20000, 2)):
        x = world_sample(w, u1, u2)
        assert x[3] > 0 and x[3] == pytest.approx(world_pdf(w, *x[:3]), rel=1e-9)
        k += (np.dot(x[:3], s) >= w[W_SUN + 3])
    ps = w[W_SUN + 4]
    cone = 1 / (2 * math.pi * (1 - w[W_SUN + 3]))
    map_in_cone = (world_pdf(w, *s) - ps * cone) / cone      # the map's (tiny) mass in the cone
    p_cone = ps + map_in_cone
    assert abs(k / 20000 - p_cone) < 4 * math.sqrt(p_cone * (1 - p_cone) / 20000) + 2e-3


def floor_irradiance(params, n=512, m=48):
    """E on an upward plane from the sky of ``params``: the sky without the disc by
    a midpoint rule on the upper hemisphere (n x 2n cells), the disc by a polar grid
    of m x 4m cells on its cap (limb darkening, its elevation ramp: all in sky_eval)."""
    t = sky.sky_table(params)
    th = 0.5 * math.pi * (np.arange(n) + 0.5) / n
    ph = 2 * math.pi * (np.arange(2 * n) + 0.5) / (2 * n)
    st, ct = np.sin(th)[:, None], np.cos(th)[:, None]
    d = np.stack([st * np.cos(ph)[None], st * np.sin(ph)[None], np.broadcast_to(ct, (n, 2 * n))], -1)
    L = eval_table(t, d.reshape(-1, 3), no_sun=True).reshape(n, 2 * n, 3)
    dw = (0.5 * math.pi / n) * (2 * math.pi / (2 * n)) * st
    E = (L * (ct * dw)[..., None]).sum(axis=(0, 1))
    sun = sky.sun_of(params)
    if sun is not None:
        s, half, _ = sun
        a = np.cross(s, [0, 0, 1.0])
        a /= np.linalg.norm(a)
        b = np.cross(s, a)
        r = half * (np.arange(m) + 0.5) / m
        q = 2 * math.pi * (np.arange(4 * m) + 0.5) / (4 * m)
        for ri in r:
            for qi in q:
                dd = math.cos(ri) * s + math.sin(ri) * (math.cos(qi) * a + math.sin(qi) * b)
                if dd[2] <= 0:
                    continue
                Ls = np.array(sky.sky_eval(t, 0, *dd, False)) - np.array(sky.sky_eval(t, 0, *dd, True))
                E += Ls * dd[2] * math.sin(ri) * (half / m) * (2 * math.pi / (4 * m))
    return E


def test_one_sample_estimator_has_no_fireflies(lit):
    """Y = L cos θ / pdf from world_sample: mean = the quadrature's E; its largest value
    within 10x its mean, its relative deviation < 0.8 (measured 0.47, max / mean 5.8).
    The same map with the sun baked in at cell centres instead (no explicit sun): still
    unbiased (radiance is the program's), but the disc is hit by the few samples of the
    cell whose centre landed on it: deviation more than 3x (measured 2.36, max / mean 17)."""
    sc, w, info = lit
    table = sc.shader_table()
    params = sc.world_shader["nodes"]["sky"]["params"]
    E = floor_irradiance(params)
    rng = np.random.default_rng(7)
    n = 40000
    smp = np.array([world_sample(w, u1, u2) for u1, u2 in rng.random((n, 2))])
    L = eval_world(table, smp[None, :, :3])[0]
    Y = np.where((smp[:, 2] > 0)[:, None], L * np.maximum(smp[:, 2], 0)[:, None] / smp[:, 3:4], 0.0)
    m, err = Y.mean(axis=0), Y.std(axis=0) / math.sqrt(n)
    assert np.all(np.abs(m - E) < 4 * err + 1e-3 * E), (m, E, err)
    assert Y.max() < 10 * Y.mean(), (Y.max(), Y.mean())
    # the map alone, sun point-sampled at the cell centres
    from engine.world import cell_directions, pack_world
    Wm, Hm = info["map"]
    px = eval_world(table, cell_directions(Wm, Hm), RAY_DIFFUSE)
    w2 = pack_world(np.zeros(3), table.world_index, px)
    smp2 = np.array([world_sample(w2, u1, u2) for u1, u2 in rng.random((n, 2))])
    ok = smp2[:, 3] > 0
    L2 = eval_world(table, smp2[None, :, :3])[0]
    Y2 = np.where((ok & (smp2[:, 2] > 0))[:, None],
                  L2 * np.maximum(smp2[:, 2], 0)[:, None] / np.where(ok, smp2[:, 3], 1.0)[:, None], 0.0)
    m2, err2 = Y2.mean(axis=0), Y2.std(axis=0) / math.sqrt(n)
    print(f"explicit sun: std / mean {Y.std() / Y.mean():.3f}, max / mean {Y.max() / Y.mean():.1f}; "
          f"map alone: std / mean {Y2.std() / Y2.mean():.3f}, max / mean {Y2.max() / Y2.mean():.1f}")
    assert np.all(np.abs(m2 - E) < 6 * err2 + 1e-3 * E)      # unbiased all the same
    assert Y.std() / Y.mean() < 0.8 and Y2.std() > 3 * Y.std(), (Y.std(), Y2.std())


@pytest.mark.parametrize("params", [dict(sky_type="MULTIPLE_SCATTERING"),
                                    dict(sky_type="SINGLE_SCATTERING", sun_elevation=0.9,
                                         sun_rotation=2.0, sun_size=0.03, altitude=3000.0)],
                         ids=["default", "single"])
def test_path_floor_under_the_sky_matches_the_quadrature(params):
    E = floor_irradiance(params)
    sc = plane_scene(sky_world(**params), res=512)
    out = render(sc, RenderSettings(mode="PATH", samples=64, max_depth=1, seed=4))
    img = out.image[..., :3]
    assert np.isfinite(img).all()
    want = RHO / math.pi * E
    z = _z(img[..., 0], _var(out), want[0])
    print(f"floor illum / quadrature = {img.mean(axis=(0, 1)) / want}, z = {z:.2f}")
    assert abs(z) < 4, (img.mean(axis=(0, 1)), want, z)
    np.testing.assert_allclose(img.mean(axis=(0, 1)), want, rtol=0.02)
    # no fireflies: every pixel within 25 % of the mean at 64 samples
    assert np.abs(img[..., 0] / img[..., 0].mean() - 1).max() < 0.25


@pytest.mark.slow
def test_local_ambient_carries_the_sun():
    """LOCAL's SH ambient adds the sun back as a point source: the floor's ka = kd
    ambient under the default sky is the irradiance / π of the sky with its sun
    (within the order-2 SH's error for a sun at 15°: 20 %)."""
    params = dict(sky_type="MULTIPLE_SCATTERING")
    E = floor_irradiance(params)
    sc = plane_scene(sky_world(**params), res=256, ka=1.0)
    out = render(sc, RenderSettings(mode="LOCAL", samples=1))
    got = out.image[..., :3].mean(axis=(0, 1))
    np.testing.assert_allclose(got, E / math.pi, rtol=0.2)


@pytest.mark.parametrize("mode", ["WHITTED", "DISTRIBUTED"])
def test_raytree_world_shadow_rays_see_the_sky_and_its_sun(mode):
    """WHITTED / DISTRIBUTED light by the world through shadow rays (raytree.world_direct):
    cosine-lobe and world samples (map + the sun's cone) by the balance heuristic give the
    floor's ka = 1 ambient the sky's irradiance / π, sun included, within noise."""
    params = dict(sky_type="MULTIPLE_SCATTERING")
    E = floor_irradiance(params)
    sc = plane_scene(sky_world(**params), res=256, ka=1.0)
    out = render(sc, RenderSettings(mode=mode, samples=4, max_depth=1, seed=2))
    img = out.image[..., :3]
    assert np.isfinite(img).all()
    z = _z(img[..., 0], _var(out), E[0] / math.pi)
    assert abs(z) < 4, (img.mean(axis=(0, 1)) / (E / math.pi), z)
    np.testing.assert_allclose(img.mean(axis=(0, 1)), E / math.pi, rtol=0.03)
    assert np.abs(img[..., 0] / img[..., 0].mean() - 1).max() < 0.25      # no fireflies


@pytest.mark.parametrize("mode", ["RADIOSITY", "AUTO"])
def test_radiosity_and_auto_floor_see_the_sun(mode):
    """Radiosity's escape rays leave the disc out and add it by a shadow ray (a 0.545° sun
    is met by 1 cosine ray in ~4e4): the floor within 3 % of the quadrature (measured
    1.008-1.010; before, 0.15 / 0.28 / 0.53 of it: the sky alone).  AUTO picks HYBRID here."""
    params = dict(sky_type="MULTIPLE_SCATTERING")
    want = RHO / math.pi * floor_irradiance(params)
    sc = plane_scene(sky_world(**params), res=256)
    out = render(sc, RenderSettings(mode=mode, samples=16, max_depth=2, seed=1))
    got = out.image[..., :3].mean(axis=(0, 1))
    assert np.isfinite(out.image).all()
    np.testing.assert_allclose(got, want, rtol=0.03)


@pytest.mark.slow
def test_spectral_path_floor_under_the_sky():
    """PATH's spectral kernel (its own compile) samples the same world: within 3 %."""
    params = dict(sky_type="MULTIPLE_SCATTERING")
    want = RHO / math.pi * floor_irradiance(params)
    sc = plane_scene(sky_world(**params), res=256)
    out = render(sc, RenderSettings(mode="PATH", samples=64, max_depth=1, seed=4,
                                    options={"spectral": True}))
    got = out.image[..., :3].mean(axis=(0, 1))
    print(f"spectral floor / quadrature = {got / want}")
    assert np.isfinite(out.image).all()
    np.testing.assert_allclose(got, want, rtol=0.03)
