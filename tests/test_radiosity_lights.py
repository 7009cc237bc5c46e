"""Area lights as emitting radiosity patches (issue #6, part 1).

``area_lights="patches"`` (the default) turns every Blender area light whose
spread is 180° into patches of emission E = colour · P / A (= π L, Cycles'
L = P / (π A)), reflectance 0, one-sided along the light's −Z; they take part
in the form factors and the solve (progressive refinement shoots them first)
and, like Cycles' lamps by default, are invisible to the camera and
transparent to rays.  ``area_lights="direct"`` keeps the old path: the light
is shot once as direct irradiance.

Measured (2 shared cores) on the Cornell box at 0.05 m patches: the direct
irradiance delivered by the light patches differs from the shot-once direct
irradiance by 3.0 % (area-weighted mean |ΔH| / H) at light_samples 16, 1.9 %
at 64, 1.5 % at 256 (the part that does not fall is the penumbra estimator:
unoccluded factor × visibility ratio vs point-to-area Monte Carlo); totals
agree within 0.3 %, radiosity B within 2 %.
"""
import math
import sys

import numpy as np
import pytest

import engine
from engine.accel import build_bvh
from engine.radiosity import solve_scene
from engine.radiosity.patches import light_geometry, make_patches
from engine.render import RenderSettings
from engine.scene import AREA_DISK, AREA_ELLIPSE, AREA_RECTANGLE, AREA_SQUARE, Lights

from test_radiosity import lamp_floor, small_box, square_irradiance
from test_radiosity_reference import OUT, engine_scene


def _rot(ax, ay, az):
    cx, sx, cy, sy, cz, sz = math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay), math.cos(az), math.sin(az)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def test_light_patches_emit_exactly_the_lights_power():
    # every shape, rotated, with non-uniform object scale (Cycles: scale scales the area)
    mats = []
    for k, (ang, scale, pos) in enumerate([((0.3, 0.2, 0.1), (1.0, 2.0, 1.0), (0.5, 0.5, 0.8)),
                                           ((0.0, 0.0, 0.0), (1.5, 1.0, 1.0), (0.3, 0.5, 0.7)),
                                           ((1.0, -0.4, 0.7), (0.7, 0.7, 1.0), (0.6, 0.4, 0.6)),
                                           ((0.2, 0.9, 0.0), (1.2, 0.5, 3.0), (0.5, 0.6, 0.5))]):
        m = np.eye(4)
        m[:3, :3] = _rot(*ang) @ np.diag(scale)
        m[:3, 3] = pos
        mats.append(m)
    lights = Lights.make(["AREA"] * 4, power=[20.0, 7.0, 3.0, 11.0], matrix=mats,
                         color=[(1, 0.5, 0.25), (0.2, 1, 0.3), (1, 1, 1), (0.5, 0.5, 1)],
                         shape=[AREA_SQUARE, AREA_RECTANGLE, AREA_DISK, AREA_ELLIPSE],
                         size_x=[0.3, 0.2, 0.25, 0.3], size_y=[0.3, 0.1, 0.25, 0.12])
    base = small_box()
    import dataclasses
    s = dataclasses.replace(base, lights=lights)
    sol = solve_scene(s, options={"patch_size": 0.1, "cache": False})
    p = sol.patches
    E = sol.solution.E
    for i in range(4):
        sel = p.light == i
        assert sel.any()
        power = np.sum(p.area[sel, None] * E[sel], axis=0)
        assert power == pytest.approx(lights.power[i] * lights.color[i].astype(float), rel=1e-3)
        # area: |det| of the scaled frame x size (x π/4 for disk/ellipse)
        sx = lights.size_x[i]
        sy = sx if lights.shape[i] in (AREA_SQUARE, AREA_DISK) else lights.size_y[i]
        u, v = mats[i][:3, 0] * sx, mats[i][:3, 1] * sy
        A = np.linalg.norm(np.cross(u, v)) * (math.pi / 4 if lights.shape[i] >= AREA_DISK else 1)
        assert p.area[sel].sum() == pytest.approx(A, rel=1e-9)
        # one-sided, facing the light's −Z; reflectance 0
        assert np.allclose(p.normal[sel], lights.direction[i], atol=1e-9)
        assert np.all(sol.solution.rho[sel] == 0)
    assert sol.stats["light_patches"] == int(np.sum(p.light >= 0))
    assert p.scene_triangles == s.triangle_count


