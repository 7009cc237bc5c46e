"""Stiff radiosity through Blender (issue 17), built as a new user would: a
closed cube with its normals flipped inward, every wall one node material
Add Shader(Emission 0.1 white, Diffuse 0.9 white), the camera inside.  The
radiance is Le / (1 − ρ) everywhere; RADIOSITY and HYBRID must show it within
0.5 % for ρ up to 0.9999, and refuse ρ = 1 (a singular system).  The same in a
closed room with two pieces of furniture (scaled cubes) at ρ = 0.5 and 0.999."""
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the render tests")
import addon_helpers as H  # noqa: E402


def _wall_material(rho):
    m, nt, out = H.empty_material("Wall")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (1, 1, 1, 1)
    em.inputs["Strength"].default_value = 0.1
    di = nt.nodes.new("ShaderNodeBsdfDiffuse")
    di.inputs["Color"].default_value = (rho, rho, rho, 1)
    add = nt.nodes.new("ShaderNodeAddShader")
    nt.links.new(em.outputs[0], add.inputs[0])
    nt.links.new(di.outputs[0], add.inputs[1])
    nt.links.new(add.outputs[0], out.inputs["Surface"])
    return m


def _closed_cube(sc, rho, size=2.0):
    ob = H.cube("Room", size=size)
    me = ob.data
    for poly in me.polygons:                     # normals inward, as Mesh > Normals > Flip does
        poly.flip()
    me.update()
    me.materials.append(_wall_material(rho))
    H.camera(location=(0, 0, 0), rotation=(math.pi / 2, 0, 0))
    sc.render.resolution_x = sc.render.resolution_y = 8
    return ob


def _render_closed(sc, tmp_path, mode, rho, patch_size):
    """F12 of the scene in ``mode`` -> (pixels, radiosity stats); checks the image is
    Le / (1 − ρ) within 0.5 % (the float32 values Blender stores) and reciprocity."""
    from addon.engine import LAST_RENDER
    s = sc.illum
    s.mode, s.samples, s.patch_size, s.rad_cache = mode, 2, patch_size, False
    path = tmp_path / f"{mode}_{rho}.exr"
    H.exr_output(sc, path)
    bpy.ops.render.render(write_still=True)
    img = H.load_pixels(path)[..., :3]
    rad = LAST_RENDER["stats"]["radiosity"]
    assert rad["closed"], rad.get("closed_why")
    exact = float(np.float32(0.1)) / (1 - float(np.float32(rho)))
    assert np.all(np.isfinite(img))
    assert np.max(np.abs(img / exact - 1)) < 5e-3, (mode, rho, img.min(), img.max(), exact)
    assert rad["reciprocity"]["max"] < 5e-3
    return img, rad


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
@pytest.mark.parametrize("rho", [0.5, 0.9, 0.99, 0.999, 0.9999])
def test_closed_cube_through_blender_is_le_over_one_minus_rho(empty_scene, tmp_path, mode, rho):
    _closed_cube(empty_scene, rho)
    _img, rad = _render_closed(empty_scene, tmp_path, mode, rho, 0.5)
    assert rad["normalize"] == "all"
    assert abs(rad["row_sum"]["min"] - 1) < 2e-3 and abs(rad["row_sum"]["max"] - 1) < 2e-3
    assert rad["halt"] == "converged" and rad["error_bound"] < 5e-3


def _room_with_furniture(sc, rho):
    """A 4 x 3 x 2.5 m room (a scaled cube, normals flipped inward) with a table top and
    a cabinet floating in it (scaled cubes, normals out), one material everywhere."""
    m = _wall_material(rho)
    parts = (("Room", (0, 0, 1.25), (4, 3, 2.5), True), ("Table", (-0.1, -0.05, 0.74), (1.4, 0.9, 0.08), False),
             ("Cabinet", (1.4, 0.95, 0.9), (0.8, 0.7, 1.4), False))
    for name, loc, scale, inward in parts:
        ob = H.cube(name, size=1.0, location=loc)
        ob.scale = scale
        if inward:
            for poly in ob.data.polygons:
                poly.flip()
            ob.data.update()
        ob.data.materials.append(m)
    H.camera(location=(-1.5, -1.2, 1.8), rotation=(math.pi / 2, 0, -math.pi / 4))
    sc.render.resolution_x = sc.render.resolution_y = 8


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
@pytest.mark.parametrize("rho", [0.5, 0.9, 0.99, 0.999, 0.9999])
def test_closed_room_with_furniture_through_blender(empty_scene, tmp_path, mode, rho):
    _room_with_furniture(empty_scene, rho)
    _render_closed(empty_scene, tmp_path, mode, rho, 0.35)


def test_closed_cube_of_albedo_one_is_refused(empty_scene):
    sc = empty_scene
    _closed_cube(sc, 1.0)
    from addon import _vendor, properties
    from addon.engine import make_render_settings
    sc.illum.mode, sc.illum.patch_size = "RADIOSITY", 1.0
    eng = _vendor.load_engine()
    scene = H.export()
    settings = make_render_settings(eng, properties.settings_dict(sc.illum)).validate()
    with pytest.raises(ValueError, match="singular"):
        eng.render(scene, settings)


def test_solver_choices_reach_the_engine(empty_scene):
    from addon import _vendor, properties
    from addon.engine import make_render_settings
    sc = empty_scene
    sc.illum.mode = "RADIOSITY"
    for ui, opt in (("CG", "cg"), ("DIRECT", "direct"), ("AUTO", "auto")):
        sc.illum.rad_solver = ui
        o = make_render_settings(_vendor.load_engine(), properties.settings_dict(sc.illum)).validate().options
        assert o["solver"] == opt and o["normalize"] == "auto"
