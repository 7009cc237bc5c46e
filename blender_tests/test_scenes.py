"""The scene catalogue (scenes/): every builder builds, fast and deterministically, into
the counts and geometry its description promises, and survives a save / reopen.
"""
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the scene tests")
from mathutils import Vector  # noqa: E402  (comes with bpy)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
from scenes import catalogue  # noqa: E402

# name -> (meshes, lights, cameras) among scene.objects
COUNTS = {
    "cornell_box": (7, 1, 1),
    "spheres": (3, 3, 1),
    "spotlight": (1, 1, 1),
    "smooth_vs_flat": (5, 1, 1),
    "soft_shadows": (4, 3, 1),
    "dof": (8, 1, 1),
    "motion_blur": (3, 1, 1),
    "radiosity_room": (8, 1, 1),
    "stiff_box": (3, 0, 1),
    "large_mesh": (1, 1, 1),
    "instances": (3, 1, 1),
    "textured": (6, 2, 1),
    "veach_plates": (10, 0, 1),
}
BIG = ("large_mesh", "instances")


def counts(scene):
    types = [o.type for o in scene.objects]
    return types.count("MESH"), types.count("LIGHT"), types.count("CAMERA")


def world_faces(obj):
    """(centres (F, 3), normals (F, 3) unit, areas (F,)) of a mesh object's polygons, world space."""
    mw = np.array(obj.matrix_world)
    me = obj.data
    n = len(me.polygons)
    c, nn, a = np.empty(n * 3), np.empty(n * 3), np.empty(n)
    me.polygons.foreach_get("center", c)
    me.polygons.foreach_get("normal", nn)
    me.polygons.foreach_get("area", a)
    c = c.reshape(-1, 3) @ mw[:3, :3].T + mw[:3, 3]
    nn = nn.reshape(-1, 3) @ np.linalg.inv(mw[:3, :3])
    return c, nn / np.linalg.norm(nn, axis=1, keepdims=True), a


def world_bounds(objs):
    pts = np.concatenate([np.array([o.matrix_world @ v.co for v in o.data.vertices]) for o in objs])
    return pts.min(axis=0), pts.max(axis=0)


def node_types(mat):
    return {n.bl_idname for n in mat.node_tree.nodes} - {"ShaderNodeOutputMaterial"}


def signature(scene):
    """A cheap fingerprint of the built data: names, transforms, vertex sums, light settings."""
    rows = []
    for o in sorted(scene.objects, key=lambda o: o.name):
        row = [o.name, o.type, tuple(round(x, 6) for r in o.matrix_world for x in r)]
        if o.type == "MESH":
            co = np.empty(len(o.data.vertices) * 3)
            o.data.vertices.foreach_get("co", co)
            row += [len(o.data.polygons), round(float(co.sum()), 4)]
        if o.type == "LIGHT":
            row += [o.data.type, round(o.data.energy, 6)]
        rows.append(tuple(row))
    return rows


# --------------------------------------------------------------------------- catalogue

def test_catalogue_lists_every_builder_script():
    scripts = {f[:-3] for f in os.listdir(os.path.join(ROOT, "scenes"))
               if f.endswith(".py") and not f.startswith("_") and f != "catalogue.py"}
    assert scripts == set(catalogue.SCENES) == set(COUNTS) == set(catalogue.MODES)


def test_readme_has_a_row_and_a_thumbnail_per_scene():
    text = open(os.path.join(ROOT, "scenes", "README.md")).read()
    for name in catalogue.SCENES:
        assert f"`{name}`" in text, name
        thumb = os.path.join(ROOT, "scenes", "thumbs", name + ".png")
        assert os.path.isfile(thumb) and os.path.getsize(thumb) <= 30 * 1024, thumb


