"""The RenderEngine Blender calls: export → engine.render → RenderResult.

Blender quirks this file works around (BlendLuxCore keeps the same notes):

* material / world previews call ``render()`` like a final render; they are
  told apart by ``self.is_preview`` and rendered small with few samples;
* ``RenderEngine.__init__`` receives arguments in 5.0 (``*args, **kwargs``
  passed on to ``super()``); engine instances are short-lived, so nothing is
  kept on the class;
* ``render_pass.rect.foreach_set`` wants a flat (N·C,) buffer in 5.0 and an
  (N, C) one in 3.4 — both are tried; rows are bottom-up in Blender, top-down
  in the engine;
* an exception inside ``render()`` must not reach Blender: it is reported
  with ``self.report({'ERROR'}, ...)`` and an empty result is ended.
"""
import copy
import time
import traceback

import bpy
import numpy as np

from . import _vendor
from . import viewport as _vp
from .export import export_scene
from .properties import SPEC, mode_options, settings_dict

ENGINE_ID = "ILLUM"
PREVIEW_SIZE_MAX = 128          # material previews: longest side in pixels
PASSES = (("Depth", 1, "Z", "VALUE"), ("Normal", 3, "XYZ", "VECTOR"))
# The passes each mode writes beside Combined/Depth/Normal (engine RenderOutput.passes names).
def mode_passes(mode, options=None):
    """Extra passes ``mode`` writes with ``options`` (engine/modespec.py declares them: the
    Variance estimate with every mode, "AA Rays" with adaptive anti-aliasing, the
    denoising passes with Denoise), as (name, channels, channel ids, kind)."""
    return tuple((p.name, p.channels, p.chan_id, p.kind) for p in SPEC.passes(mode, options))


# What the last final render wrote: {"passes": {name: (channels, finite, mean)},
# "stats": engine stats, "warnings": [...]}.  For tests and the CLI; Blender
# 5.0 does not write extra passes of a custom engine into multilayer EXRs.
LAST_RENDER = {}


def make_render_settings(engine, d):
    """``engine.RenderSettings`` from a settings dict; unknown keys go into ``options``."""
    import dataclasses
    fields = {f.name for f in dataclasses.fields(engine.RenderSettings)}
    d = dict(d)
    options = dict(d.pop("options", {}) or {})
    for k in list(d):
        if k not in fields:
            options[k] = d.pop(k)
    if "options" in fields:
        d["options"] = options
    return engine.RenderSettings(**d)


def to_blender_rect(a):
    """(H,W,C) top-row-first image → (H·W, C) bottom-row-first float32 rows."""
    a = np.asarray(a, np.float32)
    return np.ascontiguousarray(a[::-1].reshape(-1, a.shape[-1]))


def rect_set(render_pass, a):
    """Write an (N, C) array into ``render_pass.rect`` (5.0: flat, 3.4: (N, C))."""
    try:
        render_pass.rect.foreach_set(a.ravel())
    except (TypeError, RuntimeError, ValueError):
        render_pass.rect.foreach_set(a)


