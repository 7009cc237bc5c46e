"""PATH integrator: scenes with known answers, by statistics.

* white furnace: a closed box, albedo ρ and emission Le on every face →
  radiance Le / (1 − ρ) everywhere (Neumann series; Russian roulette on);
* a point light P over a Lambert plane: ρ/π · P/(4π d²) (CYCLES.md: 5.066);
* MIS, BSDF-only and NEE-only estimate the same mean.
"""
import math

import numpy as np
import pytest

from engine.demo import box, look_at, quad
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene


def _camera(eye, target, w, h, up=(0, 0, 1), **kw):
    return Camera(width=w, height=h, matrix=look_at(eye, target, up), **kw)


def furnace_scene(rho=0.9, le=1.0, n=8):
    v, t = box([-1, -1, -1], [1, 1, 1])
    mats = Materials.make(1, base_color=[(rho, rho, rho)], specular=[0.0],
                          emission=[(le, le, le)])
    cam = _camera([0, 0, 0], [0.3, 1, 0.2], n, n)
    return Scene(vertices=v, triangles=t, materials=mats, lights=Lights.empty(), camera=cam)


def plane_scene(lights, w=8, h=8, cube=False, ortho=None, cam_eye=(0, -3, 3), albedo=0.8):
    v, t = quad([-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0])
    verts, tris, mat = [v], [t], [np.zeros(2, np.int32)]
    if cube:
        bv, bt = box([-0.4, -0.4, 0.0], [0.4, 0.4, 0.8])
        verts.append(bv)
        tris.append(bt + 4)
        mat.append(np.zeros(12, np.int32))
    if ortho is not None:
        cam = Camera(width=w, height=h, kind=1, ortho_scale=ortho,
                     matrix=look_at([0, 0, 5], [0, 0, 0], (0, 1, 0)))
    else:
        cam = _camera(cam_eye, [0, 0, 0], w, h)
    mats = Materials.make(1, base_color=[(albedo,) * 3], specular=[0.0])
    return Scene(vertices=np.concatenate(verts), triangles=np.concatenate(tris), materials=mats,
                 lights=lights, camera=cam, material=np.concatenate(mat))


def mean_and_se(out):
    """Image mean (RGB average) and its standard error from the per-pixel variance."""
    img = out.image[..., :3].astype(np.float64)
    var = out.passes["Variance"].astype(np.float64)
    n = img.size
    return img.mean(), math.sqrt(var.sum()) / n


def test_white_furnace(keep_images):
    rho, le = 0.9, 1.0
    out = render(furnace_scene(rho, le), RenderSettings(mode="PATH", samples=256, max_depth=1000,
                                                        filter="GAUSSIAN", filter_width=0.01))
    keep_images("furnace", out.image)
    m, se = mean_and_se(out)
    expect = le / (1 - rho)
    assert abs(m - expect) < 4 * se + 1e-3 * expect, (m, se, expect)
    assert se < 0.02 * expect


def test_furnace_no_emission_is_black():
    out = render(furnace_scene(0.5, 0.0), RenderSettings(mode="PATH", samples=2, max_depth=4))
    assert np.all(out.image[..., :3] == 0)
    assert np.all(out.image[..., 3] == 1)      # alpha 1 like Cycles without film transparency


def test_point_light_over_plane_is_cycles_value():
    # CYCLES.md: P = 1000 W at 2 m over albedo 0.8 -> 0.8/pi * 1000/(4 pi 4) = 5.066 below.
    lights = Lights.make(["POINT"], power=[1000.0], position=[(0, 0, 2)])
    sc = plane_scene(lights, 4, 4, ortho=0.01)
    out = render(sc, RenderSettings(mode="PATH", samples=4, max_depth=0))
    expect = 0.8 / math.pi * 1000 / (4 * math.pi * 4)
    assert abs(expect - 5.066) < 1e-3
    np.testing.assert_allclose(out.image[..., :3], expect, rtol=2e-4)


