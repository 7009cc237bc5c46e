"""Ray offsets that follow the scene's scale (engine/accel/offset.py, issue 23).

The self-intersection offset used to have a fixed absolute step (1/65536 m
near the world origin): in a scene 1e-6 m across that step is 15 times the
whole scene and every bounce ray starts outside it (PATH lost its indirect
light).  Here: the ray scale itself, bounce rays in a closed box at 1e-6, 1
and 1e6 m, and the README's demo scene scaled by 1e-6 and 1e6 (light powers
x s², so the image is the same) rendering the same mean as at scale 1 in
every mode that spawns secondary rays.
"""
import dataclasses

import numpy as np
import pytest

from engine import RenderSettings
from engine.accel import build_bvh
from engine.accel.instance import SceneAccel
from engine.accel.offset import (RAY_SCALE_AT, acc_ray_scale, offset_ray_origin, offset_ray_origin_scaled,
                                 ray_scale, spawn)
from engine.accel.traverse import closest_hit
from engine.demo import box, demo_scene
from engine.render import render


def test_ray_scale_follows_the_extent():
    """1 for scenes 1/16 m .. 1024 m across (the paper's constants), a power of
    two proportional to the extent outside that band; 1 for an empty box."""
    assert ray_scale([0, 0, 0], [2, 1, 1]) == 1.0
    assert ray_scale([-0.03, 0, 0], [0.03, 0, 0]) == 0.5           # 0.06 < 1/16: just below
    assert ray_scale([0, 0, 0], [1 / 16, 0, 0]) == 1.0
    assert ray_scale([0, 0, 0], [1000, 0, 0]) == 1.0
    assert ray_scale([0, 0, 0], [2e-6, 1e-6, 0]) == np.float32(2.0 ** -15)   # 16 * 2e-6 = 3.2e-5 → 2^-15
    assert ray_scale([0, 0, 0], [2e6, 0, 0]) == np.float32(1024.0)           # 2e6 / 1024 = 1953 → 2^10
    assert ray_scale(np.full(3, np.inf), np.full(3, -np.inf)) == 1.0
    for ext in np.geomspace(1e-9, 1e9, 37):
        s = float(ray_scale([0, 0, 0], [ext, 0, 0]))
        assert np.log2(s) == np.floor(np.log2(s))                     # a power of two
        if ext < 1 / 16 or ext > 1024:
            ratio = ext / s
            assert (1 / 16 <= ratio < 1 / 8) if ext < 1 / 16 else (1024 <= ratio < 2048)


