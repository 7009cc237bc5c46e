"""Viewport rendering: the 3D viewport in Rendered shading.

``IllumRenderEngine.view_update`` marks the scene changed; ``view_draw`` (Blender's main
thread, with the viewport's region) re-exports the scene when it changed or when the view
moved, with the VIEWPORT camera (``camera_from_view``: the region's view and projection
matrices, so a perspective or orthographic view, the camera view and its border all come
out as Blender draws them), starts a ``ViewportJob`` — ``engine.render`` in a background
thread at ``scene.illum.viewport_resolution`` % of the region and
``scene.illum.viewport_samples`` samples, in the scene's mode — and draws its latest
estimate (``engine.render``'s progress image) through Blender's ``gpu`` module with the
scene's display transform (``bind_display_space_shader``, as Blender's RenderEngine example).
A change cancels the running job (the engine's cancel callback) and starts a new one.

Left out for now (issue #18): incremental updates (every change re-exports the whole
scene; only a moved view reuses the exported scene), depth of field in the camera view,
radiosity reusing its solution while only the view moves (it re-solves), and the first
render's kernel compile, which happens in the job's thread (the viewport shows
"compiling kernels" meanwhile).
"""
import threading
import time

import numpy as np

# One viewport estimate every this many seconds at most (each costs a copy and a redraw).
REDRAW_INTERVAL = 0.2
# The newest viewport's state, for tests and diagnostics (like engine.LAST_RENDER): its job,
# camera, how many jobs it started, how many frames it drew with an image.
LAST = {}
# Bumped by every change of an Illum setting (properties.py's update callbacks): Blender sends
# no depsgraph update to a viewport engine for a Python-defined property, so without this a
# changed mode or material coefficient would not show until the view moved.
_GENERATION = [0]


def generation():
    return _GENERATION[0]


def settings_changed(_self=None, context=None):
    """Update callback of every Illum property: the viewports re-export and redraw."""
    _GENERATION[0] += 1
    try:
        import bpy
        for win in bpy.context.window_manager.windows:
            for area in win.screen.areas:
                if area.type == 'VIEW_3D':
                    area.tag_redraw()
    except Exception:      # noqa: BLE001  (background mode: no windows)
        pass


def camera_from_view(eng, view_matrix, window_matrix, width, height, clip_start=0.01,
                     clip_end=1000.0):
    """``engine.Camera`` that sees what a view with these matrices shows on a
    ``width`` × ``height`` image: ``view_matrix`` world → view (RegionView3D.view_matrix),
    ``window_matrix`` the OpenGL projection (RegionView3D.window_matrix; Blender's own
    ``Object.calc_matrix_camera`` gives the same for a camera).  The view plane at z = −1
    is read back from the projection: perspective P00 = 2/(r − l), P02 = (r + l)/(r − l);
    orthographic P00 = 2/(r − l), P03 = −(r + l)/(r − l) (likewise y), then expressed as a
    horizontal 36 mm sensor, a lens and a shift (engine/camera.py's conventions).  Raises
    ValueError for a degenerate projection."""
    P = np.asarray(window_matrix, np.float64).reshape(4, 4)
    V = np.asarray(view_matrix, np.float64).reshape(4, 4)
    if not (np.isfinite(P).all() and np.isfinite(V).all()) or P[0, 0] <= 0.0 or P[1, 1] <= 0.0:
        raise ValueError("viewport: degenerate view or projection matrix")
    m = np.linalg.inv(V)
    w, h = max(int(width), 1), max(int(height), 1)
    kw = dict(width=w, height=h, matrix=m, sensor_fit="HORIZONTAL", sensor_width=36.0,
              sensor_height=36.0 * h / w, clip_start=float(clip_start), clip_end=float(clip_end))
    if P[3, 3] == 0.0:          # perspective: w = −z
        sensor_over_lens = 2.0 / P[0, 0]                       # r − l at z = −1
        kw.update(kind=0, lens_mm=36.0 / sensor_over_lens, shift_x=0.5 * P[0, 2],
                  shift_y=0.5 * P[1, 2] * P[0, 0] / P[1, 1])
    else:
        scale = 2.0 / P[0, 0]                                  # r − l in metres
        kw.update(kind=1, ortho_scale=scale, shift_x=-0.5 * P[0, 3],
                  shift_y=-0.5 * P[1, 3] * P[0, 0] / P[1, 1])
    return eng.Camera(**kw)


