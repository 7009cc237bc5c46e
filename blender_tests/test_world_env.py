"""The World's node tree reaches the engine as a shader graph (issue #16, world part).

* export: worlds built the way users build them in the UI (Environment
  Texture ← Mapping ← Texture Coordinate Generated; a plain Background colour;
  a Mix Shader of two Backgrounds by Light Path Is Camera Ray; no world) →
  the graph description (engine/shader/README.md §1), the scene's one image
  list (the world's Environment Texture beside the materials' Image
  Textures), the fallback colour and ``world_map_resolution`` for Cycles'
  three importance-sampling methods;
* contract: an HDRI-lit scene (an equirectangular EXR written by the test: a
  smooth sky gradient over a dark ground and one warm "sun" of 5×5 texels,
  radiance 50, at 40° elevation; rotated 30° about Z by a Mapping node; a
  diffuse sphere, a Principled metal sphere of roughness 0.3, a ground plane
  with a new material's default Principled BSDF, a camera seeing sky and
  ground) rendered by illum PATH
  (as the add-on runs it) and by Cycles (configured for comparability, 8
  seeds), compared as test_shader_closures.py compares closures — the same
  render helpers and engine.stattest.block_test (4×4 block means, both
  variances, Šidák-corrected, ≥ 99.75 % of blocks) — and by the image mean
  (illum / Cycles within MEAN_TOL); the Mapping's rotation left out for illum
  must fail the same comparison (its power);
* the same scene saved as a .blend and rendered by ``illum render FILE.blend``
  (the CLI in a subprocess): finite, and the sky gradient visible (a uniform
  world, the old fallback, gives top rows equal to the rows at the horizon).
"""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

import addon_helpers as H  # noqa: E402
from addon.export import image as IM  # noqa: E402
from addon.export import material as MT  # noqa: E402
from addon.export import world as W  # noqa: E402
from engine.render import available_modes  # noqa: E402
from engine.stattest import block_test  # noqa: E402
from test_shader_closures import Nodes, render_cycles, render_illum, sphere  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HDR_W, HDR_H = 128, 64
SUN_RADIANCE = 50.0
SUN_COLOR = (1.0, 0.85, 0.6)
SUN_ELEVATION = 40.0            # degrees
SUN_COLUMN = 95                 # image column (u ≈ 0.75): azimuth -90° in the map, -120° in the world
MAPPING_Z = 30.0                # degrees, the Mapping node's rotation about Z
STRENGTH = 2.0
RES = (64, 48)
MEAN_TOL = 0.02                 # |mean(illum) / mean(Cycles) - 1|
CASE = dict(name="world_hdri", bounces=4, illum_samples=512, cycles_samples=128)


# ------------------------------------------------------------------ the HDRI
def sky_hdr():
    """(HDR_H, HDR_W, 4) float32 equirectangular radiance, top row first (the zenith).

    Sky above the horizon: (0.3, 0.45, 0.8) + sin(elevation) · (0.6, 0.9, 1.6), times
    1 + 0.3 cos(azimuth) (so that the Mapping rotation matters everywhere); below it a
    ground colour fading from the horizon's over 10°; one 5×5-texel sun of SUN_RADIANCE.
    """
    i = np.arange(HDR_H)[:, None] + 0.5
    j = np.arange(HDR_W)[None, :] + 0.5
    elev = (0.5 - i / HDR_H) * math.pi                              # Cycles: v = 0.5 + elev / π
    azim = (0.5 - j / HDR_W) * 2.0 * math.pi                        # u = 0.5 - atan2(y, x) / 2π
    t = np.sin(np.maximum(elev, 0.0))[..., None]
    sky = np.array([0.3, 0.45, 0.8]) + t * np.array([0.6, 0.9, 1.6])
    ground = np.array([0.12, 0.1, 0.08])
    g = np.clip(-elev / math.radians(10.0), 0.0, 1.0)[..., None]
    horizon = np.array([0.3, 0.45, 0.8])
    below = horizon + g * (ground - horizon)
    rgb = np.where((elev >= 0)[..., None], sky, below) * (1.0 + 0.3 * np.cos(azim))[..., None]
    rgb = np.broadcast_to(rgb, (HDR_H, HDR_W, 3)).copy()
    r0 = int(round((0.5 - math.radians(SUN_ELEVATION) / math.pi) * HDR_H - 0.5))
    rgb[r0 - 2:r0 + 3, SUN_COLUMN - 2:SUN_COLUMN + 3] = np.array(SUN_COLOR) * SUN_RADIANCE
    out = np.dstack([rgb, np.ones((HDR_H, HDR_W))]).astype(np.float32)
    assert np.isfinite(out).all()
    return out


