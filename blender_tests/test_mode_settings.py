"""Per-mode settings: scene.illum properties → RenderSettings.options, their panels,
real renders with a changed option, and the radiosity bake operator."""
import math
import types

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the add-on tests")
import addon  # noqa: E402
import addon_helpers as H  # noqa: E402
from addon import properties, ui  # noqa: E402


def _settings(s):
    from addon import _vendor
    from addon.engine import make_render_settings
    return make_render_settings(_vendor.load_engine(), properties.settings_dict(s)).validate()


@pytest.fixture
def tiny(empty_scene):
    sc = empty_scene
    sc.render.resolution_x, sc.render.resolution_y = 16, 12
    return sc


# ---------------------------------------------------------------- defaults
def test_every_mode_option_has_the_engine_default(tiny):
    import engine
    from engine import aa
    from engine.integrators.local import _flat_at
    from engine.radiosity import DEFAULTS
    tiny.illum.mode = "AUTO"                        # AUTO reads every mode's options
    tiny.illum.use_cycles_light_paths = False       # illum's own bounces, not Cycles'
    o = _settings(tiny.illum).options
    # RADIOSITY / HYBRID: exactly the engine's table
    for k, v in DEFAULTS.items():
        assert o[k] == v, k
    assert o["hybrid_light_samples"] == 4
    # WHITTED / DISTRIBUTED
    assert (o["fresnel"], o["adaptive"], o["glossy"], o["glossy_ks"], o["motion_blur"]) == \
        (False, False, True, True, True)
    assert o["adaptive_threshold"] == aa.ADAPTIVE_THRESHOLD
    assert o["adaptive_depth"] == aa.ADAPTIVE_DEPTH
    assert o["shadow_samples"] == 16
    assert o["spectral"] is False and o["dispersion"] is None       # RGB, no dispersion
    # PATH (bounces default to max_depth in the engine)
    md = engine.RenderSettings().max_depth
    assert (o["mis"], o["sampler"], o["rr_depth"], o["clamp"], o["bsdf"]) == \
        ("mis", "random", 3, 0.0, "PRINCIPLED")
    assert (o["diffuse_bounces"], o["glossy_bounces"], o["transmission_bounces"]) == (md, md, md)
    assert o["lights_visible_camera"] is False and o["film_transparent"] is False
    assert o["denoising_passes"] is False                           # Denoise off: no passes
    # LOCAL
    assert _flat_at(o) == -1 and o["normalize_coefficients"] is False
    assert o["smooth_flat"] is False and o["normal_weighting"] == "angle"
    # the plain fields the modes read keep the engine's defaults too
    rs, d = _settings(tiny.illum), engine.RenderSettings()
    assert (rs.cutoff, rs.aa_pattern, rs.model, rs.max_depth) == (d.cutoff, d.aa_pattern,
                                                                  d.model, d.max_depth)


