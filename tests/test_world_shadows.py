"""WHITTED / DISTRIBUTED lit by the world through shadow rays (raytree.world_direct):
the occluded irradiance under a uniform sky against the point-to-rectangle form
factor, an environment image with a sun against its exact quadrature (the map +
cosine-lobe balance heuristic unbiased, and far less noisy than the lobe alone),
and the classic unoccluded ambient when ``world_shadows`` is off."""
import math

import numpy as np
import pytest

from engine import Camera, Lights, Materials, Scene
from engine.demo import look_at, quad
from engine.render import RenderSettings, render
from engine.scene import CAMERA_ORTHO
from engine.shader.texture import ImageSpec

L_SKY = 0.8
KD = 0.5
ROOF_A, ROOF_B, ROOF_H = 0.5, 0.3, 1.0     # roof [-a, a] x [-b, b] at height h


def _corner_ff(a, b, c):
    """Form factor from a differential area facing +Z to a parallel a x b rectangle at
    height c with one corner straight above it (Howell's catalogue, B-3)."""
    A, B = a / c, b / c
    return (A / math.sqrt(1 + A * A) * math.atan(B / math.sqrt(1 + A * A))
            + B / math.sqrt(1 + B * B) * math.atan(A / math.sqrt(1 + B * B))) / (2 * math.pi)


def roof_ff(x, y):
    """The roof's form factor seen from floor point (x, y) under it (superposition)."""
    return sum(_corner_ff(ROOF_A + sx * x, ROOF_B + sy * y, ROOF_H)
               for sx in (-1, 1) for sy in (-1, 1))


def _mesh(parts):
    V, T, M = [], [], []
    nv = 0
    for (v, t), m in parts:
        V.append(np.asarray(v, np.float64))
        T.append(t + nv)
        M.append(np.full(len(t), m, np.int32))
        nv += len(v)
    return np.concatenate(V).astype(np.float32), np.concatenate(T), np.concatenate(M)


def roof_scene(W=8, scale=0.4):
    """A 40 m floor under a uniform sky L_SKY, a 1 x 0.6 m roof 1 m above it; an
    orthographic camera between the two looks straight down at the floor under the roof."""
    floor = quad([-20, -20, 0], [20, -20, 0], [20, 20, 0], [-20, 20, 0])
    roof = quad([-ROOF_A, -ROOF_B, ROOF_H], [-ROOF_A, ROOF_B, ROOF_H], [ROOF_A, ROOF_B, ROOF_H],
                [ROOF_A, -ROOF_B, ROOF_H])
    v, t, m = _mesh([(floor, 0), (roof, 0)])
    mats = Materials.make(1, kd=[[KD] * 3], ka=[[KD] * 3], specular=[0.0], roughness=[0.0])
    cam = Camera(width=W, height=W, kind=CAMERA_ORTHO, ortho_scale=scale,
                 matrix=look_at([0, 0, 0.5], [0, 0, 0], up=(0, 1, 0)), clip_start=0.0, clip_end=10.0)
    return Scene(vertices=v, triangles=t, material=m, materials=mats, lights=Lights.empty(),
                 camera=cam, world=np.full(3, L_SKY, np.float32))


def _expected_roof(W=8, scale=0.4):
    c = (np.arange(W) + 0.5) / W * scale - scale / 2
    return np.array([[KD * L_SKY * (1 - roof_ff(x, y)) for x in c] for y in c])


def _z(img, var, expect):
    n = img.size
    return (img.mean() - expect.mean()) / math.sqrt(max(var.mean() / n, 1e-30))


@pytest.mark.parametrize("mode", ["WHITTED", "DISTRIBUTED"])
def test_uniform_sky_under_a_roof_is_the_form_factor_complement(mode):
    sc = roof_scene()
    out = render(sc, RenderSettings(mode=mode, samples=4, max_depth=1, seed=3))
    img = out.image[..., 0]
    expect = _expected_roof()
    # shadow rays: a point under the roof's centre sees 1 - F = 0.79 of the sky
    assert expect.mean() == pytest.approx(KD * L_SKY * (1 - roof_ff(0, 0)), rel=0.02)
    assert 0.15 < roof_ff(0, 0) < 0.3
    z = _z(img, out.passes["Variance"][..., 0], expect)
    assert abs(z) < 4.0, (img.mean(), expect.mean(), z)
    assert img.mean() == pytest.approx(expect.mean(), rel=0.01)
    assert out.stats["raytree"]["world_samples"] == 16
    assert out.stats["shadow_rays"] >= 64 * 4 * 16
    assert any("shadow ray each" in s for s in out.stats["left_out"])
    # off: the classic unoccluded ambient ka·Ia, exactly, with no shadow rays
    off = render(sc, RenderSettings(mode=mode, samples=4, max_depth=1,
                                    options={"world_shadows": False}))
    np.testing.assert_allclose(off.image[..., 0], KD * L_SKY, rtol=1e-5)
    assert off.stats["shadow_rays"] == 0
    assert any("world_shadows off" in s for s in off.stats["left_out"])