class IllumRenderEngine(bpy.types.RenderEngine):
    bl_idname = ENGINE_ID
    bl_label = "Illum"
    bl_use_preview = True
    bl_use_postprocess = True
    bl_use_shading_nodes_custom = False     # show Blender's shader nodes

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._view_job = None
        self._view_dirty = True
        self._view_scene = None
        self._view_reported = None

    def __del__(self):
        job = getattr(self, "_view_job", None)
        if job is not None:
            job.stop()

    # -- viewport (addon/viewport.py) -------------------------------------------
    def view_update(self, context, depsgraph):
        """Something in the scene changed: re-export at the next draw."""
        self._view_dirty = True
        self.tag_redraw()

    def view_draw(self, context, depsgraph):
        try:
            self._view_draw(context, depsgraph)
        except Exception as exc:  # never let an exception reach Blender's draw loop
            msg = f"Illum viewport: {type(exc).__name__}: {exc}"
            if msg != self._view_reported:
                self._view_reported = msg
                traceback.print_exc()
                self.report({'ERROR'}, msg)
            self.update_stats("", msg)

    def _view_draw(self, context, depsgraph):
        region, rv3d = context.region, context.region_data
        scene = depsgraph.scene
        W, H = region.width, region.height
        d = job_settings(scene, False)
        d["samples"] = int(scene.illum.viewport_samples)
        d.setdefault("options", {})["denoising_passes"] = False
        # the settings are part of the key: a changed mode or option restarts the render even
        # where Blender sends no depsgraph update for it
        key = _vp.view_key(rv3d.view_matrix, rv3d.window_matrix, W, H) + (
            repr(sorted(d.items())), int(scene.illum.viewport_resolution))
        job = self._view_job
        if job is None:
            job = self._view_job = _vp.ViewportJob(_vendor.load_engine(), on_image=self.tag_redraw)
        if _vp.generation() != getattr(self, "_view_gen", None):     # an Illum setting changed
            self._view_gen = _vp.generation()
            self._view_dirty = True
        if self._view_dirty or key != job.key:
            eng = job.eng
            w, h = _vp.render_size(W, H, scene.illum.viewport_resolution)
            space = context.space_data
            cam = _vp.camera_from_view(eng, rv3d.view_matrix, rv3d.window_matrix, w, h,
                                       getattr(space, "clip_start", 0.01), getattr(space, "clip_end", 1000.0))
            if self._view_dirty or self._view_scene is None:
                self._view_scene = export_scene(depsgraph, camera=cam, width=w, height=h, motion_samples=1)
            else:                                   # only the view moved: the same scene, a new camera
                self._view_scene = copy.copy(self._view_scene)
                self._view_scene.camera = cam
            self._view_dirty = False
            self._view_reported = None
            job.start(self._view_scene, make_render_settings(eng, d), key)
            _vp.LAST.update(job=job, camera=cam, starts=_vp.LAST.get("starts", 0) + 1)
        version, img = job.latest()
        if job.error:
            raise RuntimeError(job.error)
        self.update_stats("", f"Illum | viewport | {job.status}")
        if img is None:
            return
        import gpu
        from gpu_extras.presets import draw_texture_2d
        cached = getattr(self, "_view_tex", None)
        if cached is None or cached[0] != version:    # upload each estimate once, not every redraw
            h, w = img.shape[:2]
            rgba = np.ascontiguousarray(img[::-1, :, :4], np.float32)      # GPU rows bottom-up
            buf = gpu.types.Buffer('FLOAT', rgba.size, rgba.ravel())
            cached = self._view_tex = (version, gpu.types.GPUTexture((w, h), format='RGBA16F', data=buf))
        tex = cached[1]
        gpu.state.blend_set('ALPHA_PREMULT')
        self.bind_display_space_shader(scene)
        draw_texture_2d(tex, (0, 0), W, H)
        _vp.LAST["draws"] = _vp.LAST.get("draws", 0) + 1
        self.unbind_display_space_shader()
        gpu.state.blend_set('NONE')

    # -- passes ---------------------------------------------------------------
    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", 'COLOR')
        vl = renderlayer
        if vl is None or getattr(vl, "use_pass_z", True):
            self.register_pass(scene, renderlayer, "Depth", 1, "Z", 'VALUE')
        if vl is None or getattr(vl, "use_pass_normal", True):
            self.register_pass(scene, renderlayer, "Normal", 3, "XYZ", 'VECTOR')
        s = getattr(scene, "illum", None) if scene is not None else None
        mode = getattr(s, "mode", "AUTO")
        for name, channels, chan_id, kind in mode_passes(mode, mode_options(s) if s is not None else None):
            self.register_pass(scene, renderlayer, name, channels, chan_id, kind)

    # -- render ---------------------------------------------------------------
    def render(self, depsgraph):
        scene = depsgraph.scene
        W, H = _size(scene, self.is_preview)
        x0, y0, w, h = _result_region(scene, W, H, self.is_preview)
        try:
            self._render(depsgraph, scene, W, H, (x0, y0, w, h))
        except Exception as exc:  # never let an exception reach Blender
            traceback.print_exc()
            self.report({'ERROR'}, f"Illum: {type(exc).__name__}: {exc}")
            try:
                result = self.begin_result(0, 0, w, h)
                self.end_result(result)
            except Exception:
                pass

    # With a render border (Render Region) Blender's render result covers only the border,
    # crop or not: begin_result takes coordinates inside it (RE_engine_begin_result clamps
    # them to the result's size), so the border's own result is (0, 0, w, h); the border's
    # offset in the frame (x0, y0) only says which pixels of the full-frame image go there.
    def _render(self, depsgraph, scene, W, H, region):
        t0 = time.perf_counter()
        self.update_stats("", "Illum | export")
        eng = _vendor.load_engine()
        d = job_settings(scene, self.is_preview)
        modes = _vendor.available_modes()
        if d["mode"] not in modes:
            raise ValueError(f"mode {d['mode']} is not built yet (built: {', '.join(modes)})")
        settings = make_render_settings(eng, d)
        frame_set = None if self.is_preview else (lambda f, sub: self.frame_set(f, subframe=sub))
        sc = export_scene(depsgraph, frame_set=frame_set,
                          width=W if self.is_preview else None,
                          height=H if self.is_preview else None)
        t_export = time.perf_counter() - t0
        for w in sc.warnings:
            self.report({'WARNING'}, f"Illum: {w}")

        x0, y0, w, h = region
        # Depth and Normal always come along (Cycles' names and channel ids).
        denoise = bool(d.get("options", {}).get("denoising_passes")) and not self.is_preview
        extra = () if self.is_preview else mode_passes(d["mode"], d.get("options"))
        for name, channels, chan_id, _ in PASSES + extra:
            self.add_pass(name, channels, chan_id)
        last = [0.0]
        told = [0.0, ""]

        def progress(ev):
            now = time.perf_counter()
            # At most 20 updates a second (a small image reports thousands of
            # chunks a second, and each update wakes Blender's main thread,
            # which also has to see the user's Esc).
            if now - told[0] >= 0.05 or ev.phase != told[1]:
                told[0], told[1] = now, ev.phase
                self.update_progress(ev.fraction)
                self.update_stats("", f"Illum | {settings.mode} | {ev.phase} | {ev.message}")
            # Show the running estimate now and then (not on every chunk: copying costs).
            if ev.phase == "render" and now - last[0] > 1.0 and not self.is_preview:
                img = ev.image()
                if img is not None:
                    last[0] = now
                    res = self.begin_result(0, 0, w, h)
                    self._fill(res, {"Combined": img}, W, H, region, combined_only=True)
                    self.update_result(res)

        out = eng.render(sc, settings, progress=progress, cancel=self.test_break)
        returned = time.time()
        result = self.begin_result(0, 0, w, h)
        if denoise:
            _denoise_guides(out, sc)
        LAST_RENDER.clear()
        LAST_RENDER.update(stats=out.stats, warnings=list(sc.warnings), preview=self.is_preview,
                           cancelled=bool(getattr(out, "cancelled", False)), returned_at=returned)
        self._fill(result, dict(out.passes, Combined=out.image), W, H, region)
        self.end_result(result)
        st = out.stats
        msg = (f"Illum | {st.get('mode', settings.mode)} | {st.get('samples', '?')} spp | "
               f"export {t_export:.2f}s | total {time.perf_counter() - t0:.2f}s")
        if getattr(out, "cancelled", False):
            msg += " | cancelled"
        self.update_stats("", msg)
        for item in st.get("left_out", []) or []:
            self.report({'INFO'}, f"Illum: left out: {item}")
        cyc = st.get("cycles_light_paths")
        if cyc:             # export/cycles_settings.py: what Cycles' light paths set, and what not
            v = cyc["values"]
            self.report({'INFO'}, (
                f"Illum: Cycles light paths: bounces {v['max_bounces']}/{v['diffuse_bounces']}/"
                f"{v['glossy_bounces']}/{v['transmission_bounces']}/{v['transparent_max_bounces']}, "
                f"clamp {v['sample_clamp_direct']:g}/{v['sample_clamp_indirect']:g}, filter glossy "
                f"{v['blur_glossy']:g}; not modelled: {', '.join(cyc.get('not_modelled', {}))}"))

    def _fill(self, result, images, W, H, region, combined_only=False):
        x0, y0, w, h = region
        layer = result.layers[0]
        for rp in layer.passes:
            img = images.get(rp.name)
            if img is None or (combined_only and rp.name != "Combined"):
                continue
            img = np.asarray(img, np.float32)
            if img.ndim == 2:
                img = img[..., None]
            # Engine rows are top-first over the full frame; the result covers the border.
            top = H - (y0 + h)
            img = img[top:top + h, x0:x0 + w]
            c = rp.channels
            if img.shape[-1] != c:
                pad = np.zeros(img.shape[:2] + (c,), np.float32)
                k = min(c, img.shape[-1])
                pad[..., :k] = img[..., :k]
                if c == 4 and img.shape[-1] == 3:
                    pad[..., 3] = 1.0
                img = pad
            if img.shape[:2] != (h, w):
                continue
            rect_set(rp, to_blender_rect(img))
            if not combined_only:
                LAST_RENDER.setdefault("passes", {})[rp.name] = (
                    c, bool(np.isfinite(img).all()), float(np.mean(img)))


