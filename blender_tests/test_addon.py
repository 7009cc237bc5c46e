"""Registration, settings and panels of the add-on (bpy 5.0 module)."""
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the add-on tests")
import addon  # noqa: E402
from addon import properties, ui  # noqa: E402


def test_register_unregister_is_repeatable():
    for _ in range(3):
        addon.register()
        addon.register()                       # idempotent
        assert "ILLUM" in {c.bl_idname for c in bpy.types.RenderEngine.__subclasses__() if hasattr(c, "bl_idname")}
        assert hasattr(bpy.types.Scene, "illum") and hasattr(bpy.types.Material, "illum")
        assert "ILLUM" in bpy.types.DATA_PT_lens.COMPAT_ENGINES
        addon.unregister()
        addon.unregister()                     # safe when not registered
        assert not hasattr(bpy.types.Scene, "illum")
        assert "ILLUM" not in {getattr(c, "bl_idname", "") for c in bpy.types.RenderEngine.__subclasses__() if c.is_registered}
        assert "ILLUM" not in bpy.types.DATA_PT_lens.COMPAT_ENGINES
        assert "ILLUM" not in bpy.types.MATERIAL_PT_preview.COMPAT_ENGINES
    addon.register()


def test_engine_identity_and_bl_info():
    addon.register()
    from addon.engine import IllumRenderEngine
    assert IllumRenderEngine.bl_idname == "ILLUM" and IllumRenderEngine.bl_label == "Illum"
    assert IllumRenderEngine.bl_use_preview
    assert addon.bl_info["name"] == "Illum" and addon.bl_info["blender"] <= (3, 4, 0)
    sc = bpy.context.scene
    sc.render.engine = "ILLUM"
    assert sc.render.engine == "ILLUM"


def test_mode_items_are_the_contract():
    addon.register()
    items = [i.identifier for i in
             properties.IllumSceneSettings.bl_rna.properties["mode"].enum_items]
    assert set(items) == {"PREVIEW", "LOCAL", "WHITTED", "DISTRIBUTED", "RADIOSITY",
                          "HYBRID", "PATH", "AUTO"}
    rna = properties.IllumSceneSettings.bl_rna.properties
    assert [i.identifier for i in rna["shading"].enum_items] == ["AUTO", "FLAT", "GOURAUD", "PHONG"]
    assert [i.identifier for i in rna["reflection_model"].enum_items] == ["PHONG", "BLINN_PHONG"]
    assert [i.identifier for i in rna["aa_pattern"].enum_items] == ["GRID", "RANDOM", "JITTERED"]
    for name in ("samples", "max_depth", "cutoff", "seed", "time_limit", "noise_threshold",
                 "filter_type", "filter_width"):
        assert name in rna
    mrna = properties.IllumMaterialSettings.bl_rna.properties
    for name in ("use_node_tree", "ka", "kd", "ks", "n", "mirror", "transmittance", "ior"):
        assert name in mrna
    assert mrna["use_node_tree"].default is True


def test_settings_dict_builds_engine_render_settings():
    addon.register()
    from addon import _vendor
    from addon.engine import make_render_settings
    eng = _vendor.load_engine()
    s = bpy.context.scene.illum
    s.samples, s.max_depth, s.seed, s.reflection_model = 7, 3, 11, "BLINN_PHONG"
    s.use_cycles_light_paths = False         # illum's own values (a PATH scene would take Cycles')
    rs = make_render_settings(eng, properties.settings_dict(s)).validate()
    assert (rs.samples, rs.max_depth, rs.seed, rs.model) == (7, 3, 11, "BLINN_PHONG")
    assert rs.mode == s.mode


def test_available_modes_include_preview():
    from addon import _vendor
    assert "PREVIEW" in _vendor.available_modes()


def test_panels_poll_only_for_illum():
    addon.register()
    for cls in ui._classes:
        assert cls.COMPAT_ENGINES == {"ILLUM"}
    # Cycles' own panels are not touched.
    assert "ILLUM" not in getattr(bpy.types, "CYCLES_RENDER_PT_sampling").COMPAT_ENGINES
