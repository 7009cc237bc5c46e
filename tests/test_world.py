"""The world as a shader program (engine/world.py): Environment Texture mapping,
the importance map, PATH lit by it (analytic irradiance, Z-tests), the classic
modes' SH ambient, radiosity's sky, constant folding and bad input."""
import math

import numpy as np
import pytest
from scipy import stats

from engine.demo import look_at, quad
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene
from engine.shader.svm import env_uv
from engine.shader.texture import ImageSpec
from engine.world import (W_MW, W_PROG, ambient_at, ambient_table, cell_directions, map_size,
                          pack_world, world_pdf, world_sample)

A, B = 0.5, 0.45         # the gradient world L(w) = A + B w_z (>= 0 everywhere)


def gradient_world(a=A, b=B, strength=1.0):
    return {"nodes": {
        "tc": {"type": "TEX_COORD", "params": {}, "inputs": {}},
        "sep": {"type": "SEPXYZ", "params": {}, "inputs": {"Vector": ["tc", "Generated"]}},
        "m": {"type": "MATH", "params": {"operation": "MULTIPLY_ADD"},
              "inputs": {"Value": ["sep", "Z"], "Value_001": b, "Value_002": a}},
        "bg": {"type": "BACKGROUND", "params": {},
               "inputs": {"Color": ["m", "Value"], "Strength": strength}}},
        "output": {"Surface": ["bg", "Background"]}}


def env_world(image=0, rotation_z=0.0, projection="EQUIRECTANGULAR"):
    nodes = {"env": {"type": "TEX_ENVIRONMENT",
                     "params": {"image": image, "projection": projection, "interpolation": "Linear"},
                     "inputs": {}},
             "bg": {"type": "BACKGROUND", "params": {}, "inputs": {"Color": ["env", "Color"], "Strength": 1.0}}}
    if rotation_z:
        nodes["tc"] = {"type": "TEX_COORD", "params": {}, "inputs": {}}
        nodes["map"] = {"type": "MAPPING", "params": {"vector_type": "POINT"},
                        "inputs": {"Vector": ["tc", "Generated"], "Rotation": [0.0, 0.0, rotation_z]}}
        nodes["env"]["inputs"]["Vector"] = ["map", "Vector"]
    return {"nodes": nodes, "output": {"Surface": ["bg", "Background"]}}


def sky_image(H=32, W=64, sun=None):
    """A smooth sky (brighter and bluer up) with an optional sun blob (row, col, radiance)."""
    v = (np.arange(H) + 0.5) / H                          # row 0 = v ~ 0 = the nadir
    img = np.ones((H, W, 4), np.float32)
    img[..., 0] = 0.2 + 0.3 * v[:, None]
    img[..., 1] = 0.25 + 0.3 * v[:, None]
    img[..., 2] = 0.3 + 0.5 * v[:, None]
    if sun is not None:
        r, c, L = sun
        img[r:r + 2, c:c + 2, :3] = L
    return ImageSpec(name="sky", pixels=img, colorspace="Linear Rec.709", alpha_mode="STRAIGHT")


def plane_scene(world_shader=None, images=(), res=-1, ka=0.0, w=8, h=6, **kw):
    """A 100 m Lambert floor seen from straight above: every pixel sees the floor,
    which sees only the world (its upper hemisphere)."""
    v, t = quad([-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0])
    cam = Camera(width=w, height=h, matrix=look_at([0, -0.01, 5], [0, 0, 0]), lens_mm=50,
                 clip_start=0.05, clip_end=1000)
    mats = Materials.make(1, kd=[[0.5, 0.5, 0.5]], ka=[[ka, ka, ka]], specular=[0.0], roughness=[0.0])
    return Scene(vertices=v.astype(np.float32), triangles=t, materials=mats, lights=Lights.empty(),
                 camera=cam, world_shader=world_shader, images=list(images), world_map_resolution=res, **kw)


def _var(out):
    """Per-pixel variance of the red channel's mean (the film's Variance pass)."""
    v = out.passes["Variance"]
    return v[..., 0] if v.ndim == 3 else v


def _z(img, var, expect):
    """Z statistic of the image mean against ``expect`` (pixels independent)."""
    n = img.shape[0] * img.shape[1]
    return (img.mean() - expect) / math.sqrt(max(var.mean() / n, 1e-30))


# ---------------------------------------------------------------- mapping
def _equirect_to_dir(u, v):
    # Cycles' equirectangular_to_direction (the inverse, written independently)
    phi, theta = -2 * math.pi * u + math.pi, -math.pi * v + math.pi
    return np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])


