"""Emissive meshes light the classic modes (issue 16): every emissive triangle is
a two-sided light — LOCAL and WHITTED a point at its centroid with a cosine lobe,
DISTRIBUTED a sampled area light (engine/lights.py mesh_lights)."""
import math

import numpy as np
import pytest

from engine.demo import look_at, quad
from engine.lights import LIGHT_MESH, LP_KIND, light_incident, mesh_lights
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene

LE = 10.0


def lamp_scene(facing_down=True, height=1.0, half=0.3, cam_height=0.8, n_lamps=1):
    fv, ft = quad([-6, -6, 0], [6, -6, 0], [6, 6, 0], [-6, 6, 0])
    vs, ts, ms = [fv], [ft], [np.zeros(2, np.int32)]
    off = 4
    for k in range(n_lamps):
        x0 = -half + 2.5 * half * k
        lv, lt = quad([x0, -half, height], [x0, half, height], [x0 + 2 * half, half, height],
                      [x0 + 2 * half, -half, height])        # faces -Z
        if not facing_down:
            lt = lt[:, ::-1].copy()
        vs.append(lv)
        ts.append(lt + off)
        ms.append(np.ones(2, np.int32))
        off += 4
    mats = Materials.make(2, kd=[[.5, .5, .5], [0, 0, 0]], specular=[0, 0], roughness=[1, 1],
                          emission=[[0, 0, 0], [LE] * 3])
    # looking straight down at the floor beside the lamp (the lamp is out of view)
    cam = Camera(width=12, height=12, matrix=look_at([1.2, 0, cam_height], [1.2, 0.001, 0]), lens_mm=50,
                 clip_start=0.05, clip_end=100)
    return Scene(vertices=np.concatenate(vs).astype(np.float32), triangles=np.concatenate(ts).astype(np.int32),
                 material=np.concatenate(ms), materials=mats, lights=Lights.empty(), camera=cam)


def test_mesh_light_rows_and_point_rule():
    sc = lamp_scene()
    lp, corners, notes = mesh_lights(sc)
    assert lp.shape[0] == 2 and np.all(lp[:, LP_KIND] == LIGHT_MESH) and notes == []
    A = 0.5 * 0.6 * 0.6
    for i in range(2):
        c = corners[i].mean(axis=0)
        for p in ([2.0, 0.3, 0.0], [0.1, 0.2, 3.0]):        # below (front) and above (back)
            ir, _ig, _ib, lx, ly, lz, d = light_incident(lp, i, *p)
            w = c - np.array(p)
            dist = np.linalg.norm(w)
            cos_l = abs(w[2]) / dist
            assert ir == pytest.approx(A * LE * cos_l / (math.pi * dist ** 2), rel=1e-6)   # float32 corners
            assert d < dist and d == pytest.approx(dist, rel=2e-4)   # stops short of the lamp


def test_many_emitters_keep_the_brightest_with_a_note():
    sc = lamp_scene(n_lamps=3)
    lp, _c, notes = mesh_lights(sc, limit=4)
    assert lp.shape[0] == 4 and len(notes) == 1 and "2 of 6" in notes[0]


@pytest.mark.parametrize("facing_down", [True, False])
def test_distributed_area_sampling_matches_path_direct_light(facing_down):
    sc = lamp_scene(facing_down)
    ref = render(sc, RenderSettings(mode="PATH", samples=256, max_depth=0, seed=1))
    out = render(sc, RenderSettings(mode="DISTRIBUTED", samples=16, max_depth=1, seed=2))
    a, b = ref.image[..., 0], out.image[..., 0]
    va, vb = ref.passes["Variance"][..., 0], out.passes["Variance"][..., 0]
    z = (b.mean() - a.mean()) / math.sqrt((va.mean() + vb.mean()) / a.size)
    assert abs(z) < 4, (a.mean(), b.mean(), z)
    assert a.mean() > 0.01


@pytest.mark.parametrize("mode", ["LOCAL", "WHITTED"])
def test_point_approximation_far_and_two_sided(mode):
    # far from the lamp (3 m beside it) the centroid points are exact to ~1 %;
    # both orientations give the same light (two-sided emission)
    got = []
    for facing_down in (True, False):
        sc = lamp_scene(facing_down)
        sc.camera.matrix = look_at([3.5, 0, 0.8], [3.5, 0.001, 0])
        got.append(render(sc, RenderSettings(mode=mode, samples=1, max_depth=1, shadows=True,
                                             shading="PHONG")).image[..., 0].mean())
    sc = lamp_scene()
    sc.camera.matrix = look_at([3.5, 0, 0.8], [3.5, 0.001, 0])
    ref = render(sc, RenderSettings(mode="PATH", samples=256, max_depth=0, seed=4)).image[..., 0].mean()
    assert got[0] == pytest.approx(got[1], rel=1e-6)
    assert got[0] == pytest.approx(ref, rel=0.03), (got, ref)


def test_emitter_behind_a_wall_casts_a_shadow():
    # a wall between the lamp and the floor patch: WHITTED and DISTRIBUTED see it dark
    sc = lamp_scene()
    wv, wt = quad([0.6, -3, 0], [0.6, 3, 0], [0.6, 3, 2], [0.6, -3, 2])
    v = np.concatenate([sc.vertices, wv.astype(np.float32)])
    t = np.concatenate([sc.triangles, wt + len(sc.vertices)])
    sc2 = Scene(vertices=v, triangles=t.astype(np.int32), material=np.concatenate([sc.material, [0, 0]]).astype(np.int32),
                materials=sc.materials, lights=Lights.empty(), camera=sc.camera)
    for mode in ("WHITTED", "DISTRIBUTED"):
        lit = render(sc, RenderSettings(mode=mode, samples=4, max_depth=1)).image[..., 0].mean()
        dark = render(sc2, RenderSettings(mode=mode, samples=4, max_depth=1)).image[..., 0].mean()
        assert lit > 0.01 and dark < 1e-3 * lit, (mode, lit, dark)