CHANGES = [
    # (property, value, option key, expected option value)
    ("rt_fresnel", True, "fresnel", True),
    ("rt_adaptive", True, "adaptive", True),
    ("rt_adaptive_threshold", 0.2, "adaptive_threshold", 0.2),
    ("rt_adaptive_depth", 5, "adaptive_depth", 5),
    ("dist_shadow_samples", 9, "shadow_samples", 9),
    ("dist_glossy", False, "glossy", False),
    ("dist_glossy_ks", False, "glossy_ks", False),
    ("dist_motion_blur", False, "motion_blur", False),
    ("spectral", True, "spectral", True),
    ("dispersion", 40.0, "dispersion", 40.0),         # after spectral: only sent with it on
    ("patch_size", 0.5, "patch_size", 0.5),
    ("ff_method", "HEMICUBE", "ff_method", "hemicube"),
    ("ff_samples", 9, "ff_samples", 9),
    ("hemicube_res", 64, "hemicube_res", 64),
    ("hemicube_subdivide", 3, "hemicube_subdivide", 3),
    ("ff_normalize", "ALL", "normalize", "all"),
    ("ff_symmetrize", True, "symmetrize", True),
    ("rad_solver", "SOR", "solver", "sor"),
    ("rad_omega", 1.3, "omega", 1.3),
    ("rad_tol", 0.001, "tol", 0.001),
    ("rad_max_iter", 50, "max_iter", 50),
    ("solve_time_limit", 2.0, "solve_time_limit", 2.0),
    ("ff_memory_mb", 64, "ff_memory_mb", 64),
    ("rad_light_samples", 4, "light_samples", 4),
    ("env_rays", 16, "env_rays", 16),
    ("rad_refine", 2, "refine", 2),
    ("refine_threshold", 0.3, "refine_threshold", 0.3),
    ("rad_cache", False, "cache", False),
    ("hybrid_light_samples", 8, "hybrid_light_samples", 8),
    ("path_mis", "BSDF", "mis", "bsdf"),
    ("path_sampler", "SOBOL", "sampler", "sobol"),
    ("rr_depth", 5, "rr_depth", 5),
    ("path_clamp", 10.0, "clamp", 10.0),
    ("path_bsdf", "BLINN_PHONG", "bsdf", "BLINN_PHONG"),
    ("diffuse_bounces", 2, "diffuse_bounces", 2),
    ("glossy_bounces", 3, "glossy_bounces", 3),
    ("transmission_bounces", 4, "transmission_bounces", 4),
    ("lights_visible_camera", True, "lights_visible_camera", True),
    ("denoise", True, "denoising_passes", True),
    ("flat_at", "V2", "flat_at", 2),
    ("normalize_coefficients", True, "normalize_coefficients", True),
    ("smooth_flat", True, "smooth_flat", True),
    ("normal_weighting", "AREA", "normal_weighting", "area"),
]


def test_changing_a_property_changes_the_options(tiny):
    s = tiny.illum
    s.mode, s.use_cycles_light_paths = "AUTO", False   # AUTO reads every mode's options
    for prop, value, key, expected in CHANGES:
        before = _settings(s).options[key]
        setattr(s, prop, value)
        after = _settings(s).options[key]
        assert after == expected and after != before, (prop, before, after)
    tiny.render.film_transparent = True
    assert _settings(s).options["film_transparent"] is True
    s.cutoff, s.reflection_model, s.use_shadows = 0.01, "BLINN_PHONG", False
    rs = _settings(s)
    assert (rs.cutoff, rs.model, rs.shadows) == (0.01, "BLINN_PHONG", False)


def test_engine_accepts_changed_options(tiny):
    """The integrators' own parsers accept what the add-on writes."""
    from engine.integrators.local import _flat_at
    from engine.radiosity import options_from
    s = tiny.illum
    s.mode = "AUTO"
    s.flat_at, s.rad_solver, s.ff_method = "V1", "PROGRESSIVE", "HEMICUBE"
    o = _settings(s).options
    assert _flat_at(o) == 1
    opt = options_from(o)
    assert (opt["solver"], opt["ff_method"]) == ("progressive", "hemicube")


def test_spectral_properties_reach_the_engine(tiny):
    """scene.illum.spectral / dispersion → options the integrators' parser accepts;
    a dispersion left set while spectral is off is not sent (no ValueError)."""
    from engine.spectral import spectral_options
    s = tiny.illum
    s.mode = "PATH"
    s.dispersion = 25.0
    o = _settings(s).options
    assert (o["spectral"], o["dispersion"]) == (False, None)
    assert spectral_options(o) == (False, None)
    s.spectral = True
    o = _settings(s).options
    assert spectral_options(o) == (True, 25.0)
    s.dispersion = 0.0
    assert _settings(s).options["dispersion"] is None