@pytest.mark.parametrize("name", list(catalogue.SCENES))
def test_builder_builds_with_expected_counts(name):
    t0 = time.perf_counter()
    scene = catalogue.build(name)
    elapsed = time.perf_counter() - t0
    assert elapsed < (30.0 if name in BIG else 5.0), f"{name} took {elapsed:.1f} s"
    assert isinstance(scene, bpy.types.Scene) and scene == bpy.context.scene
    assert counts(scene) == COUNTS[name]
    assert scene.camera is not None and scene.camera.type == "CAMERA"
    r = scene.render
    assert r.resolution_percentage == 100 and 64 <= r.resolution_x <= 640
    assert scene.world is not None
    for obj in scene.objects:
        if obj.type == "MESH" and len(obj.data.polygons):
            assert obj.data.materials, f"{obj.name} has no material"
    for mat in bpy.data.materials:
        assert mat.node_tree is not None and node_types(mat), mat.name


@pytest.mark.parametrize("name", [n for n in catalogue.SCENES if n not in BIG])
def test_builder_is_deterministic(name):
    first = signature(catalogue.build(name))
    assert signature(catalogue.build(name)) == first


@pytest.mark.parametrize("name", list(catalogue.SCENES))
def test_save_and_reopen(name, tmp_path):
    scene = catalogue.build(name)
    expected = counts(scene), scene.render.resolution_x, scene.camera.name
    path = str(tmp_path / f"{name}.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, check_existing=False)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    assert (counts(scene), scene.render.resolution_x, scene.camera.name) == expected


def test_builder_loads_by_path_and_builds_into_a_given_scene():
    import importlib.util
    path = catalogue.path("spotlight")
    spec = importlib.util.spec_from_file_location("illum_scene_under_test", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)                      # as a loader would: no package
    bpy.ops.wm.read_factory_settings(use_empty=True)
    target = bpy.data.scenes.new("target")
    scene = mod.build(target)
    assert scene == target and counts(scene) == COUNTS["spotlight"]
    assert scene.camera.name in target.objects


def test_builder_runs_as_a_script_and_saves(tmp_path):
    out = tmp_path / "spotlight.blend"
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "scenes", "spotlight.py"),
                           "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert out.is_file() and out.stat().st_size > 0


# --------------------------------------------------------------------------- cornell_box

def test_cornell_box_measured_dimensions():
    scene = catalogue.build("cornell_box")
    shell = [scene.objects[n] for n in ("floor", "ceiling", "back_wall", "left_wall_red",
                                        "right_wall_green")]
    lo, hi = world_bounds(shell)
    extent = hi - lo
    assert np.all(extent >= 0.5488 - 1e-6) and np.all(extent <= 0.5592 + 1e-6), extent
    assert np.allclose(lo, 0.0, atol=1e-6)
    assert extent[2] == pytest.approx(0.5488, abs=1e-6)      # height 548.8 mm
    assert extent[1] == pytest.approx(0.5592, abs=1e-6)      # depth 559.2 mm
    tall_lo, tall_hi = world_bounds([scene.objects["tall_block"]])
    short_lo, short_hi = world_bounds([scene.objects["short_block"]])
    assert tall_hi[2] == pytest.approx(0.330) and short_hi[2] == pytest.approx(0.165)


def test_cornell_box_surfaces_face_inward_and_blocks_outward():
    scene = catalogue.build("cornell_box")
    centre = np.array([0.278, 0.2796, 0.2744])
    for name in ("floor", "ceiling", "back_wall", "left_wall_red", "right_wall_green"):
        c, n, _ = world_faces(scene.objects[name])
        assert np.all(np.sum(n * (centre - c), axis=1) > 0), name
    for name in ("short_block", "tall_block"):
        obj = scene.objects[name]
        c, n, _ = world_faces(obj)
        assert np.all(np.sum(n * (c - c.mean(axis=0)), axis=1) > 0), name


