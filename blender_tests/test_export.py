"""The exporter against Blender's own data, on scenes built in each test."""
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the export tests")
from mathutils import Matrix  # noqa: E402

import addon_helpers as H  # noqa: E402
from scenes._common import linear_keys  # noqa: E402
from engine.scene import LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN, LIGHT_AREA, AREA_RECTANGLE, AREA_DISK  # noqa: E402


def _world_verts(obj):
    """Blender's evaluated vertex positions of ``obj`` in world space."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    co = np.array([ev.matrix_world @ v.co for v in me.vertices])
    ev.to_mesh_clear()
    return co


# -------------------------------------------------------------------- geometry
def test_subdivision_modifier_is_applied(empty_scene):
    H.camera()
    ob = H.cube()
    ob.location = (0.5, 0.2, -0.1)
    mod = ob.modifiers.new("sub", "SUBSURF")
    mod.levels = mod.render_levels = 2
    s = H.export()
    want = _world_verts(ob)
    assert s.vertices.shape == want.shape                      # 8 → 98 vertices
    assert s.vertices.shape[0] > 8
    np.testing.assert_allclose(s.vertices, want, atol=1e-5)
    assert s.triangle_count == 2 * 6 * 16                      # 96 quads → 192 triangles


def test_array_modifier_positions(empty_scene):
    H.camera()
    ob = H.cube(size=0.5)
    mod = ob.modifiers.new("arr", "ARRAY")
    mod.count = 4
    mod.relative_offset_displace = (2.0, 0, 0)
    s = H.export()
    assert s.triangle_count == 4 * 12
    np.testing.assert_allclose(s.vertices.min(0), (-0.25, -0.25, -0.25), atol=1e-6)
    np.testing.assert_allclose(s.vertices.max(0), (0.25 + 3 * 1.0, 0.25, 0.25), atol=1e-6)


def test_smooth_and_flat_normals(empty_scene):
    H.camera()
    flat = H.cube("Flat", location=(-2, 0, 0))
    smooth = H.cube("Smooth", location=(2, 0, 0))
    for p in smooth.data.polygons:
        p.use_smooth = True
    s = H.export()
    names = s.object_names
    fi, si = names.index("Flat"), names.index("Smooth")
    fmask, smask = s.object_index == fi, s.object_index == si
    assert not s.smooth[fmask].any() and s.smooth[smask].all()
    # Flat: every corner normal is the face normal.
    fn = s.face_normals()
    np.testing.assert_allclose(s.normals[fmask], np.repeat(fn[fmask][:, None], 3, 1), atol=1e-5)
    # Smooth cube corners: the normalised vertex direction (1,1,1)/√3 (up to sign per corner).
    v = s.vertices[s.triangles[smask]] - np.array([2, 0, 0], np.float32)
    expect = v / np.linalg.norm(v, axis=2, keepdims=True)
    np.testing.assert_allclose(s.normals[smask], expect, atol=1e-5)
    # …and the same as Blender's own corner normals.
    me = smooth.data
    bl = H.blender_corner_normals(me)
    me.calc_loop_triangles()
    loops = np.empty(len(me.loop_triangles) * 3, np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    np.testing.assert_allclose(s.normals[smask].reshape(-1, 3), bl[loops], atol=1e-5)


def test_collection_instance_transforms(empty_scene):
    H.camera()
    coll = bpy.data.collections.new("Src")
    bpy.context.scene.collection.children.link(coll)
    src = H.cube("Src", size=1.0)
    bpy.context.scene.collection.objects.unlink(src)
    coll.objects.link(src)
    coll.hide_render = False
    bpy.context.view_layer.layer_collection.children["Src"].exclude = True
    mats = []
    for i, (loc, rot, sc) in enumerate([((3, 0, 0), 0.0, 1.0), ((0, 4, 1), math.pi / 4, 2.0),
                                        ((-2, -1, 0.5), math.pi / 2, 0.5)]):
        e = bpy.data.objects.new(f"Inst{i}", None)
        e.instance_type = "COLLECTION"
        e.instance_collection = coll
        e.location, e.rotation_euler, e.scale = loc, (0, 0, rot), (sc, sc, sc)
        H.link(e)
        mats.append(e)
    inst = H.export()
    assert inst.triangle_count == 12 and inst.instances.count == 3     # one prototype, 3 matrices
    s = inst.flattened()
    assert s.triangle_count == 3 * 12
    assert len(set(s.object_index.tolist())) == 3
    bpy.context.view_layer.update()
    local = np.array([v.co[:] for v in src.data.vertices])
    for e in mats:
        m = np.array(e.matrix_world)
        want = local @ m[:3, :3].T + m[:3, 3]
        # The instance's 8 vertices are somewhere in the export (each instance once).
        d = np.linalg.norm(s.vertices[None, :, :] - want[:, None, :], axis=2).min(axis=1)
        assert d.max() < 1e-5


def test_mesh_read_once_for_many_instances(empty_scene, monkeypatch):
    H.camera()
    from addon.export import mesh as mesh_mod
    calls = []
    orig = mesh_mod.read_mesh
    monkeypatch.setattr(mesh_mod, "read_mesh", lambda o, t: calls.append(o.name) or orig(o, t))
    grid = H.mesh_object("Grid", [(x, y, 0) for x in range(5) for y in range(4)], [])
    src = H.cube("Dot", size=0.2)
    src.parent = grid
    grid.instance_type = "VERTS"
    s = H.export()
    assert s.triangle_count == 12 and s.flattened_triangle_count == 20 * 12
    assert calls.count("Dot") == 1


def test_export_can_flatten_instances(empty_scene):
    H.camera()
    grid = H.mesh_object("Grid", [(x, y, 0) for x in range(3) for y in range(2)], [])
    src = H.cube("Dot", size=0.2)
    src.parent = grid
    grid.instance_type = "VERTS"
    from addon.export import export_scene
    bpy.context.view_layer.update()
    s = export_scene(bpy.context.evaluated_depsgraph_get(), instancing=False)
    assert s.instances is None and s.triangle_count == 6 * 12


def test_instances_scene_exports_one_prototype_and_the_depsgraph_matrices():
    """scenes/instances.py: 10,000 vertex instances of one cube → the cube's
    vertices once, one instance row per depsgraph instance with its matrix."""
    from scenes import catalogue
    from addon.export import export_scene
    catalogue.build("instances")
    dg = bpy.context.evaluated_depsgraph_get()
    want = [np.array(i.matrix_world, np.float64) for i in dg.object_instances
            if i.is_instance and i.object.type == "MESH"]
    cube = bpy.data.objects["cube"]
    ground = bpy.data.objects["ground"]
    s = export_scene(dg)
    assert s.instances.count == len(want) == 10_000
    assert s.vertices.shape[0] == len(cube.data.vertices) + len(ground.data.vertices)
    proto = s.object_names.index("cube")
    assert np.all(s.instances.object == proto)
    got = s.instances.matrix
    np.testing.assert_allclose(got, np.array(want), atol=1e-6)
    assert s.flattened_triangle_count == s.triangle_count - 12 + 12 * 10_000


def test_mirrored_instance_keeps_front_side(empty_scene):
    H.camera()
    ob = H.plane()
    ob.scale = (-1, 1, 1)                          # det < 0
    s = H.export()
    fn = s.face_normals()
    assert np.allclose(fn[:, 2], 1.0, atol=1e-6)   # still facing +Z
    assert np.allclose(s.normals[:, :, 2], 1.0, atol=1e-6)


def test_mirrored_instances_flatten_to_the_front_side(empty_scene):
    """Two instances, one mirrored: Scene.flattened() keeps the front side (+Z) like
    the exporter's own flattening of a single mirrored object."""
    H.camera()
    coll = bpy.data.collections.new("Src")
    bpy.context.scene.collection.children.link(coll)
    src = H.plane("P")
    bpy.context.scene.collection.objects.unlink(src)
    coll.objects.link(src)
    bpy.context.view_layer.layer_collection.children["Src"].exclude = True
    for i, sx in enumerate((1.0, -1.0)):
        e = bpy.data.objects.new(f"I{i}", None)
        e.instance_type, e.instance_collection = "COLLECTION", coll
        e.location, e.scale = (3 * i, 0, 0), (sx, 1, 1)
        H.link(e)
    s = H.export()
    assert s.instances.count == 2 and np.linalg.det(s.instances.matrix[1, :3, :3]) < 0
    f = s.flattened()
    assert np.allclose(f.face_normals()[:, 2], 1.0, atol=1e-6)
    assert np.allclose(f.normals[:, :, 2], 1.0, atol=1e-6)


