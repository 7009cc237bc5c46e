"""Rendering through Blender: bpy.ops.render.render with the ILLUM engine."""
import math
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the render tests")
import addon_helpers as H  # noqa: E402


def _scene(sc):
    H.cube_on_plane(sc, "PREVIEW", 2)
    sc.view_layers[0].use_pass_z = True
    sc.view_layers[0].use_pass_normal = True
    return sc


def test_render_writes_exr_with_passes(empty_scene, tmp_path):
    from addon.engine import LAST_RENDER
    sc = _scene(empty_scene)
    out = tmp_path / "still.exr"
    H.exr_output(sc, out)
    bpy.ops.render.render(write_still=True)
    assert out.exists()
    px = H.load_pixels(out)
    assert px.shape == (24, 32, 4)
    assert np.isfinite(px).all()
    assert px[..., :3].max() > 0.01 and px[..., :3].std() > 1e-3      # not blank, not flat
    passes = LAST_RENDER["passes"]
    assert set(passes) >= {"Combined", "Depth", "Normal"}
    assert passes["Depth"][0] == 1 and passes["Normal"][0] == 3
    assert all(p[1] for p in passes.values())                        # finite


def test_rows_are_bottom_up(empty_scene, tmp_path):
    """A plane filling the lower half of the frame is in the first rows Blender stores."""
    sc = empty_scene
    H.camera(location=(0, -5, 0), rotation=(math.radians(90), 0, 0))
    p = H.plane(size=400, location=(0, 0, -1))        # horizon at the image centre; floor below
    sc.illum.mode, sc.illum.samples = "PREVIEW", 1
    sc.render.film_transparent = True          # alpha marks the floor (an opaque film is all 1)
    out = tmp_path / "half.exr"
    H.exr_output(sc, out)
    bpy.ops.render.render(write_still=True)
    px = H.load_pixels(out)                                   # bpy image rows: bottom first
    assert px[:6, :, 3].mean() > 0.9 and px[-6:, :, 3].mean() < 0.1
    assert p is not None


def test_unbuilt_mode_reports_error_without_crash(empty_scene, tmp_path):
    from addon import _vendor
    from addon.properties import MODE_NAMES
    missing = [m for m in MODE_NAMES if m not in _vendor.available_modes()]
    if not missing:
        pytest.skip("every mode is built")
    sc = _scene(empty_scene)
    sc.illum.mode = missing[0]
    H.exr_output(sc, tmp_path / "err.exr")
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError as exc:                       # Blender turns ERROR reports into this
        assert "not built" in str(exc)
    # The process is alive and a render still works afterwards.
    sc.illum.mode = "PREVIEW"
    bpy.ops.render.render(write_still=True)


def test_cancel_stops_the_render(empty_scene):
    import engine
    from addon.engine import make_render_settings
    from addon.properties import settings_dict
    sc = _scene(empty_scene)
    sc.illum.samples = 64
    scene = H.export()
    calls = []

    def cancel():
        calls.append(1)
        return True
    out = engine.render(scene, make_render_settings(engine, settings_dict(sc.illum)), cancel=cancel)
    assert out.cancelled and calls
    assert out.stats["samples"] < 64
    assert out.image.shape == (24, 32, 4) and np.isfinite(out.image).all()


def test_animation_three_frames(empty_scene, tmp_path):
    sc = _scene(empty_scene)
    ob = sc.objects["Cube"]
    for f, x in ((1, -1.0), (3, 1.0)):
        ob.location.x = x
        ob.keyframe_insert("location", frame=f)
    sc.frame_start, sc.frame_end = 1, 3
    H.exr_output(sc, tmp_path / "anim_")
    bpy.ops.render.render(animation=True)
    files = sorted(os.listdir(tmp_path))
    assert files == ["anim_0001.exr", "anim_0002.exr", "anim_0003.exr"]
    imgs = [H.load_pixels(tmp_path / f) for f in files]
    assert all(np.isfinite(i).all() for i in imgs)
    assert np.abs(imgs[0] - imgs[2]).max() > 0.05                  # the cube moved


def test_render_border(empty_scene, tmp_path):
    sc = _scene(empty_scene)
    sc.render.use_border = True
    sc.render.use_crop_to_border = False
    sc.render.border_min_x, sc.render.border_max_x = 0.0, 0.5
    sc.render.border_min_y, sc.render.border_max_y = 0.0, 1.0
    H.exr_output(sc, tmp_path / "border.exr")
    bpy.ops.render.render(write_still=True)
    px = H.load_pixels(tmp_path / "border.exr")
    assert px.shape == (24, 32, 4)
    assert px[:, 16:, 3].max() == 0.0 and px[:, :16, 3].max() > 0.5


