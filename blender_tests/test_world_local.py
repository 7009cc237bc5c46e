"""LOCAL lit by an HDRI world against Cycles' direct world light (issue #16).

The classic modes' ambient term, made directional: a Lambert surface with
ka = kd receives ka · Ia(N), Ia the irradiance of the world's order-2
spherical-harmonic projection / π (engine/world.py).  Cycles with
``max_bounces = 0`` renders exactly the unoccluded direct world light on a
lone convex object, so the two must agree on a diffuse sphere up to the SH's
truncation error.

The scene, built as a user would: a smooth UV sphere (Diffuse BSDF, 0.8) alone,
a World of Environment Texture ← Mapping (30° about Z) ← Texture Coordinate
Generated, an equirectangular EXR written by the test (a sky brighter and
bluer upwards, varying with azimuth, over a darker ground), seen by a camera
that frames the sphere.  Compared on the pixels that see the sphere's inside
(a pixel's filter footprint clear of the silhouette): the mean within
MEAN_TOL (2 %, the issue's target) and every 4×4 block within BLOCK_TOL.

A sharp sun is what order-2 SH cannot carry exactly: the same sphere with a
5×5-texel sun of radiance 50 is measured too, with a looser block bound
(SUN_BLOCK_TOL).  Measured (2026-12-24, bpy 5.0.1, 4 × 256 Cycles samples):
smooth sky mean 1.0011 × Cycles, 13 interior blocks within 0.82 %; with the
sun mean 1.0000 ×, blocks within 2.6 % (irradiance is a low-pass of radiance:
the cosine lobe's SH coefficients fall as l^-2.5, so order 2 leaves little).
"""
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

import addon_helpers as H  # noqa: E402
from reference.cycles import configure_cycles, render_bpy  # noqa: E402
from test_shader_closures import Nodes, sphere  # noqa: E402
from test_world_env import env_world  # noqa: E402

RES = 32
HDR_W, HDR_H = 128, 64
MEAN_TOL = 0.02
BLOCK_TOL = 0.02
SUN_BLOCK_TOL = 0.05           # the SH of a sharp sun (module doc: measured 2.6 %)
CYCLES_SAMPLES, SEEDS = 256, (1, 2, 3, 4)


def sky(sun=False):
    """(H, W, 4) float32, top row the zenith: sky (0.3, 0.45, 0.8) + sin(elev)(0.6, 0.9, 1.6),
    ground (0.12, 0.1, 0.08) fading in over 10° below the horizon, × (1 + 0.3 cos azimuth)."""
    i = np.arange(HDR_H)[:, None] + 0.5
    j = np.arange(HDR_W)[None, :] + 0.5
    elev = (0.5 - i / HDR_H) * math.pi
    azim = (0.5 - j / HDR_W) * 2.0 * math.pi
    t = np.sin(np.maximum(elev, 0.0))[..., None]
    top = np.array([0.3, 0.45, 0.8]) + t * np.array([0.6, 0.9, 1.6])
    g = np.clip(-elev / math.radians(10.0), 0.0, 1.0)[..., None]
    below = np.array([0.3, 0.45, 0.8]) + g * (np.array([0.12, 0.1, 0.08]) - np.array([0.3, 0.45, 0.8]))
    rgb = np.where((elev >= 0)[..., None], top, below) * (1.0 + 0.3 * np.cos(azim))[..., None]
    rgb = np.broadcast_to(rgb, (HDR_H, HDR_W, 3)).copy()
    if sun:
        r0 = int(round((0.5 - math.radians(40.0) / math.pi) * HDR_H - 0.5))
        rgb[r0 - 2:r0 + 3, 93:98] = np.array([1.0, 0.85, 0.6]) * 50.0
    return np.dstack([rgb, np.ones((HDR_H, HDR_W))]).astype(np.float32)


def build(tmp_path, sun):
    from engine.imageio import write_exr
    sc = bpy.context.scene
    sc.render.resolution_x = sc.render.resolution_y = RES
    sc.render.resolution_percentage = 100
    H.camera(location=(0.0, -3.0, 0.9), rotation=(math.radians(85.0), 0.0, 0.0), lens=60.0)
    path = tmp_path / ("sun.exr" if sun else "sky.exr")
    write_exr(str(path), sky(sun))
    env_world(str(path), strength=1.0, scene=sc)
    n = Nodes("diffuse")
    ob = sphere(n.surface(n.new("ShaderNodeBsdfDiffuse", Color=(0.8, 0.8, 0.8), Roughness=0.0)))
    ob.location.z = 0.68
    return sc


def render_cycles(sc):
    imgs = []
    for s in SEEDS:
        configure_cycles(sc, CYCLES_SAMPLES, seed=s, max_bounces=0, filter="BLACKMAN_HARRIS",
                         filter_width=1.5)
        imgs.append(render_bpy(sc)[..., :3].astype(np.float64))
    return np.mean(imgs, axis=0)


def render_local(sc):
    import engine
    from addon.engine import make_render_settings
    from addon.export import export_scene
    from addon.properties import settings_dict
    sc.render.engine = "ILLUM"
    s = sc.illum
    s.mode, s.shading, s.samples, s.seed = "LOCAL", "PHONG", 16, 1
    s.filter_type, s.filter_width = "BLACKMAN_HARRIS", 1.5
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    return engine.render(scene, make_render_settings(engine, settings_dict(s)))


def inside(out):
    """Pixels whose 3×3 neighbourhood all see the sphere (the filter footprint clear of the sky)."""
    d = out.passes["Depth"][..., 0]
    hit = np.isfinite(d) & (d > 0) & (d < 1e9)
    m = hit.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            m &= np.roll(np.roll(hit, dy, 0), dx, 1)
    m[[0, -1], :] = m[:, [0, -1]] = False
    return m


def compare(tmp_path, sun):
    sc = build(tmp_path, sun)
    ref = render_cycles(sc)
    out = render_local(sc)
    img = out.image[..., :3].astype(np.float64)
    m = inside(out)
    assert m.sum() > 150, m.sum()
    ratio = img[m].mean() / ref[m].mean()
    blocks = []
    for y in range(0, RES, 4):
        for x in range(0, RES, 4):
            b = m[y:y + 4, x:x + 4]
            if b.all():
                blocks.append(img[y:y + 4, x:x + 4].mean() / ref[y:y + 4, x:x + 4].mean())
    return ratio, np.array(blocks), out


def test_local_hdri_sphere_matches_cycles_direct_world_light(empty_scene, tmp_path):
    ratio, blocks, out = compare(tmp_path, sun=False)
    assert out.stats["mode"] == "LOCAL"
    assert abs(ratio - 1) < MEAN_TOL, (ratio, blocks)
    assert len(blocks) >= 10 and np.abs(blocks - 1).max() < BLOCK_TOL, (ratio, blocks)


def test_local_hdri_sun_is_what_order_2_sh_gives(empty_scene, tmp_path):
    # a 5x5-texel sun of radiance 50: the mean is carried by the SH's DC and linear terms,
    # the terminator's shape by order 2 only approximately
    ratio, blocks, _ = compare(tmp_path, sun=True)
    assert abs(ratio - 1) < MEAN_TOL, (ratio, blocks)
    assert len(blocks) >= 10 and np.abs(blocks - 1).max() < SUN_BLOCK_TOL, (ratio, blocks)
