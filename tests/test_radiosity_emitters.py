"""Mesh emission is two-sided in radiosity as in Cycles (issue 16): an emissive
quad lights the room whichever way its normal points — its back faces are shot
once (engine/radiosity/emission.py back_emission_irradiance)."""
import math

import numpy as np
import pytest

from engine.accel import build_bvh
from engine.demo import look_at, quad
from engine.radiosity import emission as em
from engine.radiosity import formfactors as ff
from engine.radiosity import make_patches
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene

LE, H, HALF = 10.0, 1.0, 0.3


def lamp_over_floor(facing_down):
    fv, ft = quad([-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0])
    lv, lt = quad([-HALF, -HALF, H], [-HALF, HALF, H], [HALF, HALF, H], [HALF, -HALF, H])  # faces -Z
    if not facing_down:
        lt = lt[:, ::-1].copy()
    v = np.concatenate([fv, lv]).astype(np.float32)
    t = np.concatenate([ft, lt + 4]).astype(np.int32)
    mats = Materials.make(2, kd=[[.5, .5, .5], [0, 0, 0]], specular=[0, 0], roughness=[1, 1],
                          emission=[[0, 0, 0], [LE] * 3])
    cam = Camera(width=8, height=8, matrix=look_at([0, -0.01, 0.5], [0, 0, 0]), lens_mm=100,
                 clip_start=0.05, clip_end=100)
    return Scene(vertices=v, triangles=t, material=np.array([0, 0, 1, 1], np.int32), materials=mats,
                 lights=Lights.empty(), camera=cam)


def _analytic_irradiance(x, y):
    """Irradiance at floor point (x, y) from the square lamp of radiance LE at height H."""
    n = 400
    s = (np.arange(n) + 0.5) / n * 2 * HALF - HALF
    X, Y = np.meshgrid(s, s)
    r2 = (X - x) ** 2 + (Y - y) ** 2 + H * H
    return LE * np.sum(H * H / r2 ** 2) * (2 * HALF / n) ** 2


def test_back_faces_irradiance_is_the_exact_factor():
    sc = lamp_over_floor(facing_down=False)             # the floor sees the lamp's back
    P = make_patches(sc, 0.25)
    pts = ff.sample_points(P, 16)
    Hb, note = em.back_emission_irradiance(sc, build_bvh(sc.vertices, sc.triangles), P, pts, 16)
    assert note is None
    floor = np.flatnonzero((P.tri < 2))
    for i in floor[::37]:
        want = np.mean([_analytic_irradiance(p[0], p[1]) for p in pts[i]])
        assert Hb[i, 0] == pytest.approx(want, rel=0.02, abs=1e-4), P.centroid[i]
    assert np.all(Hb[P.tri >= 2] == 0)                  # the lamp does not light itself


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_emitter_lights_the_floor_whichever_way_it_faces(mode):
    got = [render(lamp_over_floor(d), RenderSettings(mode=mode, samples=4, max_depth=2)).image[..., 0].mean()
           for d in (True, False)]
    assert got[1] == pytest.approx(got[0], rel=0.05), got
    ref = render(lamp_over_floor(False), RenderSettings(mode="PATH", samples=64, max_depth=2)).image[..., 0].mean()
    assert got[1] > 0.6 * ref, (got, ref)               # one-sided patches gave ~0 here