# ------------------------------------------------------------------- materials
def _row(s, name):
    i = s.materials.names.index(name)
    m = s.materials
    return {k: getattr(m, k)[i] for k in ("ka", "kd", "ks", "n", "mirror", "transmittance", "ior",
                                          "emission", "base_color", "roughness", "metallic",
                                          "specular", "transmission", "multiscatter")}


def _material_scene(mat):
    H.camera()
    ob = H.plane()
    ob.data.materials.append(mat)
    return H.export()


def test_principled_mapping(empty_scene):
    m, node = H.node_material("P", "ShaderNodeBsdfPrincipled", **{
        "Base Color": (0.5, 0.25, 0.1, 1), "Metallic": 0.25, "Roughness": 0.5, "IOR": 1.5})
    r = _row(_material_scene(m), "P")
    base = np.array([0.5, 0.25, 0.1])
    np.testing.assert_allclose(r["base_color"], base, rtol=1e-6)
    np.testing.assert_allclose(r["kd"], base * 0.75, rtol=1e-6)
    np.testing.assert_allclose(r["ka"], r["kd"])
    np.testing.assert_allclose(r["ks"], 0.04 * 0.75 + base * 0.25, rtol=1e-5)
    alpha = 0.25
    assert r["n"] == pytest.approx(2 / alpha ** 2 - 2, rel=1e-6)
    assert (r["roughness"], r["metallic"], r["specular"]) == pytest.approx((0.5, 0.25, 0.5))
    assert not r["mirror"].any() and not r["transmittance"].any()