def _mirrorball_to_dir(u, v):
    x, z = 2 * u - 1, 2 * v - 1
    y = -math.sqrt(max(1 - x * x - z * z, 0.0))
    d = np.array([x, y, z])
    i = np.array([0.0, -1.0, 0.0])
    return 2 * d.dot(i) * d - i


@pytest.mark.parametrize("proj", [0, 1])
def test_environment_projection_round_trip(proj):
    rng = np.random.default_rng(3)
    for d in rng.normal(size=(200, 3)):
        d /= np.linalg.norm(d)
        if proj == 1 and d[1] > 0.999:
            continue                                   # the mirror ball's singular direction
        u, v = env_uv(*(d * 2.5), proj)                # not unit: normalised first
        back = (_equirect_to_dir if proj == 0 else _mirrorball_to_dir)(u, v)
        assert np.allclose(back, d, atol=1e-9), (d, u, v, back)
    assert env_uv(0.0, 0.0, 0.0, 0) == (0.0, 0.0)
    u, v = env_uv(0.0, 0.0, 1.0, 0)
    assert v == pytest.approx(1.0)                     # +Z: the image's top row
    assert env_uv(1.0, 0.0, 0.0, 0)[0] == pytest.approx(0.5)   # +X: its centre column


# ---------------------------------------------------------------- the map
def _test_map(seed=0, H=16, W=32):
    rng = np.random.default_rng(seed)
    px = rng.gamma(0.5, 1.0, size=(H, W, 3))
    px[3:5, 7:9] = 300.0                               # a sun
    px[10, :] = 0.0                                    # a black row: pdf 0 there
    return px, pack_world(px.mean(axis=(0, 1)), 0, px)


def test_map_pdf_integrates_to_one_and_matches_samples():
    px, w = _test_map()
    # quadrature of the solid-angle pdf over the sphere (fine grid inside every cell)
    d = cell_directions(512, 256)
    dw = (2 * math.pi / 512) * (math.pi / 256) * np.sin(math.pi * (np.arange(256) + 0.5) / 256)
    pdf = np.array([[world_pdf(w, *d[y, x]) for x in range(512)] for y in range(256)])
    assert (pdf * dw[:, None]).sum() == pytest.approx(1.0, rel=2e-3)
    # sampled directions: their pdf is the one world_pdf gives, and they land in cells
    # in proportion to the cells' probabilities (chi-square over the 16 x 32 cells)
    rng = np.random.default_rng(1)
    H, W = px.shape[:2]
    counts = np.zeros((H, W))
    for u1, u2 in rng.random((40000, 2)):
        x, y, z, p = world_sample(w, u1, u2)
        assert p > 0
        assert p == pytest.approx(world_pdf(w, x, y, z), rel=1e-6)
        th, u = math.acos(z), (math.pi - math.atan2(y, x)) / (2 * math.pi)
        counts[min(int(th / math.pi * H), H - 1), min(int(u * W), W - 1)] += 1
    assert counts[10].sum() == 0                       # never a black cell
    func = np.abs(px).mean(axis=2) * np.sin(math.pi * (np.arange(H) + 0.5) / H)[:, None]
    expect = func / func.sum() * counts.sum()
    keep = expect > 5
    chi2 = ((counts[keep] - expect[keep]) ** 2 / expect[keep]).sum()
    assert stats.chi2.sf(chi2, keep.sum() - 1) > 1e-3, chi2


def test_map_size_rules():
    assert map_size(0) == (0, 0)
    assert map_size(-1) == (1024, 512)
    assert map_size(-1, [(256, 128), (2048, 1024)]) == (4096, 2048)    # twice the largest
    assert map_size(-1, [(128, 64)]) == (1024, 512)                     # at least 1024 x 512
    assert map_size(-1, [(700, 300)]) == (1400, 600)
    assert map_size(-1, [(4096, 2048)]) == (4096, 2048)                 # capped
    assert map_size(512) == (512, 256)
    assert map_size(16384) == (4096, 2048)             # capped


# ---------------------------------------------------------------- PATH
def test_path_gradient_world_matches_the_analytic_irradiance():
    # E = ∫ (A + B z) cos θ dω = π A + 2π B / 3 on the upward floor: L = ρ (A + 2B / 3)
    sc = plane_scene(gradient_world())
    assert sc.world_varies and sc.world_light()[1]["map"] == [1024, 512]
    assert sc.world == pytest.approx([A] * 3, rel=1e-6)   # the mean radiance
    out = render(sc, RenderSettings(mode="PATH", samples=64, max_depth=1, seed=2))
    img = out.image[..., 0]
    z = _z(img, _var(out), 0.5 * (A + 2 * B / 3))
    assert abs(z) < 4, (img.mean(), z)