def test_cornell_box_materials_light_and_camera():
    scene = catalogue.build("cornell_box")
    albedo = {}
    for name in ("floor", "left_wall_red", "right_wall_green"):
        node = scene.objects[name].data.materials[0].node_tree.nodes["Diffuse BSDF"]
        albedo[name] = tuple(node.inputs["Color"].default_value)[:3]
    assert albedo["floor"] == pytest.approx((0.73, 0.73, 0.73))
    assert albedo["left_wall_red"] == pytest.approx((0.63, 0.065, 0.05))
    assert albedo["right_wall_green"] == pytest.approx((0.14, 0.45, 0.091))

    lamp = scene.objects["light"]
    assert lamp.data.type == "AREA" and lamp.data.shape == "RECTANGLE"
    assert (lamp.data.size, lamp.data.size_y) == pytest.approx((0.130, 0.105))
    down = lamp.matrix_world.to_3x3() @ Vector((0, 0, -1))
    assert tuple(down) == pytest.approx((0, 0, -1), abs=1e-6)
    loc = lamp.matrix_world.translation
    assert 0.5488 - 0.005 < loc.z < 0.5488                   # just below the ceiling
    assert (loc.x, loc.y) == pytest.approx((0.278, 0.2795), abs=1e-6)
    # P = L π A for L = 17 (CYCLES.md: AREA radiance L = P / (π A))
    assert lamp.data.energy == pytest.approx(17 * math.pi * 0.130 * 0.105)

    cam = scene.camera
    assert tuple(cam.matrix_world.translation) == pytest.approx((0.278, -0.8, 0.273), abs=1e-6)
    view = cam.matrix_world.to_3x3() @ Vector((0, 0, -1))
    assert tuple(view) == pytest.approx((0, 1, 0), abs=1e-6)
    assert math.degrees(cam.data.angle) == pytest.approx(39.3, abs=0.05)
    # The red wall shows on the left (camera-space x < 0), as in the photographs.
    to_cam = cam.matrix_world.inverted()
    red = to_cam @ Vector(world_faces(scene.objects["left_wall_red"])[0][0])
    green = to_cam @ Vector(world_faces(scene.objects["right_wall_green"])[0][0])
    assert red.x < 0 < green.x


@pytest.mark.parametrize("variant", ["mesh_light", "white", "empty"])
def test_cornell_box_variants(variant):
    from scenes import cornell_box
    scene = catalogue.build("cornell_box", variant=variant)
    meshes, lights, cameras = counts(scene)
    if variant == "mesh_light":
        assert (meshes, lights) == (8, 0)
        emitter = scene.objects["light"]
        assert "ShaderNodeEmission" in node_types(emitter.data.materials[0])
        c, n, a = world_faces(emitter)
        assert tuple(n[0]) == pytest.approx((0, 0, -1)) and a.sum() == pytest.approx(0.01365)
        c, n, a = world_faces(scene.objects["ceiling"])
        assert a.sum() == pytest.approx(0.556 * 0.5592 - 0.01365)
    elif variant == "empty":
        assert (meshes, lights) == (5, 1)
    else:
        assert tuple(scene.objects["light"].data.color) == pytest.approx((1, 1, 1))
    for mat in bpy.data.materials:  # diffuse-only: Diffuse BSDF or emission, nothing else
        assert node_types(mat) <= {"ShaderNodeBsdfDiffuse", "ShaderNodeEmission"}
    with pytest.raises(ValueError):
        cornell_box.build(variant="nope")


# --------------------------------------------------------------------------- spotlight

def test_spotlight_cone_footprint_inside_one_ground_triangle():
    scene = catalogue.build("spotlight")
    ground = scene.objects["ground"]
    me = ground.data
    me.calc_loop_triangles()
    assert len(me.loop_triangles) == 2
    mw = ground.matrix_world
    tris = [np.array([tuple(mw @ me.vertices[i].co) for i in t.vertices])
            for t in me.loop_triangles]
    assert all(np.allclose(t[:, 2], 0.0) for t in tris)

    spot = scene.objects["spot"]
    m3 = spot.matrix_world.to_3x3().normalized()
    origin = np.array(spot.matrix_world.translation)
    half = spot.data.spot_size / 2
    # Rays along the cone's boundary (local frame: axis -Z) hit z = 0 inside one triangle.
    phi = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
    local = np.stack([math.sin(half) * np.cos(phi), math.sin(half) * np.sin(phi),
                      -math.cos(half) * np.ones_like(phi)], axis=1)
    dirs = local @ np.array(m3).T
    assert np.all(dirs[:, 2] < 0), "part of the cone misses the ground plane"
    hits = origin + dirs * (-origin[2] / dirs[:, 2])[:, None]

    def inside(tri, p, margin):
        a, b, c = tri[:, :2]
        def side(u, v):
            e = v - u
            return (e[0] * (p[:, 1] - u[1]) - e[1] * (p[:, 0] - u[0])) / np.linalg.norm(e)
        d = np.stack([side(a, b), side(b, c), side(c, a)])
        sign = np.sign(np.cross(b - a, c - a))
        return np.all(d * sign > margin, axis=0)

    holding = [k for k, t in enumerate(tris) if inside(t, hits[:, :2], 0.5).all()]
    assert len(holding) == 1, "the spot's footprint must lie (0.5 m clear) inside one triangle"
    # ... and no ground vertex lies inside the cone: Gouraud sees no spot light at all.
    verts = np.concatenate(tris) - origin
    axis = np.array(m3 @ Vector((0, 0, -1)))
    cos = verts @ axis / np.linalg.norm(verts, axis=1)
    assert np.all(cos < math.cos(half))


