"""Light sampling (engine.lightsample): the pdf NEE reports for a sample equals
the pdf ``light_hit`` reports when a ray finds the same light (what MIS needs),
selection probabilities sum to 1, and Cycles' unit conventions hold."""
import math

import numba as nb
import numpy as np
import pytest

from engine.bsdf import pack_materials
from engine.lightsample import (LT_RGB, LT_SEL, light_hit, pack_light_set, sample_light,
                                spot_attenuation, world_irradiance)
from engine.scene import Camera, Lights, Materials, Scene


def _scene(lights, world=0.0, world_shader=None, emission=2.0):
    v = np.array([[-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0], [0, 0, 3], [1, 0, 3], [0, 1, 3]],
                 np.float32)
    t = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]], np.int32)
    mats = Materials.make(2, emission=[(0, 0, 0), (emission,) * 3])
    return Scene(vertices=v, triangles=t, materials=mats, lights=lights, camera=Camera(8, 8),
                 material=np.array([0, 0, 1], np.int32), world=np.full(3, world, np.float32),
                 world_shader=world_shader)


@nb.njit(cache=True)
def _check(ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, verts, tris, mat, mt, p, n, seed):
    np.random.seed(seed)
    out = np.zeros((n, 4))
    for k in range(n):
        wx, wy, wz, d, lr, lg, lb, pdf, delta, _tri, _b1, _b2 = sample_light(
            ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, verts, tris, mat, mt,
            p[0], p[1], p[2], 0.0, 0.0, 1.0, np.random.random(), np.random.random(), np.random.random())
        best = -1.0
        for i in range(ltab.shape[0]):
            t, r, g, b, hp = light_hit(ltab, i, p[0], p[1], p[2], wx, wy, wz, 1e31)
            if t > 0.0 and abs(t - d) < 1e-6 * max(1.0, d):
                best = hp
        out[k, 0] = pdf
        out[k, 1] = best
        out[k, 2] = lr
        out[k, 3] = 1.0 if delta else 0.0
    return out


LIGHTS = [
    dict(kind=["AREA"], shape=["RECTANGLE"], size_x=[1.0], size_y=[0.4]),
    dict(kind=["AREA"], shape=["ELLIPSE"], size_x=[1.0], size_y=[0.4]),
    dict(kind=["POINT"], radius=[0.3], soft_falloff=[True]),
    dict(kind=["POINT"], radius=[0.3], soft_falloff=[False]),
    dict(kind=["SPOT"], radius=[0.2], spot_size=[math.radians(120)], spot_blend=[0.5]),
    dict(kind=["SUN"], angle=[math.radians(10)]),
]


@pytest.mark.parametrize("kw", LIGHTS, ids=lambda k: k["kind"][0] + str(k.get("shape", k.get("soft_falloff", ""))))
def test_nee_pdf_equals_hit_pdf(kw):
    kind = kw.pop("kind")
    m = np.eye(4)
    m[:3, 3] = (0.2, 0.1, 2.0)
    lights = Lights.make(kind, matrix=[m], power=[100.0], **kw)
    sc = _scene(lights)
    mt = pack_materials(sc.materials)
    ls = pack_light_set(sc, mt)
    assert abs(ls.ecdf[-1] - 1) < 1e-12
    p = np.array([0.5, -0.7, 0.0001])
    res = _check(*ls.arrays(), sc.vertices, sc.triangles, sc.material, mt, p, 2000, 1)
    light = res[res[:, 1] > 0]
    assert len(light) > 100
    np.testing.assert_allclose(light[:, 0], light[:, 1], rtol=1e-5)


def test_units():
    lights = Lights.make(["POINT", "AREA", "SUN"], power=[1000.0, 50.0, 3.0], size_x=[1, 2, 1],
                         size_y=[1, 0.5, 1], shape=["SQUARE", "RECTANGLE", "SQUARE"],
                         radius=[0.0, 0.0, 0.0])
    ls = pack_light_set(_scene(lights))
    assert math.isclose(ls.ltab[0, LT_RGB], 1000 / (4 * math.pi))          # I = P / 4pi
    assert math.isclose(ls.ltab[1, LT_RGB], 50 / (math.pi * 2.0 * 0.5))    # L = P/(pi A), A = 2 x 0.5
    sun = Lights.make(["SUN"], power=[3.0], angle=[0.2])
    ls = pack_light_set(_scene(sun))
    assert math.isclose(ls.ltab[0, LT_RGB], 3 / (math.pi * math.sin(0.1) ** 2))


def test_selection_includes_triangles_and_world():
    lights = Lights.make(["POINT"], power=[100.0], position=[(0, 0, 2)])
    ls = pack_light_set(_scene(lights, world=0.5))
    assert ls.count == 3
    assert math.isclose(ls.world[3], 0.25)          # beside local emitters: a fixed share
    assert math.isclose(ls.tri_sel.sum() + ls.world[3] + ls.ltab[0, LT_SEL], 1.0)


def test_sky_sun_weighs_the_world():
    """Beside suns alone the world is a distant emitter weighed by its irradiance, a Sky
    Texture's sun included: beside a 3 W/m² sun lamp, a sky whose sun gives ~100 W/m² is
    chosen nearly always (a fixed 0.25 share starved it); with a uniform world the two
    weights are π L and S, both through the scene's disk."""
    from test_sky import sky_world
    lights = Lights.make(["SUN"], power=[3.0], angle=[0.01])
    uni = pack_light_set(_scene(lights, world=0.5, emission=0.0))
    assert uni.world[3] / uni.ltab[0, LT_SEL] == pytest.approx(math.pi * 0.5 / 3.0, rel=1e-9)
    sc = _scene(lights, world_shader=sky_world(), emission=0.0)
    ls = pack_light_set(sc)
    w = sc.world_light()[0]
    from engine.world import W_SUN
    sun = float(w[W_SUN + 5:W_SUN + 8] @ np.array([0.2126, 0.7152, 0.0722]))
    assert sun > 30.0                                    # Blender's default sky: the sun dominates
    assert ls.world[3] > 0.9
    # in the proportion of the two irradiances (3 W/m² for the lamp)
    assert ls.world[3] / ls.ltab[0, LT_SEL] == pytest.approx(world_irradiance(sc) / 3.0, rel=1e-9)
    assert world_irradiance(sc) > sun


def test_spot_smoothstep():
    m = np.eye(4)
    lights = Lights.make(["SPOT"], matrix=[m], spot_size=[math.radians(60)], spot_blend=[0.5])
    ls = pack_light_set(_scene(lights))
    cos_half = math.cos(math.radians(30))
    for a in (0.0, 10.0, 20.0, 25.0, 29.0, 31.0):
        w = (math.sin(math.radians(a)), 0.0, -math.cos(math.radians(a)))
        f = min(max((math.cos(math.radians(a)) - cos_half) / ((1 - cos_half) * 0.5), 0), 1)
        assert math.isclose(spot_attenuation(ls.ltab, 0, *w), 3 * f * f - 2 * f ** 3, abs_tol=1e-12)
