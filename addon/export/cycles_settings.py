"""Cycles' light-path settings → illum's PATH and AUTO (issue 16).

Where a scene carries ``scene.cycles`` (Cycles is registered) and
``scene.illum.use_cycles_light_paths`` is on (the default), PATH and AUTO render
with Cycles' light paths, so that switching the render engine between Cycles and
Illum keeps the look.  Which setting wins is decided here and nowhere else:
Cycles' value, and the illum setting it replaces is ignored.

=========================  ==================================  =======================
Cycles (``scene.cycles``)  illum (RenderSettings / options)    replaces (scene.illum)
=========================  ==================================  =======================
max_bounces                max_depth                           Max Depth
diffuse_bounces            options["diffuse_bounces"]          Diffuse
glossy_bounces             options["glossy_bounces"]           Glossy
transmission_bounces       options["transmission_bounces"]     Transmission
transparent_max_bounces    options["transparent_bounces"]      (engine default 8)
sample_clamp_direct        options["clamp_direct"]             —
sample_clamp_indirect      options["clamp_indirect"]           Clamp (set to 0)
blur_glossy                options["filter_glossy"]            —
caustics_reflective        options["caustics_reflective"]      —
caustics_refractive        options["caustics_refractive"]      —
use_light_tree             options["light_tree"]               —
pixel_filter_type          filter                              Filter
filter_width               filter_width                        Filter Width
sampling_pattern           options["sampler"] = "sobol"        Pattern
=========================  ==================================  =======================

Every Cycles sampling pattern (Automatic, Tabulated Sobol, Blue Noise, Sobol-Burley) is
low-discrepancy; illum's nearest is its Owen-scrambled Sobol' (Burley 2020, the
first four dimensions of each bounce: engine/integrators/path_sampler.py), so PATH
uses it — measured on bench/wild.py's scenes at 16 spp it cuts the RMSE 1.3-1.7x
against illum's independent random streams.

``scene.render.film_transparent`` is one setting both engines read (Film >
Transparent): it is recorded, never replaced.  Settings PATH does not model are
named with their value and why in ``NOT_MODELLED``.  The record of both goes into
``options["cycles_light_paths"]`` and from there into ``stats["cycles_light_paths"]``
(engine/integrators/path.py).  Toggle off, mode not PATH/AUTO, or no Cycles:
nothing here applies and illum's own settings are used.  Plain attribute reads:
no bpy import, so a stand-in object works in tests.
"""

MODES = ("PATH", "AUTO")

# (Cycles property, options key of PATH) — the bounce limits and light-path tricks
_OPTIONS = (
    ("diffuse_bounces", "diffuse_bounces", int),
    ("glossy_bounces", "glossy_bounces", int),
    ("transmission_bounces", "transmission_bounces", int),
    ("transparent_max_bounces", "transparent_bounces", int),
    ("sample_clamp_direct", "clamp_direct", float),
    ("sample_clamp_indirect", "clamp_indirect", float),
    ("blur_glossy", "filter_glossy", float),
    ("caustics_reflective", "caustics_reflective", bool),
    ("caustics_refractive", "caustics_refractive", bool),
    # on: local emitters are chosen by illum's light tree (engine/lighttree.py) where there are
    # TREE_MIN or more; off: by the power cdf alone (Cycles' light tree off: its power cdf)
    ("use_light_tree", "light_tree", bool),
)
# illum settings a Cycles value replaces (scene.illum property names), for the panel and stats
REPLACED = ("max_depth", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
            "path_clamp", "filter_type", "filter_width", "path_sampler")

# Cycles light-path settings PATH does not model: property -> why
NOT_MODELLED = {
    "light_sampling_threshold": "Cycles uses it only with the light tree off (scene/integrator.cpp: "
                                "light_inv_rr_threshold, a Russian roulette on light samples); illum's "
                                "light sampler never terminates a light sample: not modelled",
    "volume_bounces": "illum has no volumes",
    "min_light_bounces": "Cycles' Russian roulette start; illum's is its own Russian Roulette Depth "
                         "(same mean, other noise)",
    "min_transparent_bounces": "Cycles' Russian roulette through transparency; illum has none there",
    "film_transparent_glass": "Transparent Glass (glass seen against a transparent film): not modelled",
    "use_fast_gi": "Fast GI approximation (AO bounces): not modelled, full GI is rendered",
}


def _fl(v):
    """A float property's value without float32 noise (0.15, not 0.15000000596...)."""
    return float(f"{float(v):.7g}")


def cycles_light_paths(scene):
    """{"values": {...}, "not_modelled": {name: {"value", "why"}}} of ``scene.cycles``,
    or None where the scene has no Cycles settings (Cycles not registered)."""
    cy = getattr(scene, "cycles", None)
    if cy is None or not hasattr(cy, "max_bounces"):
        return None
    values = {"max_bounces": int(cy.max_bounces)}
    for prop, _key, kind in _OPTIONS:
        # Blender < 3.5 has no light tree (use_light_tree): its Cycles samples by power
        v = getattr(cy, prop, False if prop == "use_light_tree" else None)
        values[prop] = _fl(v) if kind is float else kind(v)
    values["pixel_filter_type"] = str(cy.pixel_filter_type)
    values["filter_width"] = _fl(cy.filter_width)
    values["sampling_pattern"] = str(getattr(cy, "sampling_pattern", "AUTOMATIC"))
    render = getattr(scene, "render", None)
    values["film_transparent"] = bool(getattr(render, "film_transparent", False))
    missing = {}
    for prop, why in NOT_MODELLED.items():
        if hasattr(cy, prop):
            v = getattr(cy, prop)
            missing[prop] = {"value": _fl(v) if isinstance(v, float) else v, "why": why}
    return {"values": values, "not_modelled": missing}


def applies(scene, illum, mode=None):
    """True when Cycles' light paths replace illum's for this render."""
    mode = illum.mode if mode is None else mode
    return (mode in MODES and bool(getattr(illum, "use_cycles_light_paths", False))
            and cycles_light_paths(scene) is not None)


def apply_cycles_light_paths(d, scene, illum):
    """The settings dict ``d`` (addon/properties.py settings_dict) with Cycles' light
    paths where they win (see the module doc); ``d`` itself is changed and returned."""
    if not applies(scene, illum, d.get("mode")):
        return d
    info = cycles_light_paths(scene)
    v = info["values"]
    d["max_depth"] = v["max_bounces"]
    d["filter"] = v["pixel_filter_type"]
    d["filter_width"] = v["filter_width"]
    o = d.setdefault("options", {})
    for prop, key, _kind in _OPTIONS:
        o[key] = v[prop]
    o["clamp"] = 0.0                       # illum's whole-sample clamp: Cycles' clamps instead
    o["sampler"] = "sobol"                 # Cycles' patterns are all low-discrepancy (module doc)
    o["film_transparent"] = v["film_transparent"]
    o["cycles_light_paths"] = {"values": dict(v), "not_modelled": info["not_modelled"],
                               "replaces": list(REPLACED)}
    return d