# --------------------------------------------------------------------------- the others

def test_spheres_materials_and_checker():
    scene = catalogue.build("spheres")
    glass = scene.objects["glass_sphere"].data.materials[0].node_tree.nodes["Glass BSDF"]
    assert glass.inputs["IOR"].default_value == pytest.approx(1.5)
    assert glass.inputs["Roughness"].default_value == 0.0
    mirror = scene.objects["mirror_sphere"].data.materials[0].node_tree.nodes["Glossy BSDF"]
    assert mirror.inputs["Roughness"].default_value == 0.0
    floor = scene.objects["floor"].data
    idx = np.empty(len(floor.polygons), dtype=np.int32)
    floor.polygons.foreach_get("material_index", idx)
    assert len(floor.materials) == 2 and set(idx) == {0, 1} and abs(np.mean(idx) - 0.5) < 0.01
    kinds = sorted(o.data.type for o in scene.objects if o.type == "LIGHT")
    assert kinds == ["POINT", "POINT", "SUN"]
    assert max(scene.world.node_tree.nodes["Background"].inputs["Color"].default_value[:3]) < 0.2


def test_smooth_vs_flat_shading_flags():
    scene = catalogue.build("smooth_vs_flat")
    for shape in ("sphere", "torus"):
        for side, want in (("flat", False), ("smooth", True)):
            me = scene.objects[f"{shape}_{side}"].data
            flags = np.empty(len(me.polygons), dtype=bool)
            me.polygons.foreach_get("use_smooth", flags)
            assert np.all(flags == want), (shape, side)
        assert (len(scene.objects[f"{shape}_flat"].data.polygons)
                == len(scene.objects[f"{shape}_smooth"].data.polygons))
    assert [o.data.type for o in scene.objects if o.type == "LIGHT"] == ["POINT"]


def test_soft_shadows_light_kinds():
    scene = catalogue.build("soft_shadows")
    area, point, sun = (scene.objects[n].data for n in ("area", "point_r05", "sun_10deg"))
    assert area.type == "AREA" and area.shape == "RECTANGLE"
    assert point.type == "POINT" and point.shadow_soft_size == pytest.approx(0.5)
    assert sun.type == "SUN" and math.degrees(sun.angle) == pytest.approx(10.0)
    ground_top = 0.0
    for n in ("blocker_area", "blocker_point", "blocker_sun"):
        lo, _ = world_bounds([scene.objects[n]])
        assert lo[2] > ground_top + 0.1  # floating: a gap under each blocker


