"""Panels for the Illum engine, and Blender's own panels it reuses.

Blender shows a panel for a custom engine only when the engine's idname is in
the panel's ``COMPAT_ENGINES`` set.  ``register()`` adds 'ILLUM' to the stock
light, camera, world, material-slot, output and colour-management panels
(``MATERIAL_PT_preview`` has to be named explicitly in 5.0 for material
previews) and ``unregister()`` removes it again from exactly those it changed.
"""
import bpy

from . import _vendor
from .export.cycles_settings import applies as cycles_light_paths_apply
from .properties import SPEC, option_value

ENGINE_ID = "ILLUM"

# Stock panels to reuse.  Names missing in a Blender version are skipped.
REUSED_PANELS = (
    # output / format / colour management
    "RENDER_PT_format", "RENDER_PT_format_presets", "RENDER_PT_frame_range",
    "RENDER_PT_time_stretching", "RENDER_PT_stereoscopy", "RENDER_PT_output",
    "RENDER_PT_output_views", "RENDER_PT_output_color_management", "RENDER_PT_encoding",
    "RENDER_PT_encoding_video", "RENDER_PT_encoding_audio", "RENDER_PT_post_processing",
    "RENDER_PT_stamp", "RENDER_PT_stamp_note", "RENDER_PT_stamp_burn", "RENDER_PT_format",
    "RENDER_PT_color_management", "RENDER_PT_color_management_curves",
    "RENDER_PT_color_management_display_settings", "RENDER_PT_color_management_white_balance",
    "RENDER_PT_motion_blur", "RENDER_PT_motion_blur_curve",
    # camera
    "DATA_PT_context_camera", "DATA_PT_lens", "DATA_PT_camera", "DATA_PT_camera_dof",
    "DATA_PT_camera_dof_aperture", "DATA_PT_camera_display", "DATA_PT_camera_safe_areas",
    "DATA_PT_camera_background_image", "DATA_PT_camera_display_composition_guides",
    # light
    "DATA_PT_context_light", "DATA_PT_light", "DATA_PT_EEVEE_light", "DATA_PT_spot",
    "DATA_PT_area", "DATA_PT_preview",
    # world
    "WORLD_PT_context_world", "EEVEE_WORLD_PT_surface",
    # material
    "MATERIAL_PT_preview", "EEVEE_MATERIAL_PT_context_material", "EEVEE_MATERIAL_PT_surface",
    # object / view layer
    "VIEWLAYER_PT_layer", "RENDER_PT_dimensions",
)

_changed = []   # the panel classes we added ENGINE_ID to (and so must remove it from)
_modes_cache = None


def built_modes():
    """Modes the renderer has built (cached: asking imports numba once)."""
    global _modes_cache
    if _modes_cache is None:
        _modes_cache = _vendor.available_modes()
    return _modes_cache


class IllumPanel:
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    COMPAT_ENGINES = {ENGINE_ID}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class ILLUM_PT_render(IllumPanel, bpy.types.Panel):
    bl_label = "Illum"
    bl_context = "render"

    def draw(self, context):
        s = context.scene.illum
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "mode")
        built = built_modes()
        if s.mode not in built:
            layout.label(text=f"{s.mode}: (not built) — rendering is refused", icon='ERROR')
        if built:
            layout.label(text="Built: " + ", ".join(built), icon='INFO')


class ILLUM_PT_sampling(IllumPanel, bpy.types.Panel):
    bl_label = "Sampling"
    bl_context = "render"
    bl_parent_id = "ILLUM_PT_render"

    def draw(self, context):
        s = context.scene.illum
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        col = layout.column()
        col.prop(s, "samples")
        col.prop(s, "preview_samples")
        col.prop(s, "viewport_samples")
        col.prop(s, "viewport_resolution")
        col.prop(s, "aa_pattern")
        sub = col.column()
        sub.active = not cycles_light_paths_apply(context.scene, s)   # Cycles' Max Bounces instead
        sub.prop(s, "max_depth")
        col.prop(s, "noise_threshold")
        sub = col.column()
        sub.active = s.noise_threshold > 0
        sub.prop(s, "adaptive_min_samples")
        col.prop(s, "time_limit")
        col.prop(s, "seed")
        col.prop(s, "denoise")


class ILLUM_PT_film(IllumPanel, bpy.types.Panel):
    bl_label = "Film"
    bl_context = "render"
    bl_parent_id = "ILLUM_PT_render"
    OPTIONS_PANEL = "film"            # every mode's Film options (Transparent)

    def draw(self, context):
        s = context.scene.illum
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        cycles = cycles_light_paths_apply(context.scene, s)
        col = layout.column()
        col.active = not cycles
        col.prop(s, "filter_type")
        row = col.row()
        row.enabled = s.filter_type != "BOX"
        row.prop(s, "filter_width")
        draw_options(layout.column(), context, self.OPTIONS_PANEL)
        if cycles:        # Cycles' pixel filter wins (export/cycles_settings.py)
            cy = context.scene.cycles
            layout.label(text="Cycles' pixel filter (Use Cycles Light Paths):", icon='INFO')
            layout.prop(cy, "pixel_filter_type")
            row = layout.row()
            row.enabled = cy.pixel_filter_type != "BOX"
            row.prop(cy, "filter_width")