def test_point_light_with_radius_soft_falloff_on_axis():
    # On axis, facing the light: E = P / (4 pi (d^2 + r^2)) (CYCLES.md).
    lights = Lights.make(["POINT"], power=[1000.0], position=[(0, 0, 2)], radius=[0.5],
                         soft_falloff=[True])
    sc = plane_scene(lights, 4, 4, ortho=0.01)
    out = render(sc, RenderSettings(mode="PATH", samples=256, max_depth=0))
    m, se = mean_and_se(out)
    expect = 0.8 / math.pi * 1000 / (4 * math.pi * (4 + 0.25))
    assert abs(m - expect) < 4 * se + 2e-3 * expect, (m, se, expect)


def test_sphere_point_light_on_axis():
    # A sphere light of radius r is, outside it, exactly a point light: E = P/(4 pi d^2).
    lights = Lights.make(["POINT"], power=[1000.0], position=[(0, 0, 2)], radius=[0.5],
                         soft_falloff=[False])
    out = render(plane_scene(lights, 4, 4, ortho=0.01), RenderSettings(mode="PATH", samples=256,
                                                                        max_depth=0))
    m, se = mean_and_se(out)
    expect = 0.8 / math.pi * 1000 / (4 * math.pi * 4)
    assert abs(m - expect) < 4 * se + 2e-3 * expect, (m, se, expect)


def test_sun_irradiance():
    # Sun strength S is irradiance: Lambert plane shows rho/pi * S cos(theta), any angle.
    th = math.radians(30)
    m = np.eye(4)
    m[:3, :3] = [[1, 0, 0], [0, math.cos(th), -math.sin(th)], [0, math.sin(th), math.cos(th)]]
    for angle in (0.0, math.radians(10)):
        lights = Lights.make(["SUN"], power=[3.0], matrix=[m], angle=[angle])
        out = render(plane_scene(lights, 4, 4, ortho=0.01), RenderSettings(mode="PATH", samples=64,
                                                                            max_depth=0))
        mean, se = mean_and_se(out)
        expect = 0.8 / math.pi * 3.0 * math.cos(th)
        assert abs(mean - expect) < 4 * se + 1e-3 * expect, (angle, mean, se, expect)


def area_scene(shape="RECTANGLE", w=12, h=12, spread=math.pi, world=0.0):
    m = np.eye(4)
    m[:3, 3] = (0.3, 0.2, 2.0)
    lights = Lights.make(["AREA"], power=[200.0], matrix=[m], shape=[shape], size_x=[1.0],
                         size_y=[0.5], spread=[spread])
    sc = plane_scene(lights, w, h, cube=True)
    sc.world = np.full(3, world, np.float32)
    return sc


@pytest.mark.parametrize("world", [0.0, 0.3])
def test_mis_bsdf_light_agree(world, keep_images):
    sc = area_scene(world=world)
    res = {}
    for mode, spp in (("mis", 128), ("light", 128), ("bsdf", 512)):
        out = render(sc, RenderSettings(mode="PATH", samples=spp, max_depth=2,
                                        options={"mis": mode}))
        keep_images(f"area_{mode}", out.image)
        res[mode] = mean_and_se(out)
    for a in ("light", "bsdf"):
        (m0, s0), (m1, s1) = res["mis"], res[a]
        z = (m0 - m1) / math.hypot(s0, s1)
        assert abs(z) < 4, (a, res)
    assert res["mis"][1] < res["bsdf"][1] * 2     # MIS is not worse than BSDF-only at 1/4 the samples


def test_area_light_irradiance_analytic():
    # Small disk light of radius a straight above at height d, facing down:
    # E = L pi a^2/(d^2 + a^2) with L = P/(pi A).
    P, a, d = 100.0, 0.25, 1.5
    m = np.eye(4)
    m[:3, 3] = (0, 0, d)
    lights = Lights.make(["AREA"], power=[P], matrix=[m], shape=["DISK"], size_x=[2 * a])
    out = render(plane_scene(lights, 4, 4, ortho=0.01), RenderSettings(mode="PATH", samples=256,
                                                                        max_depth=0))
    mean, se = mean_and_se(out)
    A = math.pi * a * a
    expect = 0.8 / math.pi * (P / (math.pi * A)) * math.pi * a * a / (d * d + a * a)
    assert abs(mean - expect) < 4 * se + 2e-3 * expect, (mean, se, expect)