def test_dof_focuses_on_middle_sphere():
    scene = catalogue.build("dof")
    dof = scene.camera.data.dof
    assert dof.use_dof and dof.aperture_fstop == pytest.approx(1.4)
    spheres = sorted((o for o in scene.objects if o.name.startswith("sphere_")),
                     key=lambda o: (o.matrix_world.translation - scene.camera.location).length)
    assert dof.focus_object == spheres[len(spheres) // 2]


def test_motion_blur_cube_moves_linearly_along_x():
    scene = catalogue.build("motion_blur")
    assert scene.render.use_motion_blur and scene.render.motion_blur_shutter == pytest.approx(0.5)
    cube = scene.objects["moving_cube"]
    xs = []
    for f in (1.0, 1.5, 2.0, 3.0):
        scene.frame_set(int(f), subframe=f - int(f))
        xs.append(cube.matrix_world.translation.x)
    assert xs == pytest.approx([-1.5, -0.75, 0.0, 1.5], abs=1e-5)
    assert scene.frame_start <= 2 <= scene.frame_end


def test_radiosity_room_closed_diffuse_lit_from_outside():
    from scenes import radiosity_room as rr
    scene = catalogue.build("radiosity_room")
    shell = [scene.objects[n] for n, _ in rr._walls()]
    lo, hi = world_bounds(shell)
    centre = (lo + hi) / 2
    area = 0.0
    for obj in shell:
        c, n, a = world_faces(obj)
        assert np.all(np.sum(n * (centre - c), axis=1) > 0), obj.name
        area += a.sum()
    w, d, h = hi - lo
    window = (rr.WIN_Y1 - rr.WIN_Y0) * (rr.WIN_Z1 - rr.WIN_Z0)
    assert area == pytest.approx(2 * (w * d + w * h + d * h) - window)  # closed but the window
    lamp = scene.objects["window_light"]
    p = np.array(lamp.matrix_world.translation)
    assert np.any(p < lo) or np.any(p > hi), "the light must be outside the room"
    axis = np.array(lamp.matrix_world.to_3x3() @ Vector((0, 0, -1)))
    t = (rr.X1 - p[0]) / axis[0]
    y, z = (p + t * axis)[1:]
    assert rr.WIN_Y0 < y < rr.WIN_Y1 and rr.WIN_Z0 < z < rr.WIN_Z1
    for mat in bpy.data.materials:
        assert node_types(mat) == {"ShaderNodeBsdfDiffuse"}, mat.name
    assert scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value == 0.0


def test_stiff_box_closed_and_099():
    scene = catalogue.build("stiff_box")
    total = 0.0
    for obj in (o for o in scene.objects if o.type == "MESH"):
        c, n, a = world_faces(obj)
        assert np.all(np.sum(n * (np.array([0, 0, 0.5]) - c), axis=1) > 0), obj.name
        total += a.sum()
        nodes = obj.data.materials[0].node_tree.nodes
        if obj.name == "emitter":
            assert a.sum() == pytest.approx(0.01)
            assert nodes["Emission"].inputs["Strength"].default_value > 0
        else:
            assert tuple(nodes["Diffuse BSDF"].inputs["Color"].default_value)[:3] \
                == pytest.approx((0.99,) * 3)
    assert total == pytest.approx(6.0)          # six unit faces, no gap, no overlap
    cam = np.array(scene.camera.matrix_world.translation)
    assert np.all(np.abs(cam[:2]) < 0.5) and 0 < cam[2] < 1   # seen from inside


def test_large_mesh_has_a_million_triangles():
    scene = catalogue.build("large_mesh")
    dg = bpy.context.evaluated_depsgraph_get()
    tris = 0
    for obj in scene.objects:
        if obj.type == "MESH":
            ev = obj.evaluated_get(dg)
            me = ev.to_mesh()
            me.calc_loop_triangles()
            tris += len(me.loop_triangles)
            ev.to_mesh_clear()
    assert tris >= 1_000_000
    assert [o.data.type for o in scene.objects if o.type == "LIGHT"] == ["SUN"]


def test_instances_has_ten_thousand_instances_of_one_mesh():
    scene = catalogue.build("instances")
    dg = bpy.context.evaluated_depsgraph_get()
    meshes, n = set(), 0
    for inst in dg.object_instances:
        if inst.is_instance:
            n += 1
            meshes.add(inst.object.original.data.name)
    assert n >= 10_000
    assert len(meshes) == 1  # one mesh datablock, not duplicated
    assert [o.data.type for o in scene.objects if o.type == "LIGHT"] == ["SUN"]


# --------------------------------------------------------------------------- textured

def _image_array(img):
    """(H, W, 4) float32 of a bpy image, rows top-down as in its file."""
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    return px.reshape(h, w, 4)[::-1]


TEXTURED_IMAGES = {"checker.png": ((256, 256), False, "sRGB"),
                   "bumps_normal.png": ((256, 256), False, "Non-Color"),
                   "leaf.png": ((128, 128), False, "sRGB"),
                   "gradient.exr": ((128, 16), True, None)}


def test_textured_images_are_generated_and_packed():
    import glob
    import tempfile
    from scenes import textured
    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "illum_textured_*")))
    catalogue.build("textured")
    assert set(glob.glob(os.path.join(tempfile.gettempdir(), "illum_textured_*"))) == before
    assert {i.name for i in bpy.data.images} == set(TEXTURED_IMAGES)
    for name, (size, is_float, space) in TEXTURED_IMAGES.items():
        img = bpy.data.images[name]
        assert img.packed_file is not None and img.source == "FILE", name
        assert tuple(img.size) == size and img.is_float == is_float, name
        if space is not None:
            assert img.colorspace_settings.name == space, name
    px = {n: _image_array(bpy.data.images[n]) for n in TEXTURED_IMAGES}
    assert np.allclose(px["checker.png"][..., :3] * 255, textured.checker_pixels(), atol=1e-3)
    assert np.allclose(px["gradient.exr"][..., :3], textured.gradient_exr_pixels(), rtol=1e-6)
    assert px["gradient.exr"][..., :3].max() > 2.0                      # HDR: above 1
    n = px["bumps_normal.png"][..., :3] * 2.0 - 1.0                     # tangent-space normals
    assert np.all(n[..., 2] > 0.3) and np.allclose(np.linalg.norm(n, axis=-1), 1.0, atol=0.02)
    assert n[..., 0].min() < -0.4 < 0.4 < n[..., 0].max()               # the bumps tilt them
    alpha = px["leaf.png"][..., 3]
    assert alpha.min() == 0.0 and alpha.max() == 1.0 and 0.2 < alpha.mean() < 0.6
    assert np.all(px["leaf.png"][..., 1] > px["leaf.png"][..., 0])      # green even where alpha is 0


