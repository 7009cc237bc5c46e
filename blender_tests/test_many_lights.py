"""Many lights against Cycles: 1000 point lights and 10 000 emissive triangles (light tree).

The scene (``build``), made as a user would in an empty file: a 12 × 12 m floor
(Add > Mesh > Plane, Diffuse grey) with three cubes standing on it; 1000 small
point lights (radius 2 cm, soft falloff, Blender's default) of random colour and
power (0.5–20 W) scattered 0.1–1.2 m over the floor; 500 emissive icospheres
(subdivision 1: 20 triangles each, 10 000 in all, radius 3–8 cm) in one mesh
object with eight Emission materials of random colour and strength 2–20 lying
on the floor.  No world (black).  A camera looks down at the floor at 40°.
Tiny resolution (48 × 32 px) so Cycles and PATH both finish in seconds.

Render settings as blender_tests/test_emissive_box.py (configure_cycles: no
denoising, no adaptive sampling, no clamping), 4 bounces of every kind in both.
Cycles' light tree is on (its default, ``scene.cycles.use_light_tree``).

1. ``test_path_matches_cycles``: PATH's image against Cycles by engine.stattest
   block_test (4×4 blocks, both variances, Šidák, ≥ 99.75 % of blocks) and
   the image mean within MEAN_TOL.
2. ``test_noise_ratio``: per-pixel noise at equal samples, illum / Cycles, as
   the RMS over pixels of the standard deviation of one render across seeds,
   with the light tree and with the power-weighted cdf; the tree must not be
   noisier than the cdf and stays within NOISE_LIMIT of Cycles.
"""
import hashlib
import inspect
import math
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

import addon_helpers as H  # noqa: E402
from reference.cycles import CACHE, _seeded, blender_version, configure_cycles  # noqa: E402
from engine.render import available_modes  # noqa: E402
from engine.stattest import block_test  # noqa: E402

RES_X, RES_Y = 48, 32
N_POINTS = 1000
N_SPHERES = 500                   # × 20 triangles (icosphere, subdivision 1)
FLOOR = 12.0
GREY = (0.5, 0.5, 0.5)


# ------------------------------------------------------------------ scene
def diffuse(name, color):
    m, nt, out = H.empty_material(name)
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (*color, 1.0)
    nt.links.new(d.outputs[0], out.inputs["Surface"])
    return m


def emission(name, color, strength):
    m, nt, out = H.empty_material(name)
    e = nt.nodes.new("ShaderNodeEmission")
    e.inputs["Color"].default_value = (*color, 1.0)
    e.inputs["Strength"].default_value = strength
    nt.links.new(e.outputs[0], out.inputs["Surface"])
    return m


def build():
    """The many-lights scene in the current (empty) file."""
    import bmesh
    rng = np.random.default_rng(7)
    sc = bpy.context.scene
    r = sc.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = RES_X, RES_Y, 100
    grey = diffuse("Grey", GREY)
    bpy.ops.mesh.primitive_plane_add(size=FLOOR, location=(0, 0, 0))
    bpy.context.active_object.data.materials.append(grey)
    for i, (x, y, s) in enumerate([(-2.0, 1.0, 1.0), (1.5, 2.5, 1.4), (2.5, -1.0, 0.8)]):
        bpy.ops.mesh.primitive_cube_add(size=s, location=(x, y, s / 2))
        bpy.context.active_object.data.materials.append(grey)
    h = FLOOR / 2 - 0.5
    for i in range(N_POINTS):
        ld = bpy.data.lights.new(f"P{i}", "POINT")
        ld.energy = float(rng.uniform(0.5, 20.0))
        ld.color = tuple(float(c) for c in rng.uniform(0.1, 1.0, 3))
        ld.shadow_soft_size = 0.02
        ob = bpy.data.objects.new(f"P{i}", ld)
        ob.location = (float(rng.uniform(-h, h)), float(rng.uniform(-h, h)), float(rng.uniform(0.1, 1.2)))
        sc.collection.objects.link(ob)
    me = bpy.data.meshes.new("Spheres")
    mats = [emission(f"Glow{k}", tuple(float(c) for c in rng.uniform(0.2, 1.0, 3)),
                     float(rng.uniform(2.0, 20.0))) for k in range(8)]
    for m in mats:
        me.materials.append(m)
    bm = bmesh.new()
    for i in range(N_SPHERES):
        rad = float(rng.uniform(0.03, 0.08))
        c = (float(rng.uniform(-h, h)), float(rng.uniform(-h, h)), rad)
        res = bmesh.ops.create_icosphere(bm, subdivisions=1, radius=rad)
        bmesh.ops.translate(bm, vec=c, verts=res["verts"])
        k = int(rng.integers(len(mats)))
        for f in {f for v in res["verts"] for f in v.link_faces}:
            f.material_index = k
    bm.to_mesh(me)
    bm.free()
    ob = bpy.data.objects.new("Spheres", me)
    sc.collection.objects.link(ob)
    bpy.ops.object.camera_add(location=(0.0, -9.0, 7.5), rotation=(math.radians(50), 0.0, 0.0))
    cam = bpy.context.active_object
    cam.data.lens = 30.0
    sc.camera = cam
    bpy.context.view_layer.update()
    return sc


