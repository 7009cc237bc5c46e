"""Viewport rendering in Blender 3.4's GUI on a virtual display (xvfb).

The factory startup scene (cube, light, camera) with Illum; the 3D viewport is switched to
Rendered shading in the camera view, PREVIEW: the job renders and view_draw draws it (the
area's screenshot differs from the Solid one); then the cube is moved (a depsgraph update:
a new export and render, a different image), the mode is changed to LOCAL (a new render),
and the view is orbited (a new camera, the exported scene reused) — each render finite and
not black, and no traceback in Blender's console.  (That the viewport's camera shoots the
scene camera's rays is test_viewport.py's; the camera view's frame is not cropped out and
compared with F12 here.)

It runs after test_blender34.py (conftest.py), whose renders leave numba 0.56's kernels
compiled in the shared cache: a cold compile in the viewport's thread would take minutes
on 2 cores (the first-render problem issue #18 names; not solved here).
"""
import json
import os
import subprocess

import numpy as np
import pytest

from test_blender34 import BLENDER, ROOT, XVFB_RUN, _env

SCRIPT = f"""
import json, os, sys, time
sys.path.insert(0, {ROOT!r})
import bpy, addon
import numpy as np
from addon import viewport as vp
out = sys.argv[sys.argv.index("--") + 1]
addon.register()
sc = bpy.context.scene
sc.render.engine = 'ILLUM'
sc.illum.mode = 'PREVIEW'
sc.illum.viewport_samples = 4
sc.illum.viewport_resolution = 50
win = bpy.context.window_manager.windows[0]
area = max((a for a in win.screen.areas if a.type == 'VIEW_3D'), key=lambda a: a.width * a.height)
space = area.spaces[0]
rv3d = space.region_3d
rv3d.view_perspective = 'CAMERA'
st = dict(step=0, t0=time.time(), shots=[], renders=[], wait=0)
def shot(name):
    path = os.path.join(out, name + ".png")
    region = next(r for r in area.regions if r.type == 'WINDOW')
    with bpy.context.temp_override(window=win, area=area, region=region):
        bpy.ops.screen.screenshot_area(filepath=path)
    st["shots"].append(path)
def finish(ok, why=""):
    print("VIEWPORT_RESULT " + json.dumps(dict(ok=ok, why=why, shots=st["shots"], renders=st["renders"],
                                               starts=vp.LAST.get("starts"), draws=vp.LAST.get("draws"),
                                               status=getattr(vp.LAST.get("job"), "status", None),
                                               seconds=time.time() - st["t0"])), flush=True)
    os._exit(0)
def job_done(tag):
    job = vp.LAST.get("job")
    if vp.LAST.get("starts", 0) <= st.get("starts_before", 0):
        return False                     # the edit has not restarted the render yet
    if job is None or not job.done:
        if job is not None and job.error:
            finish(False, tag + ": " + job.error)
        return False
    v, img = job.latest()
    np.save(os.path.join(out, tag + ".npy"), img)
    st["renders"].append(dict(tag=tag, version=v, shape=list(img.shape), finite=bool(np.isfinite(img).all()),
                              max=float(img[..., :3].max()), mean=float(img[..., :3].mean()),
                              starts=vp.LAST.get("starts")))
    return True
def step():
    try:
        if time.time() - st["t0"] > 600:
            finish(False, "timed out at step %d" % st["step"])
        s = st["step"]
        if s == 0:
            shot("solid")
            space.shading.type = 'RENDERED'
            st["step"] = 1
            return 0.5
        if s in (1, 3, 5, 7):
            tag = {{1: "camera_preview", 3: "moved", 5: "local", 7: "orbit"}}[s]
            if not job_done(tag):
                return 0.3
            st["starts_before"] = vp.LAST.get("starts", 0)
            area.tag_redraw()
            st["step"] += 1
            return 1.0            # a redraw with the finished image before the screenshot
        if s == 2:
            shot("rendered")
            bpy.data.objects["Cube"].location.x += 0.6
            st["step"] = 3
            return 0.5
        if s == 4:
            sc.illum.mode = 'LOCAL'
            st["step"] = 5
            return 0.5
        if s == 6:
            rv3d.view_perspective = 'PERSP'
            rv3d.view_rotation.rotate(__import__("mathutils").Euler((0.0, 0.0, 0.4)))
            area.tag_redraw()
            st["step"] = 7
            return 0.5
        if s == 8:
            finish(True)
    except Exception as exc:
        import traceback
        traceback.print_exc()
        finish(False, repr(exc))
    return 0.3
bpy.app.timers.register(step, first_interval=2.0)
"""


@pytest.mark.skipif(XVFB_RUN is None or not os.path.exists(BLENDER),
                    reason="needs Debian's Blender 3.4 and xvfb-run (apt install blender xvfb)")
def test_rendered_viewport_in_blender_34(tmp_path):
    p = subprocess.run([XVFB_RUN, "-a", "-s", "-screen 0 1280x800x24", BLENDER, "--factory-startup",
                        "--python-expr", SCRIPT, "--", str(tmp_path)],
                       capture_output=True, text=True, timeout=900, env=_env())
    log = p.stdout + p.stderr
    line = next((ln for ln in log.splitlines() if ln.startswith("VIEWPORT_RESULT ")), None)
    assert line is not None, log[-3000:]
    res = json.loads(line[len("VIEWPORT_RESULT "):])
    assert res["ok"], (res, log[-3000:])
    assert "Traceback" not in log, log[-3000:]
    tags = [r["tag"] for r in res["renders"]]
    assert tags == ["camera_preview", "moved", "local", "orbit"], res
    for r in res["renders"]:
        assert r["finite"] and r["max"] > 0.01, r
    starts = [r["starts"] for r in res["renders"]]
    assert starts == sorted(starts) and len(set(starts)) == 4, starts     # each edit: a new render
    assert res["draws"] and res["draws"] >= 4, res
    imgs = {t: np.load(tmp_path / f"{t}.npy") for t in tags}
    assert not np.array_equal(imgs["camera_preview"], imgs["moved"])     # the moved cube shows
    assert not np.array_equal(imgs["moved"], imgs["local"])              # the mode changed
    assert not np.array_equal(imgs["moved"], imgs["orbit"])
    from PIL import Image
    solid = np.asarray(Image.open(tmp_path / "solid.png").convert("RGB"), np.float64)
    rendered = np.asarray(Image.open(tmp_path / "rendered.png").convert("RGB"), np.float64)
    assert solid.shape == rendered.shape
    assert np.abs(solid - rendered).mean() > 5.0      # view_draw drew the render, not Solid shading
