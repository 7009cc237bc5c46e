"""The add-on in Blender 4.2 LTS and 4.5 LTS, installed as a user installs it (a smoke set).

Each version is its own venv beside the main one (``.ci/run`` makes them:
``.venv-bpy42`` with ``bpy==4.2.23``, ``.venv-bpy45`` with ``bpy==4.5.18``,
numpy 1.26.4, no numba).  A case skips where its venv is absent.  It builds the
extension zip with ``addon/build.py`` (numba and llvmlite wheels downloaded with
``pip download``), then runs ONE Python process of that venv with a fresh
Blender user folder (``BLENDER_USER_RESOURCES`` in a temporary folder) that

* installs the zip with Blender's own extension install
  (``bpy.ops.extensions.package_install_files`` into the ``user_default``
  repository, enabled on install): Blender installs the wheels, so numba comes
  from the zip as for a user, and the engine is the zip's vendored copy;
* checks the ILLUM engine is registered by the extension (``bl_ext.user_default.illum``);
* builds the catalogue's ``textured`` scene (node materials, packed images, a
  colour attribute, alpha-cut leaves; Blender 3.4's smoke scene too), exports
  it with the extension's exporter, and renders it in every mode at 32 x 24
  with 2 samples: each image finite and not black, and the passes the mode
  writes (addon/engine.py ``mode_passes``, Depth and Normal) in the render
  result, finite;
* renders a material preview through Blender's own preview job
  (``bpy.ops.ed.lib_id_generate_preview``): the engine is called with
  ``is_preview`` and gives a finite, not black image.

The steps print their times (``LTS_STEP``); the result is one JSON line
(``LTS_RESULT``) that the test reads.  The smokes run in the background from the
end of collection (conftest.py), one version after the other, each in a fresh user
folder at the same path and with one NUMBA_CACHE_DIR: the installed files get one
fixed mtime, so the second version loads the kernels the first compiled (numba
checks a cache by source path and mtime; numba, llvmlite and numpy are the same).  The suite's ``ILLUM_NUMBA_INLINE=never``
(conftest.py) is inherited: the cold compile of every mode is the cost here.
"""
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time

import pytest

import background

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# version -> (venv folder, the bpy version it must hold)
VERSIONS = {"4.2": (".venv-bpy42", "4.2.23"), "4.5": (".venv-bpy45", "4.5.18")}
MODES = ("PREVIEW", "LOCAL", "WHITTED", "DISTRIBUTED", "RADIOSITY", "HYBRID", "PATH", "AUTO")
SCENE = "textured"
WIDTH, HEIGHT, SAMPLES = 32, 24, 2
LIMIT_S = 1500