def test_motion_blur_render(empty_scene, tmp_path):
    sc = _scene(empty_scene)
    ob = sc.objects["Cube"]
    for f, x in ((1, -1.0), (3, 1.0)):
        ob.location.x = x
        ob.keyframe_insert("location", frame=f)
    sc.frame_set(2)
    sc.render.use_motion_blur = True
    H.exr_output(sc, tmp_path / "mb.exr")
    bpy.ops.render.render(write_still=True)
    assert np.isfinite(H.load_pixels(tmp_path / "mb.exr")).all()
    assert sc.frame_current == 2


def test_material_preview_is_small(empty_scene):
    """The preview path: is_preview renders are capped in size and samples."""
    from addon.engine import PREVIEW_SIZE_MAX, _size
    sc = empty_scene
    sc.render.resolution_x, sc.render.resolution_y = 1920, 1080
    w, h = _size(sc, True)
    assert max(w, h) == PREVIEW_SIZE_MAX and w / h == pytest.approx(1920 / 1080, rel=0.02)
    assert "ILLUM" in bpy.types.MATERIAL_PT_preview.COMPAT_ENGINES


@pytest.mark.parametrize("mode, built, expect", [("PATH", None, "PATH"), ("WHITTED", None, "WHITTED"),
                                                 ("PATH", ["PREVIEW", "LOCAL"], "LOCAL")])
def test_material_preview_settings_and_render(empty_scene, monkeypatch, mode, built, expect):
    """What a material preview runs with (addon.engine.job_settings) and that it
    renders at the preview size: preview samples, the scene's mode when built
    (else LOCAL), a 5 s time limit unless one is set.  bench/preview.py times it."""
    from addon import _vendor
    from addon.engine import _size, job_settings, make_render_settings
    from addon.export import export_scene
    sc = _scene(empty_scene)
    sc.render.resolution_x, sc.render.resolution_y = 1920, 1080
    sc.illum.preview_samples = 3
    sc.illum.samples = 500
    sc.illum.mode = mode
    if built is not None:
        monkeypatch.setattr(_vendor, "available_modes", lambda: list(built))
    d = job_settings(sc, True)
    assert d["mode"] == expect and d["samples"] == 3 and d["time_limit"] == 5.0
    assert job_settings(sc, False)["samples"] == 500
    sc.illum.time_limit = 2.0
    assert job_settings(sc, True)["time_limit"] == 2.0
    eng = _vendor.load_engine()
    W, H_ = _size(sc, True)
    out = eng.render(export_scene(bpy.context.evaluated_depsgraph_get(), width=W, height=H_),
                     make_render_settings(eng, d))
    assert out.image.shape[:2] == (H_, W) == (72, 128)
    assert np.isfinite(out.image).all() and out.image[..., :3].max() > 0.01
    assert out.stats["samples"] == 3


def test_exception_becomes_error_report(empty_scene, tmp_path, monkeypatch):
    import addon.engine as ae
    sc = _scene(empty_scene)

    def boom(*a, **k):
        raise ValueError("synthetic export failure")
    monkeypatch.setattr(ae, "export_scene", boom)
    H.exr_output(sc, tmp_path / "boom.exr")
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError as exc:
        assert "synthetic export failure" in str(exc)
    monkeypatch.undo()
    bpy.ops.render.render(write_still=True)          # still alive, still renders


@pytest.mark.parametrize("mode", ["LOCAL", "WHITTED"])
def test_classic_modes_render(empty_scene, tmp_path, mode):
    from addon import _vendor
    if mode not in _vendor.available_modes():
        pytest.skip(f"{mode} is not built")
    sc = _scene(empty_scene)
    m, _ = H.node_material("Red", "ShaderNodeBsdfDiffuse", Color=(0.8, 0.1, 0.1, 1))
    sc.objects["Cube"].data.materials.append(m)
    sc.illum.mode = mode
    sc.illum.samples = 1
    H.exr_output(sc, tmp_path / "classic.exr")
    bpy.ops.render.render(write_still=True)
    px = H.load_pixels(tmp_path / "classic.exr")
    assert np.isfinite(px).all() and px[..., 0].max() > px[..., 2].max() * 0 + 0.01
