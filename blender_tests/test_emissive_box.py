"""An emissive-quad Cornell box as users make it, against Cycles (issue #16).

The scene (``build``), made the way a user makes it in the UI, in an empty
file: Add > Mesh > Plane five times for the walls (2 m box, open towards the
camera; white floor, ceiling and back wall, red left, green right), Add >
Mesh > Cube twice, scaled and turned, for a short and a tall block — every
material a new one whose Principled BSDF was swapped for a Diffuse BSDF — and
the only light: one more Plane (0.5 m) 3 cm under the ceiling with an
Emission shader of strength 20 (white).  The plane's default normal +Z faces
the ceiling (the common case); the ``flipped`` variant turns it over (normal
down).  No lamp object, no world (black).  64 × 64 px, camera at the box's
mid-height, 50 mm lens.  Render settings stay Blender's except, for a fair
comparison (reference.cycles.configure_cycles, shared/CYCLES.md): no
denoising, no adaptive sampling, no clamping, and 12 bounces of every kind
in both renderers (Cycles' default 4 diffuse bounces would cut ~2 % of this
box's light; RADIOSITY has no bounce limit).  Both use Blackman-Harris 1.5 px.
Cycles: 8 seeds × 128 samples (the variance of the mean from their spread),
cached under .cache/cycles/ by this file's scene code and Blender's version.

1. PATH (512 samples) against Cycles: engine.stattest.block_test (4×4 block
   means, both variances, Šidák-corrected, ≥ 99.75 % of the 256 blocks, i.e.
   all) and the image mean within MEAN_TOL.  Cycles' mesh emission is
   two-sided, so both orientations must match.  (Until PATH aimed its shadow rays
   from the offset origin at the light point, path.py _shadow_segment, an
   emitter's own plane blocked its light within ~0.6 m of the lamp: 0.968 of
   Cycles, 93.8 % of blocks, worst |z| 12.8.)
2. RADIOSITY, HYBRID and AUTO against Cycles "within the discretisation
   budget" — see ``test_radiosity_converges_with_patch_size`` for the study
   the budget comes from.
"""
import hashlib
import inspect
import math
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

import addon_helpers as H  # noqa: E402
from reference.cycles import CACHE, _seeded, blender_version  # noqa: E402
from engine.render import available_modes  # noqa: E402
from engine.stattest import block_test, blocks  # noqa: E402

RES = 64
BOX = 2.0                        # x, y in [-1, 1], z in [0, 2] (m); open towards the camera (-y)
LAMP_SIZE = 0.5                  # the emissive plane, 0.5 x 0.5 m ...
LAMP_GAP = 0.03                  # ... 3 cm below the ceiling
STRENGTH = 20.0                  # its Emission strength (radiance, white)
WHITE, RED, GREEN = (0.73, 0.73, 0.73), (0.63, 0.065, 0.05), (0.14, 0.45, 0.091)
ORIENTATIONS = {"default": False, "flipped": True}


# ------------------------------------------------------------------ scene
def diffuse(name, color):
    """A new material with its Principled BSDF replaced by a Diffuse BSDF."""
    m, nt, out = H.empty_material(name)
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (*color, 1.0)
    nt.links.new(d.outputs[0], out.inputs["Surface"])
    return m


def emission(name, strength):
    """A new material with an Emission shader (white) into Surface."""
    m, nt, out = H.empty_material(name)
    e = nt.nodes.new("ShaderNodeEmission")
    e.inputs["Strength"].default_value = strength
    nt.links.new(e.outputs[0], out.inputs["Surface"])
    return m


def add_plane(name, size, location, rotation, mat):
    """Add > Mesh > Plane (normal +Z before the rotation) at ``location``, rotated."""
    bpy.ops.mesh.primitive_plane_add(size=size, location=location, rotation=rotation)
    ob = bpy.context.active_object
    ob.name = name
    ob.data.materials.append(mat)
    return ob


def add_block(name, height, location, angle_deg, mat, width=0.6):
    """Add > Mesh > Cube, scaled (object scale) and turned about Z."""
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=location,
                                    rotation=(0.0, 0.0, math.radians(angle_deg)))
    ob = bpy.context.active_object
    ob.name = name
    ob.scale = (width, width, height)
    ob.data.materials.append(mat)
    return ob


