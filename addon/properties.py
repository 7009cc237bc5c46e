"""Settings stored in .blend files: ``scene.illum`` and ``material.illum``.

``IllumSceneSettings.to_render_settings()`` turns the scene settings into the
keyword arguments of ``engine.RenderSettings`` (``loader.py`` and the CLI use
the same dict).
"""
import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty)

from . import _vendor
from .export.cycles_settings import apply_cycles_light_paths

SPEC = _vendor.load_modespec()      # engine/modespec.py: the modes, their options and passes

# Mode names are a public contract (shared/DESIGN.md).  Modes the renderer has
# not built yet stay in the list (files keep their setting) and the panel marks
# them "(not built)"; rendering one is refused with an ERROR report.
MODES = tuple((m.name, m.label, m.doc) for m in SPEC.SPECS.values())
MODE_NAMES = tuple(m[0] for m in MODES)


def _denoise_update(settings, context):
    from . import denoise
    denoise.update(settings, context)


def _f(name, desc, default, lo, hi, **kw):
    return FloatProperty(name=name, description=desc, default=default, min=lo, max=hi, **kw)


class IllumSceneSettings(bpy.types.PropertyGroup):
    mode: EnumProperty(name="Mode", items=MODES, default="PREVIEW",
                       description="Illumination algorithm")
    shading: EnumProperty(
        name="Shading", default="AUTO",
        items=(("AUTO", "Auto", "Per face: flat faces flat, smooth faces Phong-interpolated"),
               ("FLAT", "Flat", "One normal per face"),
               ("GOURAUD", "Gouraud", "Light at the vertices, colour interpolated (Gouraud 1971)"),
               ("PHONG", "Phong", "Normals interpolated, light per pixel (Phong 1975)")),
        description="Shading interpolation of the classic models")
    reflection_model: EnumProperty(
        name="Reflection Model", default="PHONG",
        items=(("PHONG", "Phong", "Specular (R·V)^n (Phong 1975)"),
               ("BLINN_PHONG", "Blinn-Phong", "Specular (N·H)^n (Blinn 1977)")),
        description="Specular term of the classic models")
    samples: IntProperty(name="Samples", default=16, min=1, soft_max=4096,
                         description="Samples per pixel")
    preview_samples: IntProperty(name="Preview Samples", default=4, min=1, soft_max=256,
                                 description="Samples per pixel for material previews")
    viewport_samples: IntProperty(name="Viewport Samples", default=16, min=1, soft_max=4096,
                                  description="Samples per pixel in the 3D viewport's Rendered shading")
    viewport_resolution: IntProperty(name="Viewport Resolution", default=50, min=1, max=100,
                                     subtype='PERCENTAGE',
                                     description="Viewport render size as a percentage of the viewport "
                                                 "(drawn scaled up)")
    aa_pattern: EnumProperty(
        name="AA Pattern", default="JITTERED",
        items=(("GRID", "Grid", "Regular sub-pixel grid"),
               ("RANDOM", "Random", "Independent uniform positions"),
               ("JITTERED", "Jittered", "One random position per grid cell (stratified)")),
        description="Where the samples of a pixel lie")
    max_depth: IntProperty(name="Max Depth", default=8, min=0, soft_max=64,
                           description="Maximum ray-tree depth / path length")
    cutoff: _f("Contribution Cut-off", "Stop a ray tree branch when its weight falls below this",
               0.001, 0.0, 1.0, precision=4)
    use_shadows: BoolProperty(name="Shadows", default=True,
                              description="Trace shadow rays in LOCAL mode")
    seed: IntProperty(name="Seed", default=0, min=0, description="Random seed")
    time_limit: _f("Time Limit", "Stop after this many seconds (0 = no limit)", 0.0, 0.0, 86400.0,
                   unit='TIME_ABSOLUTE')
    noise_threshold: _f("Noise Threshold", "Adaptive sampling: stop a pixel when its error estimate "
                        "falls below this, as Cycles' Noise Threshold (PATH; other modes stop the whole "
                        "image at this relative error; 0 = off)", 0.0, 0.0, 1.0, precision=4)
    denoise: BoolProperty(
        name="Denoise", default=False, update=lambda self, ctx: _denoise_update(self, ctx),
        description="Denoise with Blender's OIDN: PATH writes the Denoising Albedo / Normal passes "
                    "(as Cycles) and the compositor gets a Denoise node fed by them (added to the "
                    "existing setup, removed again when this is turned off)")
    adaptive_min_samples: IntProperty(name="Min Samples", default=0, min=0, soft_max=4096,
                                      description="Samples every pixel takes before adaptive sampling "
                                                  "may stop it (0 = automatic from the threshold)")
    filter_type: EnumProperty(
        name="Filter", default="BLACKMAN_HARRIS",
        items=(("BLACKMAN_HARRIS", "Blackman-Harris", "Cycles' default"),
               ("GAUSSIAN", "Gaussian", "Gaussian"),
               ("BOX", "Box", "Box (forced to 1 px, like Cycles)")),
        description="Pixel reconstruction filter")
    filter_width: _f("Filter Width", "Pixel filter width in pixels", 1.5, 0.01, 10.0,
                     subtype='PIXEL')

    # The mode options (rt_*, dist_*, ff_*, rad_*, path_*, ...) are built from their
    # declarations in engine/modespec.py below the class (_mode_option_properties).
    use_cycles_light_paths: BoolProperty(
        name="Use Cycles Light Paths", default=True,
        description="PATH and AUTO take Cycles' Light Paths settings of this scene (where Cycles is "
                    "available), so switching engines keeps the look: Cycles' Max / Diffuse / Glossy / "
                    "Transmission / Transparent bounces, Clamp Direct / Indirect (per contribution, as "
                    "Cycles), Filter Glossy, Reflective / Refractive Caustics, Light Tree and pixel "
                    "filter win, and illum's Max Depth, bounces, Clamp, Filter and Filter Width are ignored. Not "
                    "modelled: Light Threshold (Cycles uses it only with the light tree off), "
                    "volume bounces, Fast GI. Off: illum's own settings")

    def to_render_settings(self, preview=False):
        """Keyword arguments for ``engine.RenderSettings`` (plain Python values)."""
        return settings_dict(self, preview=preview)


