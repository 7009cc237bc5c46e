"""Render > "Render Animation on Cluster" (addon/cluster_ops.py) with bpy 5.0 in background
mode, on a local cluster of 2 worker processes: every frame of an animated scene lands at
Blender's Output path and equals ``engine.render`` of that frame on this machine bit for
bit; cancelling keeps the finished frames and writes no other; a missing Dask and an
unreachable scheduler are ERROR reports that say what to do."""
import os
import sys

import numpy as np
import pytest

pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")
pytest.importorskip("dask.distributed", reason="the [cluster] extra (dask[distributed]) is not installed")

import bpy                                              # noqa: E402

from addon_helpers import camera, cube, light, plane   # noqa: E402


@pytest.fixture
def animated(empty_scene, tmp_path):
    """A cube moving 0.5 m along x per frame over a floor, frames 1-3, 24 x 18 PREVIEW,
    written to tmp_path/shot_##.exr."""
    sc = empty_scene
    sc.render.resolution_x, sc.render.resolution_y = 24, 18
    sc.illum.mode, sc.illum.samples = "PREVIEW", 2
    plane("Floor", size=6.0)
    ob = cube("Cube", 1.0, (-0.5, 0.0, 0.5))
    ob.keyframe_insert("location", index=0, frame=1)
    ob.location.x = 0.5
    ob.keyframe_insert("location", index=0, frame=3)
    camera((0.0, -5.0, 2.0), (1.2, 0.0, 0.0))
    light("POINT", (1.0, -2.0, 3.0), energy=500.0)
    sc.frame_start, sc.frame_end, sc.frame_current = 1, 3, 2
    sc.render.image_settings.file_format = "OPEN_EXR"
    sc.render.filepath = str(tmp_path / "shot_##")
    return sc


def local_render(sc, f):
    """What an F12 render of frame ``f`` computes, on this machine."""
    import engine
    from addon.engine import job_settings, make_render_settings
    from addon.loader import export_frame
    return engine.render(export_frame(sc, f), make_render_settings(engine, job_settings(sc, False))).image


def test_operator_frames_equal_local_renders(animated, tmp_path):
    from engine.imageio import read_exr
    sc = animated
    refs = {f: local_render(sc, f) for f in (1, 2, 3)}     # compiles here; the workers load the kernels
    sc.frame_set(2)
    assert bpy.ops.illum.render_animation_cluster(scheduler="local:2") == {'FINISHED'}
    assert sc.frame_current == 2                            # the user's frame is put back
    for f in (1, 2, 3):
        path = tmp_path / f"shot_{f:02d}.exr"
        assert path.exists() and (tmp_path / f"shot_{f:02d}.exr.illum.json").exists(), sorted(os.listdir(tmp_path))
        img = read_exr(path)[0]
        assert np.array_equal(img, refs[f]), (f, float(np.abs(img - refs[f]).max()))
    assert not np.array_equal(refs[1], refs[3])             # the cube moved: each frame was exported
    seq = bpy.data.images["Illum Cluster"]
    assert seq.source == 'SEQUENCE' and bpy.path.abspath(seq.filepath) == str(tmp_path / "shot_01.exr")


def test_cancel_keeps_finished_frames(animated, tmp_path):
    """What Esc does in the modal operator: ``ClusterAnimation.cancel()`` after the first
    frame came back (6 frames, at most 4 in flight on 2 workers)."""
    from addon.cluster_ops import ClusterAnimation
    sc = animated
    sc.frame_end = 6
    job = ClusterAnimation(sc, "local:2")
    written = []
    while not written:
        assert not job.finished
        written += job.step(poll=0.5)
    job.cancel()
    report = job.close()
    assert report["cancelled"] and sorted(report["written"]) == sorted(written)
    assert 1 <= len(written) < 6
    names = sorted(os.listdir(tmp_path))
    assert names == sorted([f"shot_{f:02d}.exr" for f in written] + [f"shot_{f:02d}.exr.illum.json" for f in written])


def test_errors_are_reports(animated, monkeypatch):
    with pytest.raises(RuntimeError, match="cannot reach the scheduler"):
        bpy.ops.illum.render_animation_cluster(scheduler="tcp://127.0.0.1:9", timeout=2.0)
    with pytest.raises(RuntimeError, match="expected local:N"):
        bpy.ops.illum.render_animation_cluster(scheduler="local:zero")
    # Dask not installed: every dask import fails as it would there
    for name in [m for m in sys.modules if m == "dask" or m.startswith("dask.")]:
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(RuntimeError, match=r"needs Dask distributed: install illum's \[cluster\] extra"):
        bpy.ops.illum.render_animation_cluster(scheduler="local:2")