def test_principled_distribution_sets_multiscatter(empty_scene):
    m, node = H.node_material("MS", "ShaderNodeBsdfPrincipled")
    assert node.distribution == "MULTI_GGX"          # Blender's default
    assert _row(_material_scene(m), "MS")["multiscatter"] == 1.0
    node.distribution = "GGX"
    assert _row(_material_scene(m), "MS")["multiscatter"] == 0.0


def test_principled_specular_zero_is_lambert(empty_scene):
    m, _ = H.node_material("L", "ShaderNodeBsdfPrincipled", **{"Specular IOR Level": 0.0})
    r = _row(_material_scene(m), "L")
    np.testing.assert_allclose(r["kd"], 0.8, rtol=1e-6)
    assert not r["ks"].any()


def test_diffuse_glossy_glass_emission(empty_scene):
    H.camera()
    specs = [("D", "ShaderNodeBsdfDiffuse", {"Color": (0.2, 0.4, 0.6, 1)}),
             ("G", "ShaderNodeBsdfGlossy", {"Color": (0.9, 0.8, 0.7, 1), "Roughness": 0.0}),
             ("T", "ShaderNodeBsdfGlass", {"Color": (1, 1, 1, 1), "Roughness": 0.0, "IOR": 1.5}),
             ("E", "ShaderNodeEmission", {"Color": (1, 0.5, 0.25, 1), "Strength": 4.0})]
    for i, (name, t, inp) in enumerate(specs):
        m, _ = H.node_material(name, t, **inp)
        H.plane(name, location=(3 * i, 0, 0)).data.materials.append(m)
    s = H.export()
    d, g, t, e = (_row(s, n) for n in "DGTE")
    np.testing.assert_allclose(d["kd"], (0.2, 0.4, 0.6), rtol=1e-6)
    assert not d["ks"].any() and not d["mirror"].any()
    np.testing.assert_allclose(g["mirror"], (0.9, 0.8, 0.7), rtol=1e-6)   # ideal mirror
    assert not g["kd"].any() and g["metallic"] == 1.0
    np.testing.assert_allclose(t["transmittance"], 1.0)
    np.testing.assert_allclose(t["mirror"], 0.04, rtol=1e-5)
    assert t["ior"] == pytest.approx(1.5) and t["transmission"] == 1.0 and not t["kd"].any()
    np.testing.assert_allclose(e["emission"], (4, 2, 1), rtol=1e-6)
    assert not e["kd"].any()


