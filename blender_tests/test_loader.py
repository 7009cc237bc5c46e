"""addon.loader: .blend files and scenes/*.py builders → engine.Scene + settings."""
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the loader tests")

BUILDER = os.path.join(os.path.dirname(__file__), "data", "tiny_builder.py")


def test_builder(addon):
    from addon.loader import load_scene
    scene, settings = load_scene(BUILDER)
    assert scene.triangle_count == 1 and scene.lights.count == 1
    assert scene.lights.power[0] == pytest.approx(2.5)
    assert (scene.camera.width, scene.camera.height) == (32, 24)
    assert settings["mode"] == "PREVIEW" and settings["samples"] == 3


def test_blend_file_and_overrides(addon, tmp_path):
    from addon.loader import load_scene
    load_scene(BUILDER)
    bpy.context.scene.illum.samples = 9
    path = tmp_path / "tiny.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene, settings = load_scene(path, frame=1, width=16, height=8)
    np.testing.assert_allclose(scene.vertices.max(0), (1, 1, 0))
    assert (scene.camera.width, scene.camera.height) == (16, 8)
    assert settings["samples"] == 9


def test_loaded_scene_renders(addon):
    import engine
    from addon.engine import make_render_settings
    from addon.loader import load_scene
    scene, settings = load_scene(BUILDER)
    out = engine.render(scene, make_render_settings(engine, settings))
    assert out.image.shape == (24, 32, 4) and np.isfinite(out.image).all()
    assert out.image[..., 3].max() > 0.5


def test_wrong_extension(addon):
    from addon.loader import load_scene
    with pytest.raises(ValueError):
        load_scene("scene.obj")
