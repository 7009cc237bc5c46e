"""Render > "Render Animation on Cluster": the scene's frame range as Dask tasks.

The work is engine/cluster.py's ``FrameJob`` — the same as ``illum render file.blend
--frames A-B --cluster ADDR``: this module only supplies what Blender knows.

* **Where**: the scheduler address is an add-on preference (Edit > Preferences > Add-ons >
  Illum: ``local:N`` starts N worker processes on this machine, ``tcp://HOST:8786`` joins a
  running ``dask scheduler``); the operator's ``scheduler`` property overrides it (scripts,
  tests).  Workers need the engine (numpy + numba), not Blender.
* **What**: every frame of Frame Start..End (every Frame Step-th) is exported here, on
  Blender's main thread (``loader.export_frame``, as the CLI does for a .blend: bpy lives
  only here), with the settings an F12 render uses, and rendered on a worker.
* **Output**: Blender's Output path (``scene.render.frame_path``: its '#'s are the frame
  number, the file format's extension added); the engine writes OpenEXR and PNG, any other
  file format is written as OpenEXR beside it (a WARNING says so).  Each frame is written
  the moment it comes back, atomically, with its ``.illum.json`` sidecar; when all are
  done an image sequence datablock "Illum Cluster" shows them in the Image Editor.
* **UI**: invoked from the menu the operator is modal: a timer step submits frames (at
  most 2 per worker in flight; one export per step), collects the finished ones, moves
  the window manager's progress and the status bar; Esc cancels — pending frames are
  cancelled on the cluster, finished ones stay written.  ``execute`` (background mode,
  scripts) runs the same steps to the end.
* **Errors** are ERROR reports: Dask not installed (install the [cluster] extra), a
  scheduler that cannot be reached, a worker refused (another engine), a task's error.

Not here: ``--resume`` (a scene in memory has no file hash to resume against) and
tiled stills (``illum render --tiles``).
"""
import os
import time
import traceback

import bpy

from . import _vendor

PREFS_DEFAULT = "local:2"
ENGINE_FORMATS = {"OPEN_EXR": ".exr", "OPEN_EXR_MULTILAYER": ".exr", "PNG": ".png"}


class IllumAddonPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    cluster_scheduler: bpy.props.StringProperty(
        name="Cluster Scheduler", default=PREFS_DEFAULT,
        description="Where Render Animation on Cluster sends frames: local:N (N worker processes on "
                    "this machine) or a Dask scheduler address, tcp://HOST:8786")
    cluster_timeout: bpy.props.FloatProperty(
        name="Connect Timeout", default=10.0, min=1.0, max=600.0,
        description="Seconds to wait for the scheduler before giving up")

    def draw(self, context):
        col = self.layout.column()
        col.prop(self, "cluster_scheduler")
        col.prop(self, "cluster_timeout")
        col.label(text="Needs Dask distributed: pip install 'illum[cluster]' into Blender's Python", icon='INFO')


def preferences(context):
    """The add-on's preferences, or None where the add-on is registered without being
    enabled in Preferences (``import addon; addon.register()``, tests)."""
    entry = context.preferences.addons.get(__package__)
    return entry.preferences if entry is not None else None


def output_path(scene, frame):
    """(path, warning or None) of ``frame`` under Blender's Output settings."""
    r = scene.render
    path = r.frame_path(frame=int(frame))
    fmt = r.image_settings.file_format
    ext = ENGINE_FORMATS.get(fmt)
    if ext is not None:
        if os.path.splitext(path)[1].lower() != ext:        # "File Extensions" off
            path += ext
        return path, None
    stem, old = os.path.splitext(path)
    return (stem if old else path) + ".exr", (f"file format {fmt}: illum writes OpenEXR or PNG; "
                                              f"the frames are written as OpenEXR")


class ClusterAnimation:
    """One "Render Animation on Cluster" job: connect, then ``step()`` until ``finished``;
    ``cancel()`` / ``close()`` give the cluster back (a ``local:N`` cluster is shut down) and
    put the scene back on the frame it was on.  Raises ValueError with the user's message."""

    def __init__(self, scene, scheduler, timeout=10.0):
        self.scene = scene
        self.frame0 = scene.frame_current
        eng = _vendor.load_engine()
        from engine import cluster
        from .engine import job_settings, make_render_settings
        from .loader import export_frame
        self.cluster = cluster
        cluster._dask()                         # the install line before anything else
        d = job_settings(scene, False)
        modes = _vendor.available_modes()
        if d["mode"] not in modes:
            raise ValueError(f"mode {d['mode']} is not built yet (built: {', '.join(modes)})")
        self.settings = make_render_settings(eng, d)
        r = scene.render
        frames = list(range(scene.frame_start, scene.frame_end + 1, max(1, scene.frame_step)))
        if not frames:
            raise ValueError(f"frame range {scene.frame_start}-{scene.frame_end}: no frames to render")
        self.warning = output_path(scene, frames[0])[1]
        folder = os.path.dirname(output_path(scene, frames[0])[0])
        if folder:
            os.makedirs(folder, exist_ok=True)
        self.client, self._close = cluster.connect(scheduler, timeout=timeout)
        self.scheduler = scheduler
        self.seconds = 0.0
        try:
            n_workers = len(self.client.scheduler_info()["workers"])
            if not self.settings.threads:
                self.settings.threads = cluster.local_threads(scheduler, n_workers)
            name = bpy.path.basename(bpy.data.filepath) or scene.name
            job = {"blend": bpy.data.filepath, "scene": scene.name,
                   "size": (r.resolution_x, r.resolution_y, r.resolution_percentage)}
            self.job = cluster.FrameJob(self.client, frames, lambda f: export_frame(scene, f, name=name),
                                        self.settings, lambda f: output_path(scene, f)[0], job=job)
        except BaseException:
            self._close()
            raise
        self.t0 = time.perf_counter()

    @property
    def finished(self):
        return self.job.finished

    @property
    def done(self):
        return self.job.done

    @property
    def total(self):
        return self.job.total

    def step(self, poll=0.05):
        return self.job.step(poll=poll)

    def cancel(self):
        self.job.cancel()

    def close(self):
        """The report (FrameJob.result()); the cluster closed, the frame restored."""
        try:
            report = self.job.result()
        finally:
            self._close()
            self.scene.frame_set(self.frame0)
        self.seconds = time.perf_counter() - self.t0
        return report

    def summary(self, report):
        n = len(report["written"])
        msg = (f"Illum: {n} of {len(report['frames'])} frames rendered on {self.scheduler} "
               f"({len(report['workers'])} workers) in {self.seconds:.1f}s")
        if report["written"]:
            msg += " → " + output_path(self.scene, report["written"][0])[0]
        return msg + (" [cancelled: the finished frames are written]" if report["cancelled"] else "")


