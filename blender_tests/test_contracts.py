"""The modes' Cycles contracts (DESIGN.md, "Modes"), checked by statistics.

Each test renders one small scene with illum and with Cycles (configured for
comparability by reference.cycles, 8 seeds for Cycles' variance) and
runs engine.stattest.block_test: 4×4 block means, per-block Z-tests with both
images' variances, Šidák-corrected, passing when ≥ 99.75 % of blocks pass.
On failure the rendered, reference and error images are kept under
tests/_failures/.  A deliberately biased render (a light 10 % too bright)
must fail the same comparison, which shows the test has the power to see it.
"""
import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

from reference.cycles import render_cycles  # noqa: E402
from engine import Camera, Lights, RenderSettings, render  # noqa: E402
from engine.demo import demo_scene, look_at, sphere_on_plane  # noqa: E402
from engine.render import available_modes  # noqa: E402
from engine.stattest import block_test  # noqa: E402

SEEDS = tuple(range(1, 9))
FILTER = dict(filter="BLACKMAN_HARRIS", filter_width=1.5)


def needs(mode):
    return pytest.mark.skipif(mode not in available_modes(), reason=f"mode {mode} is not built")


def lambert_box(w=32, h=24):
    """The demo box with every material pure Lambert (a diffuse-only Cornell-style box)."""
    sc = demo_scene(w, h)
    m = sc.materials
    m.specular[:] = 0.0
    m.ks[:] = 0.0
    m.metallic[:] = 0.0
    m.roughness[:] = 1.0
    return sc


def compare(scene, mode, samples, cycles_samples, keep_images, depth=8, cycles=None, **kw):
    out = render(scene, RenderSettings(mode=mode, samples=samples, max_depth=depth, **FILTER, **kw))
    ref, var, _ = render_cycles(scene, samples=cycles_samples, seeds=SEEDS, **FILTER,
                                **(cycles or dict(max_bounces=depth)))
    keep_images(f"{scene.name}_{mode}", out.image, ref)
    return out, ref, var, block_test(out.image, out.passes["Variance"], ref, var, k=4)


@needs("PATH")
def test_path_cornell_box_matches_cycles(keep_images):
    _, _, _, r = compare(lambert_box(), "PATH", 256, 128, keep_images)
    assert r.passed, str(r)


@needs("PATH")
def test_a_light_ten_percent_too_bright_fails(keep_images):
    sc = lambert_box()
    ref, var, _ = render_cycles(sc, samples=128, seeds=SEEDS, max_bounces=8, **FILTER)
    sc.lights.power[0] *= 1.1                   # the biased illum image
    out = render(sc, RenderSettings(mode="PATH", samples=256, max_depth=8, **FILTER))
    r = block_test(out.image, out.passes["Variance"], ref, var, k=4)
    assert not r.passed, f"a 10 % brighter light went unnoticed: {r}"


@needs("PATH")
def test_path_mirror_matches_cycles(keep_images):
    """A perfect mirror reflecting the lit floor and the world, seen from above
    so that its silhouette lies against the floor.  (Against the noiseless
    sky, silhouette blocks differ by ~0.3 % between the two renderers' edge
    coverage — z ~ 4 with almost no variance; noted, not a BSDF matter.)  Lit
    by a point light: an area light's reflection in a delta mirror covers a
    few pixels with rare, huge samples whose variance estimates are unreliable."""
    mat = dict(metallic=1.0, roughness=0.0, base_color=[1.0, 1.0, 1.0], kd=[1, 1, 1], specular=0.5)
    cam = Camera(width=32, height=24, matrix=look_at([0, -3.0, 4.0], [0, 0, 0.5]), lens_mm=40,
                 clip_start=0.05, clip_end=100)
    sc = sphere_on_plane(mat, lights=Lights.make(["POINT"], power=[400.0], position=[[1.5, -1.0, 3.0]], radius=[0.0]),
                         camera=cam)
    sc.name = "sphere_mirror"
    _, _, _, r = compare(sc, "PATH", 512, 256, keep_images)
    assert r.passed, str(r)