class IllumModePanel(IllumPanel):
    """A sub-panel of the render panel shown only for the modes in ``MODES_SHOWN``."""
    bl_context = "render"
    bl_parent_id = "ILLUM_PT_render"
    MODES_SHOWN = ()

    @classmethod
    def poll(cls, context):
        return (context.engine in cls.COMPAT_ENGINES and context.scene is not None
                and context.scene.illum.mode in cls.MODES_SHOWN)

    OPTIONS_PANEL = None   # engine/modespec.py's panel id: its options' rows, in their order
    FIELDS = ()            # RenderSettings fields drawn above them (scene.illum properties)
    OPERATOR = None        # (idname, icon) of a button below them

    def _layout(self):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        return layout

    def draw(self, context):
        s = context.scene.illum
        layout = self._layout()
        col = layout.column()
        for name in self.FIELDS:
            col.prop(s, name)
        draw_options(col, context, self.OPTIONS_PANEL)
        if self.OPERATOR:
            layout.operator(self.OPERATOR[0], icon=self.OPERATOR[1])


def _row_active(o, context, cycles):
    """Whether the row of option ``o`` is active (its declaration's ``active``)."""
    a = o.active
    if a is None:
        return True
    if a == "not_cycles":
        return not cycles
    key, values = a
    s = context.scene.illum
    try:
        v = option_value(s, SPEC.option(key))
    except KeyError:                       # a RenderSettings field (shading)
        v = getattr(s, key)
    return v > 0 if values == "positive" else v in values


def draw_options(layout, context, panel):
    """The rows of ``panel``'s options for the scene's mode, as engine/modespec.py
    declares them (label, order, when a row is active)."""
    s = context.scene.illum
    cycles = cycles_light_paths_apply(context.scene, s)
    for o in SPEC.panel_options(panel, s.mode):
        first = next((p for p in o.panel if s.mode in OPTION_PANELS.get(p, ())), panel)
        if first != panel:                 # drawn by an earlier panel of this mode
            continue
        row = layout.row()
        row.active = _row_active(o, context, cycles)
        if o.prop:
            row.prop(s, o.prop)
        elif o.source and o.source.startswith("render."):
            row.prop(context.scene.render, o.source.split(".", 1)[1], text=o.label)


class ILLUM_PT_local(IllumModePanel, bpy.types.Panel):
    bl_label = "Local Illumination"
    MODES_SHOWN = ("LOCAL", "AUTO")
    OPTIONS_PANEL = "local"
    FIELDS = ("shading", "reflection_model", "use_shadows")


class ILLUM_PT_raytree(IllumModePanel, bpy.types.Panel):
    bl_label = "Ray Tracing"
    MODES_SHOWN = ("WHITTED", "DISTRIBUTED", "AUTO")
    OPTIONS_PANEL = "raytree"
    FIELDS = ("reflection_model", "cutoff")


class ILLUM_PT_radiosity(IllumModePanel, bpy.types.Panel):
    bl_label = "Radiosity"
    MODES_SHOWN = ("RADIOSITY", "HYBRID", "AUTO")
    OPTIONS_PANEL = "radiosity"
    OPERATOR = ("illum.bake_radiosity", 'GROUP_VCOL')


def _radiosity_sub_panel(name, label, panel):
    """A closed-by-default sub-panel of Radiosity drawing the options of ``panel``."""
    return type(name, (IllumModePanel, bpy.types.Panel), {
        "bl_label": label, "bl_parent_id": "ILLUM_PT_radiosity", "bl_options": {'DEFAULT_CLOSED'},
        "MODES_SHOWN": ILLUM_PT_radiosity.MODES_SHOWN, "OPTIONS_PANEL": panel})


ILLUM_PT_radiosity_formfactors = _radiosity_sub_panel("ILLUM_PT_radiosity_formfactors", "Form Factors",
                                                      "formfactors")
ILLUM_PT_radiosity_solver = _radiosity_sub_panel("ILLUM_PT_radiosity_solver", "Solver", "solver")


class ILLUM_PT_path(IllumModePanel, bpy.types.Panel):
    bl_label = "Path Tracing"
    MODES_SHOWN = ("PATH", "AUTO")
    OPTIONS_PANEL = "path"