def load_sequence(scene, report):
    """The written frames as the image sequence datablock "Illum Cluster" (Image Editor)."""
    if not report["written"]:
        return None
    first = min(report["written"])
    img = bpy.data.images.get("Illum Cluster")
    if img is not None:
        bpy.data.images.remove(img)
    img = bpy.data.images.load(output_path(scene, first)[0])
    img.name = "Illum Cluster"
    img.source = 'SEQUENCE'
    return img


class ILLUM_OT_render_animation_cluster(bpy.types.Operator):
    """Render the frame range on a Dask cluster (scheduler in the Illum add-on preferences),
    writing each frame to the Output path"""
    bl_idname = "illum.render_animation_cluster"
    bl_label = "Render Animation on Cluster"

    scheduler: bpy.props.StringProperty(
        name="Scheduler", default="", options={'SKIP_SAVE'},
        description="local:N or tcp://HOST:8786 (empty: the add-on preference)")
    timeout: bpy.props.FloatProperty(name="Connect Timeout", default=0.0, min=0.0, options={'SKIP_SAVE'},
                                     description="Seconds to wait for the scheduler (0: the add-on preference)")

    @classmethod
    def poll(cls, context):
        return context.scene is not None and hasattr(context.scene, "illum")

    def _start(self, context):
        prefs = preferences(context)
        scheduler = self.scheduler or (prefs.cluster_scheduler if prefs else PREFS_DEFAULT)
        timeout = self.timeout or (prefs.cluster_timeout if prefs else 10.0)
        try:
            job = ClusterAnimation(context.scene, scheduler.strip(), timeout)
        except Exception as exc:    # never let an exception reach Blender
            traceback.print_exc()
            self.report({'ERROR'}, f"Illum: {exc}" if isinstance(exc, ValueError)
                        else f"Illum: cluster render failed: {type(exc).__name__}: {exc}")
            return None
        if job.warning:
            self.report({'WARNING'}, f"Illum: {job.warning}")
        return job

    def _end(self, context, job, error=None):
        try:
            report = job.close()
        except Exception as exc:
            error = error or exc
            report = None
        if error is not None:
            traceback.print_exception(error)
            self.report({'ERROR'}, f"Illum: cluster render failed: {type(error).__name__}: {error}")
            return {'CANCELLED'}
        load_sequence(context.scene, report)
        self.report({'WARNING'} if report["cancelled"] else {'INFO'}, job.summary(report))
        return {'CANCELLED'} if report["cancelled"] else {'FINISHED'}

    def execute(self, context):
        job = self._start(context)
        if job is None:
            return {'CANCELLED'}
        try:
            while not job.finished:
                job.step(poll=0.2)
        except BaseException as exc:            # a task's error, or Ctrl-C in background mode
            if isinstance(exc, KeyboardInterrupt):
                job.cancel()
            else:
                return self._end(context, job, exc)
        return self._end(context, job)

    # -- modal: the UI stays live ------------------------------------------------
    def invoke(self, context, event):
        job = self._start(context)
        if job is None:
            return {'CANCELLED'}
        self._job = job
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, max(1, job.total))
        self._status(context, f"Illum cluster: {job.done}/{job.total} frames — Esc to cancel")
        return {'RUNNING_MODAL'}

    def _status(self, context, text):
        ws = getattr(context, "workspace", None)
        if ws is not None:
            ws.status_text_set(text)

    def _finish_modal(self, context, error=None):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        self._status(context, None)
        return self._end(context, self._job, error)

    def modal(self, context, event):
        job = self._job
        if event.type == 'ESC':
            job.cancel()
            return self._finish_modal(context)
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        try:
            job.step(poll=0.02)
        except Exception as exc:
            return self._finish_modal(context, exc)
        context.window_manager.progress_update(job.done)
        self._status(context, f"Illum cluster: {job.done}/{job.total} frames — Esc to cancel")
        if job.finished:
            return self._finish_modal(context)
        return {'RUNNING_MODAL'}


def draw_menu(self, context):
    if context.scene is not None and context.scene.render.engine == "ILLUM":
        self.layout.separator()
        self.layout.operator(ILLUM_OT_render_animation_cluster.bl_idname, icon='RENDER_ANIMATION')


_classes = (IllumAddonPreferences, ILLUM_OT_render_animation_cluster)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    menu = getattr(bpy.types, "TOPBAR_MT_render", None)
    if menu is not None:
        menu.append(draw_menu)


def unregister():
    menu = getattr(bpy.types, "TOPBAR_MT_render", None)
    if menu is not None:
        menu.remove(draw_menu)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
