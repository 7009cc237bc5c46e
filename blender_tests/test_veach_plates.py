"""Veach's MIS plates against Cycles (issue #16): four metal plates of roughness
0.05 … 0.45 reflecting four emissive-mesh spheres of radii 0.03 … 0.9 m of equal
power (scenes/veach_plates.py), PATH with next-event estimation on emissive
triangles and MIS against BSDF sampling.

Cycles is configured for comparability (reference.cycles.configure_cycles:
no denoising, adaptive sampling, clamping or Filter Glossy) with 4 bounces in
both, Blackman-Harris 1.5 px, 8 seeds × 128 samples (cached under
.cache/cycles/ by the scene's source and Blender's version).  illum PATH 512
samples.  engine.stattest.block_test: 4×4 block means with both variances,
Šidák-corrected, ≥ 99.75 % of the blocks; and the image mean within MEAN_TOL.
The power check: one plate's roughness 0.25 → 0.3 for illum must fail the same
test.  (At 64 × 48 px a 10 % weaker smallest light went unnoticed: the r = 0.03 m
sphere and its reflections cover less than a pixel each.)
"""
import hashlib
import inspect
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

from reference.cycles import CACHE, _seeded, blender_version  # noqa: E402
from engine.render import available_modes  # noqa: E402
from engine.stattest import block_test  # noqa: E402
from scenes import veach_plates as V  # noqa: E402

pytestmark = pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")

W, H = 64, 48
SEEDS = tuple(range(1, 9))
CYCLES_SAMPLES = 128
PATH_SAMPLES = 512
BOUNCES = 4
CYCLES = dict(max_bounces=BOUNCES, filter="BLACKMAN_HARRIS", filter_width=1.5)
MEAN_TOL = 0.02


def build():
    sc = V.build(bpy.context.scene, width=W, height=H)
    bpy.context.view_layer.update()
    return sc


def _key():
    src = inspect.getsource(V) + inspect.getsource(sys.modules[__name__]).split("# ---- renders")[0]
    return hashlib.sha256((src + blender_version()).encode()).hexdigest()[:16]


# ---- renders (the source above this line keys the Cycles cache)
def render_cycles(sc):
    f = CACHE / f"veach_plates_{_key()}_{CYCLES_SAMPLES}x{len(SEEDS)}.npz"
    mean, var, _ = _seeded(lambda: sc, CYCLES_SAMPLES, SEEDS, f, True, CYCLES)
    return mean, var


def render_illum(sc, samples=PATH_SAMPLES):
    import engine
    from addon.engine import make_render_settings
    from addon.export import export_scene
    from addon.properties import settings_dict
    sc.render.engine = "ILLUM"
    s = sc.illum
    s.mode, s.samples, s.seed = "PATH", samples, 1
    s.filter_type, s.filter_width = "BLACKMAN_HARRIS", 1.5
    s.max_depth = s.diffuse_bounces = s.glossy_bounces = s.transmission_bounces = BOUNCES
    s.use_cycles_light_paths = False          # the comparison's settings, not the file's
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    return engine.render(scene, make_render_settings(engine, settings_dict(s)))


def test_veach_plates_match_cycles(empty_scene, keep_images):
    sc = build()
    ref, var = render_cycles(sc)
    out = render_illum(sc)
    keep_images("veach_plates_PATH", out.image, ref)
    res = block_test(out.image, out.passes["Variance"], ref, var, k=4)
    ratio = float(out.image[..., :3].mean() / ref[..., :3].mean())
    assert abs(ratio - 1.0) < MEAN_TOL, f"image mean illum / Cycles = {ratio:.4f}; {res}"
    assert res.passed, f"{res}; image mean illum / Cycles = {ratio:.4f}"
    # power: the third plate's roughness 0.25 -> 0.3 for illum only
    p = bpy.data.materials["plate2"].node_tree.nodes["Principled BSDF"].inputs["Roughness"]
    p.default_value = 0.3
    wrong = render_illum(sc)
    bad = block_test(wrong.image, wrong.passes["Variance"], ref, var, k=4)
    assert not bad.passed, f"a rougher plate went unnoticed: {bad}"
