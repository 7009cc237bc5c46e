"""Settings stored in .blend files: ``scene.illum`` and ``material.illum``.

``IllumSceneSettings.to_render_settings()`` turns the scene settings into the
keyword arguments of ``engine.RenderSettings`` (``loader.py`` and the CLI use
the same dict).
"""
import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty)

from .export.cycles_settings import apply_cycles_light_paths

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

    # -- WHITTED / DISTRIBUTED (engine/integrators/raytree.py) ---------------------
    rt_fresnel: BoolProperty(name="Fresnel", default=False,
                             description="Weight reflection/refraction by the Fresnel equations "
                                         "(off: the material's mirror/transmittance as given)")
    rt_adaptive: BoolProperty(name="Adaptive Anti-Aliasing", default=False,
                              description="Subdivide a pixel where its corner samples differ "
                                          "(Whitted 1980) instead of a fixed sample count")
    rt_adaptive_threshold: _f("Adaptive Threshold", "Subdivide while corner samples differ by "
                              "more than this", 0.05, 0.0, 10.0, precision=3)
    rt_adaptive_depth: IntProperty(name="Adaptive Depth", default=3, min=0, max=8,
                                   description="Maximum subdivision depth of adaptive anti-aliasing")
    rt_world_shadows: BoolProperty(name="World Shadows", default=True,
                                   description="WHITTED / DISTRIBUTED: the world lights surfaces "
                                               "through shadow rays (off: the classic unoccluded "
                                               "ambient ka·Ia)")
    rt_world_samples: IntProperty(name="World Samples", default=16, min=1, soft_max=256,
                                  description="WHITTED / DISTRIBUTED: world shadow rays per shading "
                                              "point (rounded up to a square)")
    dist_shadow_samples: IntProperty(name="Shadow Samples", default=16, min=1, soft_max=256,
                                     description="DISTRIBUTED: shadow rays per light (rounded up "
                                                 "to a square)")
    dist_glossy: BoolProperty(name="Glossy Reflection", default=True,
                              description="DISTRIBUTED: sample glossy lobes (off: ideal mirror only)")
    dist_glossy_ks: BoolProperty(name="Glossy from ks", default=True,
                                 description="DISTRIBUTED: the specular coefficient ks adds a glossy lobe")
    dist_motion_blur: BoolProperty(name="Motion Blur", default=True,
                                   description="DISTRIBUTED: sample time over the shutter "
                                               "(when the scene's motion blur is on)")

    # -- spectral (PATH, WHITTED, DISTRIBUTED; engine/spectral.py) -------------------
    spectral: BoolProperty(name="Spectral", default=False,
                           description="Hero-wavelength spectral rendering: colours upsampled to "
                                       "spectra, wavelength-dependent glass")
    dispersion: _f("Dispersion (Abbe)", "Abbe number V_d of every transmissive material "
                   "(Cauchy n(λ) through the material's IOR; smaller = stronger; 0 = none). "
                   "Spectral only", 0.0, 0.0, 1000.0, soft_max=100.0)

    # -- RADIOSITY / HYBRID (engine/radiosity/__init__.py DEFAULTS) ------------------
    patch_size: _f("Patch Size", "Radiosity: target patch edge length (0 = a tenth of the "
                   "scene's largest extent)", 0.0, 0.0, 100.0, unit='LENGTH')
    ff_method: EnumProperty(
        name="Form Factors", default="RAYCAST",
        items=(("RAYCAST", "Ray Cast", "Point pairs with visibility rays (Wallace 1989)"),
               ("HEMICUBE", "Hemicube", "Z-buffer projection on a hemicube (Cohen 1985)")),
        description="How form factors are computed")
    ff_samples: IntProperty(name="Form Factor Samples", default=4, min=1, soft_max=64,
                            description="Ray cast: point pairs for near patch pairs (square numbers)")
    hemicube_res: IntProperty(name="Hemicube Resolution", default=128, min=8, soft_max=1024,
                              description="Hemicube: pixels across the top face")
    ff_normalize: EnumProperty(
        name="Normalize Rows", default="AUTO",
        items=(("AUTO", "Auto", "All where the scene is proved closed, else Over 1"),
               ("OVER", "Over 1", "Rescale rows whose form factors sum above 1"),
               ("ALL", "All", "Rescale every row to sum 1 (closed scenes)"),
               ("NONE", "None", "Keep the form factors as computed")),
        description="Form-factor row normalisation")
    ff_symmetrize: BoolProperty(name="Symmetrize", default=False,
                                description="Average A_i F_ij and A_j F_ji (reciprocity; hemicube)")
    rad_solver: EnumProperty(
        name="Solver", default="AUTO",
        items=(("AUTO", "Auto", "Direct or conjugate gradient with a stored matrix, else progressive"),
               ("DIRECT", "Direct", "LU factorisation in float64 (exact; P² · 8 bytes)"),
               ("CG", "Conjugate Gradient", "Preconditioned conjugate gradient (stiff scenes, ρ near 1)"),
               ("JACOBI", "Jacobi", "Jacobi iteration"),
               ("GAUSS_SEIDEL", "Gauss-Seidel", "Gauss-Seidel iteration"),
               ("SOR", "SOR", "Successive over-relaxation"),
               ("PROGRESSIVE", "Progressive", "Progressive refinement, shooting (Cohen 1988)")),
        description="Linear solver of the radiosity system")
    rad_omega: _f("Relaxation", "Over-relaxation factor (0 = auto: 1.5 for SOR, else 1)",
                  0.0, 0.0, 2.0)
    rad_tol: _f("Tolerance", "Residual (Jacobi/Gauss-Seidel) or unshot energy (progressive) "
                "to stop at (0 = auto: 1e-4 / 1e-2)", 0.0, 0.0, 1.0, precision=5)
    rad_max_iter: IntProperty(name="Max Iterations", default=0, min=0,
                              description="Sweeps / shots at most (0 = auto: 10000 sweeps, 50·P shots)")
    solve_time_limit: _f("Solve Time Limit", "Stop the solver after this many seconds (0 = none)",
                         0.0, 0.0, 86400.0, unit='TIME_ABSOLUTE')
    ff_memory_mb: IntProperty(name="Matrix Memory", default=2048, min=1, subtype='UNSIGNED',
                              description="Largest form-factor matrix stored (MB); larger scenes "
                                          "compute rows on the fly")
    rad_light_samples: IntProperty(name="Light Samples", default=16, min=1, soft_max=256,
                                   description="Area-light samples per patch point when shooting lamps")
    rad_area_lights: EnumProperty(
        name="Area Lights", default="PATCHES",
        items=(("PATCHES", "Patches", "Area lights become emitting patches in the solve "
                "(a spread below 180° is still shot once)"),
               ("DIRECT", "Direct", "Area lights are shot once as direct light")),
        description="How area lights enter the radiosity solution")
    rad_shoot_from: EnumProperty(
        name="Shoot From", default="AUTO",
        items=(("AUTO", "Auto", "Coarse patches when the matrix does not fit Matrix Memory"),
               ("PATCHES", "Patches", "Substructuring: coarse patches shoot to all elements (Cohen 1986)"),
               ("ELEMENTS", "Elements", "Every patch shoots")),
        description="Progressive refinement: which patches shoot")
    rad_substructure: IntProperty(name="Elements per Patch Edge", default=0, min=0, soft_max=16,
                                  description="Substructuring: a coarse patch holds k x k elements "
                                              "(0 = auto: about Shooters coarse patches)")
    rad_shooters: IntProperty(name="Shooters", default=1500, min=1, soft_max=100000,
                              description="Substructuring, auto: the coarse shooter count aimed at")
    env_rays: IntProperty(name="World Rays", default=64, min=0, soft_max=1024,
                          description="Rays per patch for the world's irradiance")
    rad_refine: IntProperty(name="Refine Passes", default=0, min=0, max=8,
                            description="Adaptive refinement passes (split where node values jump)")
    refine_threshold: _f("Refine Threshold", "Relative jump between nodes that splits a patch",
                         0.15, 0.0, 10.0)
    rad_cache: BoolProperty(name="Reuse Solution", default=True,
                            description="Reuse a solution while geometry, materials, lights, world "
                                        "and these settings are unchanged")
    hybrid_light_samples: IntProperty(name="Direct Light Samples", default=4, min=1, soft_max=256,
                                      description="HYBRID: ray-traced light samples per pixel sample")

    # -- PATH (engine/integrators/path.py) -------------------------------------------
    path_mis: EnumProperty(
        name="Light Sampling", default="MIS",
        items=(("MIS", "MIS", "Next-event estimation and BSDF sampling, power heuristic"),
               ("BSDF", "BSDF Only", "No light sampling (delta lights add nothing)"),
               ("LIGHT", "Lights Only", "Next-event estimation only")),
        description="How direct light is estimated")
    path_sampler: EnumProperty(
        name="Pattern", default="RANDOM",
        items=(("RANDOM", "Random", "Independent random streams"),
               ("SOBOL", "Sobol", "Owen-scrambled Sobol' points")),
        description="Sample pattern")
    rr_depth: IntProperty(name="Russian Roulette Depth", default=3, min=0, soft_max=64,
                          description="Bounces before Russian roulette")
    path_clamp: _f("Clamp", "Scale a sample whose largest component exceeds this "
                   "(0 = off)", 0.0, 0.0, 1e6, soft_max=100.0)
    path_bsdf: EnumProperty(
        name="BSDF", default="PRINCIPLED",
        items=(("PRINCIPLED", "Principled", "Physically based GGX / Lambert (as Cycles)"),
               ("PHONG", "Phong", "Energy-normalised Phong lobes"),
               ("BLINN_PHONG", "Blinn-Phong", "Energy-normalised Blinn-Phong lobes")),
        description="Reflection model of the path tracer")
    diffuse_bounces: IntProperty(name="Diffuse", default=8, min=0, soft_max=1024,
                                 description="Maximum diffuse reflections (also limited by Max Depth)")
    glossy_bounces: IntProperty(name="Glossy", default=8, min=0, soft_max=1024,
                                description="Maximum glossy and mirror reflections")
    transmission_bounces: IntProperty(name="Transmission", default=8, min=0, soft_max=1024,
                                      description="Maximum refractions")
    lights_visible_camera: BoolProperty(name="Lights Visible to Camera", default=False,
                                        description="Camera rays see lamps (Cycles 5.0: off)")
    use_cycles_light_paths: BoolProperty(
        name="Use Cycles Light Paths", default=True,
        description="PATH and AUTO take Cycles' Light Paths settings of this scene (where Cycles is "
                    "available), so switching engines keeps the look: Cycles' Max / Diffuse / Glossy / "
                    "Transmission / Transparent bounces, Clamp Direct / Indirect (per contribution, as "
                    "Cycles), Filter Glossy, Reflective / Refractive Caustics, Light Tree and pixel "
                    "filter win, and illum's Max Depth, bounces, Clamp, Filter and Filter Width are ignored. Not "
                    "modelled: Light Threshold (Cycles uses it only with the light tree off), "
                    "volume bounces, Fast GI. Off: illum's own settings")

    # -- LOCAL (engine/integrators/local.py) -----------------------------------------
    flat_at: EnumProperty(
        name="Flat: Evaluate At", default="CENTROID",
        items=(("CENTROID", "Centroid", "The face centroid"),
               ("V0", "Vertex 0", "The first vertex"), ("V1", "Vertex 1", "The second vertex"),
               ("V2", "Vertex 2", "The third vertex")),
        description="FLAT shading: where the model is evaluated once per face")
    normalize_coefficients: BoolProperty(name="Normalize Coefficients", default=False,
                                         description="Enforce ka + kd + ks = 1 per channel")
    smooth_flat: BoolProperty(name="Smooth Flat Faces", default=False,
                              description="Forced Gouraud/Phong: smooth flat faces too")
    normal_weighting: EnumProperty(
        name="Normal Weighting", default="ANGLE",
        items=(("ANGLE", "Angle", "Angle-weighted vertex normals"),
               ("AREA", "Area", "Area-weighted vertex normals")),
        description="Vertex normals computed for Smooth Flat Faces")

    def to_render_settings(self, preview=False):
        """Keyword arguments for ``engine.RenderSettings`` (plain Python values)."""
        return settings_dict(self, preview=preview)


