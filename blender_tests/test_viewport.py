"""Viewport rendering (addon/viewport.py) in background mode.

The viewport's camera is rebuilt from a view's matrices; here the matrices are a scene
camera's own (``Object.calc_matrix_camera``, the projection Blender draws its camera view
with), so the rebuilt camera must shoot the same rays as the exported F12 camera — for
perspective and orthographic cameras, shifted, in landscape and portrait, with each sensor
fit.  The progressive job must end on exactly the image a direct render gives, keep the
viewport's latest estimate while running, survive being restarted mid-render and report
errors instead of raising them.  (Drawing through the ``gpu`` module needs a window: the
GUI test in test_addon.py covers the panels; view_draw itself is not run here.)
"""
import math
import time

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

import addon_helpers as H  # noqa: E402


def _rays(eng, cam, pts):
    from engine.camera import generate_rays, pack_camera
    c = pack_camera(cam)
    fx = np.array([p[0] for p in pts], np.float64)
    fy = np.array([p[1] for p in pts], np.float64)
    z = np.zeros(len(pts))
    o, d = generate_rays(c, fx, fy, z + 0.5, z + 0.5)[:2]
    return np.asarray(o), np.asarray(d)


CAMERAS = [
    ("persp_landscape", dict(type="PERSP", lens=35.0, shift_x=0.1, shift_y=-0.05), (64, 40), "AUTO"),
    ("persp_portrait", dict(type="PERSP", lens=50.0, shift_x=-0.2, shift_y=0.15), (30, 48), "AUTO"),
    ("persp_vertical_fit", dict(type="PERSP", lens=28.0, sensor_height=20.0, shift_y=0.1), (64, 40),
     "VERTICAL"),
    ("ortho", dict(type="ORTHO", ortho_scale=4.5, shift_x=0.25, shift_y=0.1), (50, 32), "AUTO"),
    ("ortho_portrait", dict(type="ORTHO", ortho_scale=3.0, shift_y=-0.2), (24, 40), "AUTO"),
]


@pytest.mark.parametrize("name,data,size,fit", CAMERAS, ids=[c[0] for c in CAMERAS])
def test_viewport_camera_shoots_the_scene_cameras_rays(name, data, size, fit, empty_scene):
    from addon import _vendor
    from addon.export.camera import export_camera
    from addon.viewport import camera_from_view
    eng = _vendor.load_engine()
    sc = empty_scene
    sc.render.resolution_x, sc.render.resolution_y = size
    cam = H.camera(location=(1.0, -5.0, 2.0), rotation=(math.radians(75), 0.0, math.radians(12)), **data)
    cam.data.sensor_fit = fit
    bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    W, H_ = size
    proj = cam.calc_matrix_camera(dg, x=W, y=H_)
    view = cam.matrix_world.inverted()
    vc = camera_from_view(eng, view, proj, W, H_)
    ref = export_camera(eng, dg, sc)
    pts = [(0.5, 0.5), (W - 0.5, 0.5), (0.5, H_ - 0.5), (W - 0.5, H_ - 0.5), (W / 2, H_ / 2), (3.25, 7.75)]
    o1, d1 = _rays(eng, vc, pts)
    o2, d2 = _rays(eng, ref, pts)
    np.testing.assert_allclose(d1, d2, atol=1e-6)
    np.testing.assert_allclose(o1, o2, atol=1e-5)


def test_degenerate_view_is_a_clear_error():
    from addon import _vendor
    from addon.viewport import camera_from_view
    with pytest.raises(ValueError, match="degenerate"):
        camera_from_view(_vendor.load_engine(), np.eye(4), np.zeros((4, 4)), 10, 10)


def _scene(empty_scene):
    sc = empty_scene
    H.camera(location=(0, -5, 1), rotation=(math.radians(80), 0, 0))
    H.cube()
    H.plane(size=3, location=(0, 0, -0.5))
    H.light("POINT", location=(2, -2, 3), energy=500.0)
    return sc