def test_distributed_render_uses_spectral(tiny, tmp_path):
    from addon.engine import LAST_RENDER
    _need("DISTRIBUTED")
    sc = _open_scene(tiny)
    s = sc.illum
    s.mode, s.samples, s.dist_shadow_samples = "DISTRIBUTED", 2, 1
    s.spectral, s.dispersion = True, 30.0
    H.exr_output(sc, tmp_path / "spectral.exr")
    bpy.ops.render.render(write_still=True)
    px = H.load_pixels(tmp_path / "spectral.exr")
    assert px.shape == (12, 16, 4) and np.isfinite(px).all() and px[..., :3].max() > 0.01
    assert LAST_RENDER["stats"]["raytree"]["spectral"]["wavelengths"] == 3


# ---------------------------------------------------------------- panels
def test_mode_panels_show_for_their_modes(tiny):
    assert set(ui.MODE_PANELS) >= {"ILLUM_PT_local", "ILLUM_PT_raytree", "ILLUM_PT_radiosity",
                                   "ILLUM_PT_path"}
    classes = {c.__name__: c for c in ui._classes}
    for name, modes in ui.MODE_PANELS.items():
        cls = classes[name]
        assert cls.COMPAT_ENGINES == {"ILLUM"} and cls.bl_context == "render"
        assert getattr(bpy.types, name, None) is not None            # registered
        for mode in properties.MODE_NAMES:
            tiny.illum.mode = mode
            ctx = types.SimpleNamespace(engine="ILLUM", scene=tiny)
            assert cls.poll(ctx) == (mode in modes), (name, mode)
            assert not cls.poll(types.SimpleNamespace(engine="CYCLES", scene=tiny))
    assert ui.MODE_PANELS["ILLUM_PT_raytree"] == ("WHITTED", "DISTRIBUTED", "AUTO")
    # draw() names only properties that exist (a fake layout records the calls)
    drawn = set()

    class Layout:
        use_property_split = use_property_decorate = active = enabled = False

        def __getattr__(self, name):          # column, row, separator, label, ...
            return lambda *a, **k: self

        def prop(self, data, name, **kw):
            assert name in data.bl_rna.properties, name
            drawn.add(name)

        def operator(self, idname, **kw):
            mod, op = idname.split(".")
            assert getattr(bpy.types, f"{mod.upper()}_OT_{op}", None) is not None
            drawn.add(idname)
    for mode in properties.MODE_NAMES:
        tiny.illum.mode = mode
        ctx = types.SimpleNamespace(engine="ILLUM", scene=tiny)
        for name, modes in ui.MODE_PANELS.items():
            if mode in modes:
                classes[name].draw(H.fake_panel(classes[name], Layout()), ctx)
    own = {p.identifier for p in properties.IllumSceneSettings.bl_rna.properties} - {"rna_type", "name"}
    general = {"mode", "samples", "preview_samples", "viewport_samples", "viewport_resolution",
               "aa_pattern", "seed", "time_limit",
               "noise_threshold", "adaptive_min_samples", "filter_type", "filter_width", "denoise"}
    assert own - general - drawn == set()          # every mode setting has a place in a panel
    assert "illum.bake_radiosity" in drawn
    assert "AUTO" in ui.MODE_PANELS["ILLUM_PT_path"]


# ---------------------------------------------------------------- renders
def _open_scene(sc):
    H.camera(location=(0, -5, 1), rotation=(math.radians(80), 0, 0))
    H.cube()
    H.plane(size=3, location=(0, 0, -0.5))
    H.light("POINT", location=(2, -2, 3), energy=500.0)
    return sc


def _need(mode):
    from addon import _vendor
    if mode not in _vendor.available_modes():
        pytest.skip(f"{mode} is not built")


def test_radiosity_render_uses_changed_options(tiny, tmp_path):
    from addon.engine import LAST_RENDER
    _need("RADIOSITY")
    sc = _open_scene(tiny)
    s = sc.illum
    s.mode, s.samples = "RADIOSITY", 1
    s.patch_size, s.rad_solver, s.rad_cache = 0.5, "JACOBI", False
    H.exr_output(sc, tmp_path / "rad.exr")
    bpy.ops.render.render(write_still=True)
    px = H.load_pixels(tmp_path / "rad.exr")
    assert px.shape == (12, 16, 4) and np.isfinite(px).all() and px[..., :3].max() > 0.01
    rad = LAST_RENDER["stats"]["radiosity"]
    assert rad["solver"] == "jacobi"
    assert rad["patch_size"] == pytest.approx(0.5, rel=1e-6)


