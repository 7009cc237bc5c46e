"""Blender's Sky Texture in the World against Cycles 5.0 (engine/sky.py).

* export: the node's properties reach the graph (sky_type, sun and atmosphere
  settings; the Vector unlinked: the world direction);
* background: a camera that sees only the sky (the sun's azimuth in view, the
  disc itself masked out), illum PATH's camera rays against Cycles', pixel centres
  (Gaussian 0.01 px filter) so that neither has noise: per sky type the median and
  the worst relative error of the radiance (BG_TOL);
* contract: a sun-lit exterior (a 100 m ground of the default Principled BSDF, a
  diffuse sphere) under the default Sky Texture (MULTIPLE_SCATTERING, sun at 15°)
  and under a non-default SINGLE_SCATTERING one (sun at 35°, rotated 40°, altitude
  2 km, air 1.5, aerosol 0.5, ozone 2, sun size 1.5°, intensity 0.7), rendered by
  illum PATH as the add-on runs it and by Cycles (8 seeds), compared by
  engine.stattest.block_test (4×4 block means, both variances, Šidák-corrected,
  ≥ 99.75 % of blocks) and by the image mean (MEAN_TOL).  The shadow of the sphere
  only lands where it does if the sun's direction (elevation, rotation, Cycles'
  axes) is Cycles'.
"""
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

import addon_helpers as H  # noqa: E402
from reference.cycles import configure_cycles, render_bpy  # noqa: E402
from engine.render import available_modes  # noqa: E402
from engine.stattest import block_test  # noqa: E402
from test_shader_closures import Nodes, render_cycles, render_illum, sphere  # noqa: E402
from test_world_env import export_world, new_world  # noqa: E402

BG_RES = (48, 32)
# |illum / Cycles - 1| of the background radiance per pixel: median, worst
BG_TOL = {"MULTIPLE_SCATTERING": (0.01, 0.05), "SINGLE_SCATTERING": (0.01, 0.05),
          "PREETHAM": (0.01, 0.03)}
RES = (64, 48)
MEAN_TOL = 0.03
NON_DEFAULT = dict(sky_type="SINGLE_SCATTERING", sun_elevation=math.radians(35.0),
                   sun_rotation=math.radians(40.0), altitude=2000.0, air_density=1.5,
                   aerosol_density=0.5, ozone_density=2.0, sun_size=math.radians(1.5),
                   sun_intensity=0.7)
PREETHAM = dict(sky_type="PREETHAM", sun_direction=(0.3, 0.6, 0.55), turbidity=3.0)


def sky_world(scene=None, **props):
    """World = Sky Texture -> Background, as the Shading editor's World view wires it."""
    w = new_world("Sky")
    nt = w.node_tree
    sky = nt.nodes.new("ShaderNodeTexSky")
    for k, v in props.items():
        setattr(sky, k, v)
    nt.links.new(sky.outputs["Color"], nt.nodes["Background"].inputs["Color"])
    (scene or bpy.context.scene).world = w
    return w, sky


# ------------------------------------------------------------------ export
def test_sky_texture_export(empty_scene):
    w, sky = sky_world(**NON_DEFAULT)
    got, _images, warnings = export_world(w)
    assert warnings == []
    nd = got.graph["nodes"][sky.name]
    assert nd["type"] == "TEX_SKY" and nd["inputs"] == {}
    p = nd["params"]
    assert p["sky_type"] == "SINGLE_SCATTERING" and p["sun_disc"] is True
    for k, v in NON_DEFAULT.items():
        if k != "sky_type":
            assert p[k] == pytest.approx(v, rel=1e-6), k
    assert set(p) >= {"turbidity", "ground_albedo", "sun_direction"}