def test_textured_node_graphs_and_colour_attribute():
    scene = catalogue.build("textured")
    obj = scene.objects

    def nodes(name):
        return node_types(obj[name].data.materials[0])
    assert {"ShaderNodeUVMap", "ShaderNodeTexImage", "ShaderNodeBsdfPrincipled"} <= nodes("floor")
    assert "ShaderNodeNormalMap" in nodes("normal_tile")
    assert {"ShaderNodeTexImage", "ShaderNodeEmission"} == nodes("exr_sign")
    assert {"ShaderNodeVertexColor", "ShaderNodeBsdfDiffuse"} == nodes("color_cube")
    glossy = "ShaderNodeBsdfAnisotropic" if bpy.app.version >= (4, 0, 0) else "ShaderNodeBsdfGlossy"
    assert {"ShaderNodeLayerWeight", "ShaderNodeMixShader", "ShaderNodeBsdfDiffuse",
            glossy} == nodes("car_paint_blob")
    assert {"ShaderNodeTexImage", "ShaderNodeMixShader", "ShaderNodeBsdfTransparent",
            "ShaderNodeBsdfPrincipled"} == nodes("leaves")
    leaf = obj["leaves"].data.materials[0].node_tree
    mix = next(n for n in leaf.nodes if n.bl_idname == "ShaderNodeMixShader")
    assert mix.inputs[0].links[0].from_socket.name == "Alpha"
    assert mix.inputs[1].links[0].from_node.bl_idname == "ShaderNodeBsdfTransparent"
    paint = obj["car_paint_blob"].data.materials[0].node_tree
    mix = next(n for n in paint.nodes if n.bl_idname == "ShaderNodeMixShader")
    assert mix.inputs[0].links[0].from_socket.name == "Fresnel"
    for name in ("floor", "normal_tile", "exr_sign", "leaves"):
        assert [uv.name for uv in obj[name].data.uv_layers] == ["UVMap"], name
    me = obj["color_cube"].data
    attr = me.color_attributes["Col"]
    assert (attr.data_type, attr.domain) == ("FLOAT_COLOR", "POINT")
    col = np.empty(len(me.vertices) * 4, np.float32)
    attr.data.foreach_get("color", col)
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    assert np.allclose(col.reshape(-1, 4)[:, :3], (co - co.min(axis=0)) / 0.7, atol=1e-6)
    kinds = sorted(o.data.type for o in scene.objects if o.type == "LIGHT")
    assert kinds == ["POINT", "SUN"]
    assert max(scene.world.node_tree.nodes["Background"].inputs["Color"].default_value[:3]) < 0.1