def build(flipped=False):
    """The emissive box in the current (empty) file; ``flipped``: the lamp's normal points down."""
    sc = bpy.context.scene
    r = sc.render
    r.resolution_x = r.resolution_y = RES
    r.resolution_percentage = 100
    h = BOX / 2
    white, red, green = diffuse("White", WHITE), diffuse("Red", RED), diffuse("Green", GREEN)
    add_plane("Floor", BOX, (0, 0, 0), (0, 0, 0), white)                     # normals into the box
    add_plane("Ceiling", BOX, (0, 0, BOX), (math.pi, 0, 0), white)
    add_plane("Back", BOX, (0, h, h), (math.pi / 2, 0, 0), white)
    add_plane("Left", BOX, (-h, 0, h), (0, math.pi / 2, 0), red)
    add_plane("Right", BOX, (h, 0, h), (0, -math.pi / 2, 0), green)
    add_block("Short", 0.6, (0.35, -0.3, 0.3), -17.0, white)
    add_block("Tall", 1.2, (-0.35, 0.35, 0.6), 17.0, white)
    add_plane("Lamp", LAMP_SIZE, (0, 0, BOX - LAMP_GAP), (math.pi if flipped else 0.0, 0, 0),
              emission("Lamp", STRENGTH))
    bpy.ops.object.camera_add(location=(0.0, -4.0, h), rotation=(math.pi / 2, 0.0, 0.0))
    cam = bpy.context.active_object
    cam.data.lens = 50.0
    sc.camera = cam
    bpy.context.view_layer.update()
    return sc


# ---- renders (the source above this line keys the Cycles cache)
SEEDS = tuple(range(1, 9))
CYCLES_SAMPLES = 128            # per seed: 8 × 128 = 1024
PATH_SAMPLES = 512
RAD_SAMPLES = 16                # RADIOSITY / HYBRID / AUTO: anti-aliasing (and HYBRID's gather)
BOUNCES = 12
CYCLES = dict(max_bounces=BOUNCES, filter="BLACKMAN_HARRIS", filter_width=1.5)


def _scene_key():
    src = inspect.getsource(sys.modules[__name__]).split("# ---- renders")[0]
    return hashlib.sha256((src + blender_version()).encode()).hexdigest()[:16]


def render_cycles(sc, orientation):
    """Cycles' mean over SEEDS and the per-pixel variance of that mean (cached)."""
    f = CACHE / f"emissive_box_{orientation}_{_scene_key()}_{CYCLES_SAMPLES}x{len(SEEDS)}.npz"
    mean, var, _ = _seeded(lambda: sc, CYCLES_SAMPLES, SEEDS, f, True, CYCLES)
    return mean, var


def render_illum(sc, mode, samples, patch_size=None):
    """illum as the add-on runs it (scene.illum, export_scene): RenderOutput."""
    import engine
    from addon.engine import make_render_settings
    from addon.export import export_scene
    from reference.cycles import configure_cycles
    from addon.properties import settings_dict
    # Cycles' light paths are what PATH / AUTO take (the add-on's default): the comparison's,
    # also when the reference came from the cache and never configured this scene
    configure_cycles(sc, samples, **CYCLES)
    sc.render.engine = "ILLUM"
    s = sc.illum
    s.mode, s.samples, s.seed = mode, samples, 1
    s.filter_type, s.filter_width = "BLACKMAN_HARRIS", 1.5
    s.max_depth = s.diffuse_bounces = s.glossy_bounces = s.transmission_bounces = BOUNCES
    s.patch_size = patch_size or 0.0            # 0: the default, a tenth of the scene's extent
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    return engine.render(scene, make_render_settings(engine, settings_dict(s)))


def errors(img, ref):
    """(image mean illum / Cycles, mean |difference| of 4×4 blocks / mean of Cycles' blocks)."""
    a, b = blocks(img[..., :3], 4), blocks(ref[..., :3], 4)
    return float(img[..., :3].mean() / ref[..., :3].mean()), float(np.mean(np.abs(a - b)) / np.mean(b))


def reference(orientation):
    sc = build(ORIENTATIONS[orientation])
    return sc, render_cycles(sc, orientation)


# ------------------------------------------------------------------ PATH
MEAN_TOL = 0.02                 # |mean(illum) / mean(Cycles) - 1|

@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
@pytest.mark.parametrize("orientation", list(ORIENTATIONS))
def test_path_matches_cycles(empty_scene, orientation, keep_images):
    sc, (ref, var) = reference(orientation)
    out = render_illum(sc, "PATH", PATH_SAMPLES)
    keep_images(f"emissive_box_{orientation}_PATH", out.image, ref)
    res = block_test(out.image, out.passes["Variance"], ref, var, k=4)
    ratio, _ = errors(out.image, ref)
    assert abs(ratio - 1.0) < MEAN_TOL, f"image mean illum / Cycles = {ratio:.4f}; {res}"
    assert res.passed, f"{res}; image mean illum / Cycles = {ratio:.4f}"


# ------------------------------------------------------------------ RADIOSITY / HYBRID / AUTO
DEFAULT_PATCH = 0.2             # a tenth of the scene's 2 m extent (engine/radiosity default_patch_size)
PATCH_SIZES = (None, 0.1, 0.07)  # the default and two finer ones (m)
BLOCK_BUDGET = 0.10             # mean |block error| / mean at the default patch size ...
MEAN_BUDGET = 0.06              # ... and |image mean / Cycles - 1| (derivation below)