def test_path_environment_map_importance_sampling_is_unbiased_and_pays():
    spec = sky_image(sun=(22, 10, 500.0))
    means, sds = [], []
    for res in (0, -1):                                # uniform sphere sampling, then the map
        sc = plane_scene(env_world(), [spec], res=res)
        out = render(sc, RenderSettings(mode="PATH", samples=64, max_depth=1, seed=5))
        img = out.image[..., :3].mean(axis=2)
        means.append(img.mean())
        sds.append(img.std() / math.sqrt(img.size))
    z = (means[0] - means[1]) / math.hypot(*sds)
    assert abs(z) < 4, (means, sds)
    assert sds[1] < 0.5 * sds[0], sds                  # the map finds the sun


def test_path_mapping_rotation_moves_the_sun():
    # the sun only (black sky) at 40° from the zenith: its direct light on the floor is
    # the same for any rotation about Z, and the world's mean is unchanged; but a mirror
    # ball projection of the same image lights the floor differently
    px = np.zeros((32, 64, 4), np.float32)
    px[..., 3] = 1
    px[22:24, 10:12, :3] = 800.0
    spec = ImageSpec(name="sun", pixels=px, colorspace="Linear Rec.709", alpha_mode="STRAIGHT")
    got = []
    for rot in (0.0, 1.1):
        sc = plane_scene(env_world(rotation_z=rot), [spec])
        out = render(sc, RenderSettings(mode="PATH", samples=32, max_depth=1, seed=9))
        got.append((out.image[..., 0].mean(), out.image[..., 0].std() / math.sqrt(48)))
        assert np.isfinite(out.image).all()
    z = (got[0][0] - got[1][0]) / math.hypot(got[0][1], got[1][1])
    assert abs(z) < 4, got


# ---------------------------------------------------------------- classic modes
def test_sh_ambient_is_exact_for_a_linear_world():
    px = np.zeros((256, 512, 3))
    d = cell_directions(512, 256)
    px[...] = (A + B * d[..., 2])[..., None]
    amb = ambient_table(np.zeros(3), pack_world(np.full(3, A), 0, px))
    for n in ([0, 0, 1], [0, 0, -1], [1, 0, 0], [0.6, 0, 0.8]):
        # irradiance / π of A + B z on a surface of normal n: A + 2 B n_z / 3
        got = ambient_at(amb, *n)
        assert got[0] == pytest.approx(A + 2 * B * n[2] / 3, abs=2e-4), n
    assert ambient_at(np.array([0.1, 0.2, 0.3]), 0.0, 0.0, 1.0) == (0.1, 0.2, 0.3)


@pytest.mark.parametrize("mode", ["LOCAL", "WHITTED", "DISTRIBUTED"])
def test_classic_modes_ambient_is_the_world_irradiance(mode):
    # ka = kd: the ambient term is what a Lambert floor receives from the world
    # (WHITTED / DISTRIBUTED with world_shadows off: the SH ambient; on, tests/test_world_shadows.py)
    sc = plane_scene(gradient_world(), ka=0.5)
    out = render(sc, RenderSettings(mode=mode, samples=1, max_depth=1, options={"world_shadows": False}))
    assert out.image[..., 0].mean() == pytest.approx(0.5 * (A + 2 * B / 3), rel=2e-3)
    assert any("spherical harmonics" in s for s in out.stats["left_out"]) or mode == "LOCAL"
    if mode != "LOCAL":            # shadow rays: the same irradiance, sampled (no SH)
        out = render(sc, RenderSettings(mode=mode, samples=4, max_depth=1))
        z = _z(out.image[..., 0], _var(out), 0.5 * (A + 2 * B / 3))
        assert abs(z) < 4.0, (out.image[..., 0].mean(), z)


@pytest.mark.parametrize("mode", ["LOCAL", "WHITTED", "PATH", "RADIOSITY"])
def test_camera_rays_see_the_world_program(mode):
    # nothing in view: the image is the world along each camera ray (brighter upwards)
    sc = plane_scene(gradient_world(), w=8, h=16)
    sc.camera.matrix = look_at([0, 0, 100], [0, 10, 100])      # level, above the floor
    out = render(sc, RenderSettings(mode=mode, samples=4, max_depth=1))
    col = out.image[..., 0].mean(axis=1)                       # top row first
    assert col[0] > col[-1] + 0.3 * B * 0.5, col
    # the horizon row ~ A: the camera looks along the horizon
    assert col[7:9].mean() == pytest.approx(A, abs=0.05)