def test_textured_renders_from_its_blend_without_the_image_files(tmp_path):
    catalogue.build("textured")
    path = str(tmp_path / "textured.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, check_existing=False)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    assert os.listdir(tmp_path) == ["textured.blend"]
    for name, (size, _, _) in TEXTURED_IMAGES.items():
        img = bpy.data.images[name]
        assert img.packed_file is not None and tuple(img.size) == size and img.has_data, name


@pytest.fixture(scope="module")
def textured_export():
    from addon.loader import load_scene
    return load_scene(catalogue.path("textured"), width=32, height=24)


def test_textured_exports_shaders_images_and_attributes(textured_export):
    sc, _ = textured_export
    assert sc.warnings == []
    assert len(sc.shaders) == 6
    types = {n["type"] for g in sc.shaders for n in g["nodes"].values()}
    assert {"TEX_IMAGE", "UVMAP", "NORMAL_MAP", "VERTEX_COLOR", "LAYER_WEIGHT", "MIX_SHADER",
            "BSDF_TRANSPARENT", "EMISSION", "BSDF_PRINCIPLED"} <= types
    images = {i.name: i for i in sc.images}
    assert set(images) == set(TEXTURED_IMAGES)
    assert not any(i.missing for i in sc.images)
    assert images["gradient.exr"].pixels.dtype == np.float32
    assert images["gradient.exr"].pixels[..., :3].max() > 2.0
    assert images["checker.png"].pixels.dtype == np.uint8
    assert images["bumps_normal.png"].colorspace == "Non-Color"
    leaf_alpha = images["leaf.png"].pixels[..., 3]
    assert leaf_alpha.min() == 0 and leaf_alpha.max() == 255
    attrs = sc.attributes
    assert {"uv:UVMap", "tangent:UVMap", "color:Col"} <= set(attrs)
    T = len(sc.triangles)
    for key in ("uv:UVMap", "tangent:UVMap", "color:Col"):
        assert attrs[key].shape[:2] == (T, 3) and np.all(np.isfinite(attrs[key])), key
    oid = {n: i for i, n in enumerate(sc.object_names)}
    tile = sc.object_index == oid["normal_tile"]
    t = attrs["tangent:UVMap"][tile]
    assert np.allclose(np.linalg.norm(t[..., :3], axis=-1), 1.0, atol=1e-4)
    assert np.all(np.abs(t[..., 3]) == 1.0)
    # the tile's u runs along its local +x: turned 25 deg about z, leaning back 10 deg
    assert np.allclose(t[..., :3], [math.cos(math.radians(25)), math.sin(math.radians(25)), 0.0],
                       atol=1e-4)
    floor_uv = attrs["uv:UVMap"][sc.object_index == oid["floor"]]
    assert floor_uv.min() == pytest.approx(0.0) and floor_uv.max() == pytest.approx(3.0)
    col = attrs["color:Col"][sc.object_index == oid["color_cube"]]
    assert col[..., :3].min() == pytest.approx(0.0, abs=1e-6)
    assert col[..., :3].max() == pytest.approx(1.0, abs=1e-6) and np.all(col[..., 3] == 1.0)


@pytest.mark.parametrize("mode", catalogue.MODES["textured"])
def test_textured_renders_in_its_modes(textured_export, mode):
    """Each mode the scene is meant for renders it (32 x 24, 2 samples): finite, not black,
    and the checker texture shows on the floor near the camera (its pixels differ)."""
    from engine import RenderSettings, render
    from engine.render import available_modes
    if mode not in available_modes():
        pytest.skip(f"{mode} not built")
    sc, _ = textured_export
    out = render(sc, RenderSettings(mode=mode, samples=2, max_depth=4))
    img = out.image
    assert img.shape == (24, 32, 4) and np.all(np.isfinite(img))
    assert float(img[..., :3].mean()) > 0.05, "a black image"
    assert out.stats["nonfinite_samples"] == 0
    floor = img[-4:, :, :3].mean(axis=-1)             # the bottom rows: floor only
    assert floor.std() > 0.15, f"no checker on the floor (std {floor.std():.3f})"
