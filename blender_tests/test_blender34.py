"""The add-on in the Blender 3.4 binary (Debian's blender, Python 3.11, python3-numba).

Runs ``blender -b --factory-startup`` with the repository on sys.path, registers
the add-on and renders frame 1 with ``-E ILLUM``.  The first run compiles the
numba kernels for numba 0.56 (about 20 s a mode: there every helper is its own
function, engine/_jit.py; up to 30 min allowed); later runs use its own cache
folder (~/.cache/illum/numba-blender34).  The smoke render starts in the
background as soon as the session's tests are collected and this file's tests
run last (conftest.py), so its compile overlaps the rest of the suite.  Then
the GUI test, and every catalogue scene in every mode it is meant for
(about 3 min cold for the whole catalogue).
"""
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import pytest

import background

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
    # Named by the engine's sources (engine/_cache.py): numba validates a cache only against
    # the defining file, so a folder kept across edits would serve stale kernels.
    from engine._cache import source_hash
    return dict(os.environ, NUMBA_CACHE_DIR=os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "illum",
        "numba-blender34-" + source_hash()))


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
    """Kill the background run if it still runs when the session ends (conftest.py)."""
    background.stop(_RUN, "out")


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


XVFB_RUN = shutil.which("xvfb-run")

XDOTOOL = shutil.which("xdotool")

