"""Settings stored in .blend files: ``scene.illum`` and ``material.illum``.

``IllumSceneSettings.to_render_settings()`` turns the scene settings into the
keyword arguments of ``engine.RenderSettings`` (``loader.py`` and the CLI use
the same dict).
"""
import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty)

# Mode names are a public contract (shared/DESIGN.md).  Modes the renderer has
# not built yet stay in the list (files keep their setting) and the panel marks
# them "(not built)"; rendering one is refused with an ERROR report.
MODES = (
    ("PREVIEW", "Preview", "Clay N·V shading, no lights: fast look at geometry and camera"),
    ("LOCAL", "Local", "Phong / Blinn-Phong at the first hit, ambient term, optional shadow rays"),
    ("WHITTED", "Whitted", "Shadow rays, ideal reflection and refraction trees (Whitted 1980)"),
    ("DISTRIBUTED", "Distributed", "Glossy lobes, soft lights, depth of field, motion blur (Cook 1984)"),
    ("RADIOSITY", "Radiosity", "Diffuse interreflection on patches, Gouraud display (Cohen 1988)"),
    ("HYBRID", "Hybrid", "Radiosity for diffuse indirect plus ray-traced direct and specular paths"),
    ("PATH", "Path", "The rendering equation by Monte Carlo path tracing (Kajiya 1986)"),
    ("AUTO", "Auto", "The cheapest mode that reproduces what the scene contains"),
)
MODE_NAMES = tuple(m[0] for m in MODES)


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
    noise_threshold: _f("Noise Threshold", "Stop a pixel when its relative error falls below "
                        "this (0 = off)", 0.0, 0.0, 1.0, precision=4)
    filter_type: EnumProperty(
        name="Filter", default="BLACKMAN_HARRIS",
        items=(("BLACKMAN_HARRIS", "Blackman-Harris", "Cycles' default"),
               ("GAUSSIAN", "Gaussian", "Gaussian"),
               ("BOX", "Box", "Box (forced to 1 px, like Cycles)")),
        description="Pixel reconstruction filter")
    filter_width: _f("Filter Width", "Pixel filter width in pixels", 1.5, 0.01, 10.0,
                     subtype='PIXEL')
    patch_size: _f("Patch Size", "Radiosity: target patch edge length (m)", 0.25, 0.001, 100.0,
                   unit='LENGTH')

    def to_render_settings(self, preview=False):
        """Keyword arguments for ``engine.RenderSettings`` (plain Python values)."""
        return settings_dict(self, preview=preview)


def settings_dict(s, preview=False):
    """``scene.illum`` → keyword arguments of ``engine.RenderSettings``.

    Keys the engine's dataclass does not (yet) have go into ``options``
    (``make_render_settings`` in engine.py sorts them at render time).
    """
    return {
        "mode": s.mode,
        "samples": int(s.preview_samples if preview else s.samples),
        "max_depth": int(s.max_depth),
        "seed": int(s.seed),
        "time_limit": float(s.time_limit),
        "noise_threshold": float(s.noise_threshold),
        "filter": s.filter_type,
        "filter_width": float(s.filter_width),
        "shading": s.shading,
        "model": s.reflection_model,
        "shadows": bool(s.use_shadows),
        "aa_pattern": s.aa_pattern,
        "cutoff": float(s.cutoff),
        "options": {"patch_size": float(s.patch_size)},
    }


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