def test_mix_and_add_shaders(empty_scene):
    m = bpy.data.materials.new("Mix")
    if bpy.app.version < (5, 0, 0):
        m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        if n.type != "OUTPUT_MATERIAL":
            nt.nodes.remove(n)
    out = next(n for n in nt.nodes if n.type == "OUTPUT_MATERIAL")
    mix = nt.nodes.new("ShaderNodeMixShader")
    mix.inputs[0].default_value = 0.25
    dif = nt.nodes.new("ShaderNodeBsdfDiffuse")
    dif.inputs["Color"].default_value = (0.8, 0.4, 0.2, 1)
    add = nt.nodes.new("ShaderNodeAddShader")
    gl = nt.nodes.new("ShaderNodeBsdfGlossy")
    gl.inputs["Color"].default_value = (1, 1, 1, 1)
    gl.inputs["Roughness"].default_value = 0.0
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 2.0
    nt.links.new(dif.outputs[0], mix.inputs[1])
    nt.links.new(gl.outputs[0], add.inputs[0])
    nt.links.new(em.outputs[0], add.inputs[1])
    nt.links.new(add.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], out.inputs["Surface"])
    r = _row(_material_scene(m), "Mix")
    np.testing.assert_allclose(r["kd"], 0.75 * np.array([0.8, 0.4, 0.2]), rtol=1e-6)
    np.testing.assert_allclose(r["mirror"], 0.25, rtol=1e-6)
    np.testing.assert_allclose(r["emission"], 0.25 * 2.0, rtol=1e-6)


def test_unknown_node_warns_and_uses_viewport_colour(empty_scene):
    m, node = H.node_material("Toon", "ShaderNodeBsdfToon")
    m.diffuse_color = (0.1, 0.7, 0.3, 1)
    s = _material_scene(m)
    r = _row(s, "Toon")
    np.testing.assert_allclose(r["kd"], (0.1, 0.7, 0.3), rtol=1e-6)
    assert any("Toon" in w and node.name in w for w in s.warnings)


def test_linked_texture_input_is_evaluated(empty_scene):
    """A Checker into a Diffuse colour: compiled (varying over the surface, no
    warning), the material's row the texture's average over the faces."""
    m, node = H.node_material("Tex", "ShaderNodeBsdfDiffuse")
    tex = m.node_tree.nodes.new("ShaderNodeTexChecker")
    m.node_tree.links.new(tex.outputs[0], node.inputs["Color"])
    s = _material_scene(m)
    i = s.materials.names.index("Tex")
    assert s.shader_table().varying[i] and not s.warnings
    kd = s.materials.kd[i]
    assert 0.2 - 1e-6 <= kd.min() and kd.max() <= 0.8 + 1e-6


def test_rgb_node_input_is_followed(empty_scene):
    m, node = H.node_material("RGB", "ShaderNodeBsdfDiffuse")
    rgb = m.node_tree.nodes.new("ShaderNodeRGB")
    rgb.outputs[0].default_value = (0.3, 0.2, 0.1, 1)
    m.node_tree.links.new(rgb.outputs[0], node.inputs["Color"])
    s = _material_scene(m)
    np.testing.assert_allclose(_row(s, "RGB")["kd"], (0.3, 0.2, 0.1), rtol=1e-6)
    assert not s.warnings


def test_material_illum_override(empty_scene):
    m, _ = H.node_material("Ov", "ShaderNodeBsdfDiffuse")
    ill = m.illum
    ill.use_node_tree = False
    ill.kd, ill.ks, ill.n, ill.mirror, ill.ior = (0.1, 0.2, 0.3), (0.5, 0.5, 0.5), 77.0, (0.3, 0.3, 0.3), 1.33
    r = _row(_material_scene(m), "Ov")
    np.testing.assert_allclose(r["kd"], (0.1, 0.2, 0.3), rtol=1e-6)
    np.testing.assert_allclose(r["ks"], 0.5)
    assert r["n"] == pytest.approx(77.0) and r["ior"] == pytest.approx(1.33)
    np.testing.assert_allclose(r["mirror"], 0.3, rtol=1e-6)


