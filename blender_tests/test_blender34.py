"""The add-on in the Blender 3.4 binary (Debian's blender, Python 3.11, python3-numba).

Runs ``blender -b --factory-startup`` with the repository on sys.path, registers
the add-on and renders frame 1 with ``-E ILLUM``.  The first run compiles the
numba kernels for numba 0.56 (about seven minutes on one core; up to 30 min
allowed); later runs use its own cache folder (~/.cache/illum/numba-blender34),
about 15 s.  The render starts in the background as soon as the session's
tests are collected and the test runs last (conftest.py), so the compile
overlaps the rest of the suite.
"""
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BLENDER = shutil.which("blender") or "/usr/bin/blender"
pytestmark = pytest.mark.skipif(not os.path.exists(BLENDER),
                                reason="no Blender binary at /usr/bin/blender (apt install blender)")
LIMIT_S = 1800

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


_RUN = {}


def _env():
    # numba 0.56 and the venv's numba share cache file names in engine/__pycache__ and
    # evict each other's entries: give the binary its own cache folder.
    return dict(os.environ, NUMBA_CACHE_DIR=os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "illum", "numba-blender34"))


def start():
    """Start the render in the background (conftest.py calls this when the
    collected session includes this test, so that the cold numba 0.56 compile
    runs beside the rest of the suite; the test itself then runs last)."""
    if "proc" in _RUN or not os.path.exists(BLENDER):
        return
    out = tempfile.mkdtemp(prefix="illum-blender34-")
    cmd = [BLENDER, "-b", "--factory-startup", "--python-expr", SETUP,
           "-E", "ILLUM", "-o", os.path.join(out, "frame_####"), "-F", "OPEN_EXR_MULTILAYER", "-f", "1"]
    _RUN.update(out=out, started=time.monotonic(),
                proc=subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                      env=_env()))


def stop():
    """Kill a render still running when the session ends (conftest.py)."""
    proc = _RUN.get("proc")
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.communicate()
    if "out" in _RUN:
        shutil.rmtree(_RUN["out"], ignore_errors=True)


def test_render_in_blender_34():
    start()
    proc = _RUN["proc"]
    try:
        log, _ = proc.communicate(timeout=max(1.0, LIMIT_S - (time.monotonic() - _RUN["started"])))
    except subprocess.TimeoutExpired:
        proc.kill()
        log = proc.communicate()[0]
        pytest.fail(f"Blender 3.4 render still running after {LIMIT_S} s:\n{log[-3000:]}")
    path = pathlib.Path(_RUN["out"]) / "frame_0001.exr"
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


CATALOGUE = f"""
import sys, time
sys.path.insert(0, {ROOT!r})
import bpy, addon
import numpy as np
from scenes import catalogue
addon.register()
out = sys.argv[sys.argv.index("--") + 1]
for name in catalogue.SCENES:
    for mode in catalogue.MODES[name]:
        sc = catalogue.build(name)
        sc.render.engine = 'ILLUM'
        sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 48, 36, 100
        sc.illum.mode = mode
        sc.illum.samples = 4
        sc.render.image_settings.file_format = 'OPEN_EXR'
        sc.render.filepath = f"{{out}}/{{name}}_{{mode}}.exr"
        t = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        print(f"CATALOGUE {{name}} {{mode}} {{time.perf_counter() - t:.1f}} s", flush=True)
"""


@pytest.mark.slow
def test_catalogue_in_blender_34(tmp_path):
    """Every catalogue scene in every mode it is meant for, built and rendered
    by the Blender 3.4 binary (48 x 36 px, 4 samples).  Slow: the first run
    compiles every mode for numba 0.56 (about an hour on one core)."""
    from scenes import catalogue
    p = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-expr", CATALOGUE, "--", str(tmp_path)],
                       capture_output=True, text=True, timeout=3 * LIMIT_S, env=_env())
    log = p.stdout + p.stderr
    assert "Traceback" not in log, log[-3000:]
    import numpy as np
    from engine.imageio import read_exr
    for name, modes in catalogue.MODES.items():
        for mode in modes:
            path = tmp_path / f"{name}_{mode}.exr"
            assert path.exists(), (name, mode, log[-3000:])
            rgba = read_exr(path)[0]
            assert rgba.shape[:2] == (36, 48) and np.isfinite(rgba).all(), (name, mode)
            assert rgba[..., :3].max() > 1e-3, (name, mode, "black image")