# Runs inside the Blender 3.4 GUI (on a virtual X display): every Illum panel's
# draw() records itself; a timer walks the Properties editor through the render
# tab in every mode and the output, view layer, world, object, light, camera and
# material tabs (the material tab starts Blender's material preview, rendered by
# Illum), then renders with F12's operator and saves the result.  Then a second
# F12 render of a million samples, and 3 s into it a real Esc key press
# (xdotool, through X like a user's key) into the render window: the time from
# the key to Blender's render_cancel handler is recorded.
GUI = f"""
import json, os, subprocess, sys, time
sys.path.insert(0, {ROOT!r})
import bpy, addon
from addon import engine as ae
out = sys.argv[sys.argv.index("--") + 1]
addon.register()
panels = [c for c in bpy.types.Panel.__subclasses__() if c.__module__.startswith("addon")]
addon.unregister()
drawn = set()
def recording(orig, name):
    def draw(self, context):
        drawn.add(name)
        return orig(self, context)
    return draw
for c in panels:
    c.draw = recording(c.draw, c.__name__)
addon.register()
sc = bpy.context.scene
sc.render.engine = 'ILLUM'
sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 48, 100
sc.render.image_settings.file_format = 'OPEN_EXR'
steps = [(m, "RENDER") for m in ("LOCAL", "WHITTED", "DISTRIBUTED", "RADIOSITY", "HYBRID", "PATH", "AUTO",
                                 "PREVIEW")]
steps += [("Cube", "OUTPUT"), ("Cube", "VIEW_LAYER"), ("Cube", "WORLD"), ("Light", "OBJECT"),
          ("Light", "DATA"), ("Camera", "DATA"), ("Cube", "MATERIAL")]
st = dict(i=0, pending=None, wait=0, rendered=False, preview=False, t0=time.time(), contexts=[],
          esc=None, started=None, cancelled=None, esc_render=None)
@bpy.app.handlers.persistent
def done(*_):
    st["rendered"] = True
@bpy.app.handlers.persistent
def started(*_):
    st["started"] = time.time()
@bpy.app.handlers.persistent
def cancelled(*_):
    st["cancelled"] = time.time()
bpy.app.handlers.render_complete.append(done)
bpy.app.handlers.render_init.append(started)
bpy.app.handlers.render_cancel.append(cancelled)
def finish(ok, why=""):
    res = dict(ok=ok, why=why, drawn=sorted(drawn), panels=sorted(c.__name__ for c in panels),
               preview=st["preview"], rendered=st["rendered"], contexts=st["contexts"],
               seconds=time.time() - st["t0"], esc_render=st["esc_render"], catalogue=cat["done"],
               esc_to_cancel=(st["cancelled"] - st["esc"]) if st["cancelled"] and st["esc"] else None)
    print("GUI_RESULT " + json.dumps(res), flush=True)
    os._exit(0)
def guarded(step, what):
    # A timer function: step() with any exception, or the time limit, ending the run.
    def timer():
        if time.time() - st["t0"] > 840:
            finish(False, "timed out " + what)
        try:
            return step()
        except Exception as exc:
            import traceback
            traceback.print_exc()
            finish(False, repr(exc))
    return timer
def step():
    win = bpy.context.window_manager.windows[0]
    area = next(a for a in win.screen.areas if a.type == 'PROPERTIES')
    if st["pending"]:
        area.spaces[0].context = st["pending"]
        st["contexts"].append(st["pending"])
        st["pending"] = None
        area.tag_redraw()
        return 0.4
    if st["i"] < len(steps):
        who, ctx = steps[st["i"]]
        if who in bpy.data.objects:
            bpy.context.view_layer.objects.active = bpy.data.objects[who]
        else:
            sc.illum.mode = who
        st["pending"] = ctx
        st["i"] += 1
        return 0.4
    if not st["preview"]:
        st["preview"] = bool(ae.LAST_RENDER.get("preview"))
        st["wait"] += 1
        return 0.5 if st["wait"] < 240 else finish(False, "no material preview")
    if st["i"] == len(steps):
        st["i"] += 1
        with bpy.context.temp_override(window=win, area=area):
            bpy.ops.render.render('INVOKE_DEFAULT')
        return 0.5
    if not st["rendered"]:
        return 0.5
    if st["i"] == len(steps) + 1:
        bpy.data.images["Render Result"].save_render(os.path.join(out, "gui.exr"))
        if not {bool(XDOTOOL)!r}:
            finish(True)
        st["i"] += 1
        sc.illum.samples = 1000000                # minutes of PREVIEW: only Esc ends it
        st["started"] = None
        with bpy.context.temp_override(window=win, area=area):
            bpy.ops.render.render('INVOKE_DEFAULT')
        return 0.5
    return 0.5
def esc_tick():
    if st["i"] != len(steps) + 2 or st["started"] is None or time.time() - st["started"] < 3.0:
        return 0.1
    if st["esc"] is None:
        w = bpy.context.window_manager.windows[-1]     # the render window
        subprocess.run(["xdotool", "mousemove", str(w.x + w.width // 2), str(w.y + w.height // 2)], check=True)
        time.sleep(0.3)                                  # the pointer is in the window before the key
        subprocess.run(["xdotool", "key", "Escape"], check=True)
        st["esc"] = time.time()                         # the key is in X's queue
        return 0.05
    if st["cancelled"] is None and time.time() - st["esc"] < 20.0:
        return 0.05
    last = ae.LAST_RENDER
    st["esc_render"] = dict(cancelled=last.get("cancelled"), halt=last.get("stats", {{}}).get("halt"),
                            engine_returned=last.get("returned_at", 0.0) - st["esc"],
                            samples=last.get("stats", {{}}).get("samples"),
                            finite=all(v[1] for v in last.get("passes", {{}}).values()))
    st["i"] += 1
    bpy.app.timers.register(guarded(catalogue_step, "in the catalogue"), first_interval=0.5, persistent=True)
# Then every catalogue scene as a user has it: its .blend (saved by a background
# Blender, SAVE_BLENDS) opened in this window, rendered with F12 and saved.
blends = sys.argv[sys.argv.index("--") + 2:]
cat = dict(path=None, done=[], opened=False)
def catalogue_step():
    if cat["path"] is not None and not cat["opened"]:
        win = bpy.context.window_manager.windows[0]
        area = next(a for a in win.screen.areas if a.type == 'VIEW_3D')
        st["rendered"] = False
        with bpy.context.temp_override(window=win, area=area):
            bpy.ops.render.render('INVOKE_DEFAULT')
        cat["opened"] = True
        return 0.5
    if cat["path"] is not None:
        if not st["rendered"] or bpy.app.is_job_running('RENDER'):
            return 0.2
        name = os.path.splitext(os.path.basename(cat["path"]))[0]
        bpy.data.images["Render Result"].save_render(os.path.join(out, name + ".exr"))
        cat["done"].append(name)
        cat["path"] = None
    if not blends:
        finish(True)
    cat["path"], cat["opened"] = blends.pop(0), False
    try:
        bpy.ops.wm.open_mainfile(filepath=cat["path"])
    except RuntimeError as e:
        # the render window may still be drawing the finished render: open it on a later
        # tick ("can't modify blend data in this state"), at most 50 times
        cat["retries"] = cat.get("retries", 0) + 1
        if "can't modify blend data" not in str(e) or cat["retries"] > 50:
            raise
        blends.insert(0, cat["path"])
        cat["path"] = None
        return 0.5
    return 1.0
bpy.app.timers.register(guarded(step, "in the panels"), first_interval=2.0)
bpy.app.timers.register(esc_tick, first_interval=2.0)
"""

# Saves every catalogue scene as a .blend, set to render with Illum in the first
# mode it is meant for (48 x 36, 4 samples), for the GUI test to open.
SAVE_BLENDS = f"""
import sys
sys.path.insert(0, {ROOT!r})
import bpy, addon
addon.register()
from scenes import catalogue
out = sys.argv[sys.argv.index("--") + 1]
for name in catalogue.SCENES:
    s = catalogue.build(name)
    s.render.engine = 'ILLUM'
    s.render.resolution_x, s.render.resolution_y, s.render.resolution_percentage = 48, 36, 100
    s.illum.mode = catalogue.MODES[name][0]
    s.illum.samples = 4
    s.render.image_settings.file_format = 'OPEN_EXR'
    bpy.ops.wm.save_as_mainfile(filepath=f"{{out}}/{{name}}.blend")
"""


