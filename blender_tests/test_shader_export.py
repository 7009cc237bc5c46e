"""Node materials, images and corner attributes as the add-on exports them.

Materials are built the way users build them (Principled + Image Texture,
Mix with a Layer Weight factor, Color Ramp, nested groups, muted nodes,
reroutes, MixRGB, Normal Map, colour attributes) and the graph descriptions
(engine/shader/README.md §1) are checked node by node; images round-trip
through files written here; attributes are compared with Blender's own data.
"""
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the export tests")

import addon_helpers as H  # noqa: E402
from addon.export import attributes as A  # noqa: E402
from addon.export import image as IM  # noqa: E402
from addon.export import shader as S  # noqa: E402


# -------------------------------------------------------------------- helpers
def write_png(path, a):
    """Write (H, W, C) uint8 / uint16 ``a`` (rows top-down, as in the file) as a PNG.

    uint16 -> 16-bit PNG through pypng; anything else is cast to uint8 and written by Pillow.
    """
    a = np.ascontiguousarray(a)
    h, w, c = a.shape
    if a.dtype == np.uint16:
        import png
        with open(path, "wb") as f:
            png.Writer(w, h, greyscale=c < 3, alpha=c in (2, 4), bitdepth=16).write(
                f, a.reshape(h, w * c).tolist())
    else:
        from PIL import Image
        a = a.astype(np.uint8)
        Image.fromarray(a[..., 0] if c == 1 else a).save(path, format="PNG")
    return str(path)


def srgb_decode(c):
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def by_id(sockets, identifier):
    return next(s for s in sockets if s.identifier == identifier)


def new_material(name="M"):
    """A material with only its Material Output (5.0 starts with a Principled BSDF)."""
    return H.empty_material(name)


def describe(mat, images=None):
    warnings = []
    images = images if images is not None else IM.ImageTable(warnings)
    return S.material_graph(mat, images, warnings), images, warnings


def rgb8(seed=0, h=3, w=5):
    a = np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)
    a[..., 3] = 255
    return a


@pytest.fixture
def fresh(bpy):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


# -------------------------------------------------------------------- graphs
def test_principled_with_image_texture(fresh, tmp_path):
    a = rgb8()
    img = bpy.data.images.load(write_png(tmp_path / "albedo.png", a))
    m, nt, out = new_material()
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.inputs["Roughness"].default_value = 0.25
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image, tex.interpolation, tex.extension = img, "Closest", "CLIP"
    uv = nt.nodes.new("ShaderNodeUVMap")
    uv.uv_map = "UVMap"
    nt.links.new(uv.outputs["UV"], tex.inputs["Vector"])
    nt.links.new(tex.outputs["Color"], p.inputs["Base Color"])
    nt.links.new(p.outputs["BSDF"], out.inputs["Surface"])
    g, images, warnings = describe(m)
    assert warnings == []
    assert g["output"] == {"Surface": ["Principled BSDF", "BSDF"]}
    assert set(g["nodes"]) == {"Principled BSDF", "Image Texture", "UV Map"}
    pn = g["nodes"]["Principled BSDF"]
    assert pn["type"] == "BSDF_PRINCIPLED"
    assert pn["params"] == {"distribution": "MULTI_GGX", "subsurface_method": "RANDOM_WALK"}
    assert pn["inputs"]["Base Color"] == ["Image Texture", "Color"]
    assert pn["inputs"]["Roughness"] == pytest.approx(0.25)
    assert pn["inputs"]["Specular IOR Level"] == pytest.approx(0.5)
    assert "Weight" not in pn["inputs"]                       # unavailable socket
    assert "Normal" not in pn["inputs"]                       # implicit: the shading normal
    tn = g["nodes"]["Image Texture"]
    assert tn["type"] == "TEX_IMAGE" and tn["inputs"] == {"Vector": ["UV Map", "UV"]}
    assert tn["params"] == {"image": 0, "interpolation": "Closest", "extension": "CLIP",
                            "projection": "FLAT", "projection_blend": 0.0}
    assert g["nodes"]["UV Map"] == {"type": "UVMAP", "inputs": {},
                                    "params": {"uv_map": "UVMap", "from_instancer": False}}
    assert A.needed_attributes(g) == {"uv:UVMap"}
    (spec,) = images.specs()
    assert spec.pixels.dtype == np.uint8 and not spec.missing
    np.testing.assert_array_equal(spec.pixels[::-1], a)       # rows bottom-up


def test_unlinked_image_vector_is_implicit_uv(fresh, tmp_path):
    m, nt, out = new_material()
    tex = nt.nodes.new("ShaderNodeTexImage")
    nt.links.new(tex.outputs["Color"], out.inputs["Surface"])
    g, _, _ = describe(m)
    node = g["nodes"]["Image Texture"]
    assert node["inputs"] == {} and node["params"]["image"] == -1     # no image: magenta
    assert A.needed_attributes(g) == {"uv:"}