def test_light_patches_are_invisible_and_light_the_floor_in_cycles_units():
    # camera above the lamp looking down: the lamp (0.5 m at 1 m) covers the centre
    # pixel, yet the display shows the floor (Cycles: lamps invisible to the camera)
    s = lamp_floor()
    out = engine.render(s, RenderSettings(mode="RADIOSITY", samples=1, filter="GAUSSIAN",
                                          filter_width=0.01,
                                          options={"patch_size": 0.1, "light_samples": 64,
                                                   "cache": False, "area_lights": "patches"}))
    assert out.stats["radiosity"]["light_patches"] > 0
    n_scene = make_patches(s, 0.1).count
    pid = out.passes["Patch Index"][16, 16, 0]
    assert 0 <= pid < n_scene
    L = 100.0 / (math.pi * 0.25)
    E0 = square_irradiance(L, 0.5, 1.0)
    assert out.image[16, 16, :3] == pytest.approx(np.full(3, 0.5 * E0 / math.pi), rel=0.02)


def test_spread_below_180_stays_direct_light_and_says_so():
    import dataclasses
    s = lamp_floor()
    lt = dataclasses.replace(s.lights, spread=np.array([math.radians(60.0)]))
    s = dataclasses.replace(s, lights=lt)
    sol = solve_scene(s, options={"patch_size": 0.2, "cache": False})
    assert sol.stats["light_patches"] == 0
    assert any("spread" in x for x in sol.stats["left_out"])
    assert sol.H_direct.max() > 0
    out = engine.render(s, RenderSettings(mode="RADIOSITY", samples=1, options={"patch_size": 0.2}))
    assert any("spread" in x for x in out.stats["left_out"])


@pytest.mark.skipif(not OUT.exists(), reason=f"no cached Cycles reference {OUT}")
def test_patches_agree_with_the_shot_once_direct_light_on_the_cornell_box(record_property):
    s = engine_scene(dict(np.load(OUT)))
    bvh = build_bvh(s.vertices, s.triangles)
    o = {"patch_size": 0.05, "cache": False, "light_samples": 64}
    a = solve_scene(s, bvh, dict(o, area_lights="patches"))
    b = solve_scene(s, bvh, dict(o, area_lights="direct"))
    assert a.stats["area_lights"] == "patches" and a.stats["light_patches"] > 0
    assert b.stats["light_patches"] == 0
    sc = a.patches.light < 0
    assert a.patches.count == b.patches.count + int(np.sum(~sc))   # same scene patches
    A = a.patches.area[sc][:, None]
    Hp, Hd = a.H_light_patches[sc], b.H_direct
    l1 = float(np.sum(A * np.abs(Hp - Hd)) / np.sum(A * Hd))
    total = float(np.sum(A * Hp) / np.sum(A * Hd))
    Ba, Bb = a.display_B()[sc], b.display_B()
    lb = float(np.sum(A * np.abs(Ba - Bb)) / np.sum(A * Bb))
    record_property("direct_l1", l1)
    record_property("B_l1", lb)
    print(f"patches vs direct: direct irradiance L1 {l1:.4f}, total {total:.4f}, B L1 {lb:.4f}")
    assert l1 < 0.03 and abs(total - 1) < 0.005 and lb < 0.025       # measured 1.9 %, 0.2 %, 1.5 %
    # the power leaving the light patches is the lamp's (W, RGB summed)
    lam = float(np.sum(s.lights.color[0]) * s.lights.power[0])
    assert a.stats["light_power_w"] == pytest.approx(lam, rel=1e-3)
    # HYBRID ray traces the lamp itself: its indirect G excludes the patches' direct part
    Gi_a = (a.solution.G - a.H_light_patches)[sc]
    Gi_b = b.solution.G
    gl1 = float(np.sum(A * np.abs(Gi_a - Gi_b)) / np.sum(A * Gi_b))
    print(f"indirect G L1 {gl1:.4f}")
    assert gl1 < 0.03