SMOKE = r"""
import json, os, sys, time, traceback
T0 = time.perf_counter()
res = dict(steps={}, modes={}, errors=[])
def step(name, t):
    dt = time.perf_counter() - t
    res["steps"][name] = round(dt, 2)
    print(f"LTS_STEP {name} {dt:.1f} s", flush=True)
def done():
    res["total"] = round(time.perf_counter() - T0, 2)
    print("LTS_RESULT " + json.dumps(res), flush=True)
    sys.stdout.flush()
    os._exit(0)
zip_path, out, scenes_dir, width, height, samples = sys.argv[sys.argv.index("--") + 1:]
width, height, samples = int(width), int(height), int(samples)
MODES = %(modes)r
t = time.perf_counter()
import bpy, addon_utils
res["bpy"] = bpy.app.version_string
res["user_extensions"] = bpy.utils.user_resource('EXTENSIONS')
bpy.ops.wm.read_factory_settings(use_empty=True)      # an empty file; the scene is built into it
step("import bpy", t)
try:
    t = time.perf_counter()
    r = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                 enable_on_install=True)
    res["install"] = sorted(r)
    # One fixed time on the installed files (extraction stamps them now): numba validates its
    # cache by the source file's path and mtime, so the second version, installed at the same
    # path, loads the kernels the first compiled (same numba, llvmlite, numpy and sources).
    for d, _, files in os.walk(os.path.join(res["user_extensions"], "user_default", "illum")):
        for f in files:
            os.utime(os.path.join(d, f), (1.7e9, 1.7e9))
    step("install extension", t)
    pkg = "bl_ext.user_default.illum"
    res["enabled"] = pkg in bpy.context.preferences.addons and addon_utils.check(pkg)[1]
    ae = sys.modules[pkg + ".engine"]
    res["engine_class"] = bpy.types.RenderEngine.bl_rna_get_subclass_py("ILLUM").__module__
    t = time.perf_counter()
    import numba
    res["numba"] = [numba.__version__, numba.__file__]
    eng = sys.modules[pkg + "._vendor"].load_engine()
    res["engine_file"] = eng.__file__
    res["modes_built"] = sys.modules[pkg + "._vendor"].available_modes()
    step("import engine", t)
except Exception:
    res["errors"].append(traceback.format_exc())
    done()

sys.path.insert(0, scenes_dir)            # the scene builders only: not the repository's add-on or engine
import catalogue
t = time.perf_counter()
sc = catalogue.build(%(scene)r, scene=bpy.context.scene)   # no reset: the extension stays enabled
sc.render.engine = 'ILLUM'
sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = width, height, 100
sc.illum.samples = samples
vl = sc.view_layers[0]
vl.use_pass_z = vl.use_pass_normal = True
sc.render.image_settings.file_format = 'OPEN_EXR'
step("build scene", t)

try:
    t = time.perf_counter()
    export = sys.modules[pkg + ".export"]
    s = export.export_scene(bpy.context.evaluated_depsgraph_get())
    res["export"] = dict(triangles=int(len(s.triangles)), lights=[str(n) for n in s.lights.names],
                         scene_lights=sorted(o.name for o in sc.objects if o.type == 'LIGHT'),
                         images=len(s.images or []), warnings=list(s.warnings)[:20])
    step("export", t)
except Exception:
    res["errors"].append(traceback.format_exc())

import numpy as np
for mode in MODES:
    t = time.perf_counter()
    try:
        sc.illum.mode = mode
        sc.render.filepath = os.path.join(out, mode + ".exr")
        ae.LAST_RENDER.clear()
        bpy.ops.render.render(write_still=True)
        img = bpy.data.images.load(sc.render.filepath)
        px = np.array(img.pixels[:], np.float32).reshape(img.size[1], img.size[0], img.channels)
        bpy.data.images.remove(img)
        last = ae.LAST_RENDER
        res["modes"][mode] = dict(
            shape=list(px.shape), finite=bool(np.isfinite(px).all()), max=float(px[..., :3].max()),
            passes={k: list(v) for k, v in last.get("passes", {}).items()},
            expected=["Combined", "Depth", "Normal"] + [p[0] for p in ae.mode_passes(mode)],
            stats_mode=last.get("stats", {}).get("mode"), preview=last.get("preview"),
            nonfinite=last.get("stats", {}).get("nonfinite_samples"))
    except Exception:
        res["errors"].append(mode + ": " + traceback.format_exc())
    step("render " + mode, t)

# A material preview through Blender's own preview job (a worker thread: this
# thread sleeps, giving it the GIL, until the engine has rendered it).
t = time.perf_counter()
try:
    mat = next(m for m in bpy.data.materials if m.users and m.node_tree)
    ae.LAST_RENDER.clear()
    with bpy.context.temp_override(id=mat):
        bpy.ops.ed.lib_id_generate_preview()
    while not ae.LAST_RENDER.get("preview") and time.perf_counter() - t < 300:
        time.sleep(0.1)
    last = ae.LAST_RENDER
    res["preview"] = dict(material=mat.name, rendered=bool(last.get("preview")),
                          mode=last.get("stats", {}).get("mode"),
                          passes={k: list(v) for k, v in last.get("passes", {}).items()})
except Exception:
    res["errors"].append("preview: " + traceback.format_exc())
step("material preview", t)
done()
"""


def _venv_python(version):
    return os.path.join(ROOT, VERSIONS[version][0], "bin", "python")


_RUN = {}