def test_unoccluded_uniform_sky_is_exact_and_noise_free():
    # the cosine lobe alone for a uniform world: an open flat floor gets L exactly
    sc = roof_scene()
    sc.vertices[4:] += np.float32(100.0)                  # the roof moved far away
    out = render(sc, RenderSettings(mode="WHITTED", samples=2, max_depth=1))
    np.testing.assert_allclose(out.image[..., 0], KD * L_SKY, rtol=1e-5)


# ---------------------------------------------------------------- an environment with a sun
H_ENV, W_ENV = 32, 64
SUN = (26, 10, 400.0)          # texel row, column (2 x 2 texels), radiance: high in the sky


def sky_with_sun():
    v = (np.arange(H_ENV) + 0.5) / H_ENV
    img = np.ones((H_ENV, W_ENV, 4), np.float32)
    img[..., 0] = 0.2 + 0.3 * v[:, None]
    img[..., 1] = 0.25 + 0.3 * v[:, None]
    img[..., 2] = 0.3 + 0.5 * v[:, None]
    r, c, L = SUN
    img[r:r + 2, c:c + 2, :3] = L
    return img


def env_world():
    return {"nodes": {
        "env": {"type": "TEX_ENVIRONMENT",
                "params": {"image": 0, "projection": "EQUIRECTANGULAR", "interpolation": "Closest"},
                "inputs": {}},
        "bg": {"type": "BACKGROUND", "params": {}, "inputs": {"Color": ["env", "Color"], "Strength": 1.0}}},
        "output": {"Surface": ["bg", "Background"]}}


def floor_irradiance_over_pi(img):
    """(1/π) ∫ L cos θ dω over the upper hemisphere of the piecewise-constant image
    (row r spans θ from π(1 - (r+1)/H) to π(1 - r/H): v = 1 - θ/π, +Z the top row)."""
    tot = np.zeros(3)
    for r in range(H_ENV):
        t0 = math.pi * (1 - (r + 1) / H_ENV)
        t1 = min(math.pi * (1 - r / H_ENV), math.pi / 2)
        if t0 >= math.pi / 2:
            continue
        ring = (math.sin(t1) ** 2 - math.sin(t0) ** 2) / 2 * (2 * math.pi / W_ENV)
        tot += img[r, :, :3].sum(axis=0) * ring
    return tot / math.pi


def env_floor_scene(res=-1):
    floor = quad([-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0])
    v, t, m = _mesh([(floor, 0)])
    mats = Materials.make(1, kd=[[KD] * 3], ka=[[KD] * 3], specular=[0.0], roughness=[0.0])
    cam = Camera(width=8, height=8, kind=CAMERA_ORTHO, ortho_scale=1.0,
                 matrix=look_at([0, 0, 1], [0, 0, 0], up=(0, 1, 0)), clip_start=0.0, clip_end=10.0)
    spec = ImageSpec(name="sky", pixels=sky_with_sun(), colorspace="Linear Rec.709", alpha_mode="STRAIGHT")
    return Scene(vertices=v, triangles=t, material=m, materials=mats, lights=Lights.empty(), camera=cam,
                 world_shader=env_world(), images=[spec], world_map_resolution=res)


@pytest.mark.parametrize("mode", ["WHITTED", "DISTRIBUTED"])
def test_environment_with_a_sun_matches_its_quadrature(mode):
    expect = KD * floor_irradiance_over_pi(sky_with_sun())
    assert expect[0] > 3 * KD * 0.5, "the sun dominates the floor's light"   # the sky alone < 0.5
    out = render(env_floor_scene(), RenderSettings(mode=mode, samples=4, max_depth=1, seed=5))
    img, var = out.image[..., :3], out.passes["Variance"]
    for c in range(3):
        z = _z(img[..., c], var[..., c], np.full(1, expect[c]))
        assert abs(z) < 4.0, (c, img[..., c].mean(), expect[c], z)
    assert img.mean(axis=(0, 1)) == pytest.approx(expect, rel=0.03)
    assert any("balance heuristic" in s for s in out.stats["left_out"])
    # the map finds the sun: the lobe alone (no map) is unbiased but much noisier
    lobe = render(env_floor_scene(res=0), RenderSettings(mode=mode, samples=4, max_depth=1, seed=5))
    assert any("cosine-lobe samples" in s for s in lobe.stats["left_out"])
    s_map = np.sqrt(var[..., 0].mean())
    s_lobe = np.sqrt(lobe.passes["Variance"][..., 0].mean())
    assert s_map < 0.3 * s_lobe, (s_map, s_lobe)
    assert np.isfinite(lobe.image).all()