def settings_dict(s, preview=False):
    """``scene.illum`` → keyword arguments of ``engine.RenderSettings``.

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
        "options": mode_options(s),
    }
    scene = getattr(s, "id_data", None)
    return apply_cycles_light_paths(d, scene, s) if scene is not None else d


def _or_none(v):
    return v if v else None


def _fl(v):
    """A float property's value without float32 noise (0.15, not 0.15000000596...)."""
    return float(f"{float(v):.7g}")


def mode_options(s):
    """The mode-specific ``RenderSettings.options`` of ``scene.illum`` (every mode's;
    each integrator reads only its own keys)."""
    render = getattr(getattr(s, "id_data", None), "render", None)
    return {
        # WHITTED / DISTRIBUTED
        "fresnel": bool(s.rt_fresnel),
        "adaptive": bool(s.rt_adaptive),
        "adaptive_threshold": _fl(s.rt_adaptive_threshold),
        "adaptive_depth": int(s.rt_adaptive_depth),
        "shadow_samples": int(s.dist_shadow_samples),
        "world_shadows": bool(s.rt_world_shadows),
        "world_samples": int(s.rt_world_samples),
        "glossy": bool(s.dist_glossy),
        "glossy_ks": bool(s.dist_glossy_ks),
        "motion_blur": bool(s.dist_motion_blur),
        # PATH / WHITTED / DISTRIBUTED: dispersion only with spectral on (0 = none)
        "spectral": bool(s.spectral),
        "dispersion": _fl(s.dispersion) if (s.spectral and s.dispersion > 0) else None,
        # RADIOSITY / HYBRID
        "patch_size": _or_none(_fl(s.patch_size)),
        "ff_method": s.ff_method.lower(),
        "ff_samples": int(s.ff_samples),
        "hemicube_res": int(s.hemicube_res),
        "normalize": s.ff_normalize.lower(),
        "symmetrize": bool(s.ff_symmetrize),
        "solver": s.rad_solver.lower(),
        "omega": _or_none(_fl(s.rad_omega)),
        "tol": _or_none(_fl(s.rad_tol)),
        "max_iter": _or_none(int(s.rad_max_iter)),
        "solve_time_limit": _fl(s.solve_time_limit),
        "ff_memory_mb": int(s.ff_memory_mb),
        "light_samples": int(s.rad_light_samples),
        "area_lights": s.rad_area_lights.lower(),
        "shoot_from": s.rad_shoot_from.lower(),
        "substructure": int(s.rad_substructure),
        "shooters": int(s.rad_shooters),
        "env_rays": int(s.env_rays),
        "refine": int(s.rad_refine),
        "refine_threshold": _fl(s.refine_threshold),
        "cache": bool(s.rad_cache),
        "hybrid_light_samples": int(s.hybrid_light_samples),
        # PATH
        "mis": s.path_mis.lower(),
        "sampler": s.path_sampler.lower(),
        "rr_depth": int(s.rr_depth),
        "clamp": _fl(s.path_clamp),
        "bsdf": s.path_bsdf,
        "diffuse_bounces": int(s.diffuse_bounces),
        "glossy_bounces": int(s.glossy_bounces),
        "transmission_bounces": int(s.transmission_bounces),
        "lights_visible_camera": bool(s.lights_visible_camera),
        "denoising_passes": bool(s.denoise),
        "film_transparent": bool(getattr(render, "film_transparent", False)),
        # LOCAL
        "flat_at": "centroid" if s.flat_at == "CENTROID" else int(s.flat_at[1]),
        "normalize_coefficients": bool(s.normalize_coefficients),
        "smooth_flat": bool(s.smooth_flat),
        "normal_weighting": s.normal_weighting.lower(),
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