def settings_dict(s, preview=False, all_modes=False):
    """``scene.illum`` → keyword arguments of ``engine.RenderSettings``.

    ``options`` holds the options of the scene's mode (``all_modes``: of every mode).
    Keys the engine's dataclass does not (yet) have go into ``options``
    (``make_render_settings`` in engine.py sorts them at render time).  For PATH and
    AUTO with ``use_cycles_light_paths`` on, Cycles' light-path settings replace
    illum's (export/cycles_settings.py says which).
    """
    d = {
        "mode": s.mode,
        "samples": int(s.preview_samples if preview else s.samples),
        "max_depth": int(s.max_depth),
        "seed": int(s.seed),
        "time_limit": _fl(s.time_limit),
        "noise_threshold": _fl(s.noise_threshold),
        "adaptive_min_samples": int(s.adaptive_min_samples),
        "filter": s.filter_type,
        "filter_width": _fl(s.filter_width),
        "shading": s.shading,
        "model": s.reflection_model,
        "shadows": bool(s.use_shadows),
        "aa_pattern": s.aa_pattern,
        "cutoff": _fl(s.cutoff),
        "options": mode_options(s, "AUTO" if all_modes else None),
    }
    scene = getattr(s, "id_data", None)
    return apply_cycles_light_paths(d, scene, s) if scene is not None else d


def _or_none(v):
    return v if v else None


def _fl(v):
    """A float property's value without float32 noise (0.15, not 0.15000000596...)."""
    return float(f"{float(v):.7g}")


def _engine_value(o, v):
    """A property's value as the engine option ``o`` takes it."""
    if o.items:
        v = next(val for bid, val, _label, _doc in o.items if bid == v)
    elif isinstance(v, float):
        v = _fl(v)
    if o.zero_is_none and not isinstance(v, bool) and v == 0:
        v = None
    return v


def option_value(s, o, scene=None):
    """The engine value of option ``o`` from ``scene.illum`` (``s``) or Blender's own
    setting it names (``source``, e.g. render.film_transparent); None where it has neither."""
    if o.prop:
        return _engine_value(o, getattr(s, o.prop))
    if o.source and o.source.startswith("render."):
        render = getattr(scene if scene is not None else getattr(s, "id_data", None), "render", None)
        return bool(getattr(render, o.source.split(".", 1)[1], o.default))
    return None


