"""The scene camera → ``engine.Camera`` (resolution, lens, DOF, shutter, border)."""
import numpy as np

from . import motion


def resolution(render):
    """Pixels after the resolution percentage, as Blender computes them."""
    pct = render.resolution_percentage
    return max(1, int(render.resolution_x * pct / 100)), max(1, int(render.resolution_y * pct / 100))


def focus_distance(cam_matrix, cam_data, depsgraph):
    """Cycles' focal distance: the focus object's depth along the view axis, or focus_distance."""
    dof = cam_data.dof
    fobj = dof.focus_object
    if fobj is not None:
        try:
            fobj = fobj.evaluated_get(depsgraph)
        except (AttributeError, RuntimeError):
            pass
        pos = np.array(fobj.matrix_world.translation, np.float64)
        cm = np.asarray(cam_matrix, np.float64)
        view = -cm[:3, 2] / max(np.linalg.norm(cm[:3, 2]), 1e-300)
        return float(abs(np.dot(view, pos - cm[:3, 3])))
    return float(dof.focus_distance)


def export_camera(engine, depsgraph, scene, width=None, height=None):
    """``engine.Camera`` of ``scene.camera`` (evaluated); raises ValueError without one."""
    render = scene.render
    W, H = resolution(render)
    if width is not None:
        W, H = int(width), int(height)
    cam_obj = scene.camera
    if cam_obj is None:
        raise ValueError("the scene has no active camera")
    cam_obj = cam_obj.evaluated_get(depsgraph)
    m = np.array(cam_obj.matrix_world, np.float64)
    c = cam_obj.data
    kw = dict(width=W, height=H, matrix=m,
              pixel_aspect=float(render.pixel_aspect_x) / float(render.pixel_aspect_y))
    if cam_obj.type == "CAMERA":
        kind = 1 if c.type == "ORTHO" else 0
        kw.update(kind=kind, lens_mm=float(c.lens), sensor_width=float(c.sensor_width),
                  sensor_height=float(c.sensor_height), sensor_fit=c.sensor_fit,
                  ortho_scale=float(c.ortho_scale), shift_x=float(c.shift_x),
                  shift_y=float(c.shift_y), clip_start=float(c.clip_start),
                  clip_end=float(c.clip_end))
        if c.type == "PANO":
            raise ValueError(f"camera '{cam_obj.name}': panoramic cameras are not supported")
        dof = c.dof
        if dof.use_dof and dof.aperture_fstop > 0:
            kw.update(aperture_radius=float(c.lens) * 1e-3 / (2.0 * float(dof.aperture_fstop)),
                      focus_distance=max(focus_distance(m, c, depsgraph), 1e-6),
                      aperture_blades=int(dof.aperture_blades),
                      aperture_rotation=float(dof.aperture_rotation),
                      aperture_ratio=float(dof.aperture_ratio))
    if render.use_motion_blur:
        kw["shutter"] = motion.shutter_interval(scene)
    if render.use_border:
        kw["border"] = (float(render.border_min_x), float(render.border_min_y),
                        float(render.border_max_x), float(render.border_max_y))
    cam = engine.Camera(**kw)
    cam.validate()
    return cam