def write_hdr(path):
    from engine.imageio import write_exr
    px = sky_hdr()
    write_exr(str(path), px)
    return str(path), px


def new_world(name="World"):
    w = bpy.data.worlds.new(name)
    if bpy.app.version < (5, 0, 0):
        w.use_nodes = True
    return w


def env_world(image_path, strength=STRENGTH, scene=None):
    """Environment Texture ← Mapping (rotation Z) ← Texture Coordinate Generated → Background,
    as a user wires it in the Shading editor's World view."""
    w = new_world("HDRI")
    nt = w.node_tree
    bg = nt.nodes["Background"]
    bg.inputs["Strength"].default_value = strength
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(str(image_path))
    mp = nt.nodes.new("ShaderNodeMapping")
    mp.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(MAPPING_Z))
    tc = nt.nodes.new("ShaderNodeTexCoord")
    nt.links.new(tc.outputs["Generated"], mp.inputs["Vector"])
    nt.links.new(mp.outputs["Vector"], env.inputs["Vector"])
    nt.links.new(env.outputs["Color"], bg.inputs["Color"])
    (scene or bpy.context.scene).world = w
    return w, env, mp, tc


def export_world(w, images=None):
    warnings = []
    images = images if images is not None else IM.ImageTable(warnings)
    return W.export(w, images, warnings), images, warnings


# ------------------------------------------------------------------ export
def test_environment_world_graph(empty_scene, tmp_path):
    path, px = write_hdr(tmp_path / "sky.exr")
    w, env, mp, tc = env_world(path)
    got, images, warnings = export_world(w)
    g = got.graph
    assert warnings == []
    assert g["output"] == {"Surface": ["Background", "Background"]}
    assert set(g["nodes"]) == {"Background", env.name, mp.name, tc.name}
    bg = g["nodes"]["Background"]
    assert bg["type"] == "BACKGROUND"
    assert bg["inputs"] == {"Color": [env.name, "Color"], "Strength": STRENGTH}
    e = g["nodes"][env.name]
    assert e["type"] == "TEX_ENVIRONMENT"
    assert e["params"] == {"image": 0, "interpolation": "Linear", "projection": "EQUIRECTANGULAR"}
    assert e["inputs"] == {"Vector": [mp.name, "Vector"]}
    m = g["nodes"][mp.name]
    assert m["type"] == "MAPPING" and m["params"] == {"vector_type": "POINT"}
    assert m["inputs"]["Vector"] == [tc.name, "Generated"]
    np.testing.assert_allclose(m["inputs"]["Rotation"], [0, 0, math.radians(MAPPING_Z)], atol=1e-7)
    np.testing.assert_allclose(m["inputs"]["Location"], [0, 0, 0])
    np.testing.assert_allclose(m["inputs"]["Scale"], [1, 1, 1])
    assert g["nodes"][tc.name] == {"type": "TEX_COORD", "inputs": {},
                                   "params": {"from_instancer": False, "object": None}}
    specs = images.specs()
    assert len(specs) == 1 and not specs[0].missing
    np.testing.assert_allclose(specs[0].pixels[..., :3], px[::-1, :, :3], rtol=1e-6)   # rows bottom-up
    # fallback: the linked Colour's own value (Blender's 0.05 grey) × Strength 2
    np.testing.assert_allclose(got.color, [0.1, 0.1, 0.1], rtol=1e-6)
    assert got.color.dtype == np.float32 and got.color.shape == (3,)


@pytest.mark.parametrize("method, res, want", [("AUTOMATIC", 512, -1), ("MANUAL", 256, 256),
                                                ("NONE", 512, 0)])
def test_world_map_resolution(empty_scene, method, res, want):
    w = H.world((0.5, 0.5, 0.5))
    w.cycles.sampling_method, w.cycles.sample_map_resolution = method, res
    assert export_world(w)[0].map_resolution == want