def mode_options(s, mode=None):
    """The ``RenderSettings.options`` of ``scene.illum`` for ``mode`` (default: its own):
    the options that mode reads (engine/modespec.py; AUTO reads every mode's).  Cycles'
    light-path options come from export/cycles_settings.py where they apply."""
    spec = SPEC.SPECS[mode or s.mode]
    out = {}
    for o in spec.options:
        if o.prop or (o.source and o.source.startswith("render.")):
            out[o.key] = option_value(s, o)
    for o in spec.options:
        if o.requires and not out.get(o.requires):
            out[o.key] = None
    return out


def _blender_property(o):
    """The Blender property of option ``o`` (its declaration's label, doc, default, limits)."""
    kw = {"name": o.label, "description": o.doc}
    extra = dict(o.blender)
    d = o.blender_default
    if o.items:
        return EnumProperty(items=tuple((bid, label, doc) for bid, _v, label, doc in o.items),
                            default=d, **kw)
    if isinstance(d, bool):
        return BoolProperty(default=d, **kw)
    lo, hi = extra.pop("min", o.lo), extra.pop("max", o.hi)
    num = int if isinstance(d, int) else float
    if lo is not None:
        kw["min"] = num(lo)
    if hi is not None:
        kw["max"] = num(hi)
    if num is int:
        return IntProperty(default=d, **kw, **extra)
    return FloatProperty(default=float(d), **kw, **extra)


def _mode_option_properties(cls):
    for o in SPEC.OPTIONS:
        if o.prop and o.define:
            cls.__annotations__[o.prop] = _blender_property(o)


_mode_option_properties(IllumSceneSettings)


def _color(name, desc, default):
    return FloatVectorProperty(name=name, description=desc, subtype='COLOR', size=3,
                               default=default, min=0.0, soft_max=1.0)


class IllumMaterialSettings(bpy.types.PropertyGroup):
    use_node_tree: BoolProperty(
        name="Derive from Node Tree", default=True,
        description="Derive the coefficients from the shader nodes (Principled, Diffuse, "
                    "Glossy, Glass, Emission, Mix, Add); off: use the values below")
    ka: _color("Ambient (ka)", "Ambient reflectance", (0.0, 0.0, 0.0))
    kd: _color("Diffuse (kd)", "Diffuse reflectance", (0.8, 0.8, 0.8))
    ks: _color("Specular (ks)", "Specular reflectance", (0.0, 0.0, 0.0))
    n: _f("Exponent (n)", "Phong specular exponent", 32.0, 0.0, 100000.0, soft_max=1000.0)
    mirror: _color("Mirror", "Ideal (mirror) reflectance", (0.0, 0.0, 0.0))
    transmittance: _color("Transmittance", "Ideal (refraction) transmittance", (0.0, 0.0, 0.0))
    ior: _f("IOR", "Index of refraction", 1.5, 0.01, 10.0)
    emission: _color("Emission", "Emitted radiance W/(sr m²)", (0.0, 0.0, 0.0))
    roughness: _f("Roughness", "Physically based modes: GGX roughness (alpha = roughness²)",
                  0.5, 0.0, 1.0, subtype='FACTOR')
    metallic: _f("Metallic", "Physically based modes: metallic", 0.0, 0.0, 1.0, subtype='FACTOR')


def _chained(first, then):
    def update(self, context):
        first(self, context)
        then(self, context)
    return update


def _redraw_viewports_on_change(cls):
    """Give every property of ``cls`` an update callback that tells rendered viewports the
    settings changed (addon/viewport.py settings_changed), after the callback it had."""
    from .viewport import settings_changed
    for name, prop in list(cls.__annotations__.items()):
        fn, kw = getattr(prop, "function", None), getattr(prop, "keywords", None)
        if fn is None or kw is None or fn is PointerProperty:
            continue
        kw = dict(kw)
        own = kw.get("update")
        if own is None:
            kw["update"] = settings_changed
        else:
            kw["update"] = _chained(own, settings_changed)
        cls.__annotations__[name] = fn(**kw)


_redraw_viewports_on_change(IllumSceneSettings)
_redraw_viewports_on_change(IllumMaterialSettings)

_classes = (IllumSceneSettings, IllumMaterialSettings)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.illum = PointerProperty(type=IllumSceneSettings)
    bpy.types.Material.illum = PointerProperty(type=IllumMaterialSettings)


def unregister():
    del bpy.types.Material.illum
    del bpy.types.Scene.illum
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