def _wait(job, timeout=300.0):
    t0 = time.perf_counter()
    while not job.done and job.error is None and time.perf_counter() - t0 < timeout:
        time.sleep(0.05)
    assert job.error is None, job.error
    assert job.done, f"viewport job not done after {timeout} s ({job.status})"


@pytest.mark.parametrize("mode", ["LOCAL", "PATH"])
def test_viewport_job_ends_on_the_direct_render(mode, empty_scene):
    """The job's last image is bit-identical to engine.render of the same scene and settings;
    a restart while it runs cancels the first render and the second one completes."""
    from addon import _vendor
    from addon.engine import job_settings, make_render_settings
    from addon.export import export_scene
    from addon.viewport import ViewportJob, camera_from_view
    if mode not in _vendor.available_modes():
        pytest.skip(f"{mode} is not built")
    eng = _vendor.load_engine()
    sc = _scene(empty_scene)
    sc.illum.mode = mode
    cam = sc.camera
    bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    W, H_ = 32, 24
    vc = camera_from_view(eng, cam.matrix_world.inverted(), cam.calc_matrix_camera(dg, x=W, y=H_), W, H_)
    scene = export_scene(dg, camera=vc, width=W, height=H_, motion_samples=1)
    d = job_settings(sc, False)
    d["samples"] = 8
    settings = make_render_settings(eng, d)
    redraws = []
    job = ViewportJob(eng, on_image=lambda: redraws.append(time.perf_counter()))
    job.start(scene, settings, "first")
    job.start(scene, settings, "second")          # restarted at once: the first is cancelled
    _wait(job)
    assert job.key == "second"
    version, img = job.latest()
    assert version >= 1 and redraws
    direct = eng.render(scene, settings).image
    assert np.array_equal(img, direct)
    assert np.isfinite(img).all() and img[..., :3].max() > 0.0
    job.stop()


def test_viewport_job_reports_errors_instead_of_raising(empty_scene):
    from addon import _vendor
    from addon.viewport import ViewportJob

    class Broken:
        def render(self, *a, **k):
            raise ValueError("mesh 'X': face 3 has a NaN vertex")

    job = ViewportJob(Broken())
    job.start(None, None, "k")
    t0 = time.perf_counter()
    while job.error is None and time.perf_counter() - t0 < 10:
        time.sleep(0.01)
    assert job.error == "ValueError: mesh 'X': face 3 has a NaN vertex"
    assert job.latest() == (0, None)
    job.stop()


def test_render_size_keeps_at_least_one_pixel():
    from addon.viewport import render_size
    assert render_size(1, 1, 50) == (1, 1)
    assert render_size(1920, 1080, 50) == (960, 540)
    assert render_size(7680, 4320, 100) == (7680, 4320)
    assert render_size(640, 360, 0) == (6, 4)          # clamped to 1 %


def test_every_illum_setting_tells_the_viewport(empty_scene):
    """Blender sends a viewport engine no depsgraph update for a Python-defined property:
    every Illum scene and material setting bumps viewport.generation() (a rendered viewport
    re-exports and redraws), its own update callback (Denoise's) still running."""
    from addon import properties, viewport
    sc = empty_scene
    g = viewport.generation()
    sc.illum.mode = "LOCAL"
    assert viewport.generation() == g + 1
    sc.illum.viewport_samples = 3
    assert viewport.generation() == g + 2
    mat = bpy.data.materials.new("M")
    mat.illum.kd = (0.1, 0.2, 0.3)
    assert viewport.generation() == g + 3
    sc.illum.denoise = True               # has its own update: the compositor's Denoise node
    assert viewport.generation() == g + 4
    tree = getattr(sc, "compositing_node_group", None) or getattr(sc, "node_tree", None)
    assert tree is not None and any(n.type == "DENOISE" for n in tree.nodes)     # Denoise's own update ran
    for cls in (properties.IllumSceneSettings, properties.IllumMaterialSettings):
        for name, prop in cls.__annotations__.items():
            assert "update" in prop.keywords, (cls.__name__, name)
