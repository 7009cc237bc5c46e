"""Cycles' light-path settings reach PATH / AUTO (issue 16): a scene built in bpy with
non-default ``scene.cycles`` light paths renders with exactly those values (stats), the
"Use Cycles Light Paths" toggle off ignores them, other modes never see them, the panels
draw them, and Cycles itself clamps directly seen emission with the DIRECT clamp on the
sum of the channels (what PATH's clamp_direct reproduces)."""
import math
import types

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the add-on tests")
import addon_helpers as H  # noqa: E402
from addon import properties, ui  # noqa: E402
from addon.engine import LAST_RENDER, make_render_settings  # noqa: E402

CYCLES = dict(max_bounces=3, diffuse_bounces=1, glossy_bounces=2, transmission_bounces=2,
              transparent_max_bounces=5, sample_clamp_direct=0.0, sample_clamp_indirect=2.0,
              blur_glossy=0.5, caustics_reflective=False, caustics_refractive=False,
              use_light_tree=False, pixel_filter_type="GAUSSIAN", filter_width=0.75)


def _settings(s):
    from addon import _vendor
    return make_render_settings(_vendor.load_engine(), properties.settings_dict(s)).validate()


@pytest.fixture
def lit(empty_scene):
    """A plane, a camera and a point light; Cycles' light paths set to CYCLES, film transparent,
    light threshold 0.05; illum's own settings set to other values."""
    sc = empty_scene
    sc.render.resolution_x, sc.render.resolution_y = 16, 12
    H.camera(location=(0, -4, 2), rotation=(math.radians(65), 0, 0))
    H.plane(size=4.0)
    H.light("POINT", location=(0, 0, 2), energy=200.0, shadow_soft_size=0.0)
    for k, v in CYCLES.items():
        setattr(sc.cycles, k, v)
    sc.cycles.light_sampling_threshold = 0.05
    sc.render.film_transparent = True
    s = sc.illum
    s.mode, s.samples = "PATH", 2
    s.max_depth, s.diffuse_bounces, s.glossy_bounces, s.transmission_bounces = 9, 7, 6, 5
    s.path_clamp, s.filter_type, s.filter_width = 4.0, "BOX", 1.0
    return sc


def _render(sc, tmp_path):
    H.exr_output(sc, tmp_path / "lp.exr")
    bpy.ops.render.render(write_still=True)
    assert not LAST_RENDER.get("cancelled")
    return LAST_RENDER["stats"]


def test_cycles_light_paths_reach_path_and_its_stats(lit, tmp_path):
    assert lit.illum.use_cycles_light_paths                    # on by default
    rs = _settings(lit.illum)
    o = rs.options
    assert (rs.max_depth, rs.filter, rs.filter_width) == (3, "GAUSSIAN", 0.75)
    assert (o["diffuse_bounces"], o["glossy_bounces"], o["transmission_bounces"],
            o["transparent_bounces"]) == (1, 2, 2, 5)
    assert (o["clamp_direct"], o["clamp_indirect"], o["filter_glossy"], o["clamp"]) == (0.0, 2.0, 0.5, 0.0)
    assert o["caustics_reflective"] is False and o["caustics_refractive"] is False
    assert o["film_transparent"] is True
    assert o["light_tree"] is False
    st = _render(lit, tmp_path)                                # the RenderEngine path
    rec = st["cycles_light_paths"]
    assert rec["applied_by"] == "PATH"
    want = dict(CYCLES, max_bounces=3, film_transparent=True, sampling_pattern=lit.cycles.sampling_pattern)
    assert rec["values"] == want
    assert o["sampler"] == "sobol" and st["path"]["sampler"] == "sobol"   # Cycles' patterns are QMC
    nm = rec["not_modelled"]
    assert nm["light_sampling_threshold"]["value"] == pytest.approx(0.05)
    assert "not modelled" in nm["light_sampling_threshold"]["why"]
    assert "volume_bounces" in nm and "use_light_tree" not in nm      # the light tree is mapped
    assert set(rec["replaces"]) >= {"max_depth", "diffuse_bounces", "path_clamp", "filter_type"}
    p = st["path"]                                             # what the kernel ran with
    assert p["bounces"] == {"max": 3, "diffuse": 1, "glossy": 2, "transmission": 2, "transparent": 5}
    assert (p["clamp_direct"], p["clamp_indirect"], p["filter_glossy"], p["clamp"]) == (0.0, 2.0, 0.5, 0.0)
    assert p["caustics_reflective"] is False and p["caustics_refractive"] is False
    assert p["light_sampler"] == "power"


def test_auto_records_them_whatever_it_chooses(lit, tmp_path):
    lit.illum.mode = "AUTO"
    rs = _settings(lit.illum)
    assert (rs.max_depth, rs.filter) == (3, "GAUSSIAN")
    st = _render(lit, tmp_path)
    rec = st["cycles_light_paths"]
    assert rec["values"]["sample_clamp_indirect"] == 2.0
    assert rec["applied_by"] == st["auto"]["mode"]