# ------------------------------------------------------------------ background
def _bg_scene(pitch=9.0, **props):
    sc = bpy.context.scene
    r = sc.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = *BG_RES, 100
    # looking north (+Y, the sun's azimuth at rotation 0), ``pitch`` degrees up: the
    # view spans ±31° vertically about it (9°: 22° below the horizon to 40° above)
    H.camera(location=(0.0, 0.0, 1.0), rotation=(math.radians(90.0 + pitch), 0.0, 0.0), lens=20.0)
    sky_world(scene=sc, **props)
    return sc


def _illum_bg(sc):
    import engine
    from addon.engine import make_render_settings
    from addon.export import export_scene
    from addon.properties import settings_dict
    sc.render.engine = "ILLUM"
    s = sc.illum
    s.mode, s.samples, s.seed, s.max_depth = "PATH", 1, 1, 1
    s.filter_type, s.filter_width = "GAUSSIAN", 0.01
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    return engine.render(scene, make_render_settings(engine, settings_dict(s))).image


@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
@pytest.mark.parametrize("kind, pitch, props", [
    ("MULTIPLE_SCATTERING", 9.0, {}),
    # above the horizon only: below it see test_single_scattering_ground_fade_differs
    ("SINGLE_SCATTERING", 32.0, NON_DEFAULT),
    ("PREETHAM", 9.0, PREETHAM)])
def test_background_radiance_matches_cycles(empty_scene, kind, pitch, props, keep_images):
    sc = _bg_scene(pitch, **props)
    configure_cycles(sc, 1, seed=0, max_bounces=1)          # Gaussian 0.01 px: pixel centres
    ref = render_bpy(sc)[..., :3].astype(np.float64)
    img = _illum_bg(sc)[..., :3].astype(np.float64)
    keep_images(f"sky_bg_{kind}", img, ref)
    assert np.isfinite(img).all()
    lum = ref @ np.array([0.2126, 0.7152, 0.0722])
    ok = (lum > 1e-3) & (lum < 50.0 * np.median(lum))         # the disc (if seen) and black ground out
    rel = np.abs(img - ref)[ok] / np.maximum(ref[ok], 1e-3)
    med, worst = float(np.median(rel)), float(rel.max())
    tol = BG_TOL[kind]
    print(f"{kind}: median {med:.4f} worst {worst:.4f} mean ratio {img[ok].mean() / ref[ok].mean():.4f}")
    assert ok.mean() > 0.5, ok.mean()
    assert med < tol[0] and worst < tol[1], \
        f"{kind}: background |illum/Cycles - 1| median {med:.4f}, worst {worst:.4f} (tolerance {tol})"


@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
@pytest.mark.parametrize("props", [{}, NON_DEFAULT], ids=["default", "single"])
def test_sun_disc_matches_cycles(empty_scene, props, keep_images):
    """A view twice the disc's width centred on where the sun should be, from sun_elevation / sun_rotation as
    Blender's UI means them (rotation turns the sun from +Y towards +X): the disc is
    there, as large, as bright and limb-darkened as Cycles'."""
    sc = _bg_scene(**props)
    e = props.get("sun_elevation", math.radians(15.0))
    rho = props.get("sun_rotation", 0.0)
    cam = sc.camera
    cam.rotation_euler = (math.pi / 2 + e, 0.0, -rho)
    size = props.get("sun_size", 0.009512044489383698)
    fov = 2.0 * size                                         # the disc spans half the width
    cam.data.lens = 18.0 / math.tan(fov / 2)
    configure_cycles(sc, 1, seed=0, max_bounces=1)
    ref = render_bpy(sc)[..., :3].astype(np.float64)
    img = _illum_bg(sc)[..., :3].astype(np.float64)
    keep_images("sun_disc", img, ref)
    lum_r = ref @ np.array([0.2126, 0.7152, 0.0722])
    lum_i = img @ np.array([0.2126, 0.7152, 0.0722])
    disc_r, disc_i = lum_r > 1e3, lum_i > 1e3                # the sky is ~10, the disc ~1e6
    want = math.pi * (size / 2) ** 2 / (fov / BG_RES[0]) ** 2
    print(f"disc pixels illum {disc_i.sum()} Cycles {disc_r.sum()} (expected ~{want:.0f}); "
          f"sum ratio {lum_i.sum() / lum_r.sum():.4f}")
    assert abs(int(disc_i.sum()) - int(disc_r.sum())) <= max(2, 0.02 * disc_r.sum())
    assert 0.8 * want < disc_r.sum() < 1.2 * want
    both = disc_r & disc_i
    rel = np.abs(img - ref)[both] / ref[both]
    assert np.median(rel) < 0.01 and abs(lum_i.sum() / lum_r.sum() - 1) < 0.02, \
        (float(np.median(rel)), float(lum_i.sum() / lum_r.sum()))