def _denoise_guides(out, sc):
    """Modes that do not write the denoising passes (all but PATH) still give the
    Denoise node guides: the first-hit Normal in Cycles' camera space and a white
    albedo (no texture information: the denoiser then leans on the image alone)."""
    p = out.passes
    if "Denoising Albedo" in p:
        return
    h, w = out.image.shape[:2]
    p["Denoising Albedo"] = np.ones((h, w, 3), np.float32)
    from engine.integrators.path import camera_space
    if "Normal" in p:
        p["Denoising Normal"] = (np.asarray(p["Normal"], np.float32) @ camera_space(sc.camera).T).astype(np.float32)


def _size(scene, preview):
    r = scene.render
    W = max(1, int(r.resolution_x * r.resolution_percentage / 100))
    H = max(1, int(r.resolution_y * r.resolution_percentage / 100))
    if preview and max(W, H) > PREVIEW_SIZE_MAX:
        s = PREVIEW_SIZE_MAX / max(W, H)
        W, H = max(1, int(W * s)), max(1, int(H * s))
    return W, H


def _result_region(scene, W, H, preview):
    """(x, y, w, h) of the render result in pixels from the bottom-left (the border)."""
    r = scene.render
    if preview or not r.use_border:
        return 0, 0, W, H
    x0 = int(np.floor(r.border_min_x * W + 0.5))
    x1 = max(int(np.floor(r.border_max_x * W + 0.5)), x0 + 1)
    y0 = int(np.floor(r.border_min_y * H + 0.5))
    y1 = max(int(np.floor(r.border_max_y * H + 0.5)), y0 + 1)
    x0, y0 = max(0, x0), max(0, y0)
    return x0, y0, min(W, x1) - x0, min(H, y1) - y0


def job_settings(scene, preview):
    """The settings dict a render of ``scene`` runs with.  Material previews
    (``preview``): the preview sample count, the scene's mode if it is built
    (else LOCAL, else PREVIEW) and a 5 s time limit unless one is set."""
    d = settings_dict(scene.illum, preview=preview)
    if preview:
        mode = _preview_mode(d["mode"])
        if mode != d["mode"]:          # the fallback mode's own options
            d["mode"], d["options"] = mode, mode_options(scene.illum, mode)
        d["time_limit"] = d["time_limit"] or 5.0
    return d


def _preview_mode(mode):
    modes = _vendor.available_modes()
    for m in (mode, "LOCAL", "PREVIEW"):
        if m in modes:
            return m
    return mode


def register():
    bpy.utils.register_class(IllumRenderEngine)


def unregister():
    bpy.utils.unregister_class(IllumRenderEngine)