def test_toggle_off_or_another_mode_ignores_them(lit, tmp_path):
    s = lit.illum
    s.use_cycles_light_paths = False
    rs = _settings(s)
    o = rs.options
    assert (rs.max_depth, rs.filter, rs.filter_width) == (9, "BOX", 1.0)
    assert (o["diffuse_bounces"], o["glossy_bounces"], o["transmission_bounces"], o["clamp"]) == (7, 6, 5, 4.0)
    for k in ("clamp_direct", "clamp_indirect", "filter_glossy", "caustics_reflective", "cycles_light_paths"):
        assert k not in o, k
    st = _render(lit, tmp_path)
    assert "cycles_light_paths" not in st
    assert st["path"]["bounces"]["max"] == 9 and st["path"]["clamp"] == 4.0
    assert st["path"]["clamp_indirect"] == 0.0 and st["path"]["filter_glossy"] == 0.0
    s.use_cycles_light_paths = True
    s.mode = "WHITTED"                                         # not PATH / AUTO: illum's own depth
    rs = _settings(s)
    assert rs.max_depth == 9 and "cycles_light_paths" not in rs.options


class _Layout:
    """A stand-in UILayout recording (owner, property, active) for each prop() call."""

    def __init__(self, log, parent=None):
        self.log, self.parent = log, parent
        self.active = self.enabled = True
        self.use_property_split = self.use_property_decorate = False

    def _child(self, *a, **k):
        return _Layout(self.log, self)

    column = row = box = split = _child

    def is_active(self):
        return self.active and (self.parent is None or self.parent.is_active())

    def prop(self, data, name, **kw):
        assert name in data.bl_rna.properties, name
        self.log.append((type(data).__name__, name, self.is_active()))

    def label(self, text="", **kw):
        self.log.append(("label", text, self.is_active()))

    def separator(self, *a, **k):
        pass

    def operator(self, *a, **k):
        pass


def _draw(sc, panels=("ILLUM_PT_path_bounces", "ILLUM_PT_path", "ILLUM_PT_film", "ILLUM_PT_sampling")):
    log = []
    classes = {c.__name__: c for c in ui._classes}
    ctx = types.SimpleNamespace(engine="ILLUM", scene=sc)
    for name in panels:
        cls = classes[name]
        assert cls.poll(ctx), name
        cls.draw(H.fake_panel(cls, _Layout(log)), ctx)
    return log


def test_panel_draws_cycles_light_paths_and_greys_out_what_they_replace(lit):
    log = _draw(lit)
    cyc = {n for owner, n, _ in log if owner == "CyclesRenderSettings"}
    assert {"max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
            "transparent_max_bounces", "sample_clamp_direct", "sample_clamp_indirect", "blur_glossy",
            "caustics_reflective", "caustics_refractive", "light_sampling_threshold",
            "pixel_filter_type", "filter_width"} <= cyc
    own = {n: a for owner, n, a in log if owner == "IllumSceneSettings"}
    assert own["use_cycles_light_paths"] is True
    for n in ("max_depth", "diffuse_bounces", "glossy_bounces", "transmission_bounces", "path_clamp",
              "filter_type", "filter_width", "path_sampler"):
        assert own[n] is False, n                          # shown, inactive: Cycles' value wins
    thr = [a for owner, n, a in log if n == "light_sampling_threshold"]
    assert thr == [False]                                  # shown as not modelled
    desc = properties.IllumSceneSettings.bl_rna.properties["use_cycles_light_paths"].description
    assert "Light Threshold" in desc and "Not modelled" in desc
    lit.illum.use_cycles_light_paths = False
    log = _draw(lit)
    assert not [n for owner, n, _ in log if owner == "CyclesRenderSettings"]
    own = {n: a for owner, n, a in log if owner == "IllumSceneSettings"}
    assert all(own[n] for n in ("max_depth", "diffuse_bounces", "path_clamp", "filter_type"))


def test_cycles_clamps_directly_seen_emission_with_the_direct_clamp_on_the_sum(empty_scene, tmp_path):
    """The fact PATH's clamp_direct follows (kernel/film/light_passes.h, bounce − 1 < 1 for the
    camera ray; the limit is 3 x clamp on |R| + |G| + |B|), checked on Cycles itself, and
    PATH through the add-on gives the same pixels."""
    from reference.cycles import configure_cycles, render_bpy
    sc = empty_scene
    sc.render.resolution_x, sc.render.resolution_y = 8, 8
    H.camera(location=(0, 0, 3), rotation=(0, 0, 0), type="ORTHO", ortho_scale=1.0)
    m, _ = H.node_material("emit", "ShaderNodeEmission", Color=(1.0, 0.1, 0.1, 1.0), Strength=50.0)
    H.plane(size=4.0).data.materials.append(m)
    le = np.array([50.0, 5.0, 5.0])
    got = {}
    for name, direct, indirect in (("indirect", 0.0, 0.1), ("direct", 1.0, 0.0)):
        configure_cycles(sc, 4)
        sc.cycles.sample_clamp_direct, sc.cycles.sample_clamp_indirect = direct, indirect
        got["cycles", name] = render_bpy(sc)[..., :3].astype(np.float64)
        sc.render.engine = "ILLUM"
        sc.illum.mode, sc.illum.samples = "PATH", 4
        got["illum", name] = render_bpy(sc)[..., :3].astype(np.float64)
    for who in ("cycles", "illum"):
        np.testing.assert_allclose(got[who, "indirect"], np.broadcast_to(le, (8, 8, 3)), rtol=1e-4)
        np.testing.assert_allclose(got[who, "direct"], np.broadcast_to(le * 3.0 / le.sum(), (8, 8, 3)),
                                   rtol=1e-4)