@pytest.mark.skipif(XVFB_RUN is None, reason="no xvfb-run for a virtual display (apt install xvfb)")
def test_gui_panels_preview_and_f12_in_blender_34(tmp_path):
    """The add-on in Blender 3.4's GUI on a virtual display: every panel that is
    open by default draws without error in its tab (sub-panels closed by default,
    and the Background panel where Blender's own world panel is shown, do not
    draw), Blender's material preview is rendered by Illum, F12's render
    operator completes with a finite image, and Esc pressed in the render
    window of a long F12 render cancels it, with the partial image kept
    (finite passes).  Runs after the smoke render above, whose numba
    0.56 cache it reuses (conftest.py).  Last, every catalogue scene's .blend
    is opened in that window and rendered with F12 (the first mode it is
    meant for): finite, not black."""
    from scenes import catalogue
    blends = tmp_path / "blends"
    blends.mkdir()
    p = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-expr", SAVE_BLENDS, "--", str(blends)],
                       capture_output=True, text=True, timeout=600, env=_env())
    paths = [str(blends / f"{n}.blend") for n in catalogue.SCENES]
    assert all(os.path.exists(q) for q in paths), (p.stdout + p.stderr)[-3000:]
    p = subprocess.run([XVFB_RUN, "-a", "-s", "-screen 0 1600x1000x24", BLENDER, "--factory-startup",
                        "--python-expr", GUI, "--", str(tmp_path)] + paths,
                       capture_output=True, text=True, timeout=1200, env=_env())
    log = p.stdout + p.stderr
    line = next((ln for ln in log.splitlines() if ln.startswith("GUI_RESULT ")), None)
    assert line is not None, log[-3000:]
    import json
    res = json.loads(line[len("GUI_RESULT "):])
    assert res["ok"], (res, log[-3000:])
    assert "Traceback" not in log, log[-3000:]
    closed_by_default = {"ILLUM_PT_radiosity_formfactors", "ILLUM_PT_radiosity_solver"}
    stock_world_panel = {"ILLUM_PT_world"}       # EEVEE_WORLD_PT_surface exists in 3.4
    assert set(res["panels"]) - closed_by_default - stock_world_panel <= set(res["drawn"]), res
    assert res["preview"] and res["rendered"], res
    from engine.imageio import read_exr
    import numpy as np
    img = read_exr(tmp_path / "gui.exr")[0]
    assert img.shape[:2] == (48, 64) and np.isfinite(img).all() and img[..., :3].max() > 0.01
    if XDOTOOL is None:
        pytest.skip("no xdotool to press Esc in the render window (apt install xdotool)")
    esc = res["esc_render"]
    print(f"Esc to render_cancel: {res['esc_to_cancel']} s; {esc}")
    # Cancelled by the key (within the script's 20 s wait; the latency against
    # Cycles' in the same harness is bench/cancel.py's, not a timed assertion).
    assert res["esc_to_cancel"] is not None, res
    assert esc["cancelled"] and esc["halt"] == "cancel" and esc["finite"], esc
    assert 0 < esc["samples"] < 1000000, esc
    assert res["catalogue"] == list(catalogue.SCENES), res["catalogue"]
    for name in catalogue.SCENES:
        img = read_exr(tmp_path / f"{name}.exr")[0]
        assert img.shape[:2] == (36, 48) and np.isfinite(img).all() and img[..., :3].max() > 1e-3, name


CATALOGUE = f"""
import sys, time
sys.path.insert(0, {ROOT!r})
import bpy, addon
import numpy as np
from scenes import catalogue
addon.register()
out, name = sys.argv[sys.argv.index("--") + 1:][:2]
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


SMOKE_34 = ("textured",)     # node materials, images and attributes in every mode it is meant for


def _catalogue_names():
    """Catalogue scenes; outside SMOKE_34 marked slow (pytest -m slow): each compiles its
    modes' kernels cold for numba 0.56, and the default run keeps Blender 3.4 to a smoke set."""
    sys.path.insert(0, ROOT)
    from scenes import catalogue
    return [n if n in SMOKE_34 else pytest.param(n, marks=pytest.mark.slow) for n in catalogue.SCENES]


@pytest.mark.parametrize("name", _catalogue_names())
def test_catalogue_in_blender_34(tmp_path, name):
    """A catalogue scene in every mode it is meant for (scenes.catalogue.MODES),
    built and rendered by the Blender 3.4 binary (48 x 36 px, 4 samples): finite,
    not black.  The whole catalogue compiles and renders in about 3 min cold
    (numba 0.56; it took about an hour while helpers were IR-inlined there)."""
    from scenes import catalogue
    p = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-expr", CATALOGUE, "--", str(tmp_path),
                        name], capture_output=True, text=True, timeout=3 * LIMIT_S, env=_env())
    log = p.stdout + p.stderr
    assert "Traceback" not in log, log[-3000:]
    import numpy as np
    from engine.imageio import read_exr
    for mode in catalogue.MODES[name]:
        path = tmp_path / f"{name}_{mode}.exr"
        assert path.exists(), (name, mode, log[-3000:])
        rgba = read_exr(path)[0]
        assert rgba.shape[:2] == (36, 48) and np.isfinite(rgba).all(), (name, mode)
        assert rgba[..., :3].max() > 1e-3, (name, mode, "black image")
