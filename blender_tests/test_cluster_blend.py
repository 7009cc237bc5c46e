"""An animated scene through `illum render SCENE --frames … --cluster local:2`: the client
exports every frame with bpy, the worker processes (no bpy imported there) render it, and
each frame equals `illum render SCENE -f N` on this machine bit for bit."""
import os

import numpy as np
import pytest

pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")
pytest.importorskip("dask.distributed", reason="the [cluster] extra (dask[distributed]) is not installed")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "scenes", "motion_blur.py")      # a cube keyframed across frames 1-3


def test_animated_builder_on_a_local_cluster(tmp_path):
    from engine.cli import main
    from engine.imageio import read_exr
    common = ["--width", "32", "--height", "24", "--mode", "PREVIEW", "--samples", "2", "-q"]
    # the local renders first: their kernels are compiled once, and the workers load them
    for f in (1, 2, 3):
        assert main(["render", SCENE, "-f", str(f), "-o", str(tmp_path / f"l_{f}.exr")] + common) == 0
    rc = main(["render", SCENE, "--frames", "1-3", "--cluster", "local:2", "-o", str(tmp_path / "c_#.exr")]
              + common)
    assert rc == 0
    images = []
    for f in (1, 2, 3):
        img, ref = read_exr(tmp_path / f"c_{f}.exr")[0], read_exr(tmp_path / f"l_{f}.exr")[0]
        assert np.array_equal(img, ref), (f, float(np.abs(img - ref).max()))
        images.append(img)
    assert not np.array_equal(images[0], images[2])        # the cube moved: frames were exported apart
