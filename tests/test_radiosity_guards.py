"""Radiosity guards against silent wrong images (issue 23): faces seen from
behind (one-sided patches), tiny and huge area lights, float32 overflow of
the emission.  engine/radiosity/__init__.py and engine/integrators/radiosity.py
say what each does."""
import dataclasses

import numpy as np
import pytest

from engine import Materials, RenderSettings, Scene
from engine.accel import build_bvh
from engine.camera import pack_camera
from engine.demo import box, demo_scene, look_at
from engine.integrators.radiosity import BACK_VIEW_WARN, back_view
from engine.radiosity import MIN_LIGHT_SIZE, clamp_light_sizes
from engine.render import render
from engine.scene import Camera, Lights


def flipped(sc):
    """The scene with every face turned inside out: winding and normals both
    reversed (a box whose normals point out of the room)."""
    return dataclasses.replace(sc, triangles=sc.triangles[:, ::-1].copy(),
                               normals=None if sc.normals is None else -sc.normals[:, ::-1])


def test_back_view_counts_faces_seen_from_behind():
    sc = demo_scene(24, 18)
    share, objs, n = back_view(sc, pack_camera(sc.camera), build_bvh(sc.vertices, sc.triangles))
    assert n > 300 and share <= BACK_VIEW_WARN, (share, objs)
    fl = flipped(sc)
    share, objs, n = back_view(fl, pack_camera(fl.camera), build_bvh(fl.vertices, fl.triangles))
    assert share > 0.95 and objs == list(fl.object_names)[:1], (share, objs)     # the demo is one object


def test_radiosity_warns_when_the_camera_sees_patch_backs():
    """The demo room turned inside out: RADIOSITY comes out much darker than
    the room as built (its walls face away from the light) and says so; the
    room as built gives no such warning."""
    st = RenderSettings(mode="RADIOSITY", samples=1, seed=1)
    good = render(demo_scene(12, 9), st)
    bad = render(flipped(demo_scene(12, 9)), st)
    assert not any("from behind" in w for w in good.stats["warnings"]), good.stats["warnings"]
    warn = [w for w in bad.stats["warnings"] if "from behind" in w]
    assert warn and "one-sided" in warn[0] and "'" in warn[0], bad.stats["warnings"]
    assert bad.image[..., :3].mean() < 0.7 * good.image[..., :3].mean()   # the image the warning is about


def one_area_light(size, res=12):
    sc = demo_scene(res, res)
    lt = sc.lights
    rows = {k: getattr(lt, k)[[0]] for k in ("kind", "color", "power", "matrix", "radius", "soft_falloff",
                                              "spot_size", "spot_blend", "angle", "shape", "spread")}
    lt = dataclasses.replace(lt, **rows, size_x=np.array([size]), size_y=np.array([size]), names=["ceiling_light"])
    return dataclasses.replace(sc, lights=lt)


def test_tiny_area_lights_are_clamped_with_a_warning():
    sc = one_area_light(1e-10)
    lo, hi = sc.bounds()
    floor = MIN_LIGHT_SIZE * float(np.max(hi - lo))
    out, notes = clamp_light_sizes(sc)
    assert len(notes) == 1 and "'ceiling_light'" in notes[0] and "power kept" in notes[0]
    assert np.allclose([out.lights.size_x[0], out.lights.size_y[0]], floor)
    assert out.lights.power[0] == sc.lights.power[0]
    same, none = clamp_light_sizes(one_area_light(0.4))
    assert none == [] and same.lights.size_x[0] == 0.4


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_tiny_area_light_renders_like_a_small_one(mode):
    """Area lights of 1e-10 and 1e-20 m render what one at the clamp size
    renders (the same light up to the rounding of its size), finite, with the warning; and that
    is close to a 1 cm light's image (a light that small is nearly a point:
    within 3 %).  Unclamped, 1e-10 m made RADIOSITY 400x too bright and
    1e-20 m made HYBRID NaN."""
    sc = one_area_light(0.01)
    lo, hi = sc.bounds()
    floor = MIN_LIGHT_SIZE * float(np.max(hi - lo))
    st = RenderSettings(mode=mode, samples=4, seed=3)
    ref = render(one_area_light(floor), st).image[..., :3]
    cm = render(sc, st).image[..., :3]
    for size in (1e-10, 1e-20):
        out = render(one_area_light(size), st)
        img = out.image[..., :3]
        assert np.all(np.isfinite(img))
        assert any("'ceiling_light'" in w and "power kept" in w for w in out.stats["warnings"])
        assert np.allclose(img, ref, rtol=1e-3, atol=1e-6 * float(ref.max()))   # sizes equal up to rounding
    assert abs(ref.mean() - cm.mean()) <= 0.03 * cm.mean(), (ref.mean(), cm.mean())


def test_a_huge_area_light_is_refused_before_meshing():
    """A 1 km area light over the 2 m room would be tens of millions of
    patches: refused with the estimate and the way out, before any array of
    that size exists."""
    with pytest.raises(ValueError, match="MAX_PATCHES.*area_lights='direct'"):
        render(one_area_light(1000.0), RenderSettings(mode="RADIOSITY", samples=1))


def closed_box(emission):
    v, t = box([-1, -1, -1], [1, 1, 1])
    t = t[:, ::-1].copy()
    m = Materials.make(1, kd=[[0.5] * 3], specular=[0.0], emission=[[emission] * 3], names=["hot"])
    cam = Camera(width=8, height=8, matrix=look_at([0, 0, 0], [0, 1, 0]), clip_start=1e-3)
    return Scene(vertices=v.astype(np.float32), triangles=t, materials=m, lights=Lights.empty(), camera=cam)


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_emission_beyond_float32_is_refused_by_name(mode):
    """Emission 1e38 in a closed box of albedo 0.5: radiosity π·1e38 / 0.5
    overflows float32 (it rendered Inf/NaN): refused naming the material.
    1e30 is not refused and renders finite (the film clamps samples at 1e15);
    1e12 renders right (radiance E / (1 - ρ) = 2e12, within 1 %)."""
    with pytest.raises(ValueError, match="material 'hot'.*float32"):
        render(closed_box(1e38), RenderSettings(mode=mode, samples=1))
    assert np.all(np.isfinite(render(closed_box(1e30), RenderSettings(mode=mode, samples=1)).image))
    img = render(closed_box(1e12), RenderSettings(mode=mode, samples=1)).image[..., :3]
    assert abs(img.mean() - 2e12) <= 0.01 * 2e12, img.mean()