class ViewportJob:
    """One progressive viewport render in a background thread.

    ``start(scene, settings, key)`` cancels the running render (if any) and renders
    ``scene``; ``latest()`` is ``(version, image)`` — the newest estimate, (H, W, 4) float32
    top row first, or None before the first one; ``on_image`` is called (from the thread)
    after each new estimate, to ask Blender for a redraw.  ``stop()`` cancels and joins.
    Errors in the thread are kept in ``error`` (the viewport reports them), never raised."""

    def __init__(self, eng, on_image=None):
        self.eng = eng
        self.on_image = on_image
        self.key = None
        self.error = None
        self.status = ""
        self.done = False
        self._lock = threading.Lock()
        self._image = None
        self._version = 0
        self._stop = None
        self._thread = None

    def start(self, scene, settings, key):
        self.stop()
        self.key = key
        self.error = None
        self.done = False
        self.status = "starting"
        stop = threading.Event()
        self._stop = stop
        self._thread = threading.Thread(target=self._run, args=(scene, settings, stop),
                                        name="illum-viewport", daemon=True)
        self._thread.start()

    def stop(self, timeout=30.0):
        if self._stop is not None:
            self._stop.set()
        t = self._thread
        if t is not None and t.is_alive() and t is not threading.current_thread():
            t.join(timeout)
        self._thread = None

    def latest(self):
        with self._lock:
            return self._version, self._image

    def _publish(self, image, stop):
        if stop.is_set():
            return
        with self._lock:
            self._image = np.ascontiguousarray(image, np.float32)
            self._version += 1
        if self.on_image is not None:
            try:
                self.on_image()
            except Exception:      # noqa: BLE001  (the engine may be freed: drawing just stops)
                pass

    def _run(self, scene, settings, stop):
        last = [0.0]

        def progress(ev):
            self.status = f"{ev.phase} {ev.message}".strip()
            now = time.perf_counter()
            if ev.phase == "render" and now - last[0] >= REDRAW_INTERVAL:
                img = ev.image()
                if img is not None:
                    last[0] = now
                    self._publish(img, stop)

        try:
            self.status = "compiling kernels / building"
            out = self.eng.render(scene, settings, progress=progress, cancel=stop.is_set)
            if not getattr(out, "cancelled", False) and not stop.is_set():
                self._publish(out.image, stop)
                st = out.stats
                self.status = f"{st.get('mode', '')} | {st.get('samples', '?')} spp | done"
                self.done = True
        except Exception as exc:   # noqa: BLE001  (reported by view_draw)
            self.error = f"{type(exc).__name__}: {exc}"
            if self.on_image is not None:
                try:
                    self.on_image()
                except Exception:  # noqa: BLE001
                    pass


def view_key(view_matrix, window_matrix, width, height):
    """What makes a viewport render stale besides a scene change: the view, the
    projection and the region's size (rounded so that float noise is no change)."""
    return (tuple(np.round(np.asarray(view_matrix, np.float64).ravel(), 9)),
            tuple(np.round(np.asarray(window_matrix, np.float64).ravel(), 9)), int(width), int(height))


def render_size(width, height, percent):
    """The render's pixels at ``percent`` of the region (at least 1 × 1)."""
    k = max(1, min(int(percent), 100)) / 100.0
    return max(1, int(round(width * k))), max(1, int(round(height * k)))