def test_material_slots_per_face(empty_scene):
    H.camera()
    ob = H.mesh_object("Two", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)],
                       [(0, 1, 2, 3), (1, 4, 5, 2)])
    a, _ = H.node_material("A", "ShaderNodeBsdfDiffuse")
    b, _ = H.node_material("B", "ShaderNodeBsdfDiffuse")
    ob.data.materials.append(a)
    ob.data.materials.append(b)
    ob.data.polygons[1].material_index = 1
    s = H.export()
    names = [s.materials.names[i] for i in s.material]
    assert names == ["A", "A", "B", "B"]


# ---------------------------------------------------------------------- lights
def test_point_light_units(empty_scene):
    H.camera()
    H.light("POINT", location=(1, 2, 3), energy=1000.0, color=(1.0, 0.5, 0.25), shadow_soft_size=0.2)
    s = H.export()
    L = s.lights
    assert L.count == 1 and L.kind[0] == LIGHT_POINT
    assert L.power[0] == pytest.approx(1000.0)
    np.testing.assert_allclose(L.color[0], (1.0, 0.5, 0.25), rtol=1e-6)
    np.testing.assert_allclose(L.position[0], (1, 2, 3))
    assert L.radius[0] == pytest.approx(0.2)
    # 5.0 default soft falloff on; 3.x has no such setting → False.
    assert bool(L.soft_falloff[0]) == bool(getattr(bpy.data.lights[0], "use_soft_falloff", False))


def test_spot_sun_area_lights(empty_scene):
    H.camera()
    H.light("SPOT", energy=500.0, spot_size=math.radians(30), spot_blend=0.3)
    H.light("SUN", energy=3.0, angle=math.radians(10))
    H.light("AREA", energy=200.0, shape="RECTANGLE", size=2.0, size_y=0.5,
            spread=math.radians(90))
    disk = H.light("AREA", energy=100.0, shape="DISK", size=1.5)
    disk.name = "Disk"
    s = H.export()
    L = s.lights
    k = list(L.kind)
    sp, su = k.index(LIGHT_SPOT), k.index(LIGHT_SUN)
    assert L.spot_size[sp] == pytest.approx(math.radians(30)) and L.spot_blend[sp] == pytest.approx(0.3)
    assert L.power[su] == pytest.approx(3.0) and L.angle[su] == pytest.approx(math.radians(10))
    rect = [i for i in range(L.count) if L.kind[i] == LIGHT_AREA and L.shape[i] == AREA_RECTANGLE][0]
    assert (L.size_x[rect], L.size_y[rect]) == pytest.approx((2.0, 0.5))
    assert L.spread[rect] == pytest.approx(math.radians(90))
    d = [i for i in range(L.count) if L.kind[i] == LIGHT_AREA and L.shape[i] == AREA_DISK][0]
    assert (L.size_x[d], L.size_y[d]) == pytest.approx((1.5, 1.5))
    np.testing.assert_allclose(L.direction[d], (0, 0, -1), atol=1e-6)


@pytest.mark.skipif("exposure" not in bpy.types.Light.bl_rna.properties,
                    reason="light exposure/temperature exist from Blender 4.x")
def test_light_exposure_and_temperature(empty_scene):
    H.camera()
    ob = H.light("POINT", energy=10.0, color=(1, 1, 1), exposure=2.0)
    s = H.export()
    np.testing.assert_allclose(s.lights.color[0], 4.0, rtol=1e-6)
    ob.data.exposure = 0.0
    ob.data.use_temperature = True
    ob.data.temperature = 3000.0
    s = H.export()
    np.testing.assert_allclose(s.lights.color[0], ob.data.temperature_color[:3], rtol=1e-5)
    assert s.lights.color[0][0] > s.lights.color[0][2]          # warm


# ---------------------------------------------------------------------- camera
@pytest.mark.parametrize("fit,res", [("AUTO", (32, 24)), ("AUTO", (24, 32)),
                                     ("HORIZONTAL", (24, 32)), ("VERTICAL", (32, 24))])