def test_plain_background_world(empty_scene):
    w = H.world((0.5, 0.25, 0.125), strength=2.0)
    got, images, warnings = export_world(w)
    assert warnings == [] and images.specs() == []
    assert got.graph == {"nodes": {"Background": {"type": "BACKGROUND", "params": {},
                                                  "inputs": {"Color": [0.5, 0.25, 0.125, 1.0],
                                                             "Strength": 2.0}}},
                         "output": {"Surface": ["Background", "Background"]}}
    np.testing.assert_allclose(got.color, [1.0, 0.5, 0.25], rtol=1e-6)
    assert got.map_resolution == -1                       # Cycles' default: Automatic


def test_mix_of_backgrounds_by_light_path(empty_scene):
    """Camera rays see one Background, every other ray the other (the classic 'backplate')."""
    w = new_world("Backplate")
    nt = w.node_tree
    out = next(n for n in nt.nodes if n.type == "OUTPUT_WORLD")
    lit = nt.nodes["Background"]
    lit.inputs["Color"].default_value = (1.0, 0.5, 0.25, 1.0)
    lit.inputs["Strength"].default_value = 3.0
    seen = nt.nodes.new("ShaderNodeBackground")
    seen.inputs["Color"].default_value = (0.25, 0.5, 0.75, 1.0)
    lp = nt.nodes.new("ShaderNodeLightPath")
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(lp.outputs["Is Camera Ray"], mix.inputs["Fac"])
    nt.links.new(lit.outputs["Background"], mix.inputs[1])
    nt.links.new(seen.outputs["Background"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    got, _, warnings = export_world(w)
    g = got.graph
    assert warnings == []
    assert g["output"] == {"Surface": [mix.name, "Shader"]}
    assert g["nodes"][mix.name] == {"type": "MIX_SHADER", "params": {},
                                    "inputs": {"Fac": [lp.name, "Is Camera Ray"],
                                               "Shader": [lit.name, "Background"],
                                               "Shader_001": [seen.name, "Background"]}}
    assert g["nodes"][lp.name] == {"type": "LIGHT_PATH", "params": {}, "inputs": {}}
    assert g["nodes"][lit.name]["inputs"] == {"Color": [1.0, 0.5, 0.25, 1.0], "Strength": 3.0}
    assert g["nodes"][seen.name]["inputs"] == {"Color": [0.25, 0.5, 0.75, 1.0], "Strength": 1.0}
    # fallback: the Mix by its unlinked Fac (0.5)
    np.testing.assert_allclose(got.color, 0.5 * np.array([3.0, 1.5, 0.75]) + 0.5 * np.array([0.25, 0.5, 0.75]),
                               rtol=1e-6)


def test_no_world_and_unlinked_surface(empty_scene):
    got, images, warnings = export_world(None)
    assert got.graph is None and got.map_resolution == -1 and warnings == []
    np.testing.assert_array_equal(got.color, [0, 0, 0])
    w = new_world("Empty")
    nt = w.node_tree
    nt.nodes.remove(nt.nodes["Background"])
    got, _, warnings = export_world(w)
    assert got.graph == {"nodes": {}, "output": {}} and warnings == []
    np.testing.assert_array_equal(got.color, [0, 0, 0])


def test_world_images_share_the_material_table(empty_scene, tmp_path):
    """One ImageTable: the material's Image Texture first, the world's after, one spec list."""
    import engine
    path, px = write_hdr(tmp_path / "sky.exr")
    from PIL import Image
    Image.fromarray(np.full((4, 4, 3), 200, np.uint8)).save(str(tmp_path / "c.png"))
    m, nt, out = H.empty_material("Tex")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = bpy.data.images.load(str(tmp_path / "c.png"))
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(tex.outputs["Color"], d.inputs["Color"])
    nt.links.new(d.outputs[0], out.inputs["Surface"])
    mats = MT.MaterialTable()
    mats.index(m)
    w, env, _, _ = env_world(path)
    got, _, _ = export_world(w, mats.images)
    _, graphs, specs = mats.build(engine)
    assert graphs[0]["nodes"][tex.name]["params"]["image"] == 0
    assert got.graph["nodes"][env.name]["params"]["image"] == 1
    assert [s.name for s in specs] == ["c.png", "sky.exr"]


def test_export_scene_passes_the_world(empty_scene, tmp_path):
    """export_scene: the graph, the shared image list and the map resolution reach engine.Scene."""
    path, px = write_hdr(tmp_path / "sky.exr")
    w, env, _, _ = env_world(path)
    w.cycles.sampling_method, w.cycles.sample_map_resolution = "MANUAL", 300
    H.plane("Floor")
    H.camera()
    s = H.export()
    assert s.world_shader["nodes"][env.name]["params"]["image"] == 0
    assert [i.name for i in s.images] == ["sky.exr"]
    assert s.world_map_resolution == 300
    # a varying world: engine.Scene replaces the fallback by the map's mean radiance
    # (its solid-angle mean over the texels, times Strength)
    cos = np.cos((0.5 - (np.arange(HDR_H) + 0.5) / HDR_H) * math.pi)[:, None, None]
    mean = STRENGTH * (px[..., :3] * cos).sum(axis=(0, 1)) / (cos.sum() * HDR_W)
    np.testing.assert_allclose(s.world, mean, rtol=0.01)
    bpy.context.scene.world = None
    s = H.export()
    assert s.world_shader is None and not np.any(s.world)


# ------------------------------------------------------------------ the HDRI scene
def hdri_scene(tmp_path):
    """The bpy scene of the module doc in the current (empty) file."""
    sc = bpy.context.scene
    r = sc.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = *RES, 100
    H.camera(location=(0.0, -3.2, 0.9), rotation=(math.radians(86.6), 0.0, 0.0), lens=30.0)
    env_world(write_hdr(tmp_path / "sky.exr")[0], scene=sc)
    n = Nodes("ground")                       # a new material: the default Principled BSDF
    H.plane("Ground", size=100.0).data.materials.append(n.surface(n.new("ShaderNodeBsdfPrincipled")))
    n = Nodes("diffuse")
    a = sphere(n.surface(n.new("ShaderNodeBsdfDiffuse", Color=(0.8, 0.3, 0.2), Roughness=0.0)))
    a.location.x, a.name = -0.7, "Diffuse"
    n = Nodes("metal")
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.3)
    b = sphere(n.surface(p))
    b.location.x, b.name = 0.7, "Metal"
    return sc


@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
def test_hdri_world_matches_cycles(empty_scene, tmp_path, keep_images):
    sc = hdri_scene(tmp_path)
    ref, var = render_cycles(sc, CASE)
    out = render_illum(sc, CASE)
    keep_images("world_hdri", out.image, ref)
    res = block_test(out.image, out.passes["Variance"], ref, var, k=4)
    ratio = float(out.image[..., :3].mean() / ref[..., :3].mean())
    assert abs(ratio - 1.0) < MEAN_TOL, f"image mean illum / Cycles = {ratio:.4f}; {res}"
    assert res.passed, f"{res}; image mean illum / Cycles = {ratio:.4f}"
    # power: the same comparison sees the Mapping's 30° dropped (sun, shadows and sky turned)
    sc.world.node_tree.nodes["Mapping"].inputs["Rotation"].default_value = (0.0, 0.0, 0.0)
    wrong = render_illum(sc, CASE, samples=128)
    bad = block_test(wrong.image, wrong.passes["Variance"], ref, var, k=4)
    assert not bad.passed, f"an unrotated environment went unnoticed: {bad}"


@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
def test_cli_renders_the_hdri_blend(empty_scene, tmp_path):
    from engine.imageio import read_exr
    hdri_scene(tmp_path)
    blend, exr = tmp_path / "hdri.blend", tmp_path / "out.exr"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    r = subprocess.run([sys.executable, "-m", "engine.cli", "render", str(blend), "-o", str(exr),
                        "--mode", "PATH", "--samples", "16", "-q"],
                       capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    img, _ = read_exr(exr)
    assert img.shape[:2] == (RES[1], RES[0]) and np.isfinite(img).all()
    lum = img[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    sides = np.r_[0:6, RES[0] - 6:RES[0]]                   # columns clear of the spheres
    top, horizon = lum[0:4, sides].mean(), lum[14:18, sides].mean()   # sky at ~17-21° and ~3-6°
    # the sky rises from 0.3-0.8 at the horizon by sin(elevation) · (0.6, 0.9, 1.6): ~1.4x
    # here; a uniform world (the fallback 0.1 grey) gives 1.0
    assert top > 1.2 * horizon, (top, horizon, r.stderr[-2000:])
    assert top > 0.5, (top, r.stderr[-2000:])               # not the 0.1 grey fallback