def _extension_zip(out):
    """The extension zip with numba/llvmlite wheels (one build for both versions)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("illum_addon_build", os.path.join(ROOT, "addon", "build.py"))
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    t = time.perf_counter()
    _, zips, errors = build.build(out, wheels=True, platforms=["linux-x64"])
    ext, wheels = zips.get("linux-x64", (None, []))
    _RUN["zip_seconds"] = time.perf_counter() - t
    if not {"numba", "llvmlite"} <= {w.split("-")[0] for w in wheels}:
        raise RuntimeError("addon/build.py downloaded no numba/llvmlite wheels (pip download needs PyPI): "
                           f"the extension cannot render without them ({errors})")
    return ext


def _smoke(version, extension_zip, base):
    """One version's smoke process; returns (log, wall seconds, user folder)."""
    user = os.path.join(base, "blender_user")          # the same path for every version (module doc)
    shutil.rmtree(user, ignore_errors=True)
    out = os.path.join(base, "out_" + version)
    os.makedirs(user)
    os.makedirs(out, exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH" and not k.startswith("BLENDER_USER_")}
    env["BLENDER_USER_RESOURCES"] = user
    env["NUMBA_CACHE_DIR"] = os.path.join(base, "numba")
    env.setdefault("ILLUM_NUMBA_INLINE", "never")
    script = SMOKE % dict(modes=MODES, scene=SCENE)
    log_path = os.path.join(base, f"blender_{version}.log")
    t = time.perf_counter()
    with open(log_path, "w") as log_f:
        proc = subprocess.Popen([_venv_python(version), "-c", script, "--", extension_zip, out,
                                 os.path.join(ROOT, "scenes"), str(WIDTH), str(HEIGHT), str(SAMPLES)],
                                stdout=log_f, stderr=subprocess.STDOUT, text=True, env=env, cwd=base)
        _RUN["proc"] = proc
        try:
            proc.wait(timeout=LIMIT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return None, time.perf_counter() - t, user
    with open(log_path) as f:
        return f.read(), time.perf_counter() - t, user


def start():
    """Run the smokes in the background, one version after the other (conftest.py calls this
    when collection ends, so that their cold compile overlaps the rest of the suite; the
    tests here run last and wait for them).  The first version compiles every mode cold; the
    second loads its kernels (the same install path, mtimes and NUMBA_CACHE_DIR)."""
    versions = [v for v in sorted(VERSIONS) if os.path.exists(_venv_python(v))]
    if "thread" in _RUN or not versions:
        return
    base = tempfile.mkdtemp(prefix="illum-lts-")
    results = {}

    def work():
        try:
            ext = _extension_zip(os.path.join(base, "dist"))
        except Exception as exc:              # noqa: BLE001  (reported by every test)
            for v in versions:
                results[v] = exc
            return
        for v in versions:
            try:
                results[v] = _smoke(v, ext, base)
            except Exception as exc:          # noqa: BLE001
                results[v] = exc
    _RUN.update(base=base, results=results, thread=threading.Thread(target=work, daemon=True))
    _RUN["thread"].start()


def stop():
    """Kill the background run if it still runs when the session ends (conftest.py)."""
    background.stop(_RUN, "base")


@pytest.mark.parametrize("version", sorted(VERSIONS))
def test_extension_smoke(version):
    if not os.path.exists(_venv_python(version)):
        pytest.skip(f"no {VERSIONS[version][0]} (Blender {version} LTS as bpy=={VERSIONS[version][1]}; "
                    f".ci/run makes it)")
    start()                                   # (already running when conftest started it)
    deadline = time.monotonic() + 2 * LIMIT_S + 600
    while version not in _RUN["results"] and time.monotonic() < deadline:
        time.sleep(1.0)
    got = _RUN["results"].get(version)
    if isinstance(got, Exception):
        raise got
    assert got is not None, f"Blender {version} smoke did not finish"
    log, wall, user = got
    assert log is not None, f"Blender {version} smoke still running after {LIMIT_S} s"
    for ln in log.splitlines():
        if ln.startswith("LTS_STEP"):
            print(version, ln)
    print(f"Blender {version} smoke: {wall:.1f} s wall")
    line = next((ln for ln in log.splitlines() if ln.startswith("LTS_RESULT ")), None)
    assert line is not None, log[-4000:]
    res = json.loads(line[len("LTS_RESULT "):])
    assert not res["errors"], "\n".join(res["errors"])[-6000:]
    assert res["bpy"].startswith(VERSIONS[version][1]), res["bpy"]
    # Installed by Blender's extension system into the isolated user folder, enabled.
    assert res["install"] == ["FINISHED"] and res["enabled"], res
    assert res["user_extensions"].startswith(user), res["user_extensions"]
    assert res["engine_class"].startswith("bl_ext.user_default.illum"), res["engine_class"]
    # numba from the zip's wheels (Blender's extensions/.local site-packages), the engine its vendored copy.
    assert res["numba"][1].startswith(user), res["numba"]
    assert res["engine_file"].startswith(os.path.join(user, "extensions", "user_default", "illum",
                                                      "vendor", "engine")), res["engine_file"]
    assert set(MODES) <= set(res["modes_built"]), res["modes_built"]
    ex = res["export"]
    assert ex["triangles"] > 0 and ex["images"] > 0, ex
    assert len(ex["scene_lights"]) == 2 and set(ex["scene_lights"]) <= set(ex["lights"]), ex
    for mode in MODES:
        m = res["modes"][mode]
        assert m["shape"][:2] == [HEIGHT, WIDTH] and m["finite"], (mode, m)
        assert m["max"] > 1e-3, (mode, "black image", m)
        assert not m["preview"] and m["nonfinite"] == 0, (mode, m)
        assert set(m["expected"]) <= set(m["passes"]), (mode, "passes missing", m)
        assert all(v[1] for v in m["passes"].values()), (mode, "non-finite pass", m["passes"])
    # AUTO picks a mode (stats say "AUTO→PATH"); every other mode renders as itself.
    assert all(res["modes"][m]["stats_mode"] == m for m in MODES if m != "AUTO"), res["modes"]
    assert res["modes"]["AUTO"]["stats_mode"].startswith("AUTO"), res["modes"]["AUTO"]
    pv = res["preview"]
    assert pv["rendered"] and pv["passes"]["Combined"][1] and pv["passes"]["Combined"][2] > 1e-3, pv