def check_budget(ratio, err, what):
    assert err < BLOCK_BUDGET and abs(ratio - 1.0) < MEAN_BUDGET, (
        f"{what}: mean block error {100 * err:.2f} % (budget {100 * BLOCK_BUDGET:.0f} %), image mean "
        f"illum / Cycles = {ratio:.4f} (budget ±{100 * MEAN_BUDGET:.0f} %)")


@pytest.mark.slow
@pytest.mark.parametrize("orientation", list(ORIENTATIONS))
@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_radiosity_converges_with_patch_size(empty_scene, mode, orientation, keep_images):
    """Within the discretisation budget at the default patch size, and closer with smaller patches.

    The study (RADIOSITY, 16 samples, against Cycles at 8 × 1024 samples, whose noise adds
    0.17 % to the block error; HYBRID gives the same image here: the mesh emitter's direct
    light comes from the radiosity solution), as image mean illum / Cycles and mean |4×4
    block error| / mean:

    ==========  ========  =======================  =======================
    patch (m)   patches   default plane (+Z up)    flipped (normal down)
    ==========  ========  =======================  =======================
    0.2 (dflt)  1 642     1.0441   7.93 %          1.0478   8.26 %
    0.1         5 810     1.0193   3.25 %          1.0223   3.32 %
    0.07        11 186    1.0084   1.86 %          1.0111   1.92 %
    0.05        22 144    1.0062   1.46 %          1.0076   1.48 %
    ==========  ========  =======================  =======================

    (0.05 m needs a 1.96 GB matrix and 60-90 s on 2 cores, so the test stops at 0.07 m.)
    The error falls as h^1.3 to h^1.6 from 0.2 to 0.07 m (first-order elements, plus the
    3 cm gap where the lamp lights the ceiling, which coarse ceiling patches smear out
    below it: illum is too bright, never too dark).  The budget is the measured default-size
    error plus 20 % for this test's 8 × 128-sample reference (its noise adds ~0.5 % to the
    block error) and for small solver changes: 8.3 % × 1.2 → BLOCK_BUDGET 10 %, 4.8 % × 1.2 →
    MEAN_BUDGET 6 %.  (The one-sided emitter before the fix gave 55-67 % of Cycles' mean.)

    Not in the table: at 0.035 m (50 050 patches) the matrix no longer fits ff_memory_mb and
    the solver becomes progressive with substructuring (coarse shooters, element-to-patch
    factors): the error jumps back to 1.0384 / 4.38 % (flipped 1.0393 / 4.44 %).
    """
    if mode not in available_modes():
        pytest.skip(f"mode {mode} is not built")
    sc, (ref, var) = reference(orientation)
    got = []
    for ps in PATCH_SIZES:
        out = render_illum(sc, mode, RAD_SAMPLES, ps)
        rad = out.stats["radiosity"]
        assert rad["patch_size"] == pytest.approx(ps or DEFAULT_PATCH, rel=1e-6)
        got.append((ps, *errors(out.image, ref), rad["patches"]))
        keep_images(f"emissive_box_{orientation}_{mode}_{ps or 'default'}", out.image, ref)
    table = "; ".join(f"patch {ps or DEFAULT_PATCH} m ({n} patches): mean {r:.4f}, blocks {100 * e:.2f} %"
                      for ps, r, e, n in got)
    check_budget(got[0][1], got[0][2], f"{mode} at the default patch size ({table})")
    for (_, r0, e0, _), (ps, r1, e1, _) in zip(got, got[1:]):
        assert e1 < e0 and abs(r1 - 1) < abs(r0 - 1), f"{mode}: no closer at {ps} m: {table}"


@pytest.mark.skipif("AUTO" not in available_modes(), reason="mode AUTO is not built")
@pytest.mark.parametrize("orientation", list(ORIENTATIONS))
def test_auto_picks_hybrid_within_budget(empty_scene, orientation, keep_images):
    """AUTO on a Diffuse-only box lit by an emissive mesh picks HYBRID (stats["auto"]) and
    lands within the discretisation budget of test_radiosity_converges_with_patch_size
    (measured 1.0441 / 7.93 %, flipped 1.0478 / 8.26 %)."""
    sc, (ref, var) = reference(orientation)
    out = render_illum(sc, "AUTO", RAD_SAMPLES)
    keep_images(f"emissive_box_{orientation}_AUTO", out.image, ref)
    assert out.stats["auto"]["mode"] == "HYBRID", out.stats["auto"]
    assert out.stats["mode"] == "AUTO→HYBRID"
    assert out.stats["radiosity"]["patch_size"] == pytest.approx(DEFAULT_PATCH, rel=1e-6)
    check_budget(*errors(out.image, ref), "AUTO (HYBRID) at the default patch size")