@pytest.mark.xfail(strict=True, reason="known: below the horizon Cycles 5.0.1's SINGLE_SCATTERING "
                   "is darker than its source's fade (1 + 2.5 z)^3 x LUT(v = 0.508), by 0.4 % at "
                   "z = -0.01 growing to 32 % at z = -0.36 (measured, directions identical); unexplained")
@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
def test_single_scattering_ground_fade_differs(empty_scene):
    sc = _bg_scene(-20.0, sky_type="SINGLE_SCATTERING")      # the view is all below 11°
    configure_cycles(sc, 1, seed=0, max_bounces=1)
    ref = render_bpy(sc)[..., 1].astype(np.float64)
    img = _illum_bg(sc)[..., 1].astype(np.float64)
    ok = ref > 1e-3
    rel = np.abs(img - ref)[ok] / ref[ok]
    assert rel.max() < BG_TOL["SINGLE_SCATTERING"][1], rel.max()


# ------------------------------------------------------------------ exterior contract
def exterior(**props):
    sc = bpy.context.scene
    r = sc.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = *RES, 100
    H.camera(location=(0.0, -3.4, 1.4), rotation=(math.radians(75.0), 0.0, 0.0), lens=30.0)
    sky_world(scene=sc, **props)
    n = Nodes("ground")
    H.plane("Ground", size=100.0).data.materials.append(n.surface(n.new("ShaderNodeBsdfPrincipled")))
    n = Nodes("diffuse")
    sphere(n.surface(n.new("ShaderNodeBsdfDiffuse", Color=(0.8, 0.3, 0.2), Roughness=0.0)))
    return sc


CASES = {"default": ({}, dict(name="sky_default", bounces=3, illum_samples=256, cycles_samples=64)),
         "single": (NON_DEFAULT, dict(name="sky_single", bounces=3, illum_samples=256, cycles_samples=64))}


@pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")
@pytest.mark.parametrize("which", sorted(CASES))
def test_sun_lit_exterior_matches_cycles(empty_scene, which, keep_images):
    props, case = CASES[which]
    sc = exterior(**props)
    ref, var = render_cycles(sc, case)
    out = render_illum(sc, case)
    keep_images(case["name"], out.image, ref)
    assert np.isfinite(out.image).all()
    res = block_test(out.image, out.passes["Variance"], ref, var, k=4)
    ratio = float(out.image[..., :3].mean() / ref[..., :3].mean())
    print(f"{which}: illum / Cycles = {ratio:.4f}; {res}")
    assert abs(ratio - 1.0) < MEAN_TOL, f"image mean illum / Cycles = {ratio:.4f}; {res}"
    assert res.passed, f"{res}; image mean illum / Cycles = {ratio:.4f}"


def test_blender_4_sky_is_versioned_as_5_0_does():
    """A 3.x / 4.x node (NISHITA, dust_density) reads as 5.0's SINGLE_SCATTERING, aerosol."""
    from types import SimpleNamespace

    from addon.export.shader import _sky_legacy
    old = SimpleNamespace(sky_type="NISHITA", dust_density=2.5)
    assert _sky_legacy(old) == {"sky_type": "SINGLE_SCATTERING", "aerosol_density": 2.5}
    new = SimpleNamespace(sky_type="PREETHAM", aerosol_density=1.0)
    assert _sky_legacy(new) == {}