def test_sobol_beats_random():
    """Error against spp on a diffuse plane under an area light (direct light):
    the Owen-scrambled Sobol' sampler converges faster than independent streams."""
    sc = area_scene(w=8, h=8)
    sc.vertices = sc.vertices[:4].copy()
    sc.triangles = sc.triangles[:2].copy()
    sc.material = sc.material[:2].copy()
    sc.object_index = sc.object_index[:2].copy()
    sc.smooth = sc.smooth[:2].copy()
    sc.normals = None
    settings = dict(mode="PATH", max_depth=0, filter="GAUSSIAN", filter_width=0.01)
    ref = render(sc, RenderSettings(samples=4096, options={"sampler": "sobol"}, seed=99,
                                    **settings)).image[..., :3]
    spps = [4, 16, 64]
    err = {}
    for sampler in ("random", "sobol"):
        e = []
        for spp in spps:
            r = []
            for seed in range(3):
                img = render(sc, RenderSettings(samples=spp, seed=seed, options={"sampler": sampler},
                                                **settings)).image[..., :3]
                r.append(np.mean((img - ref) ** 2))
            e.append(math.sqrt(np.mean(r)))
        err[sampler] = np.array(e)
    slope = {k: np.polyfit(np.log(spps), np.log(v), 1)[0] for k, v in err.items()}
    assert err["sobol"][-1] < err["random"][-1], err
    assert slope["sobol"] < slope["random"], slope
    assert -0.65 < slope["random"] < -0.35, slope          # Monte Carlo's 1/sqrt(n)


def test_passes_and_determinism():
    sc = area_scene(w=6, h=5)
    s = RenderSettings(mode="PATH", samples=4, max_depth=3, seed=3)
    a = render(sc, s)
    b = render(sc, RenderSettings(mode="PATH", samples=4, max_depth=3, seed=3, threads=1))
    np.testing.assert_array_equal(a.image, b.image)
    for name in ("Depth", "Normal", "Albedo", "Variance"):
        assert name in a.passes
    alb = a.passes["Albedo"]
    assert np.allclose(alb[alb.sum(-1) > 0], 0.8, atol=1e-6)
    assert np.all(np.isfinite(a.image))
    assert a.stats["rays"] > 0


def test_bounce_dims_stratify_the_lobe_and_light_choices():
    """PATH's per-bounce numbers (path_sampler.bounce_dims): with Sobol' the lobe choice and
    the light choice are stratified (64 samples put exactly one choice in each 1/64 of [0, 1),
    where an i.i.d. choice leaves bins empty), the BSDF and light directions are (0, 6, 2)-nets,
    and the light point is not the BSDF point; the random streams keep their dimensions."""
    from engine.integrators.path_sampler import SOBOL_V, bounce_dims
    from engine.sampling import pixel_key, rand
    key = pixel_key(3, 1234)
    for tag in (1, 2, 7):
        P = np.array([bounce_dims(SOBOL_V, True, key, s, tag, 40) for s in range(64)])
        for col in (2, 5):                                   # lobe, light choice
            assert (np.bincount((P[:, col] * 64).astype(int), minlength=64) == 1).all()
        for a, b in ((0, 1), (3, 4)):                         # BSDF (u1, u2), light (u1, u2)
            for k in range(7):
                cell = (P[:, a] * 2 ** k).astype(int) * 2 ** (6 - k) + (P[:, b] * 2 ** (6 - k)).astype(int)
                assert (np.bincount(cell, minlength=64) == 1).all(), (tag, a, k)
        assert not np.allclose(P[:, :3], P[:, 3:])
    iid = np.array([rand(key, s, 40 + 5) for s in range(64)])
    assert (np.bincount((iid * 64).astype(int), minlength=64) == 0).any()
    for s in range(8):
        got = bounce_dims(SOBOL_V, False, key, s, 1, 40)
        want = tuple(rand(key, s, 40 + d) for d in (0, 1, 4, 2, 3, 5))
        assert got == want