@needs("PATH")
@pytest.mark.parametrize("name, material", [
    ("rough_glossy", dict(metallic=1.0, roughness=0.4, base_color=[0.9, 0.6, 0.3], kd=[0.9, 0.6, 0.3])),
    ("glass", dict(transmission=1.0, roughness=0.0, ior=1.5, base_color=[1, 1, 1], kd=[1, 1, 1])),
    ("principled", dict(roughness=0.3, specular=0.5, base_color=[0.2, 0.4, 0.8], kd=[0.2, 0.4, 0.8])),
    ("emission", dict(emission=[2.0, 1.0, 0.5], specular=0.0)),
])
def test_path_materials_match_cycles(name, material, keep_images):
    sc = sphere_on_plane(material)
    sc.name = f"sphere_{name}"
    _, _, _, r = compare(sc, "PATH", 512, 256, keep_images)
    assert r.passed, str(r)


@needs("PATH")
def test_path_world_light_and_dof_match_cycles(keep_images):
    cam = Camera(width=32, height=24, matrix=look_at([0, -4.5, 2.2], [0, 0, 0.6]), lens_mm=40,
                 clip_start=0.05, clip_end=100, aperture_radius=0.15, focus_distance=3.0)
    sc = sphere_on_plane({"specular": 0.0}, lights=Lights.empty(), world=(0.8, 0.9, 1.0), camera=cam)
    sc.name = "world_dof"
    _, _, _, r = compare(sc, "PATH", 256, 128, keep_images)
    assert r.passed, str(r)


@needs("PATH")
def test_path_principled_under_world_light_matches_cycles(keep_images):
    """Uniform light shows the layering: the diffuse base is weighted by one
    minus the rough specular layer's directional albedo (Cycles' albedo
    scaling, engine/bsdf/principled.py).  With the smooth-surface Fresnel in
    its place illum was ~1 % darker (91.7 % of blocks, z ~ 6)."""
    sc = sphere_on_plane({}, lights=Lights.empty(), world=(0.8, 0.9, 1.0))
    sc.name = "world_principled"
    _, _, _, r = compare(sc, "PATH", 256, 128, keep_images)
    assert r.passed, str(r)


@needs("PATH")
@pytest.mark.parametrize("name, material", [
    ("metal", dict(metallic=1.0, roughness=0.7, base_color=[0.9, 0.6, 0.3], kd=[0.9, 0.6, 0.3])),
    ("principled", dict(roughness=0.6)),
])
def test_path_multiscatter_ggx_matches_cycles(name, material, keep_images):
    """Cycles' Multiscatter GGX (the node default) against illum's energy
    compensation of the metal and specular lobes, under world light.  Single
    scattering makes the rough metal ~21 % darker (z ~ 42)."""
    sc = sphere_on_plane(dict(material, multiscatter=1.0), lights=Lights.empty(), world=(0.8, 0.9, 1.0))
    sc.name = f"world_multiscatter_{name}"
    _, _, _, r = compare(sc, "PATH", 256, 128, keep_images)
    assert r.passed, str(r)


@needs("HYBRID")
def test_hybrid_cornell_box_within_discretisation(keep_images):
    """HYBRID converges to full GI minus discretisation error: the bias is
    bounded (mean relative error of 4×4 blocks), not zero."""
    sc = lambert_box()
    out, ref, var, _ = compare(sc, "HYBRID", 64, 128, keep_images)
    from engine.stattest import blocks
    a = blocks(out.image[..., :3], 4)
    b = blocks(ref[..., :3], 4)
    rel = float(np.mean(np.abs(a - b)) / np.mean(b))
    assert rel < 0.10, f"HYBRID's mean block error {100 * rel:.1f} % exceeds the 10 % discretisation budget"