def test_camera_fov_matches_blender(empty_scene, fit, res):
    from engine.camera import view_plane
    sc = empty_scene
    sc.render.resolution_x, sc.render.resolution_y = res
    cam = H.camera(lens=35.0, sensor_width=36.0, sensor_height=20.0, sensor_fit=fit)
    s = H.export()
    c = s.camera
    assert (c.width, c.height) == res and c.lens_mm == 35.0 and c.sensor_fit == fit
    left, right, bottom, top = view_plane(c)
    # Blender's own view frame at distance 1 (camera_data.view_frame of the scene).
    frame = [np.array(v) for v in cam.data.view_frame(scene=sc)]
    xs, ys, zs = zip(*frame)
    z = -zs[0]
    assert 2 * math.atan((right - left) / 2) == pytest.approx(2 * math.atan((max(xs) - min(xs)) / 2 / z), rel=1e-5)
    assert 2 * math.atan((top - bottom) / 2) == pytest.approx(2 * math.atan((max(ys) - min(ys)) / 2 / z), rel=1e-5)


def test_camera_dof_border_percentage(empty_scene):
    sc = empty_scene
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 200, 100, 50
    sc.render.use_border = True
    sc.render.border_min_x, sc.render.border_max_x = 0.25, 0.75
    sc.render.pixel_aspect_x = 2.0
    cam = H.camera(location=(0, -6, 0), lens=50.0)
    cam.data.dof.use_dof = True
    cam.data.dof.aperture_fstop = 2.0
    cam.data.dof.aperture_blades = 6
    cam.data.dof.aperture_ratio = 1.5
    target = H.cube("Target", size=0.1, location=(1.0, 2.0, 0.5))
    cam.data.dof.focus_object = target
    c = H.export().camera
    assert (c.width, c.height) == (100, 50)
    assert c.pixel_aspect == pytest.approx(2.0)
    assert c.aperture_radius == pytest.approx(50e-3 / 4)
    assert c.focus_distance == pytest.approx(8.0)            # depth along the view axis (+Y)
    assert (c.aperture_blades, c.aperture_ratio) == (6, pytest.approx(1.5))
    assert c.border == pytest.approx((0.25, 0.0, 0.75, 1.0))
    cam.data.dof.focus_object = None
    cam.data.dof.focus_distance = 3.5
    assert H.export().camera.focus_distance == pytest.approx(3.5)


def test_ortho_camera(empty_scene):
    H.camera(type="ORTHO", ortho_scale=4.0)
    c = H.export().camera
    assert c.kind == 1 and c.ortho_scale == 4.0


def test_no_camera_is_an_error(empty_scene):
    H.cube()
    with pytest.raises(ValueError, match="camera"):
        H.export()


# ----------------------------------------------------------------------- world
def test_world_background_and_none(empty_scene):
    H.camera()
    assert np.all(H.export().world == 0)                     # empty factory scene: no world
    H.world((0.5, 0.25, 0.125), strength=2.0)
    np.testing.assert_allclose(H.export().world, (1.0, 0.5, 0.25), rtol=1e-6)


# ---------------------------------------------------------------------- motion
@pytest.mark.parametrize("position,times", [("CENTER", (-0.25, 0.25)), ("START", (0.0, 0.5)),
                                            ("END", (-0.5, 0.0))])
def test_motion_blur_deltas(empty_scene, position, times):
    sc = empty_scene
    H.camera()
    ob = H.cube("Mover")
    for f, x in ((1, 0.0), (3, 3.0)):
        ob.location = (x, 0, 0)
        ob.keyframe_insert("location", frame=f)
    linear_keys(ob)
    still = H.cube("Still", location=(0, 3, 0))
    sc.frame_set(2)
    sc.render.use_motion_blur = True
    sc.render.motion_blur_shutter = 0.5
    if hasattr(sc.render, "motion_blur_position"):
        sc.render.motion_blur_position = position
    else:
        sc.cycles.motion_blur_position = position
    s = H.export()
    assert s.motion_times[0] == pytest.approx(times[0]) and s.motion_times[-1] == pytest.approx(times[1])
    mi, si = s.object_names.index("Mover"), s.object_names.index("Still")
    dx = s.object_motion[mi, :, 0, 3]
    np.testing.assert_allclose(dx, 1.5 * np.asarray(s.motion_times), atol=1e-5)   # 1.5 m / frame
    np.testing.assert_allclose(s.object_motion[si], np.broadcast_to(np.eye(4), s.object_motion[si].shape), atol=1e-9)
    assert sc.frame_current == 2
    assert s.camera.shutter == pytest.approx(times)