# ---- renders (the source above this line keys the Cycles cache)
# Measured (Blender 5.0.1, numba 0.68.1; 2-core shared machine): PATH 256 spp at 0.9924 x Cycles'
# mean, 288 / 288 block tests pass (96 blocks x RGB), worst |z| 2.66.  Noise at 64 spp, illum /
# Cycles: tree 1.22, power cdf 1.87 (Variance pass); from the spread of 4 seeds: 1.235 / 1.873.
SEEDS = tuple(range(1, 9))
SAMPLES = 64                     # per seed, both renderers (equal samples)
BOUNCES = 4
CYCLES = dict(max_bounces=BOUNCES, filter="BLACKMAN_HARRIS", filter_width=1.5)


def _scene_key():
    src = inspect.getsource(sys.modules[__name__]).split("# ---- renders")[0]
    return hashlib.sha256((src + blender_version()).encode()).hexdigest()[:16]


def render_cycles(sc):
    """Cycles' mean over SEEDS, the variance of that mean, and the seconds per render (cached)."""
    assert sc.cycles.use_light_tree, "Cycles' light tree is expected on (Blender's default)"
    f = CACHE / f"many_lights_{_scene_key()}_{SAMPLES}x{len(SEEDS)}.npz"
    return _seeded(lambda: sc, SAMPLES, SEEDS, f, True, CYCLES)


def render_illum(sc, samples, seed=1, light_tree=True):
    """illum PATH as the add-on runs it: RenderOutput."""
    import engine
    from addon.engine import make_render_settings
    from addon.export import export_scene
    from addon.properties import settings_dict
    configure_cycles(sc, samples, **CYCLES)       # Cycles' light paths are what PATH takes (add-on default)
    sc.render.engine = "ILLUM"
    s = sc.illum
    s.mode, s.samples, s.seed = "PATH", samples, seed
    s.filter_type, s.filter_width = "BLACKMAN_HARRIS", 1.5
    s.max_depth = s.diffuse_bounces = s.glossy_bounces = s.transmission_bounces = BOUNCES
    sc.cycles.use_light_tree = light_tree
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    return engine.render(scene, make_render_settings(engine, settings_dict(s)))


def noise(var_single):
    """RMS over pixels and channels of one render's per-pixel standard deviation."""
    return float(np.sqrt(np.mean(var_single)))


# ------------------------------------------------------------------ PATH
MEAN_TOL = 0.03                 # |mean(illum) / mean(Cycles) - 1|
PATH_SAMPLES = 256              # the contract render (the noise test renders at SAMPLES)
NOISE_LIMIT = 1.5               # illum / Cycles at equal samples, with the tree


@pytest.fixture(scope="module")
def many(request):
    import addon
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon.register()
    sc = build()
    mean, var, _ = render_cycles(sc)
    return sc, mean, var


@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
def test_path_matches_cycles(many, keep_images, record_property):
    sc, ref, var = many
    out = render_illum(sc, PATH_SAMPLES)
    assert out.stats["path"]["light_sampler"] == "tree"
    assert out.stats["path"]["emitters"] == N_POINTS + 20 * N_SPHERES
    keep_images("many_lights_PATH", out.image, ref)
    res = block_test(out.image, out.passes["Variance"], ref, var, k=4)
    ratio = float(out.image[..., :3].mean() / ref[..., :3].mean())
    record_property("mean_illum_over_cycles", ratio)
    print(f"many lights PATH {PATH_SAMPLES} spp: mean illum / Cycles = {ratio:.4f}; {res}")
    assert abs(ratio - 1.0) < MEAN_TOL, f"image mean illum / Cycles = {ratio:.4f}; {res}"
    assert res.passed, f"{res}; image mean illum / Cycles = {ratio:.4f}"


@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
def test_noise_ratio(many, record_property):
    """Noise at equal samples (SAMPLES): one illum render's Variance pass against the spread
    of Cycles' seeds (both the variance of one SAMPLES-sample render), tree and power cdf."""
    sc, ref, var = many
    nc = noise(var * len(SEEDS))
    ratios = {}
    for tree in (True, False):
        out = render_illum(sc, SAMPLES, light_tree=tree)
        assert out.stats["path"]["light_sampler"] == ("tree" if tree else "power")
        ratios["tree" if tree else "power"] = noise(out.passes["Variance"] * 1.0) / nc
    record_property("noise_illum_over_cycles", ratios)
    print(f"noise illum / Cycles at {SAMPLES} spp: {ratios}")
    assert ratios["tree"] < ratios["power"], ratios
    assert ratios["tree"] < NOISE_LIMIT, ratios