def test_path_render_uses_changed_options(tiny, tmp_path):
    _need("PATH")
    sc = _open_scene(tiny)
    s = sc.illum
    s.mode, s.samples, s.diffuse_bounces = "PATH", 2, 1
    H.exr_output(sc, tmp_path / "opaque.exr")
    bpy.ops.render.render(write_still=True)
    a = H.load_pixels(tmp_path / "opaque.exr")
    sc.render.film_transparent = True               # → options["film_transparent"]
    H.exr_output(sc, tmp_path / "clear.exr")
    bpy.ops.render.render(write_still=True)
    b = H.load_pixels(tmp_path / "clear.exr")
    assert np.isfinite(a).all() and np.isfinite(b).all()
    assert a[..., 3].min() == pytest.approx(1.0)     # no world: black, but opaque
    assert b[..., 3].min() < 0.5 < b[..., 3].max()   # sky is transparent, the cube is not


# ---------------------------------------------------------------- bake
def _box_with_emissive_ceiling(sc):
    """A 2 m closed box with inward faces; the ceiling (material 1) emits."""
    h = 1.0
    v = [(x, y, z) for x in (-h, h) for y in (-h, h) for z in (-h, h)]
    outward = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    ob = H.mesh_object("Box", v, [f[::-1] for f in outward], sc)
    wall, _ = H.node_material("Wall", "ShaderNodeBsdfDiffuse", Color=(0.8, 0.8, 0.8, 1.0))
    emit, _ = H.node_material("Lamp", "ShaderNodeEmission", Color=(1.0, 1.0, 1.0, 1.0),
                              Strength=1.0)
    me = ob.data
    me.materials.append(wall)
    me.materials.append(emit)
    top = None
    for p in me.polygons:
        if p.center.z > 0.99:
            p.material_index, top = 1, p.index
    H.camera(location=(0, 0, 0), rotation=(math.radians(90), 0, 0), scene=sc)
    return ob, top


def _poly_of(me, loop):
    return next(p.index for p in me.polygons if loop in p.loop_indices)


def test_bake_radiosity_writes_corner_colours(tiny):
    _need("RADIOSITY")
    sc = tiny
    ob, top = _box_with_emissive_ceiling(sc)
    sc.illum.patch_size = 0.5
    bpy.context.view_layer.update()
    assert bpy.ops.illum.bake_radiosity() == {'FINISHED'}
    me = ob.data
    attr = me.color_attributes.get("IllumRadiosity")
    assert attr is not None and attr.domain == 'CORNER' and attr.data_type == 'FLOAT_COLOR'
    c = np.empty(len(me.loops) * 4, np.float32)
    attr.data.foreach_get("color", c)
    c = c.reshape(-1, 4)[:, :3]
    assert np.isfinite(c).all() and c.min() >= 0.0
    # the emitter shows its radiance (1) plus what it reflects; walls show less, not nothing
    p = me.polygons[top]
    ceiling = c[list(p.loop_indices)]
    others = np.array([i for i in range(len(me.loops)) if i not in set(p.loop_indices)])
    assert 0.9 < ceiling.mean() < 3.0
    assert 0.02 < c[others].mean() < ceiling.mean()
    assert c.max() < 5.0
    # corners map to the right loops: wall corners at the lit ceiling are brighter than
    # wall corners at the floor
    z = np.array([me.vertices[me.loops[i].vertex_index].co.z for i in range(len(me.loops))])
    wall = np.array([abs(me.polygons[_poly_of(me, i)].normal.z) < 0.5 for i in range(len(me.loops))])
    assert c[wall & (z > 0)].mean() > 1.2 * c[wall & (z < 0)].mean()
    # a second bake reuses the cached solution and keeps one attribute
    assert bpy.ops.illum.bake_radiosity() == {'FINISHED'}
    assert len([a for a in me.color_attributes if a.name == "IllumRadiosity"]) == 1