def test_motion_blur_keeps_moving_instances_instanced(empty_scene):
    """Collection instances on animated empties: with motion blur the cube is
    still stored once; each instance's deltas are its empty's motion
    (Scene.instances.motion) and match what the flattening export gives per
    object; DISTRIBUTED renders both exports alike."""
    from addon.export import export_scene
    from engine import RenderSettings, render
    sc = empty_scene
    H.camera(location=(0, -9, 0.5))
    H.light("POINT", location=(2, -3, 5), energy=800)
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 48, 27, 100
    coll = bpy.data.collections.new("Src")
    sc.collection.children.link(coll)
    src = H.cube("Src", size=1.0)
    sc.collection.objects.unlink(src)
    coll.objects.link(src)
    bpy.context.view_layer.layer_collection.children["Src"].exclude = True
    empties = []
    for i, loc in enumerate([(-2, 0, 0), (0, 0, 0), (2, 0, 0)]):
        e = bpy.data.objects.new(f"Inst{i}", None)
        e.instance_type, e.instance_collection = "COLLECTION", coll
        e.location = loc
        H.link(e)
        empties.append(e)
    mover, spinner = empties[0], empties[2]
    for f, z in ((1, 0.0), (3, 3.0)):
        mover.location.z = z
        mover.keyframe_insert("location", frame=f)
    for f, a in ((1, 0.0), (3, 1.0)):
        spinner.rotation_euler.z = a
        spinner.keyframe_insert("rotation_euler", frame=f)
    linear_keys(mover)
    linear_keys(spinner)
    sc.frame_set(2)
    sc.render.use_motion_blur = True
    sc.render.motion_blur_shutter = 0.5
    s = H.export()
    assert s.triangle_count == 12 and s.instances.count == 3               # the cube once
    times = np.asarray(s.motion_times)
    assert times[0] == pytest.approx(-0.25) and times[-1] == pytest.approx(0.25)
    names = [n.split("/")[0] for n in s.instances.names]
    mv, st, sp = (names.index(e.name) for e in empties)
    np.testing.assert_allclose(s.instances.motion[mv, :, 2, 3], 1.5 * times, atol=1e-5)   # 1.5 m / frame up
    np.testing.assert_allclose(s.instances.motion[st], np.broadcast_to(np.eye(4), (len(times), 4, 4)), atol=1e-9)
    full = s.instances.motion[sp] @ s.instances.matrix[sp]                  # world matrix at each sample
    ang = np.arctan2(full[:, 1, 0], full[:, 0, 0])
    np.testing.assert_allclose(ang, 0.5 + 0.5 * times, atol=1e-5)          # 0.5 rad / frame
    assert s.object_motion is None or np.allclose(s.object_motion, np.eye(4))
    flat = export_scene(bpy.context.evaluated_depsgraph_get(), instancing=False)
    assert flat.instances is None and flat.triangle_count == 36
    fl = s.flattened()
    for i in range(3):                          # the same motion, object by object
        want = fl.object_motion[len(s.object_names) + i]
        j = flat.object_names.index(s.instances.names[i])
        np.testing.assert_allclose(flat.object_motion[j], want, atol=1e-5)
    stg = RenderSettings(mode="DISTRIBUTED", samples=8, seed=4)
    a, b = render(s, stg), render(flat, stg)
    assert a.stats["raytree"]["moving_instances"] == 2 and b.stats["raytree"]["moving_objects"] == 2
    d = np.abs(a.image[..., :3] - b.image[..., :3]).max(axis=2)
    assert (d > 1e-3 * np.maximum(1.0, b.image[..., :3].max(axis=2))).sum() <= 6, d.max()
    assert np.isfinite(a.image).all() and a.image[..., :3].max() > 0.01

