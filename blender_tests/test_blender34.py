"""The add-on in the Blender 3.4 binary (Debian's blender, Python 3.11, python3-numba).

Runs ``blender -b --factory-startup`` with the repository on sys.path, registers
the add-on and renders frame 1 with ``-E ILLUM``.  The first run compiles the
numba kernels for numba 0.56 (about ten minutes on 2 cores since the two-level
accel; up to 30 min allowed); later runs use
its own cache folder (~/.cache/illum/numba-blender34), about 15 s.
"""
import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BLENDER = shutil.which("blender") or "/usr/bin/blender"
pytestmark = pytest.mark.skipif(not os.path.exists(BLENDER),
                                reason="no Blender binary at /usr/bin/blender (apt install blender)")

SETUP = f"""
import sys
sys.path.insert(0, {ROOT!r})
import bpy, addon
addon.register(); addon.unregister(); addon.register()
sc = bpy.context.scene
sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 32, 24, 100
sc.illum.mode = 'PREVIEW'; sc.illum.samples = 2
sc.view_layers[0].use_pass_z = True; sc.view_layers[0].use_pass_normal = True
sc.render.image_settings.file_format = 'OPEN_EXR_MULTILAYER'
"""


def test_render_in_blender_34(tmp_path):
    out = tmp_path / "frame_"
    cmd = [BLENDER, "-b", "--factory-startup", "--python-expr", SETUP,
           "-E", "ILLUM", "-o", str(out) + "####", "-F", "OPEN_EXR_MULTILAYER", "-f", "1"]
    # numba 0.56 and the venv's numba share cache file names in engine/__pycache__ and
    # evict each other's entries: give the binary its own cache folder.
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "illum", "numba-blender34"))
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, env=env)
    log = p.stdout + p.stderr
    path = tmp_path / "frame_0001.exr"
    assert path.exists(), log[-3000:]
    assert "Traceback" not in log and "Error" not in log.replace("ERROR_", ""), log[-3000:]
    OpenEXR = pytest.importorskip("OpenEXR", reason="OpenEXR (pip) reads the multilayer EXR back")
    import numpy as np
    f = OpenEXR.File(str(path))
    ch = f.channels()
    assert {"ViewLayer.Combined", "ViewLayer.Depth.Z", "ViewLayer.Normal.X"} <= set(ch), set(ch)
    rgba = np.asarray(ch["ViewLayer.Combined"].pixels)
    assert rgba.shape == (24, 32, 4) and np.isfinite(rgba).all() and rgba[..., :3].max() > 0.01
    assert np.isfinite(np.asarray(ch["ViewLayer.Depth.Z"].pixels)).all()