def test_scale_one_is_the_paper_bit_for_bit():
    """At ray scale 1 the offset is Wächter & Binder's exactly (scenes 1/16 m ..
    1 km across render bit-identically to before), and a power-of-two scale
    scales the offset point exactly."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        p = rng.normal(size=3) * 10.0 ** rng.integers(-4, 4)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        a = offset_ray_origin(*p, *n)
        b = offset_ray_origin_scaled(*p, *n, np.float32(1.0))
        assert [np.float32(x).tobytes() for x in a] == [np.float32(x).tobytes() for x in b]
        s = np.float32(2.0 ** -20)
        ps = np.float32(p) * s                                       # exact: a power of two
        c = offset_ray_origin_scaled(*ps, *n, s)
        assert np.array_equal(np.float32(c), np.float32(a) * s)


def test_bvh_and_scene_accel_carry_the_scale():
    v, t = box([0, 0, 0], [2e-6, 2e-6, 2e-6])
    bvh = build_bvh(v.astype(np.float32), t)
    assert bvh.data[0][RAY_SCALE_AT] == ray_scale([0, 0, 0], [2e-6] * 3) == acc_ray_scale(bvh.data)
    sc = demo_scene(8, 8)
    acc = SceneAccel.build(sc)
    assert acc_ray_scale(acc.data) == 1.0
    big = dataclasses.replace(sc, vertices=(sc.vertices * np.float32(1e6)).astype(np.float32))
    assert acc_ray_scale(SceneAccel.build(big).data) == ray_scale(big.vertices.min(0), big.vertices.max(0))


def _bounce_hits(data, p, n, d):
    out = np.empty(p.shape[0], np.int32)
    for i in range(p.shape[0]):
        ox, oy, oz = spawn(data, p[i, 0], p[i, 1], p[i, 2], n[i, 0], n[i, 1], n[i, 2])
        out[i] = closest_hit(data, ox, oy, oz, d[i, 0], d[i, 1], d[i, 2], np.float32(np.inf))[1]
    return out


@pytest.mark.parametrize("scale", [1e-6, 1e-3, 1.0, 1e3, 1e6])
def test_bounce_rays_stay_inside_a_closed_box(scale):
    """Rays leaving the inside of a closed box (random wall points, directions
    over the inner hemisphere) all hit the box again, never their own
    triangle, at every scale: the offset origin stays inside the box.  At
    1e-6 m the fixed 1/65536 m step put every origin outside it."""
    rng = np.random.default_rng(5)
    v, t = box([-1, -1, 0], [1, 1, 2])
    t = t[:, ::-1].copy()                                             # normals facing inwards
    v = (v * scale).astype(np.float32)
    bvh = build_bvh(v, t)
    tv = v[t].astype(np.float64)
    ng = np.cross(tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0])
    ng /= np.linalg.norm(ng, axis=1, keepdims=True)
    n = 4000
    j = rng.integers(0, len(t), n)
    b = rng.dirichlet([1, 1, 1], n)
    p = (b[:, :, None] * tv[j]).sum(1).astype(np.float32)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d *= np.sign((d * ng[j]).sum(1))[:, None]
    prim = _bounce_hits(bvh.data, p, ng[j].astype(np.float32), d.astype(np.float32))
    assert np.all(prim >= 0), f"{(prim < 0).sum()} of {n} bounce rays left the closed box"
    assert not np.any(prim == j), f"{(prim == j).sum()} of {n} rays re-hit their start triangle"


# ---------------------------------------------------------------- renders

def scaled_demo(s, res=12):
    """The demo scene with every length times s: vertices, light positions and
    sizes, camera position and clip range; light powers x s² (point and area
    lights alike: irradiance P / d², area radiance P / (π A)) so that every
    pixel's expected value is the same at every scale."""
    sc = demo_scene(res, res)
    lt = sc.lights
    m = lt.matrix.copy()
    m[:, :3, 3] *= s
    lights = dataclasses.replace(lt, matrix=m, power=lt.power * s * s, size_x=lt.size_x * s,
                                 size_y=lt.size_y * s, radius=lt.radius * s)
    cm = sc.camera.matrix.copy()
    cm[:3, 3] *= s
    cam = dataclasses.replace(sc.camera, matrix=cm, clip_start=sc.camera.clip_start * s,
                              clip_end=sc.camera.clip_end * s)
    return dataclasses.replace(sc, vertices=(sc.vertices.astype(np.float64) * s).astype(np.float32),
                               lights=lights, camera=cam)


MODES = ["LOCAL", "WHITTED", "DISTRIBUTED", "PATH", "RADIOSITY", "HYBRID"]
_REF = {}


def _render(mode, s, seed):
    st = RenderSettings(mode=mode, samples=16, seed=seed, filter="GAUSSIAN", filter_width=0.01)
    out = render(scaled_demo(s), st)
    img = out.image[..., :3].astype(np.float64)
    var = out.passes["Variance"].astype(np.float64) if "Variance" in out.passes else np.zeros_like(img)
    return img.mean(), var.sum() / img.size ** 2


@pytest.mark.parametrize("scale", [1e-6, 1e6])
@pytest.mark.parametrize("mode", MODES)
def test_scaled_scene_renders_the_same(mode, scale):
    """The demo scene at 1e-6 and 1e6 times its size renders the mean of the
    scale-1 render in every mode, within 4 standard errors of the two
    independent renders' means (each pixel's samples stay in the pixel: the
    pixel variances add) plus 0.2 % for float32 geometry (deterministic modes).
    Before the scaled offset, PATH at 1e-6 came out 2.6x too dark."""
    if mode not in _REF:
        _REF[mode] = _render(mode, 1.0, 1)
    m1, v1 = _REF[mode]
    ms, vs = _render(mode, scale, 2)
    tol = 4.0 * np.sqrt(v1 + vs) + 2e-3 * m1
    assert abs(ms - m1) <= tol, f"{mode} at scale {scale:g}: mean {ms:.5f} vs {m1:.5f} at scale 1 (tol {tol:.2g})"