def test_mix_with_layer_weight_factor(fresh):
    m, nt, out = new_material()
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type, mix.clamp_result = "RGBA", "MULTIPLY", True
    by_id(mix.inputs, "A_Color").default_value = (0.1, 0.2, 0.3, 1.0)
    lw = nt.nodes.new("ShaderNodeLayerWeight")
    lw.inputs["Blend"].default_value = 0.3
    em = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(lw.outputs["Facing"], by_id(mix.inputs, "Factor_Float"))
    nt.links.new(by_id(mix.outputs, "Result_Color"), em.inputs["Color"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    g, _, _ = describe(m)
    mx = g["nodes"]["Mix"]
    assert mx["params"] == {"data_type": "RGBA", "blend_type": "MULTIPLY", "clamp_factor": True,
                            "clamp_result": True, "factor_mode": "UNIFORM"}
    assert set(mx["inputs"]) == {"Factor_Float", "A_Color", "B_Color"}    # only the RGBA kind
    assert mx["inputs"]["Factor_Float"] == ["Layer Weight", "Facing"]
    assert mx["inputs"]["A_Color"] == pytest.approx([0.1, 0.2, 0.3, 1.0])
    assert g["nodes"]["Emission"]["inputs"]["Color"] == ["Mix", "Result_Color"]
    assert g["nodes"]["Layer Weight"] == {"type": "LAYER_WEIGHT", "params": {},
                                          "inputs": {"Blend": pytest.approx(0.3)}}


def test_color_ramp_stops_and_table(fresh):
    m, nt, out = new_material()
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    cr = ramp.color_ramp
    cr.interpolation = "EASE"
    cr.elements[0].color = (1.0, 0.0, 0.0, 1.0)
    e = cr.elements.new(0.4)
    e.color = (0.0, 1.0, 0.0, 0.5)
    em = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(ramp.outputs["Color"], em.inputs["Color"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    p = describe(m)[0]["nodes"]["Color Ramp"]["params"]
    assert p["interpolation"] == "EASE" and p["color_mode"] == "RGB"
    assert p["hue_interpolation"] == "NEAR"
    np.testing.assert_allclose(p["elements"], [[0, 1, 0, 0, 1], [0.4, 0, 1, 0, 0.5],
                                               [1, 1, 1, 1, 1]], atol=1e-6)
    assert len(p["table"]) == 256
    np.testing.assert_allclose(p["table"][102], cr.evaluate(102 / 255), atol=1e-6)


def test_rgb_curves_tables(fresh):
    m, nt, out = new_material()
    cu = nt.nodes.new("ShaderNodeRGBCurve")
    c = cu.mapping.curves[3]                       # C, the combined curve
    c.points[1].location = (1.0, 0.5)
    cu.mapping.update()
    em = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(cu.outputs["Color"], em.inputs["Color"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    p = describe(m)[0]["nodes"]["RGB Curves"]["params"]
    assert p["range"] == [0.0, 1.0] and p["extend"] == cu.mapping.extend
    assert p["extrapolate"] == (cu.mapping.extend == "EXTRAPOLATED")
    n = S.CURVE_SAMPLES                            # 257: what Blender 5.0's Cycles sync bakes
    assert len(p["curves"]) == 4 and all(len(t) == n for t in p["curves"])
    np.testing.assert_allclose(p["curves"][0], np.linspace(0, 1, n), atol=1e-4)   # R: identity
    np.testing.assert_allclose(p["curves"][3], np.linspace(0, 0.5, n), atol=1e-4)
    table = np.array(p["table"])                   # rows (R(C(t)), G(C(t)), B(C(t)))
    assert table.shape == (n, 3)
    np.testing.assert_allclose(table[:, 1], np.linspace(0, 0.5, n), atol=1e-4)  # G(C(t))


def _group(name, inner=None):
    """A node group: Value input → (inner group or Math ×2) → Value output."""
    g = bpy.data.node_groups.new(name, "ShaderNodeTree")
    g.interface.new_socket("In", in_out="INPUT", socket_type="NodeSocketFloat")
    g.interface.new_socket("Out", in_out="OUTPUT", socket_type="NodeSocketFloat")
    gi, go = g.nodes.new("NodeGroupInput"), g.nodes.new("NodeGroupOutput")
    if inner is None:
        n = g.nodes.new("ShaderNodeMath")
        n.operation = "MULTIPLY"
        n.inputs[1].default_value = 2.0
    else:
        n = g.nodes.new("ShaderNodeGroup")
        n.node_tree = inner
    g.links.new(gi.outputs[0], n.inputs[0])
    g.links.new(n.outputs[0], go.inputs[0])
    return g


def test_node_group_nested_three_deep(fresh):
    inner = _group("G3")
    mid = _group("G2", inner)
    outer = _group("G1", mid)
    m, nt, out = new_material()
    gn = nt.nodes.new("ShaderNodeGroup")
    gn.node_tree = outer
    gn.inputs[0].default_value = 0.25
    em = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(gn.outputs[0], em.inputs["Strength"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    g, _, warnings = describe(m)
    assert warnings == []
    in_id, out_id = gn.inputs[0].identifier, gn.outputs[0].identifier
    node = g["nodes"]["Group"]
    assert node["type"] == "GROUP" and node["inputs"] == {in_id: pytest.approx(0.25)}
    assert g["nodes"]["Emission"]["inputs"]["Strength"] == ["Group", out_id]
    tree = node["params"]["tree"]
    for depth in range(2):                                  # G1, G2: a group node inside
        assert tree["output"] == {out_id: ["Group", out_id]}
        assert tree["nodes"]["Group"]["inputs"] == {in_id: ["Group Input", in_id]}
        assert tree["nodes"]["Group Input"] == {"type": "GROUP_INPUT", "params": {}, "inputs": {}}
        tree = tree["nodes"]["Group"]["params"]["tree"]
    assert tree["output"] == {out_id: ["Math", "Value"]}   # G3
    assert tree["nodes"]["Math"]["params"] == {"operation": "MULTIPLY", "use_clamp": False}
    assert tree["nodes"]["Math"]["inputs"] == {"Value": ["Group Input", in_id],
                                               "Value_001": pytest.approx(2.0)}


def test_group_depth_guard_warns(fresh, monkeypatch):
    monkeypatch.setattr(S, "MAX_GROUP_DEPTH", 2)
    outer = _group("G1", _group("G2", _group("G3")))
    m, nt, out = new_material()
    gn = nt.nodes.new("ShaderNodeGroup")
    gn.node_tree = outer
    em = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(gn.outputs[0], em.inputs["Strength"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    g, _, warnings = describe(m)
    assert len(warnings) == 1 and "deeper than 2" in warnings[0] and "material 'M'" in warnings[0]
    deepest = g["nodes"]["Group"]["params"]["tree"]["nodes"]["Group"]["params"]["tree"]
    assert deepest["nodes"]["Group"]["params"]["tree"] == {"nodes": {}, "output": {}}


def test_muted_nodes_pass_their_input_through(fresh):
    m, nt, out = new_material()
    val = nt.nodes.new("ShaderNodeValue")
    val.outputs[0].default_value = 0.45
    muted = nt.nodes.new("ShaderNodeMath")
    muted.mute = True
    nt.links.new(val.outputs[0], muted.inputs[0])
    lonely = nt.nodes.new("ShaderNodeMath")           # muted, its passed input unlinked
    lonely.name = "Lonely"
    lonely.mute = True
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 3.0
    em.inputs["Color"].default_value = (0.3, 0.3, 0.3, 1.0)
    nt.links.new(muted.outputs[0], em.inputs["Color"])
    nt.links.new(lonely.outputs[0], em.inputs["Strength"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    g, _, _ = describe(m)
    assert set(g["nodes"]) == {"Emission", "Value"}
    assert g["nodes"]["Value"]["params"] == {"value": pytest.approx(0.45)}
    assert g["nodes"]["Emission"]["inputs"] == {"Color": ["Value", "Value"],
                                                "Strength": pytest.approx(3.0)}


def test_muted_and_invalid_links_are_dropped(fresh):
    m, nt, out = new_material()
    val = nt.nodes.new("ShaderNodeValue")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 2.0
    link = nt.links.new(val.outputs[0], em.inputs["Strength"])
    link.is_muted = True
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    g, _, _ = describe(m)
    assert g["nodes"]["Emission"]["inputs"]["Strength"] == pytest.approx(2.0)
    assert "Value" not in g["nodes"]


def test_reroute_chain_is_resolved(fresh):
    m, nt, out = new_material()
    rgb = nt.nodes.new("ShaderNodeRGB")
    rgb.outputs[0].default_value = (0.2, 0.4, 0.6, 1.0)
    prev = rgb.outputs[0]
    for _ in range(3):
        r = nt.nodes.new("NodeReroute")
        nt.links.new(prev, r.inputs[0])
        prev = r.outputs[0]
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(prev, d.inputs["Color"])
    nt.links.new(d.outputs[0], out.inputs["Surface"])
    dangling = nt.nodes.new("NodeReroute")           # a reroute fed by nothing
    e = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(dangling.outputs[0], e.inputs["Color"])
    g, _, _ = describe(m)
    assert set(g["nodes"]) == {"Diffuse BSDF", rgb.name}              # no REROUTE left
    assert g["nodes"]["Diffuse BSDF"]["inputs"]["Color"] == [rgb.name, "Color"]
    assert g["nodes"][rgb.name] == {"type": "RGB", "inputs": {},
                                    "params": {"value": pytest.approx([0.2, 0.4, 0.6, 1.0])}}


def test_mix_rgb_keeps_its_identifiers(fresh):
    m, nt, out = new_material()
    mr = nt.nodes.new("ShaderNodeMixRGB")
    mr.blend_type, mr.use_clamp = "OVERLAY", True
    mr.inputs["Color2"].default_value = (0.9, 0.1, 0.1, 1.0)
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(mr.outputs["Color"], d.inputs["Color"])
    nt.links.new(d.outputs[0], out.inputs["Surface"])
    n = describe(m)[0]["nodes"][mr.name]
    assert n["type"] == "MIX_RGB"
    assert n["params"] == {"blend_type": "OVERLAY", "use_clamp": True, "use_alpha": False}
    assert set(n["inputs"]) == {"Fac", "Color1", "Color2"}
    assert n["inputs"]["Color2"] == pytest.approx([0.9, 0.1, 0.1, 1.0])


def test_normal_map_and_colour_attribute_needs(fresh):
    m, nt, out = new_material()
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nm.uv_map = "Bake"
    vc = nt.nodes.new("ShaderNodeVertexColor")
    vc.layer_name = "Dirt"
    at = nt.nodes.new("ShaderNodeAttribute")
    at.attribute_name = "wear"
    tc = nt.nodes.new("ShaderNodeTexCoord")
    noise = nt.nodes.new("ShaderNodeTexNoise")
    nt.links.new(tc.outputs["Object"], noise.inputs["Vector"])
    nt.links.new(noise.outputs["Fac"], p.inputs["Roughness"])
    nt.links.new(nm.outputs[0], p.inputs["Normal"])
    nt.links.new(vc.outputs["Color"], p.inputs["Base Color"])
    nt.links.new(at.outputs["Fac"], p.inputs["Metallic"])
    nt.links.new(p.outputs[0], out.inputs["Surface"])
    g, _, _ = describe(m)
    assert g["nodes"]["Normal Map"]["params"] == {"space": "TANGENT", "uv_map": "Bake"}
    assert g["nodes"]["Color Attribute"]["params"] == {"layer_name": "Dirt"}
    assert g["nodes"]["Attribute"]["params"] == {"attribute_type": "GEOMETRY",
                                                 "attribute_name": "wear"}
    assert g["nodes"]["Texture Coordinate"]["params"] == {"from_instancer": False, "object": None}
    assert g["nodes"]["Noise Texture"]["params"]["noise_dimensions"] == "3D"
    assert A.needed_attributes(g) == {"tangent:Bake", "uv:Bake", "normal", "color:Dirt",
                                      "attr:wear", "color:wear", "object"}


def test_displacement_is_ignored_with_a_warning(fresh):
    m, nt, out = new_material()
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    disp = nt.nodes.new("ShaderNodeDisplacement")
    nt.links.new(d.outputs[0], out.inputs["Surface"])
    nt.links.new(disp.outputs[0], out.inputs["Displacement"])
    g, _, warnings = describe(m)
    assert warnings == ["material 'M': displacement is not supported: ignored"]
    assert set(g["nodes"]) == {"Diffuse BSDF"}


def test_inactive_and_eevee_outputs_are_skipped(fresh):
    m, nt, out = new_material()
    out.target = "EEVEE"
    cy = nt.nodes.new("ShaderNodeOutputMaterial")
    cy.target = "CYCLES"
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    e = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(e.outputs[0], out.inputs["Surface"])
    nt.links.new(d.outputs[0], cy.inputs["Surface"])
    g, _, _ = describe(m)
    assert g["output"] == {"Surface": ["Diffuse BSDF", "BSDF"]}


def test_unknown_node_types_are_emitted_with_their_properties(fresh):
    m, nt, out = new_material()
    wf = nt.nodes.new("ShaderNodeWireframe")
    wf.use_pixel_size = True
    e = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(wf.outputs[0], e.inputs["Strength"])
    nt.links.new(e.outputs[0], out.inputs["Surface"])
    n = describe(m)[0]["nodes"]["Wireframe"]
    assert n["type"] == "WIREFRAME" and n["params"] == {"use_pixel_size": True}
    assert n["inputs"] == {"Size": pytest.approx(0.01)}


def test_material_without_node_tree(fresh):
    m = bpy.data.materials.new("Plain")
    if bpy.app.version >= (5, 0, 0):
        m.node_tree.nodes.clear()                  # 5.0: always a tree; an empty one
        g, _, w = describe(m)
        assert g == {"nodes": {}, "output": {}} and len(w) == 1
    else:
        assert describe(m)[0] is None


def test_faces_without_a_material_get_cycles_default_surface(fresh):
    """No slot and an empty slot both take Cycles' default surface (a default
    Principled BSDF, ShaderManager::add_default), the same BSDF row as a default
    Principled material; every mode's classic row is derived from that row, so
    all modes agree with Cycles (PATH: test_shader_closures' no_material case)."""
    from addon.export import export_scene
    from addon.export.material import default_surface_graph
    H.camera()
    H.plane("NoSlot", location=(-3, 0, 0))
    H.plane("EmptySlot", location=(0, 0, 0)).data.materials.append(None)
    m, nt, out = new_material("DefaultPrincipled")
    nt.links.new(nt.nodes.new("ShaderNodeBsdfPrincipled").outputs[0], out.inputs["Surface"])
    H.plane("Principled", location=(3, 0, 0)).data.materials.append(m)
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    names = list(scene.materials.names)
    assert sorted(names) == ["(default)", "DefaultPrincipled"], names
    d, p = names.index("(default)"), names.index("DefaultPrincipled")
    assert scene.shaders[d] == default_surface_graph()
    table = scene.shader_table()
    assert not table.varying[d] and not table.varying[p]
    np.testing.assert_array_equal(table.const_rows[d], table.const_rows[p])
    for col in ("ka", "kd", "ks", "n", "mirror", "transmittance", "ior", "base_color", "roughness",
                "specular"):
        np.testing.assert_array_equal(getattr(scene.materials, col)[d],
                                      getattr(scene.materials, col)[p], err_msg=col)
    assert scene.materials.ks[d].max() > 0          # a specular layer: not the old Diffuse 0.8


class _Sock:
    def __init__(self, identifier, value, kind="VALUE"):
        self.identifier = self.name = identifier
        self.default_value, self.type, self.enabled, self.hide_value = value, kind, True, False

    def as_pointer(self):
        return id(self)


class _Node:
    """A stand-in for a Blender 3.x Principled BSDF (bpy 5.0 cannot create one)."""

    type, name, mute, internal_links = "BSDF_PRINCIPLED", "Principled BSDF", False, ()

    def __init__(self):
        self.inputs = [_Sock("Base Color", (0.8, 0.2, 0.2, 1.0), "RGBA"), _Sock("Specular", 0.6),
                       _Sock("Specular Tint", 0.0), _Sock("Sheen Tint", 0.5),
                       _Sock("Transmission", 0.1), _Sock("Emission", (1.0, 0.5, 0.0, 1.0), "RGBA"),
                       _Sock("Clearcoat", 0.2), _Sock("Clearcoat Roughness", 0.03),
                       _Sock("Subsurface", 0.0), _Sock("Subsurface Color", (1, 1, 1, 1), "RGBA"),
                       _Sock("Sheen", 0.3)]
        self.inputs_by_name = {s.identifier: s for s in self.inputs}
        self.distribution, self.subsurface_method = "GGX", "BURLEY"
        self.outputs = [_Sock("BSDF", None, "SHADER")]


def test_principled_3x_sockets_get_4x_identifiers():
    node = _Node()
    node.inputs = type("Inputs", (list,), {"get": lambda self, k: node.inputs_by_name.get(k)})(
        node.inputs)
    tree = type("Tree", (), {"links": [type("L", (), {
        "to_socket": None, "from_node": node, "from_socket": node.outputs[0],
        "is_muted": False, "is_valid": True})()]})()
    out = _Sock("Surface", None, "SHADER")
    tree.links[0].to_socket = out
    warns = []
    g = S.graph_from_tree(tree, out, None, warns, "material 'Old'")
    # 3.x's Schlick-based sheen is rendered as 4.x's microfiber sheen: said so
    assert any("3.x Principled sheen" in w for w in warns), warns
    ins = g["nodes"]["Principled BSDF"]["inputs"]
    assert set(ins) == {"Base Color", "Specular IOR Level", "Specular Tint", "Sheen Tint",
                        "Transmission Weight", "Emission Color", "Coat Weight", "Coat Roughness",
                        "Subsurface Weight", "Sheen Weight", "Coat IOR"}
    assert ins["Specular IOR Level"] == pytest.approx(0.6)
    assert ins["Coat Weight"] == pytest.approx(0.05) and ins["Coat IOR"] == 1.5   # 4.0 versioning: /4
    assert ins["Specular Tint"] == pytest.approx([1, 1, 1, 1])           # 3.x tint 0: white
    lum = 0.2126 * 0.8 + 0.7152 * 0.2 + 0.0722 * 0.2
    assert ins["Sheen Tint"] == pytest.approx([1 + (c / lum - 1) * 0.5 for c in (0.8, 0.2, 0.2)]
                                              + [1.0])
    assert g["nodes"]["Principled BSDF"]["params"] == {"distribution": "GGX",
                                                       "subsurface_method": "BURLEY"}


# -------------------------------------------------------------------- images
def test_png_8bit_round_trip_exact(fresh, tmp_path):
    a = np.random.default_rng(1).integers(0, 256, (7, 9, 4), dtype=np.uint8)
    img = bpy.data.images.load(write_png(tmp_path / "rgba.png", a))
    t = IM.ImageTable([])
    assert t.index(img) == 0 and t.index(img) == 0            # once per image
    (s,) = t.specs()
    assert s.pixels.dtype == np.uint8 and s.pixels.shape == (7, 9, 4)
    np.testing.assert_array_equal(s.pixels[::-1], a)
    assert (s.colorspace, s.alpha_mode, s.source, s.missing, s.tiles) == (
        "sRGB", "STRAIGHT", "FILE", False, None)


def test_png_16bit_file_keeps_its_ushort_values(fresh, tmp_path):
    pytest.importorskip("png", reason="pypng reads 16-bit PNGs")
    a = np.random.default_rng(2).integers(0, 65536, (4, 6, 4), dtype=np.uint16)
    img = bpy.data.images.load(write_png(tmp_path / "deep.png", a))
    t = IM.ImageTable([])
    t.index(img)
    (s,) = t.specs()
    # Cycles' OIIO loader: the file's ushorts, sRGB-encoded, straight alpha.
    assert s.pixels.dtype == np.uint16 and (s.colorspace, s.alpha_mode) == ("sRGB", "STRAIGHT")
    np.testing.assert_array_equal(s.pixels[::-1], a)


def test_packed_png_16bit_is_blenders_linear_premultiplied_float(fresh, tmp_path):
    a = np.random.default_rng(2).integers(0, 65536, (4, 6, 4), dtype=np.uint16)
    img = bpy.data.images.load(write_png(tmp_path / "deep.png", a))
    img.pack()                                     # Cycles: a builtin image, Blender's buffer
    t = IM.ImageTable([])
    t.index(img)
    (s,) = t.specs()
    assert s.pixels.dtype == np.float32 and (s.colorspace, s.alpha_mode) == (IM.LINEAR, "PREMUL")
    ref = a.astype(np.float64) / 65535
    want = srgb_decode(ref[..., :3]) * ref[..., 3:]
    np.testing.assert_allclose(s.pixels[::-1, :, :3], want, atol=1e-4)   # Blender's OCIO LUT
    np.testing.assert_allclose(s.pixels[::-1, :, 3], ref[..., 3], atol=1e-6)


def test_non_color_png_16bit_stays_raw(fresh, tmp_path):
    a = np.random.default_rng(3).integers(0, 65536, (2, 3, 3), dtype=np.uint16)
    img = bpy.data.images.load(write_png(tmp_path / "data.png", a))
    img.colorspace_settings.name = "Non-Color"
    img.pack()                                     # Blender's float buffer: raw for data
    t = IM.ImageTable([])
    t.index(img)
    (s,) = t.specs()
    assert s.colorspace == "Non-Color" and s.pixels.dtype == np.float32
    np.testing.assert_allclose(s.pixels[::-1, :, :3], a / 65535, atol=1e-6)


def test_exr_float_values_exact(fresh, tmp_path):
    OpenEXR = pytest.importorskip("OpenEXR", reason="the OpenEXR module writes the test file")
    vals = (np.random.default_rng(4).normal(size=(3, 5, 4)) * 10).astype(np.float32)
    path = str(tmp_path / "v.exr")
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, {"RGBA": vals}).write(path)
    t = IM.ImageTable([])
    t.index(bpy.data.images.load(path))
    (s,) = t.specs()
    assert s.pixels.dtype == np.float32 and s.colorspace == IM.LINEAR
    np.testing.assert_array_equal(s.pixels[::-1], vals)


def test_packed_image_reads_without_its_file(fresh, tmp_path):
    a = rgb8(5)
    path = write_png(tmp_path / "packed.png", a)
    img = bpy.data.images.load(path)
    img.pack()
    os.remove(path)
    img.reload()
    t = IM.ImageTable([])
    t.index(img)
    (s,) = t.specs()
    assert not s.missing
    np.testing.assert_array_equal(s.pixels[::-1], a)


def test_relative_path_resolves_from_the_blend_file(fresh, tmp_path):
    a = rgb8(6)
    os.makedirs(tmp_path / "tex")
    write_png(tmp_path / "tex" / "rel.png", a)
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"))
    img = bpy.data.images.load("//tex/rel.png")
    assert img.filepath.startswith("//")
    t = IM.ImageTable([])
    t.index(img)
    (s,) = t.specs()
    assert not s.missing
    np.testing.assert_array_equal(s.pixels[::-1], a)


def test_missing_file_is_magenta_with_one_warning(fresh, tmp_path):
    path = write_png(tmp_path / "gone.png", rgb8())
    img = bpy.data.images.load(path)
    os.remove(path)
    img.reload()
    assert tuple(img.size) == (0, 0)
    m, nt, out = new_material()
    a, b = nt.nodes.new("ShaderNodeTexImage"), nt.nodes.new("ShaderNodeTexImage")
    a.image = b.image = img
    mix = nt.nodes.new("ShaderNodeMixShader")
    ea, eb = nt.nodes.new("ShaderNodeEmission"), nt.nodes.new("ShaderNodeEmission")
    nt.links.new(a.outputs["Color"], ea.inputs["Color"])
    nt.links.new(b.outputs["Color"], eb.inputs["Color"])
    nt.links.new(ea.outputs[0], mix.inputs[1])
    nt.links.new(eb.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], out.inputs["Surface"])
    g, images, warnings = describe(m)
    assert g["nodes"]["Image Texture"]["params"]["image"] == 0
    assert g["nodes"]["Image Texture.001"]["params"]["image"] == 0
    assert len(warnings) == 1
    w = warnings[0]
    assert w.startswith("material 'M': node 'Image Texture") and "image 'gone.png'" in w
    assert path in w and w.endswith("could not be read: rendering magenta as Cycles")
    (s,) = images.specs()
    assert s.missing
    np.testing.assert_array_equal(s.pixels.reshape(-1), [1, 0, 1, 1])


def test_udim_tiles(fresh, tmp_path):
    for n in (1001, 1002, 1011):
        write_png(tmp_path / f"t.{n}.png", np.full((2, 4, 4), n - 1000, np.uint8))
    img = bpy.data.images.load(str(tmp_path / "t.1001.png"))
    img.source = "TILED"
    for n in (1002, 1011):
        img.tiles.new(tile_number=n)
    t = IM.ImageTable([])
    t.index(img)
    (s,) = t.specs()
    assert s.source == "TILED" and sorted(s.tiles) == [1001, 1002, 1011]
    for n, px in s.tiles.items():
        assert px.shape == (2, 4, 4) and (px[..., 0] == n - 1000).all()
    assert s.pixels is s.tiles[1001]


def test_udim_missing_tile_and_mixed_storage(fresh, tmp_path):
    write_png(tmp_path / "m.1001.png", np.full((2, 2, 4), 255, np.uint8))
    write_png(tmp_path / "m.1002.png", np.full((2, 2, 4), 65535, np.uint16))
    img = bpy.data.images.load(str(tmp_path / "m.1001.png"))
    img.source = "TILED"
    for n in (1002, 1003):                         # 1003 has no file
        img.tiles.new(tile_number=n)
    warnings = []
    t = IM.ImageTable(warnings)
    t.index(img, where="material 'M': node 'T'")
    (s,) = t.specs()
    assert sorted(s.tiles) == [1001, 1002] and not s.missing
    assert len(warnings) == 1 and "m.1003.png" in warnings[0]
    assert (s.colorspace, s.alpha_mode) == (IM.LINEAR, "PREMUL")   # one storage for all
    for px in s.tiles.values():
        assert px.dtype == np.float32
        np.testing.assert_allclose(px, 1.0, atol=1e-6)


def test_image_sequence_frame(fresh, tmp_path):
    for f in range(1, 5):
        write_png(tmp_path / f"seq_{f:03d}.png", np.full((1, 2, 4), 10 * f, np.uint8))
    img = bpy.data.images.load(str(tmp_path / "seq_001.png"))
    img.source = "SEQUENCE"
    m, nt, out = new_material()
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    iu = tex.image_user
    iu.frame_duration, iu.frame_start, iu.frame_offset = 4, 10, 0
    t = IM.ImageTable([])
    i12 = t.index(img, iu, frame=12)                      # 12 − 10 + 1 = frame 3
    i13 = t.index(img, iu, frame=13)
    assert t.index(img, iu, frame=12) == i12 != i13
    s = t.specs()
    assert s[i12].pixels[0, 0, 0] == 30 and s[i13].pixels[0, 0, 0] == 40
    assert IM.sequence_frame(iu, 99) == 4                  # held at the last frame
    iu.use_cyclic = True
    assert IM.sequence_frame(iu, 14) == 1
    assert IM.sequence_path("/a/b_0042.exr", 7) == "/a/b_0007.exr"


# -------------------------------------------------------------------- attributes
def _eval_mesh(ob):
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    me = ev.to_mesh()
    me.calc_loop_triangles()
    loops = np.empty(len(me.loop_triangles) * 3, np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    return ev, me, loops.reshape(-1, 3)


def _uv_plane():
    ob = H.plane()
    me = ob.data
    for name, off in (("UVMap", 0.0), ("Second", 0.25)):
        uv = me.uv_layers.new(name=name)
        uv.data.foreach_set("uv", (np.array([0, 0, 1, 0, 1, 1, 0, 1], np.float32) * 0.5 + off))
    me.uv_layers["Second"].active_render = True
    return ob


def test_uv_values_equal_the_mesh_uv_layers(fresh):
    ob = _uv_plane()
    ev, me, lt = _eval_mesh(ob)
    got = A.corner_attributes(me, {"uv:", "uv:UVMap", "uv:Missing", "attr:UVMap"}, None, lt)
    assert set(got) == {"uv:", "uv:UVMap", "attr:UVMap"}         # "uv:Missing" left out
    for key, layer in (("uv:", "Second"), ("uv:UVMap", "UVMap")):
        want = np.empty(len(me.loops) * 2, np.float32)
        me.uv_layers[layer].data.foreach_get("uv", want)
        assert got[key].shape == (2, 3, 2) and got[key].dtype == np.float32
        np.testing.assert_array_equal(got[key], want.reshape(-1, 2)[lt])
    np.testing.assert_array_equal(got["attr:UVMap"][..., :2], got["uv:UVMap"])
    assert (got["attr:UVMap"][..., 2] == 0).all()
    ev.to_mesh_clear()


def test_tangents_unit_length_and_sign(fresh):
    ob = _uv_plane()
    ev, me, lt = _eval_mesh(ob)
    got = A.corner_attributes(me, {"tangent:UVMap"}, None, lt)["tangent:UVMap"]
    assert got.shape == (2, 3, 4)
    np.testing.assert_allclose(np.linalg.norm(got[..., :3], axis=-1), 1, atol=1e-5)
    np.testing.assert_allclose(got[..., :3], np.broadcast_to([1, 0, 0], (2, 3, 3)), atol=1e-5)
    np.testing.assert_array_equal(got[..., 3], 1)         # u along +x, v along +y, normal +z
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    w = A.corner_attributes(me, {"tangent:UVMap"}, mirror, lt)["tangent:UVMap"]
    np.testing.assert_allclose(w[..., :3], np.broadcast_to([-1, 0, 0], (2, 3, 3)), atol=1e-5)
    np.testing.assert_array_equal(w[..., 3], -1)
    ev.to_mesh_clear()


def test_ngon_tangents_from_triangles(fresh):
    a = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    ob = H.mesh_object("Hex", np.c_[np.cos(a), np.sin(a), np.zeros(6)], [tuple(range(6))])
    uv = ob.data.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", (np.c_[np.cos(a), np.sin(a)] * 0.5 + 0.5).astype(np.float32).ravel())
    ev, me, lt = _eval_mesh(ob)
    got = A.corner_attributes(me, {"tangent:"}, None, lt)["tangent:"]
    assert got.shape == (4, 3, 4)
    np.testing.assert_allclose(got[..., :3], np.broadcast_to([1, 0, 0], (4, 3, 3)), atol=1e-5)
    np.testing.assert_array_equal(got[..., 3], 1)
    ev.to_mesh_clear()


def test_generated_and_object_coordinates_on_a_cube(fresh):
    ob = H.cube(size=2.0, location=(3, 0, 0))
    ob.scale = (2, 1, 1)                                  # object space is unaffected
    ev, me, lt = _eval_mesh(ob)
    got = A.corner_attributes(me, {"generated", "object"}, None, lt)
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    vi = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", vi)
    obj = co.reshape(-1, 3)[vi[lt]]
    np.testing.assert_array_equal(got["object"], obj)
    gen = got["generated"]
    assert gen.min() >= 0 and gen.max() <= 1
    np.testing.assert_allclose(gen, (obj + 1) / 2, atol=1e-6)   # corners of the cube → 0 / 1
    ev.to_mesh_clear()


def test_colour_attribute_values(fresh):
    ob = H.plane()
    me = ob.data
    corner = me.color_attributes.new("Dirt", "BYTE_COLOR", "CORNER")
    srgb = np.random.default_rng(7).integers(0, 256, (4, 4)).astype(np.float32) / 255
    corner.data.foreach_set("color_srgb", srgb.ravel())
    point = me.color_attributes.new("Tint", "FLOAT_COLOR", "POINT")
    pv = np.random.default_rng(8).random((4, 4), dtype=np.float32) * 2
    point.data.foreach_set("color", pv.ravel())
    me.color_attributes.render_color_index = [a.name for a in me.color_attributes].index("Dirt")
    face = me.attributes.new("wear", "FLOAT", "FACE")
    face.data.foreach_set("value", np.array([0.7], np.float32))
    ev, em, lt = _eval_mesh(ob)
    got = A.corner_attributes(em, {"color:", "color:Tint", "attr:wear", "attr:Tint",
                                   "color:wear"}, None, lt)
    assert set(got) == {"color:", "color:Tint", "attr:wear", "attr:Tint"}
    vi = np.empty(len(em.loops), np.int32)
    em.loops.foreach_get("vertex_index", vi)
    lin = srgb.copy()
    lin[:, :3] = srgb_decode(srgb[:, :3].astype(np.float64))
    np.testing.assert_allclose(got["color:"], lin[lt], atol=2e-6)       # linear, as Cycles
    np.testing.assert_array_equal(got["color:Tint"], pv[vi[lt]])
    np.testing.assert_array_equal(got["attr:Tint"], pv[vi[lt]][..., :3])
    np.testing.assert_allclose(got["attr:wear"], 0.7)
    assert got["attr:wear"].shape == (2, 3, 3)
    ev.to_mesh_clear()


def test_object_info_random_matches_cycles(fresh):
    ob = H.plane("Plane", location=(1, 2, 3))
    ob.color = (0.1, 0.2, 0.3, 0.4)
    ob.pass_index = 5
    bpy.context.view_layer.update()
    info = A.object_info(ob)
    # Cycles 5.0 renders Object Info › Random of an object named "Plane" as 0.1357643.
    np.testing.assert_array_equal(info, np.array([1, 2, 3, 0.1, 0.2, 0.3, 0.4, 5, 0.1357643],
                                                 np.float32))


def test_object_info_random_of_instances(fresh):
    src = H.plane("Src")
    col = bpy.data.collections.new("Col")
    col.objects.link(src)
    bpy.context.scene.collection.objects.unlink(src)
    e = bpy.data.objects.new("Inst", None)
    e.instance_type, e.instance_collection = "COLLECTION", col
    e.location = (0, 0, 2)
    bpy.context.scene.collection.objects.link(e)
    dg = bpy.context.evaluated_depsgraph_get()
    rows = [(A.object_info(i.object, i), i.random_id) for i in dg.object_instances
            if i.is_instance]
    assert len(rows) == 1
    info, rid = rows[0]
    assert info[2] == 2
    assert info[8] == np.float32(np.float32(rid & 0xFFFFFFFF) * np.float32(2.0 ** -32))


def test_generated_uses_undeformed_coordinates(fresh):
    ob = H.plane()
    mod = ob.modifiers.new("taper", "SIMPLE_DEFORM")
    mod.deform_method, mod.factor, mod.deform_axis = "TAPER", 0.3, "Y"
    ev, me, lt = _eval_mesh(ob)
    orco = A.undeformed_coordinates(ev, me)
    np.testing.assert_array_equal(orco, [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    got = A.corner_attributes(me, {"generated"}, None, lt, orco=orco)["generated"]
    vi = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", vi)
    # Cycles (checked by rendering): Generated follows the undeformed plane, not the taper.
    np.testing.assert_allclose(got[..., :2], (orco[vi[lt]][..., :2] + 1) / 2, atol=1e-6)
    ev.to_mesh_clear()
    ev2, me2, _ = _eval_mesh(H.cube("Plain"))                # nothing deforms it
    assert A.undeformed_coordinates(ev2, me2) is None
    ev2.to_mesh_clear()


def test_world_environment_texture(fresh, tmp_path):
    w = bpy.data.worlds.new("Sky")
    if bpy.app.version < (5, 0, 0):
        w.use_nodes = True
    nt = w.node_tree
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(write_png(tmp_path / "sky.png", rgb8(9)))
    env.projection = "MIRROR_BALL"
    nt.links.new(env.outputs["Color"], nt.nodes["Background"].inputs["Color"])
    warnings = []
    images = IM.ImageTable(warnings)
    g = S.world_graph(w, images, warnings)
    assert g["output"] == {"Surface": ["Background", "Background"]}
    assert g["nodes"]["Background"]["inputs"]["Color"] == [env.name, "Color"]
    assert g["nodes"][env.name]["params"] == {"image": 0, "interpolation": "Linear",
                                              "projection": "MIRROR_BALL"}
    assert g["nodes"][env.name]["inputs"] == {}              # the view direction
    assert A.needed_attributes(g) == set() and warnings == []


def test_a_rich_material_compiles(fresh, tmp_path):
    """The descriptions are what engine.shader compiles (groups, reroutes, attributes)."""
    compiler = pytest.importorskip("engine.shader.compiler")
    m, nt, out = new_material()
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = bpy.data.images.load(write_png(tmp_path / "c.png", rgb8()))
    r = nt.nodes.new("NodeReroute")
    nt.links.new(tex.outputs["Color"], r.inputs[0])
    mix = nt.nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    nt.links.new(nt.nodes.new("ShaderNodeLayerWeight").outputs["Facing"], mix.inputs[0])
    nt.links.new(r.outputs[0], by_id(mix.inputs, "A_Color"))
    vc = nt.nodes.new("ShaderNodeVertexColor")
    nt.links.new(vc.outputs["Color"], by_id(mix.inputs, "B_Color"))
    nt.links.new(by_id(mix.outputs, "Result_Color"), p.inputs["Base Color"])
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    gn = nt.nodes.new("ShaderNodeGroup")
    gn.node_tree = _group("G1", _group("G2"))
    nt.links.new(tex.outputs["Alpha"], gn.inputs[0])
    nt.links.new(gn.outputs[0], ramp.inputs["Fac"])
    nt.links.new(ramp.outputs["Color"], p.inputs["Roughness"])
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nt.links.new(nt.nodes.new("ShaderNodeRGBCurve").outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs[0], p.inputs["Normal"])
    nt.links.new(p.outputs[0], out.inputs["Surface"])
    g, images, warnings = describe(m)
    keys = sorted(A.needed_attributes(g))
    assert keys == ["color:", "normal", "tangent:", "uv:"]
    width = {"uv:": 2, "color:": 4, "tangent:": 4, "normal": 3}
    attrs, col = {}, 0
    for k in keys:
        attrs[k] = (col, width[k])
        col += width[k]
    prog = compiler.compile_graph(g, attrs=attrs, n_images=len(images.specs()), name="M")
    assert len(prog.ops) > 0 and warnings == [] and prog.warnings == []