def test_bake_skips_instances_and_reports(tiny):
    _need("RADIOSITY")
    from addon import operators
    sc = tiny
    ob, _ = _box_with_emissive_ceiling(sc)
    coll = bpy.data.collections.new("Inst")
    small = H.cube("Small", size=0.3)
    sc.collection.objects.unlink(small)
    coll.objects.link(small)
    empty = bpy.data.objects.new("Holder", None)
    empty.instance_type, empty.instance_collection = 'COLLECTION', coll
    sc.collection.objects.link(empty)
    sc.illum.patch_size = 0.5
    bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    from addon.export import export_scene
    import engine.radiosity as rad
    scn = export_scene(dg)
    sol = rad.solve_scene(scn, None, properties.mode_options(sc.illum))
    baked, skipped = operators.bake_objects(dg, scn, rad.bake_vertex_colors(scn, sol))
    assert baked == ["Box"]
    assert any("instance" in s for s in skipped)
    assert small.data.color_attributes.get("IllumRadiosity") is None


def test_bake_on_an_empty_scene_reports_error(tiny):
    with pytest.raises(RuntimeError):            # Blender turns the ERROR report into this
        bpy.ops.illum.bake_radiosity()


# ---------------------------------------------------------------- register
def test_unregister_register_is_clean(tiny):
    addon.unregister()
    assert not hasattr(bpy.types.Scene, "illum")
    assert getattr(bpy.types, "ILLUM_OT_bake_radiosity", None) is None
    for name in ui.MODE_PANELS:
        assert getattr(bpy.types, name, None) is None
    addon.register()
    assert hasattr(bpy.types.Scene, "illum")
    assert getattr(bpy.types, "ILLUM_OT_bake_radiosity", None) is not None
    assert bpy.context.scene.illum.rad_solver == "AUTO"


def _lit_plane(w, h):
    """A fresh ILLUM scene: a 4 m plane under a point light, seen from above."""
    import bpy
    import addon
    addon.register()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon.register()
    sc = bpy.context.scene
    sc.render.engine = "ILLUM"
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = w, h, 100
    bpy.ops.mesh.primitive_plane_add(size=4)
    bpy.ops.object.light_add(type="POINT", location=(0, 0, 2))
    bpy.ops.object.camera_add(location=(0, 0, 5))
    sc.camera = bpy.context.object
    return sc


@pytest.mark.parametrize("mode, names, props", [
    ("LOCAL", {"Shading Normal"}, {}), ("PATH", {"Albedo", "Sample Count"}, {}),
    ("RADIOSITY", {"Patch Index", "Radiosity"}, {}),
    ("WHITTED", {"AA Rays"}, {"rt_adaptive": True}),      # declared with adaptive AA (was never registered)
])
def test_mode_passes_reach_the_render_result(mode, names, props, tmp_path):
    """Each mode's own passes (and the Variance estimate) are in Blender's render result."""
    from addon import engine as ae
    sc = _lit_plane(16, 12)
    sc.illum.mode = mode
    sc.illum.samples = 2
    for k, v in props.items():
        setattr(sc.illum, k, v)
    sc.render.filepath = str(tmp_path / "out.exr")
    seen = []

    orig = ae.IllumRenderEngine._fill

    def spy(self, result, images, *a, **k):
        seen.extend(rp.name for rp in result.layers[0].passes)
        return orig(self, result, images, *a, **k)
    ae.IllumRenderEngine._fill = spy
    try:
        bpy.ops.render.render(write_still=True)
    finally:
        ae.IllumRenderEngine._fill = orig
    assert names | {"Variance", "Combined", "Depth", "Normal"} <= set(seen), seen