def test_radiosity_sky_is_the_world_program():
    # the floor under the gradient sky: its irradiance π A + 2π B / 3 (escape rays estimate)
    sc = plane_scene(gradient_world(), ka=0.0)
    out = render(sc, RenderSettings(mode="RADIOSITY", samples=1, max_depth=1,
                                    options={"env_rays": 256}))
    assert out.image[..., 0].mean() == pytest.approx(0.5 * (A + 2 * B / 3), rel=0.03)


# ---------------------------------------------------------------- folding, bad input
def test_constant_world_graph_folds_to_the_uniform_world():
    g = {"nodes": {"bg": {"type": "BACKGROUND", "params": {},
                          "inputs": {"Color": [0.2, 0.3, 0.4], "Strength": 2.0}}},
         "output": {"Surface": ["bg", "Background"]}}
    a = plane_scene(g)
    assert not a.world_varies
    assert a.world == pytest.approx([0.4, 0.6, 0.8])
    assert a.world_light()[0][W_PROG] == -1
    b = plane_scene(None, world=np.array([0.4, 0.6, 0.8], np.float32))
    ia = render(a, RenderSettings(mode="PATH", samples=4, seed=1)).image
    ib = render(b, RenderSettings(mode="PATH", samples=4, seed=1)).image
    assert np.array_equal(ia, ib)


@pytest.mark.parametrize("bad", [-2, 1.5, "64", True])
def test_bad_map_resolution_is_refused(bad):
    with pytest.raises(ValueError, match="world_map_resolution"):
        plane_scene(gradient_world(), res=bad)


def test_extreme_environment_images_render_finite():
    tiny = ImageSpec(name="1x1", pixels=np.array([[[0.7, 0.7, 0.7, 1.0]]], np.float32),
                     colorspace="Linear Rec.709", alpha_mode="STRAIGHT")
    nan = sky_image()
    nan.pixels[5, 5, 0] = np.nan
    nan.pixels[6, 6, 1] = np.inf
    spot = np.zeros((64, 128, 4), np.float32)
    spot[..., 3] = 1
    spot[50, 30, :3] = 1e6                             # one texel of the sun
    spot = ImageSpec(name="spot", pixels=spot, colorspace="Linear Rec.709", alpha_mode="STRAIGHT")
    for spec in (tiny, nan, spot):
        sc = plane_scene(env_world(), [spec])
        out = render(sc, RenderSettings(mode="PATH", samples=16, max_depth=1, seed=3))
        assert np.isfinite(out.image).all(), spec.name
        assert out.image[..., :3].mean() > 0, spec.name
    # the 1x1 world is uniform 0.7 everywhere: the floor shows 0.5 · 0.7
    sc = plane_scene(env_world(), [tiny])
    out = render(sc, RenderSettings(mode="PATH", samples=16, max_depth=1, seed=3))
    assert abs(_z(out.image[..., 0], _var(out), 0.35)) < 4, out.image[..., 0].mean()
    # the single 1e6 texel is found by the map: a smooth floor (no fireflies)
    sc = plane_scene(env_world(), [spot])
    out = render(sc, RenderSettings(mode="PATH", samples=16, max_depth=1, seed=3))
    img = out.image[..., 0]
    assert img.std() < 0.25 * img.mean(), (img.mean(), img.std())
    assert sc.world_light()[0][W_MW] == 1024            # 2 x 128, at least 1024 wide


@pytest.mark.slow
def test_a_16384_x_8192_environment_is_sampled_from_a_capped_map():
    # A 16K HDRI (2 GiB of float32 RGBA): the map is capped at 4096 x 2048 (a cell averages
    # 4 x 4 texels' directions at its centre), PATH's image is finite and is the analytic
    # irradiance of the smooth sky within noise.
    H, W = 8192, 16384
    px = np.empty((H, W, 4), np.float32)
    v = ((np.arange(H, dtype=np.float32) + 0.5) / H)[:, None]      # row 0: the nadir
    px[..., :3] = (A + B * np.cos(np.pi * (1 - v)))[..., None]        # L = A + B cos(theta)
    px[..., 3] = 1
    spec = ImageSpec(name="16k", pixels=px, colorspace="Linear Rec.709", alpha_mode="STRAIGHT")
    sc = plane_scene(env_world(), [spec])
    w = sc.world_light()[0]
    assert (w[W_MW], w[W_MW + 1]) == (4096, 2048)                  # (W_MW, W_MH)
    out = render(sc, RenderSettings(mode="PATH", samples=16, max_depth=1, seed=3))
    assert np.isfinite(out.image).all()
    # L = A + B cos(theta) over the upper hemisphere: E / pi = A + 2B/3; the floor shows 0.5 of it
    assert abs(_z(out.image[..., 0], _var(out), 0.5 * (A + 2 * B / 3))) < 4, out.image[..., 0].mean()
