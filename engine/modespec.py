"""One declaration per mode: its name, label, passes, options and Cycles contract.

Everything that used to restate a mode's options reads them from here:

* the engine's validation (``check_options``, called by ``RenderSettings.validate``):
  an option key no mode reads is a ``ValueError`` with a did-you-mean, a value of the
  wrong type or out of its limits a ``ValueError`` naming the option, and keys the
  chosen mode does not read are reported (``unread_options``: ``stats["warnings"]``);
* the integrators' defaults (``default(key)``) and radiosity's ``DEFAULTS``;
* the add-on: ``scene.illum``'s mode properties (``addon/properties.py`` builds one
  Blender property per option that names ``prop``, keeping the names saved .blend
  files carry), the options a render sends (only the chosen mode's), the panel rows
  (``addon/ui.py`` draws the options of each panel in declaration order) and the
  passes registered with Blender (``passes``);
* ``illum modes`` (``--options`` lists every option with its default and limits).

This module uses the standard library only: the add-on loads it by path at
registration, before (and without) numba.  pbrt-v4's ``ParameterDictionary``
(unused parameters reported), Mitsuba 3's plugin parameter tables and blenderseed's
generated properties are the models.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field

MODES = ("PREVIEW", "LOCAL", "WHITTED", "DISTRIBUTED", "RADIOSITY", "HYBRID", "PATH", "AUTO")
ALL = MODES
RAYTREE = ("WHITTED", "DISTRIBUTED", "AUTO")
RAD = ("RADIOSITY", "HYBRID", "AUTO")
PATHS = ("PATH", "AUTO")
SPECTRAL = ("WHITTED", "DISTRIBUTED", "PATH", "AUTO")


@dataclass(frozen=True)
class Option:
    """One ``settings.options`` key.

    kind: "bool", "int", "float", "enum" or "any" (checked by the integrator's own parser).
    default: the value the engine uses when the key is absent (None: see doc).
    lo / hi: inclusive limits (lo_open / hi_open: the limit itself is refused).  nullable: None is a
    value (automatic).  items (enum): (Blender identifier, engine value, label, tooltip).
    prop: the ``scene.illum`` property (None: not one of illum's; ``source`` names
    Blender's own, e.g. "render.film_transparent").  zero_is_none: the property's 0
    means None (automatic).  requires: the option is sent as None unless that boolean
    option is on.  panel: the add-on panels that draw it; active: (option key, values)
    the row is active for, or "not_cycles" (inactive while Cycles' light paths apply).
    blender: extra keyword arguments of the Blender property (soft_max, precision, unit).
    prop_default: the property's default where it differs from the engine's.
    define: False where addon/properties.py defines the property itself (an update
    callback).  order: rows of a panel are drawn by (order, declaration order).
    """
    key: str
    kind: str
    default: object
    modes: tuple
    label: str = ""
    doc: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    nullable: bool = False
    items: tuple = ()
    prop: str | None = None
    source: str | None = None
    zero_is_none: bool = False
    requires: str | None = None
    panel: tuple = ()
    active: object = None
    blender: dict = field(default_factory=dict)
    prop_default: object = None
    define: bool = True
    order: int = 0

    @property
    def blender_default(self):
        if self.prop_default is not None:
            return self.prop_default
        if self.items:
            return next(i[0] for i in self.items if i[1] == self.default)
        if self.default is None:
            return 0 if self.kind == "int" else 0.0
        return self.default

    def check(self, value):
        """The value as the engine uses it; a ValueError naming the option otherwise."""
        where = f"settings.options[{self.key!r}] = {value!r}"
        if value is None:
            if self.nullable or self.kind == "any":
                return None
            raise ValueError(f"{where}: expected {self.expected()}")
        if self.kind == "any":
            return value
        if self.kind == "bool":
            if isinstance(value, bool) or (isinstance(value, (int, float)) and not isinstance(value, bool)
                                           and value in (0, 1)):
                return bool(value)
            if type(value).__name__ == "bool_":           # numpy bool
                return bool(value)
            raise ValueError(f"{where}: expected true or false")
        if self.kind == "enum":
            for _bid, val, _label, _doc in self.items:
                if value == val or (isinstance(value, str) and isinstance(val, str)
                                    and value.lower() == val.lower()):
                    return val
            raise ValueError(f"{where}: expected one of {', '.join(repr(i[1]) for i in self.items)}")
        # numbers
        if isinstance(value, bool) or isinstance(value, str):
            raise ValueError(f"{where}: expected {self.expected()}")
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: expected {self.expected()}") from None
        if not math.isfinite(v):
            raise ValueError(f"{where}: expected {self.expected()}")
        if self.kind == "int":
            if v != int(v):
                raise ValueError(f"{where}: expected {self.expected()}")
            v = int(v)
        if (self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo))) or \
                (self.hi is not None and (v > self.hi or (self.hi_open and v == self.hi))):
            raise ValueError(f"{where}: expected {self.expected()}")
        return v

    def expected(self):
        if self.kind == "bool":
            return "true or false"
        what = {"int": "an integer", "float": "a finite number"}.get(self.kind, "a value")
        if self.lo is not None and self.hi is not None:
            what += f" in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        elif self.lo is not None:
            what += f" {'>' if self.lo_open else '>='} {self.lo:g}"
        elif self.hi is not None:
            what += f" <= {self.hi:g}"
        return what + (" or null (automatic)" if self.nullable else "")


@dataclass(frozen=True)
class Pass:
    """A pass a mode writes beside Combined / Depth / Normal: Blender's name, channels,
    channel ids and kind; ``when`` names the boolean option it needs (None: always)."""
    name: str
    channels: int
    chan_id: str
    kind: str
    when: str | None = None


@dataclass(frozen=True)
class ModeSpec:
    """A mode.  contract: what it converges to, in words (the README's column); cycles:
    the Cycles settings of that contract for a max depth d (``illum compare`` renders its
    contract reference with them; None: no Cycles counterpart); deterministic: the same
    image at every sample count past the first few (``illum compare`` stops early)."""
    name: str
    label: str
    doc: str
    passes: tuple = ()
    contract: str = ""
    cycles: object = None
    deterministic: bool = False

    @property
    def options(self):
        return tuple(o for o in OPTIONS if self.name in o.modes)


def _e(*rows):
    """Enum items from (identifier, engine value, label, tooltip) rows."""
    return tuple(rows)


_ADAPTIVE_THRESHOLD, _ADAPTIVE_DEPTH, _ADAPTIVE_CAP = 0.05, 3, 8   # engine/aa.py, raytree.py

OPTIONS = (
    # ---- every mode ---------------------------------------------------------------------
    Option("prune", "bool", True, ALL, "Prune by Render Plan",
           "Leave out what the render plan proves the scene does not need (false: every "
           "feature on, for comparisons; the image is the same)"),
    Option("film_transparent", "bool", False, ALL, "Transparent Film",
           "Alpha 0 where camera rays see the world (Film > Transparent)",
           source="render.film_transparent", panel=("film",)),
    Option("denoising_passes", "bool", False, ALL, "Denoise",
           "Write Cycles' Denoising Albedo / Normal passes (PATH) for a denoiser",
           prop="denoise", define=False),
    # ---- LOCAL --------------------------------------------------------------------------
    Option("flat_at", "any", "centroid", ("LOCAL", "AUTO"), "Flat: Evaluate At",
           "FLAT shading: where the model is evaluated once per face",
           items=_e(("CENTROID", "centroid", "Centroid", "The face centroid"),
                    ("V0", 0, "Vertex 0", "The first vertex"), ("V1", 1, "Vertex 1", "The second vertex"),
                    ("V2", 2, "Vertex 2", "The third vertex")),
           prop="flat_at", panel=("local",), active=("shading", ("FLAT",))),
    Option("normalize_coefficients", "bool", False, ("LOCAL", "AUTO"), "Normalize Coefficients",
           "Enforce ka + kd + ks = 1 per channel", prop="normalize_coefficients", panel=("local",)),
    Option("smooth_flat", "bool", False, ("LOCAL", "AUTO"), "Smooth Flat Faces",
           "Forced Gouraud/Phong: smooth flat faces too", prop="smooth_flat", panel=("local",),
           active=("shading", ("GOURAUD", "PHONG"))),
    Option("normal_weighting", "enum", "angle", ("LOCAL", "AUTO"), "Normal Weighting",
           "Vertex normals computed for Smooth Flat Faces",
           items=_e(("ANGLE", "angle", "Angle", "Angle-weighted vertex normals"),
                    ("AREA", "area", "Area", "Area-weighted vertex normals")),
           prop="normal_weighting", panel=("local",), active=("smooth_flat", (True,))),
    # ---- WHITTED / DISTRIBUTED (engine/integrators/raytree.py) -----------------------------
    Option("fresnel", "bool", False, RAYTREE, "Fresnel",
           "Weight reflection/refraction by the Fresnel equations (off: the material's "
           "mirror/transmittance as given)", prop="rt_fresnel", panel=("raytree",)),
    Option("adaptive", "bool", False, RAYTREE, "Adaptive Anti-Aliasing",
           "Subdivide a pixel where its corner samples differ (Whitted 1980) instead of a "
           "fixed sample count", prop="rt_adaptive", panel=("raytree",)),
    Option("adaptive_threshold", "float", _ADAPTIVE_THRESHOLD, RAYTREE, "Adaptive Threshold",
           "Subdivide while corner samples differ by more than this", lo=0.0, hi=10.0,
           prop="rt_adaptive_threshold", panel=("raytree",), active=("adaptive", (True,)),
           blender={"precision": 3}),
    Option("adaptive_depth", "int", _ADAPTIVE_DEPTH, RAYTREE, "Adaptive Depth",
           "Maximum subdivision depth of adaptive anti-aliasing", lo=0, hi=_ADAPTIVE_CAP,
           prop="rt_adaptive_depth", panel=("raytree",), active=("adaptive", (True,))),
    Option("world_shadows", "bool", True, RAYTREE, "World Shadows",
           "WHITTED / DISTRIBUTED: the world lights surfaces through shadow rays (off: the "
           "classic unoccluded ambient ka·Ia)", prop="rt_world_shadows", panel=("raytree",)),
    Option("world_samples", "int", 16, RAYTREE, "World Samples",
           "WHITTED / DISTRIBUTED: world shadow rays per shading point (rounded up to a square; "
           "0 = the world does not light)", lo=0, hi=4096, prop="rt_world_samples", panel=("raytree",),
           active=("world_shadows", (True,)), blender={"min": 1, "soft_max": 256}),
    Option("shadow_samples", "int", 16, ("DISTRIBUTED", "AUTO"), "Shadow Samples",
           "DISTRIBUTED: shadow rays per light (rounded up to a square)", lo=1, hi=4096,
           prop="dist_shadow_samples", panel=("raytree",), blender={"soft_max": 256}),
    Option("glossy", "bool", True, ("DISTRIBUTED", "AUTO"), "Glossy Reflection",
           "DISTRIBUTED: sample glossy lobes (off: ideal mirror only)", prop="dist_glossy",
           panel=("raytree",)),
    Option("glossy_ks", "bool", True, ("DISTRIBUTED", "AUTO"), "Glossy from ks",
           "DISTRIBUTED: the specular coefficient ks adds a glossy lobe", prop="dist_glossy_ks",
           panel=("raytree",), active=("glossy", (True,))),
    Option("motion_blur", "bool", True, ("DISTRIBUTED", "AUTO"), "Motion Blur",
           "DISTRIBUTED: sample time over the shutter (when the scene's motion blur is on)",
           prop="dist_motion_blur", panel=("raytree",)),
    # ---- spectral (PATH, WHITTED, DISTRIBUTED; engine/spectral.py checks the values) --------
    Option("spectral", "any", False, SPECTRAL, "Spectral",
           "Hero-wavelength spectral rendering: colours upsampled to spectra, "
           "wavelength-dependent glass", prop="spectral", panel=("raytree", "path"), order=90),
    Option("dispersion", "any", None, SPECTRAL, "Dispersion (Abbe)",
           "Abbe number V_d of every transmissive material (Cauchy n(λ) through the material's "
           "IOR; smaller = stronger; 0 = none), or {material index: V_d}. Spectral only",
           prop="dispersion", zero_is_none=True, requires="spectral", panel=("raytree", "path"),
           active=("spectral", (True,)), blender={"min": 0.0, "max": 1000.0, "soft_max": 100.0},
           prop_default=0.0, order=91),
    # ---- RADIOSITY / HYBRID (engine/radiosity/__init__.py) ---------------------------------
    Option("patch_size", "float", None, RAD, "Patch Size",
           "Radiosity: target patch edge length (0 = a tenth of the scene's largest extent)",
           lo=0.0, lo_open=True, nullable=True, prop="patch_size", zero_is_none=True, panel=("radiosity",),
           blender={"min": 0.0, "max": 100.0, "unit": "LENGTH"}),
    Option("refine", "int", 0, RAD, "Refine Passes",
           "Adaptive refinement passes (split where node values jump)", lo=0, hi=8,
           prop="rad_refine", panel=("radiosity",)),
    Option("refine_threshold", "float", 0.15, RAD, "Refine Threshold",
           "Relative jump between nodes that splits a patch", lo=0.0, hi=10.0,
           prop="refine_threshold", panel=("radiosity",), active=("refine", "positive")),
    Option("area_lights", "enum", "patches", RAD, "Area Lights",
           "How area lights enter the radiosity solution",
           items=_e(("PATCHES", "patches", "Patches", "Area lights become emitting patches in the "
                     "solve (a spread below 180° is still shot once)"),
                    ("DIRECT", "direct", "Direct", "Area lights are shot once as direct light")),
           prop="rad_area_lights", panel=("radiosity",)),
    Option("light_samples", "int", 16, RAD, "Light Samples",
           "Area-light samples per patch point when shooting lamps", lo=1, hi=65536,
           prop="rad_light_samples", panel=("radiosity",), blender={"soft_max": 256}),
    Option("env_rays", "int", 64, RAD, "World Rays", "Rays per patch for the world's irradiance",
           lo=0, hi=65536, prop="env_rays", panel=("radiosity",), blender={"soft_max": 1024}),
    Option("hybrid_light_samples", "int", 4, ("HYBRID", "AUTO"), "Direct Light Samples",
           "HYBRID: ray-traced light samples per pixel sample", lo=1, hi=65536,
           prop="hybrid_light_samples", panel=("radiosity",), blender={"soft_max": 256}),
    Option("cache", "bool", True, RAD, "Reuse Solution",
           "Reuse a solution while geometry, materials, lights, world and these settings are "
           "unchanged", prop="rad_cache", panel=("radiosity",)),
    Option("ff_method", "enum", "raycast", RAD, "Form Factors", "How form factors are computed",
           items=_e(("RAYCAST", "raycast", "Ray Cast", "Point pairs with visibility rays (Wallace 1989)"),
                    ("HEMICUBE", "hemicube", "Hemicube", "Z-buffer projection on a hemicube (Cohen 1985)")),
           prop="ff_method", panel=("formfactors",)),
    Option("ff_samples", "int", 4, RAD, "Form Factor Samples",
           "Ray cast: point pairs for near patch pairs (square numbers)", lo=1, hi=4096,
           prop="ff_samples", panel=("formfactors",), active=("ff_method", ("raycast",)),
           blender={"soft_max": 64}),
    Option("hemicube_res", "int", 128, RAD, "Hemicube Resolution", "Hemicube: pixels across the top face",
           lo=8, hi=8192, prop="hemicube_res", panel=("formfactors",), active=("ff_method", ("hemicube",)),
           blender={"soft_max": 1024}),
    Option("hemicube_subdivide", "int", 1, RAD, "Sender Subdivision",
           "Hemicube: cut the sending patch into m x m sub-triangles, put a hemicube at each one's "
           "centre and average their form factors (Cohen 1985 steps 1 and 5); 1 = the centroid alone",
           lo=1, hi=16, prop="hemicube_subdivide", panel=("formfactors",),
           active=("ff_method", ("hemicube",)), blender={"soft_max": 4}),
    Option("normalize", "enum", "auto", RAD, "Normalize Rows", "Form-factor row normalisation",
           items=_e(("AUTO", "auto", "Auto", "All where the scene is proved closed, else Over 1"),
                    ("OVER", "over", "Over 1", "Rescale rows whose form factors sum above 1"),
                    ("ALL", "all", "All", "Rescale every row to sum 1 (closed scenes)"),
                    ("NONE", "none", "None", "Keep the form factors as computed")),
           prop="ff_normalize", panel=("formfactors",)),
    Option("symmetrize", "bool", False, RAD, "Symmetrize",
           "Average A_i F_ij and A_j F_ji (reciprocity; hemicube)", prop="ff_symmetrize",
           panel=("formfactors",)),
    Option("ff_memory_mb", "int", 2048, RAD, "Matrix Memory",
           "Largest form-factor matrix stored (MB); larger scenes compute rows on the fly",
           lo=1, prop="ff_memory_mb", panel=("formfactors",), blender={"subtype": "UNSIGNED"}),
    Option("solver", "enum", "auto", RAD, "Solver", "Linear solver of the radiosity system",
           items=_e(("AUTO", "auto", "Auto", "Direct or conjugate gradient with a stored matrix, else progressive"),
                    ("DIRECT", "direct", "Direct", "LU factorisation in float64 (exact; P² · 8 bytes)"),
                    ("CG", "cg", "Conjugate Gradient", "Preconditioned conjugate gradient (stiff scenes, ρ near 1)"),
                    ("JACOBI", "jacobi", "Jacobi", "Jacobi iteration"),
                    ("GAUSS_SEIDEL", "gauss_seidel", "Gauss-Seidel", "Gauss-Seidel iteration"),
                    ("SOR", "sor", "SOR", "Successive over-relaxation"),
                    ("PROGRESSIVE", "progressive", "Progressive", "Progressive refinement, shooting (Cohen 1988)")),
           prop="rad_solver", panel=("solver",)),
    Option("omega", "float", None, RAD, "Relaxation",
           "Over-relaxation factor, 0 < ω < 2 (0 = auto: 1.5 for SOR, else 1); ω ≥ 2 diverges",
           lo=0.0, hi=2.0, lo_open=True, hi_open=True, nullable=True, prop="rad_omega", zero_is_none=True,
           panel=("solver",), active=("solver", ("gauss_seidel", "sor")),
           blender={"min": 0.0, "max": 2.0}),
    Option("tol", "float", None, RAD, "Tolerance",
           "Residual (Jacobi/Gauss-Seidel) or unshot energy (progressive) to stop at "
           "(0 = auto: 1e-4 / 1e-2)", lo=0.0, hi=1.0, lo_open=True, nullable=True, prop="rad_tol",
           zero_is_none=True, panel=("solver",), blender={"min": 0.0, "max": 1.0, "precision": 5}),
    Option("max_iter", "int", None, RAD, "Max Iterations",
           "Sweeps / shots at most (0 = auto: 10000 sweeps, 50·P shots)", lo=1, nullable=True,
           prop="rad_max_iter", zero_is_none=True, panel=("solver",), blender={"min": 0}),
    Option("solve_time_limit", "float", 0.0, RAD, "Solve Time Limit",
           "Stop the solver after this many seconds (0 = none)", lo=0.0, hi=86400.0,
           prop="solve_time_limit", panel=("solver",), blender={"unit": "TIME_ABSOLUTE"}),
    Option("shoot_from", "enum", "auto", RAD, "Shoot From", "Progressive refinement: which patches shoot",
           items=_e(("AUTO", "auto", "Auto", "Coarse patches when the matrix does not fit Matrix Memory"),
                    ("PATCHES", "patches", "Patches", "Substructuring: coarse patches shoot to all elements (Cohen 1986)"),
                    ("ELEMENTS", "elements", "Elements", "Every patch shoots")),
           prop="rad_shoot_from", panel=("solver",), active=("solver", ("auto", "progressive"))),
    Option("substructure", "int", 0, RAD, "Elements per Patch Edge",
           "Substructuring: a coarse patch holds k x k elements (0 = auto: about Shooters coarse "
           "patches)", lo=0, hi=64, prop="rad_substructure", panel=("solver",),
           active=("solver", ("auto", "progressive")), blender={"soft_max": 16}),
    Option("shooters", "int", 1500, RAD, "Shooters",
           "Substructuring, auto: the coarse shooter count aimed at", lo=1, prop="rad_shooters",
           panel=("solver",), active=("solver", ("auto", "progressive")), blender={"soft_max": 100000}),
    # ---- PATH (engine/integrators/path.py) -------------------------------------------------
    Option("mis", "enum", "mis", PATHS, "Light Sampling", "How direct light is estimated",
           items=_e(("MIS", "mis", "MIS", "Next-event estimation and BSDF sampling, power heuristic"),
                    ("BSDF", "bsdf", "BSDF Only", "No light sampling (delta lights add nothing)"),
                    ("LIGHT", "light", "Lights Only", "Next-event estimation only")),
           prop="path_mis", panel=("path",)),
    Option("sampler", "enum", "random", PATHS, "Pattern", "Sample pattern",
           items=_e(("RANDOM", "random", "Random", "Independent random streams"),
                    ("SOBOL", "sobol", "Sobol", "Owen-scrambled Sobol' points")),
           prop="path_sampler", panel=("path",), active="not_cycles"),
    Option("bsdf", "enum", "PRINCIPLED", PATHS, "BSDF", "Reflection model of the path tracer",
           items=_e(("PRINCIPLED", "PRINCIPLED", "Principled", "Physically based GGX / Lambert (as Cycles)"),
                    ("PHONG", "PHONG", "Phong", "Energy-normalised Phong lobes"),
                    ("BLINN_PHONG", "BLINN_PHONG", "Blinn-Phong", "Energy-normalised Blinn-Phong lobes")),
           prop="path_bsdf", panel=("path",)),
    Option("rr_depth", "int", 3, PATHS, "Russian Roulette Depth", "Bounces before Russian roulette",
           lo=0, prop="rr_depth", panel=("path",), blender={"soft_max": 64}),
    Option("clamp", "float", 0.0, PATHS, "Clamp",
           "Scale a sample whose largest component exceeds this (0 = off)", lo=0.0,
           prop="path_clamp", panel=("path",), active="not_cycles",
           blender={"max": 1e6, "soft_max": 100.0}),
    Option("lights_visible_camera", "bool", False, PATHS, "Lights Visible to Camera",
           "Camera rays see lamps (Cycles 5.0: off)", prop="lights_visible_camera", panel=("path",)),
    Option("diffuse_bounces", "int", None, PATHS, "Diffuse",
           "Maximum diffuse reflections (also limited by Max Depth; absent: Max Depth)", lo=0,
           prop="diffuse_bounces", panel=("bounces",), active="not_cycles",
           blender={"soft_max": 1024}, prop_default=8),
    Option("glossy_bounces", "int", None, PATHS, "Glossy",
           "Maximum glossy and mirror reflections (absent: Max Depth)", lo=0,
           prop="glossy_bounces", panel=("bounces",), active="not_cycles",
           blender={"soft_max": 1024}, prop_default=8),
    Option("transmission_bounces", "int", None, PATHS, "Transmission",
           "Maximum refractions (absent: Max Depth)", lo=0, prop="transmission_bounces",
           panel=("bounces",), active="not_cycles", blender={"soft_max": 1024}, prop_default=8),
    # Cycles' light paths (addon/export/cycles_settings.py sets them from scene.cycles)
    Option("transparent_bounces", "int", 8, PATHS, "Transparent",
           "Cycles' Transparent bounces (Light Paths)", lo=0, source="cycles.transparent_max_bounces"),
    Option("clamp_direct", "float", 0.0, PATHS, "Clamp Direct",
           "Cycles' Clamp Direct, per contribution (0 = off)", lo=0.0, source="cycles.sample_clamp_direct"),
    Option("clamp_indirect", "float", 0.0, PATHS, "Clamp Indirect",
           "Cycles' Clamp Indirect, per contribution (0 = off)", lo=0.0,
           source="cycles.sample_clamp_indirect"),
    Option("filter_glossy", "float", 0.0, PATHS, "Filter Glossy",
           "Cycles' Filter Glossy (roughness added after blurry bounces)", lo=0.0, source="cycles.blur_glossy"),
    Option("caustics_reflective", "bool", True, PATHS, "Reflective Caustics",
           "Cycles' Reflective Caustics", source="cycles.caustics_reflective"),
    Option("caustics_refractive", "bool", True, PATHS, "Refractive Caustics",
           "Cycles' Refractive Caustics", source="cycles.caustics_refractive"),
    Option("light_tree", "bool", True, PATHS, "Light Tree",
           "Local emitters chosen by the light tree (off: by the power cdf alone)",
           source="cycles.use_light_tree"),
    Option("cycles_light_paths", "any", None, PATHS, "Cycles Light Paths",
           "The record of Cycles' light-path settings applied (the add-on writes it into stats)"),
)

_BY_KEY = {o.key: o for o in OPTIONS}
assert len(_BY_KEY) == len(OPTIONS), "an option key is declared twice"

_VARIANCE = Pass("Variance", 3, "RGB", "COLOR")
_DENOISE = (Pass("Denoising Normal", 3, "XYZ", "VECTOR", when="denoising_passes"),
            Pass("Denoising Albedo", 3, "RGB", "COLOR", when="denoising_passes"))
_RAD_PASSES = (Pass("Patch Index", 1, "X", "VALUE"), Pass("Radiosity", 3, "RGB", "COLOR"))
_AA = Pass("AA Rays", 1, "X", "VALUE", when="adaptive")

def _direct(d):
    return dict(max_bounces=0)


def _no_diffuse(d):
    return dict(max_bounces=d, diffuse_bounces=0, glossy_bounces=d, transmission_bounces=d)


def _diffuse_only(d):
    return dict(max_bounces=64, diffuse_bounces=64, glossy_bounces=0, transmission_bounces=0)


def _diffuse_gi(d):
    return dict(max_bounces=64, diffuse_bounces=64)


def _full(d):
    return dict(max_bounces=d, diffuse_bounces=d, glossy_bounces=d, transmission_bounces=d)


SPECS = {s.name: s for s in (
    ModeSpec("PREVIEW", "Preview", "Clay N·V shading, no lights: fast look at geometry and camera",
             (_VARIANCE,)),
    ModeSpec("LOCAL", "Local", "Phong / Blinn-Phong at the first hit, ambient term, optional shadow rays",
             (Pass("Shading Normal", 3, "XYZ", "VECTOR"), _VARIANCE),
             "Lambert + point lights + shadows: Cycles direct light (max_bounces = 0)", _direct, True),
    ModeSpec("WHITTED", "Whitted", "Shadow rays, ideal reflection and refraction trees (Whitted 1980)",
             (_VARIANCE, _AA), "Cycles with diffuse_bounces = 0 (point lights, mirrors, smooth glass)",
             _no_diffuse, True),
    ModeSpec("DISTRIBUTED", "Distributed", "Glossy lobes, soft lights, depth of field, motion blur (Cook 1984)",
             (_VARIANCE, _AA), "Cycles with diffuse_bounces = 0", _no_diffuse),
    ModeSpec("RADIOSITY", "Radiosity", "Diffuse interreflection on patches, Gouraud display (Cohen 1988)",
             _RAD_PASSES + (_VARIANCE,), "Cycles full GI on diffuse scenes, minus discretisation error",
             _diffuse_only, True),
    ModeSpec("HYBRID", "Hybrid", "Radiosity for diffuse indirect plus ray-traced direct and specular paths",
             (_VARIANCE,), "Cycles full GI, minus discretisation error", _diffuse_gi),
    ModeSpec("PATH", "Path", "The rendering equation by Monte Carlo path tracing (Kajiya 1986)",
             (Pass("Albedo", 3, "RGB", "COLOR"), Pass("Sample Count", 1, "X", "VALUE"), _VARIANCE) + _DENOISE,
             "Cycles within noise", _full),
    # AUTO writes the passes of the mode it picks; Blender is told of the common one
    ModeSpec("AUTO", "Auto", "The cheapest mode that reproduces what the scene contains",
             (_VARIANCE,), "what PATH gives", _full),
)}
assert tuple(SPECS) == MODES


def option(key):
    """The declaration of ``key`` (KeyError where no mode has it)."""
    return _BY_KEY[key]


def default(key):
    """The engine's value of an option that is absent."""
    return _BY_KEY[key].default


def value(options, key):
    """``options[key]``, or the option's declared default where it is absent."""
    return (options or {}).get(key, _BY_KEY[key].default)


def suggest(key):
    """Did-you-mean text for an unknown key: the closest option key (or Blender property)."""
    names = {o.key: o.key for o in OPTIONS}
    names.update({o.prop: o.key for o in OPTIONS if o.prop})
    close = difflib.get_close_matches(str(key), list(names), n=1, cutoff=0.6)
    return f"; did you mean {names[close[0]]!r}?" if close else ""


def check_options(mode, options):
    """``options`` with every value checked against its declaration (a new dict).

    A key no mode reads raises ValueError with a did-you-mean; values are coerced
    (int-valued floats to int, enum names to the engine's spelling) or refused with
    the option's name, type and limits."""
    out = {}
    for k, v in dict(options or {}).items():
        o = _BY_KEY.get(k)
        if o is None:
            known = ", ".join(sorted(x.key for x in SPECS[mode].options)) if mode in SPECS else ""
            raise ValueError(f"settings.options[{k!r}]: no mode has this option{suggest(k)}"
                             + (f" ({mode} reads: {known})" if known else ""))
        out[k] = o.check(v)
    return out


def unread_options(mode, options):
    """The keys of ``options`` that ``mode`` does not read and that are set to something
    other than their default (a bundle of every mode's settings at their defaults is
    quiet), with the modes that do read them."""
    return {k: tuple(m for m in _BY_KEY[k].modes if m != "AUTO")
            for k, v in (options or {}).items()
            if k in _BY_KEY and mode not in _BY_KEY[k].modes and not _same(v, _BY_KEY[k].default)}


def _same(a, b):
    try:
        return bool(a == b)
    except (TypeError, ValueError):        # arrays and the like
        return False


def passes(mode, options=None):
    """The extra passes ``mode`` writes with ``options`` (conditional ones where their
    option is on)."""
    opts = options or {}
    return tuple(p for p in SPECS[mode].passes if p.when is None or bool(opts.get(p.when, False)))


def panel_options(panel, mode):
    """The options the add-on panel ``panel`` draws for ``mode``, in declaration order."""
    rows = [(o.order, i, o) for i, o in enumerate(OPTIONS) if panel in o.panel and mode in o.modes]
    return tuple(o for _, _, o in sorted(rows, key=lambda r: r[:2]))


def describe(mode):
    """Plain-text lines of ``illum modes --options`` for one mode."""
    spec = SPECS[mode]
    lines = [f"{spec.name} ({spec.label}): {spec.doc}"]
    if spec.contract:
        lines.append(f"  converges to: {spec.contract}")
    lines.append("  passes: " + ", ".join(p.name + (f" (with {p.when})" if p.when else "") for p in spec.passes))
    for o in spec.options:
        dv = "absent" if o.default is None and not o.nullable else repr(o.default)
        kind = "one of " + ", ".join(repr(i[1]) for i in o.items) if o.items else o.expected()
        lines.append(f"  {o.key}: default {dv}; {kind} — {o.doc}")
    return lines