def test_adaptive_sampling_from_blender(tmp_path):
    """Noise Threshold and Min Samples reach PATH: pixels of a plain lit plane
    under a black sky stop early, and the Sample Count pass shows it."""
    from addon import engine as ae
    sc = _lit_plane(24, 16)
    s = sc.illum
    s.mode, s.samples, s.noise_threshold, s.adaptive_min_samples = "PATH", 512, 0.05, 8
    sc.render.filepath = str(tmp_path / "out.exr")
    bpy.ops.render.render(write_still=True)
    st = ae.LAST_RENDER["stats"]
    assert st["adaptive"]["threshold"] == pytest.approx(0.05) and st["adaptive"]["min_samples"] == 8
    assert st["adaptive"]["mean_samples"] < 512
    channels, finite, mean = ae.LAST_RENDER["passes"]["Sample Count"]
    assert finite and mean == pytest.approx(st["adaptive"]["mean_samples"], rel=1e-5)


# ---------------------------------------------------------------- one declaration per mode
def test_every_declared_option_is_a_property_with_its_declaration(tiny):
    """scene.illum's mode properties are built from engine/modespec.py: same names (saved
    files keep their settings), labels, defaults and limits as declared."""
    rna = properties.IllumSceneSettings.bl_rna.properties
    for o in properties.SPEC.OPTIONS:
        if not o.prop:
            continue
        p = rna[o.prop]
        assert p.name == o.label, o.key
        if o.items:
            assert p.type == "ENUM" and p.default == o.blender_default
            assert [i.identifier for i in p.enum_items] == [i[0] for i in o.items]
        elif isinstance(o.blender_default, bool):
            assert p.type == "BOOLEAN" and p.default == o.blender_default, o.key
        else:
            assert p.type == ("INT" if isinstance(o.blender_default, int) else "FLOAT"), o.key
            assert p.default == pytest.approx(o.blender_default), o.key
            lo = o.blender.get("min", o.lo)
            if lo is not None:
                assert p.hard_min == pytest.approx(lo), o.key
        # the property's default reaches the engine as the engine's own default
        if o.prop_default is None and o.define:
            assert properties._engine_value(o, getattr(tiny.illum, o.prop)) == o.default, o.key


class _Recorder:
    """A stand-in UILayout recording the property names drawn."""
    use_property_split = use_property_decorate = active = enabled = False

    def __init__(self, drawn):
        self.drawn = drawn

    def __getattr__(self, name):
        return lambda *a, **k: self

    def prop(self, data, name, **kw):
        assert name in data.bl_rna.properties, name
        self.drawn.add(("render." + name) if data.bl_rna.identifier == "RenderSettings" else name)


def test_every_option_of_a_mode_has_a_panel_row_in_that_mode(tiny):
    classes = {c.__name__: c for c in ui._classes}
    for mode in properties.MODE_NAMES:
        tiny.illum.mode = mode
        ctx = types.SimpleNamespace(engine="ILLUM", scene=tiny)
        drawn = set()
        shown = [n for n, modes in ui.MODE_PANELS.items() if mode in modes] + ["ILLUM_PT_film"]
        for name in shown:
            classes[name].draw(H.fake_panel(classes[name], _Recorder(drawn)), ctx)
        want = {o.prop or o.source for o in properties.SPEC.SPECS[mode].options
                if o.prop and o.define or (o.source or "").startswith("render.")}
        assert want <= drawn, (mode, want - drawn)
        # and no row of another mode's options
        others = {o.prop for o in properties.SPEC.OPTIONS if o.prop and mode not in o.modes}
        assert not (others & drawn), (mode, others & drawn)


def test_a_render_sends_only_its_modes_options(tiny):
    s = tiny.illum
    s.mode = "PATH"
    o = _settings(s).options
    assert "shadow_samples" not in o and "patch_size" not in o and "flat_at" not in o
    assert {"mis", "sampler", "rr_depth", "film_transparent", "spectral"} <= set(o)
    s.mode = "RADIOSITY"
    o = _settings(s).options
    assert "patch_size" in o and "mis" not in o and "hybrid_light_samples" not in o
    for mode in properties.MODE_NAMES:
        s.mode = mode
        rs = _settings(s)
        from engine.modespec import unread_options
        assert unread_options(mode, rs.options) == {}, mode