class ILLUM_PT_path_bounces(IllumModePanel, bpy.types.Panel):
    bl_label = "Light Paths"
    bl_parent_id = "ILLUM_PT_path"
    MODES_SHOWN = ILLUM_PT_path.MODES_SHOWN
    OPTIONS_PANEL = "bounces"

    def draw(self, context):
        s = context.scene.illum
        layout = self._layout()
        layout.prop(s, "use_cycles_light_paths")
        cycles = cycles_light_paths_apply(context.scene, s)
        if s.use_cycles_light_paths and not cycles:
            layout.label(text="Cycles is not available: illum's settings are used", icon='INFO')
        if cycles:
            _draw_cycles_light_paths(layout, context.scene.cycles)
        col = layout.column(align=True)
        row = col.row()
        row.active = not cycles
        row.prop(s, "max_depth", text="Total")
        draw_options(col, context, self.OPTIONS_PANEL)


def _draw_cycles_light_paths(layout, cy):
    """Cycles' own Light Paths properties (editing them here edits Cycles' settings: one source)."""
    col = layout.column(align=True)
    col.label(text="Cycles' Light Paths:")
    col.prop(cy, "max_bounces", text="Total")
    col.prop(cy, "diffuse_bounces", text="Diffuse")
    col.prop(cy, "glossy_bounces", text="Glossy")
    col.prop(cy, "transmission_bounces", text="Transmission")
    col.prop(cy, "transparent_max_bounces", text="Transparent")
    col = layout.column(align=True)
    col.prop(cy, "sample_clamp_direct", text="Clamp Direct")
    col.prop(cy, "sample_clamp_indirect", text="Clamp Indirect")
    col.prop(cy, "blur_glossy", text="Filter Glossy")
    col.prop(cy, "caustics_reflective", text="Reflective Caustics")
    col.prop(cy, "caustics_refractive", text="Refractive Caustics")
    if hasattr(cy, "sampling_pattern"):
        layout.prop(cy, "sampling_pattern", text="Pattern (illum: Sobol')")
    row = layout.row()
    row.active = False
    row.prop(cy, "light_sampling_threshold", text="Light Threshold (not modelled)")


class ILLUM_PT_material(IllumPanel, bpy.types.Panel):
    bl_label = "Illum"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES and context.material is not None

    def draw(self, context):
        m = context.material.illum
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(m, "use_node_tree")
        col = layout.column()
        col.enabled = not m.use_node_tree
        for name in ("ka", "kd", "ks", "n", "mirror", "transmittance", "ior", "emission",
                     "roughness", "metallic"):
            col.prop(m, name)


class ILLUM_PT_world(IllumPanel, bpy.types.Panel):
    """Background colour and strength when the stock world panel is absent."""
    bl_label = "Background"
    bl_context = "world"

    @classmethod
    def poll(cls, context):
        return (context.engine in cls.COMPAT_ENGINES and context.world is not None
                and not hasattr(bpy.types, "EEVEE_WORLD_PT_surface"))

    def draw(self, context):
        w = context.world
        layout = self.layout
        bg = None
        if w.use_nodes and w.node_tree:
            bg = next((n for n in w.node_tree.nodes if n.type == 'BACKGROUND'), None)
        if bg is not None:
            layout.prop(bg.inputs["Color"], "default_value", text="Color")
            layout.prop(bg.inputs["Strength"], "default_value", text="Strength")
        else:
            layout.prop(w, "color")


_classes = (ILLUM_PT_render, ILLUM_PT_sampling, ILLUM_PT_film,
            ILLUM_PT_local, ILLUM_PT_raytree, ILLUM_PT_radiosity, ILLUM_PT_radiosity_formfactors,
            ILLUM_PT_radiosity_solver, ILLUM_PT_path, ILLUM_PT_path_bounces,
            ILLUM_PT_material, ILLUM_PT_world)
# Mode sub-panels, for tests: {panel: modes it is shown for}
MODE_PANELS = {c.__name__: c.MODES_SHOWN for c in _classes if issubclass(c, IllumModePanel)}
# The option panels of engine/modespec.py: {OPTIONS_PANEL id: modes the panel is shown for}
OPTION_PANELS = {c.OPTIONS_PANEL: getattr(c, "MODES_SHOWN", SPEC.MODES)
                 for c in _classes if getattr(c, "OPTIONS_PANEL", None)}


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    for name in dict.fromkeys(REUSED_PANELS):
        panel = getattr(bpy.types, name, None)
        compat = getattr(panel, "COMPAT_ENGINES", None) if panel is not None else None
        if isinstance(compat, set) and ENGINE_ID not in compat:
            compat.add(ENGINE_ID)
            _changed.append(panel)


def unregister():
    while _changed:
        _changed.pop().COMPAT_ENGINES.discard(ENGINE_ID)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
