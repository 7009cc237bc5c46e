"""PATH against Cycles on scenes built the way users build them (issue #16): "wild".

    .venv/bin/python bench/wild.py [--quick] [--only NAME[,NAME]]

Scenes (each built in a fresh file with bpy, render settings left at Blender's
defaults — the file's own Cycles light paths: 12 bounces, Clamp Indirect 10,
Filter Glossy 1, caustics on, light tree on — except denoising and adaptive
sampling, off in both so that noise is measured, not hidden):

* ``hdri``: an HDRI-lit product shot — ground plane (a new material's default
  Principled), diffuse, rough-metal and glass spheres; World = Environment
  Texture (an EXR written here: smooth sky + a 5 × 5-texel sun) ← Mapping;
* ``emissive_box``: a Cornell box lit only by an emissive quad, with a glass
  sphere and a brushed-metal block;
* ``veach``: Veach's MIS plates (scenes/veach_plates.py);
* ``sky``: a sun lamp + Sky Texture exterior with glass and metal (where the Sky
  Texture is evaluated by illum; see ``left_out`` in the results);
* ``many_lights``: 1000 point lights and ~10 000 emissive triangles over a floor
  with glass and metal (built here from the same recipe as
  blender_tests/test_many_lights.py where that exists).

Per scene: a converged Cycles reference (REF_SPP, cached in
bench/results/wild_ref_<scene>_<res>.npz, keyed by nothing but the file name:
delete to rebuild), then Cycles and illum PATH (through the add-on:
export_scene + scene.illum with "Use Cycles light paths" on) at SPPS in this
run: wall time (Cycles: its render call, scene sync included; illum: export +
render), RMSE against the reference (all pixels, RGB, linear); the faster
renderer's series is extended (spp doubled, up to MAX_SPP) until both cover the
same times, and the RMSE illum reaches at each of Cycles' times is read off by
log-log interpolation (equal time); RMSE ratios at equal spp too.
Target (issue 16): equal-time RMSE illum / Cycles <= 1.0 on every scene.
Results: bench/results/wild.json.
"""
import datetime
import json
import math
import os
import pathlib
import platform
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402

from scenes import _common as C  # noqa: E402
from scenes import veach_plates as VP  # noqa: E402

W, H = 80, 60
REF_SPP = 4096
SPPS = [16, 64, 256]
MAX_SPP = 8192
RESULTS = ROOT / "bench" / "results"
OUT = RESULTS / "wild.json"


# ------------------------------------------------------------------ scenes
def _hdri(path):
    """An equirectangular sky (top row the zenith) with a warm 5 × 5-texel sun, radiance 50."""
    from engine.imageio import write_exr
    h, w = 64, 128
    i = np.arange(h)[:, None] + 0.5
    j = np.arange(w)[None, :] + 0.5
    elev = (0.5 - i / h) * math.pi
    azim = (0.5 - j / w) * 2 * math.pi
    t = np.sin(np.maximum(elev, 0.0))[..., None]
    sky = np.array([0.3, 0.45, 0.8]) + t * np.array([0.6, 0.9, 1.6])
    g = np.clip(-elev / math.radians(10.0), 0, 1)[..., None]
    below = np.array([0.3, 0.45, 0.8]) + g * (np.array([0.12, 0.1, 0.08]) - np.array([0.3, 0.45, 0.8]))
    rgb = np.where((elev >= 0)[..., None], sky, below) * (1 + 0.3 * np.cos(azim))[..., None]
    rgb = np.broadcast_to(rgb, (h, w, 3)).copy()
    r0 = int(round((0.5 - math.radians(40.0) / math.pi) * h - 0.5))
    rgb[r0 - 2:r0 + 3, 93:98] = np.array([1.0, 0.85, 0.6]) * 50.0
    write_exr(str(path), np.dstack([rgb, np.ones((h, w))]).astype(np.float32))
    return str(path)


def _env_world(scene, image_path, rotation_z=30.0):
    w = bpy.data.worlds.new("HDRI")
    if bpy.app.version < (5, 0, 0):
        w.use_nodes = True
    nt = w.node_tree
    bg = nt.nodes["Background"]
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(image_path)
    mp = nt.nodes.new("ShaderNodeMapping")
    mp.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(rotation_z))
    tc = nt.nodes.new("ShaderNodeTexCoord")
    nt.links.new(tc.outputs["Generated"], mp.inputs["Vector"])
    nt.links.new(mp.outputs["Vector"], env.inputs["Vector"])
    nt.links.new(env.outputs["Color"], bg.inputs["Color"])
    scene.world = w


def _sphere(scene, name, radius, location, mat, seg=32, rings=16):
    v, f = C.uv_sphere(radius, seg, rings)
    return C.mesh_object(scene, name, v, f, [mat], smooth=True, location=location)


def build_hdri(tmp):
    sc = C.begin(None, "hdri")
    C.set_render(sc, W, H)
    _env_world(sc, _hdri(pathlib.Path(tmp) / "sky.exr"))
    gv, gf = C.grid(1, 1, 60.0, 60.0)
    C.mesh_object(sc, "ground", gv, gf, [C.principled("ground", (0.8, 0.8, 0.8))])
    _sphere(sc, "diffuse", 0.5, (-1.2, 0.3, 0.5), C.diffuse("diffuse", (0.8, 0.3, 0.2)))
    _sphere(sc, "metal", 0.5, (0.0, 0.6, 0.5), C.principled("metal", (0.9, 0.7, 0.4), roughness=0.2, metallic=1.0))
    _sphere(sc, "glass", 0.5, (1.2, 0.0, 0.5), C.glass("glass", ior=1.5))
    C.camera(sc, (0.0, -5.0, 1.6), (0.0, 0.2, 0.45), lens=40.0)
    return C.finish(sc)


def build_emissive_box(tmp):
    sc = C.begin(None, "emissive_box")
    C.set_render(sc, W, H)
    sc.world = None
    white, red, green = (C.diffuse("white", (0.73, 0.73, 0.73)), C.diffuse("red", (0.63, 0.065, 0.05)),
                         C.diffuse("green", (0.14, 0.45, 0.091)))
    walls = [([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], white),        # floor
             ([[-1, -1, 2], [-1, 1, 2], [1, 1, 2], [1, -1, 2]], white),        # ceiling
             ([[-1, 1, 0], [1, 1, 0], [1, 1, 2], [-1, 1, 2]], white),          # back
             ([[-1, -1, 0], [-1, 1, 0], [-1, 1, 2], [-1, -1, 2]], red),        # left
             ([[1, -1, 0], [1, -1, 2], [1, 1, 2], [1, 1, 0]], green)]          # right
    for k, (q, m) in enumerate(walls):
        C.mesh_object(sc, f"wall{k}", np.array(q, float), [(0, 1, 2, 3)], [m])
    lv = np.array([[-0.25, -0.25, 1.97], [0.25, -0.25, 1.97], [0.25, 0.25, 1.97], [-0.25, 0.25, 1.97]])
    C.mesh_object(sc, "lamp", lv, [(0, 1, 2, 3)], [C.emission("lamp", (1, 1, 1), 20.0)])
    _sphere(sc, "glass", 0.35, (0.4, -0.3, 0.35), C.glass("glass", ior=1.5))
    bv, bf = C.box((0.5, 0.5, 1.1))
    ob = C.mesh_object(sc, "metal", bv, bf, [C.principled("metal", (0.8, 0.8, 0.85), roughness=0.15,
                                                           metallic=1.0)], location=(-0.4, 0.35, 0.55))
    ob.rotation_euler = (0.0, 0.0, math.radians(20.0))
    C.camera(sc, (0.0, -4.0, 1.0), (0.0, 0.0, 1.0), lens=45.0)
    return C.finish(sc)


def build_veach(tmp):
    sc = C.begin(None, "veach")
    return VP.build(sc, width=W, height=H)


def build_sky(tmp):
    sc = C.begin(None, "sky")
    C.set_render(sc, W, H)
    w = bpy.data.worlds.new("Sky")
    if bpy.app.version < (5, 0, 0):
        w.use_nodes = True
    nt = w.node_tree
    sky = nt.nodes.new("ShaderNodeTexSky")          # Blender's default sky type and sun
    nt.links.new(sky.outputs["Color"], nt.nodes["Background"].inputs["Color"])
    sc.world = w
    gv, gf = C.grid(1, 1, 80.0, 80.0)
    C.mesh_object(sc, "ground", gv, gf, [C.principled("ground", (0.5, 0.5, 0.5))])
    _sphere(sc, "glass", 0.5, (0.7, 0.0, 0.5), C.glass("glass", ior=1.5))
    _sphere(sc, "metal", 0.5, (-0.7, 0.4, 0.5), C.principled("metal", (0.9, 0.9, 0.9), roughness=0.1, metallic=1.0))
    C.light(sc, "SUN", "sun", (0, 0, 10), target=(-1.5, 2.0, 0.0), energy=3.0, angle=math.radians(0.53))
    C.camera(sc, (0.0, -5.0, 1.5), (0.0, 0.2, 0.5), lens=40.0)
    return C.finish(sc)


def build_many_lights(tmp):
    sc = C.begin(None, "many_lights")
    C.set_render(sc, W, H)
    C.set_world(sc, (0.005, 0.005, 0.005), 1.0)
    rng = np.random.default_rng(7)
    gv, gf = C.grid(1, 1, 30.0, 30.0)
    C.mesh_object(sc, "floor", gv, gf, [C.diffuse("floor", (0.6, 0.6, 0.6))])
    _sphere(sc, "glass", 0.6, (0.8, 0.5, 0.6), C.glass("glass", ior=1.5))
    _sphere(sc, "metal", 0.6, (-0.8, 1.0, 0.6), C.principled("metal", (0.9, 0.9, 0.9), roughness=0.2, metallic=1.0))
    for i in range(1000):                           # point lights over a 12 x 12 m area
        x, y = rng.uniform(-6, 6), rng.uniform(-4, 8)
        C.light(sc, "POINT", f"p{i}", (x, y, rng.uniform(0.1, 2.0)), energy=float(rng.uniform(0.5, 5.0)),
                color=tuple(rng.uniform(0.3, 1.0, 3)), shadow_soft_size=0.02)
    sv, sf = C.uv_sphere(1.0, 12, 6)                # 12 x 6 segments: 132 triangles a sphere
    mats = [C.emission(f"e{k}", tuple(rng.uniform(0.3, 1.0, 3)), float(rng.uniform(2, 20))) for k in range(8)]
    for i in range(76):                             # 76 x 132 = 10 032 emissive triangles
        C.mesh_object(sc, f"s{i}", sv * rng.uniform(0.03, 0.12), sf, [mats[i % 8]],
                      location=(rng.uniform(-6, 6), rng.uniform(-4, 8), rng.uniform(0.1, 1.5)))
    C.camera(sc, (0.0, -7.0, 3.0), (0.0, 1.0, 0.4), lens=32.0)
    return C.finish(sc)


SCENES = {"hdri": build_hdri, "emissive_box": build_emissive_box, "veach": build_veach,
          "sky": build_sky, "many_lights": build_many_lights}


# ------------------------------------------------------------------ renders
def _common_film(sc, spp, seed):
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = W, H, 100
    cy = sc.cycles
    cy.device = "CPU"
    cy.samples = int(spp)
    cy.seed = int(seed)
    cy.use_animated_seed = False
    cy.use_denoising = False
    cy.use_adaptive_sampling = False
    sc.view_settings.view_transform = "Standard"
    sc.view_settings.exposure = 0.0
    sc.view_settings.look = "None"
    im = sc.render.image_settings
    im.file_format, im.color_depth, im.color_mode = "OPEN_EXR", "32", "RGBA"


def cycles_render(sc, spp, seed=0):
    from reference.cycles import render_bpy
    sc.render.engine = "CYCLES"
    _common_film(sc, spp, seed)
    t0 = time.perf_counter()
    img = render_bpy(sc)[..., :3].astype(np.float64)
    return img, time.perf_counter() - t0


def illum_render(sc, spp, seed=0):
    """illum PATH as the add-on runs it: export (timed) + render, with the file's Cycles light paths."""
    import engine
    from addon.engine import make_render_settings
    from addon.export import export_scene
    from addon.properties import settings_dict
    _common_film(sc, spp, seed)
    sc.render.engine = "ILLUM"
    s = sc.illum
    s.mode, s.samples, s.seed = "PATH", int(spp), int(seed)
    s.use_cycles_light_paths = True
    t0 = time.perf_counter()
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    out = engine.render(scene, make_render_settings(engine, settings_dict(s)))
    return out.image[..., :3].astype(np.float64), time.perf_counter() - t0, out


def rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def rmse_at(runs, t):
    """RMSE a run series reaches at time t: log-log interpolation (None outside the runs)."""
    ts = np.array([r["time_s"] for r in runs])
    es = np.array([r["rmse"] for r in runs])
    for i in range(len(runs) - 1):
        if ts[i] <= t <= ts[i + 1]:
            f = (math.log(t) - math.log(ts[i])) / (math.log(ts[i + 1]) - math.log(ts[i]))
            return float(math.exp(math.log(es[i]) + f * (math.log(es[i + 1]) - math.log(es[i]))))
    return None


def bench_scene(name, spps, tmp):
    import addon
    sc = SCENES[name](tmp)
    addon.register()
    ref_file = RESULTS / f"wild_ref_{name}_{W}x{H}.npz"
    if ref_file.exists():
        ref, ref_time = np.load(ref_file)["image"].astype(np.float64), None
    else:
        print(f"{name}: Cycles reference {REF_SPP} spp ...", flush=True)
        ref, ref_time = cycles_render(sc, REF_SPP, seed=1234)
        np.savez_compressed(ref_file, image=ref.astype(np.float32), spp=REF_SPP)
    illum_render(sc, 1)                                  # JIT warm-up / cache load
    runs = {"cycles": [], "illum": []}
    stats = {}
    for spp in spps:
        img, dt = cycles_render(sc, spp)
        runs["cycles"].append(dict(spp=spp, time_s=dt, rmse=rmse(img, ref)))
        img, dt, out = illum_render(sc, spp)
        runs["illum"].append(dict(spp=spp, time_s=dt, rmse=rmse(img, ref),
                                  mean_ratio=float(img.mean() / ref.mean())))
        stats = {k: out.stats.get(k) for k in ("left_out", "cycles_light_paths", "mode")}
        print(name, spp, runs["cycles"][-1], runs["illum"][-1], flush=True)
    # extend the faster renderer's series (doubling spp) until it reaches the other's longest time
    target = max(runs["cycles"][-1]["time_s"], runs["illum"][-1]["time_s"])
    short = "illum" if runs["illum"][-1]["time_s"] < runs["cycles"][-1]["time_s"] else "cycles"
    for _ in range(8):
        if runs[short][-1]["time_s"] >= target / 1.05:
            break
        spp = 2 * runs[short][-1]["spp"]
        if spp > MAX_SPP:
            break
        if short == "illum":
            img, dt, out = illum_render(sc, spp)
            runs["illum"].append(dict(spp=spp, time_s=dt, rmse=rmse(img, ref),
                                      mean_ratio=float(img.mean() / ref.mean())))
        else:
            img, dt = cycles_render(sc, spp)
            runs["cycles"].append(dict(spp=spp, time_s=dt, rmse=rmse(img, ref)))
        print(name, "extend", spp, flush=True)
    equal_time = []
    for rc in runs["cycles"]:
        e = rmse_at(runs["illum"], rc["time_s"])
        if e is not None:
            equal_time.append(dict(time_s=rc["time_s"], cycles_rmse=rc["rmse"], illum_rmse=e,
                                   ratio=e / rc["rmse"]))
    by_spp = {r["spp"]: r for r in runs["illum"]}
    equal_spp = [dict(spp=a["spp"], ratio=by_spp[a["spp"]]["rmse"] / a["rmse"])
                 for a in runs["cycles"] if a["spp"] in by_spp]
    worst = max((r["ratio"] for r in equal_time), default=None)
    return dict(reference=dict(spp=REF_SPP, seed=1234, render_time_s=ref_time, file=ref_file.name),
                runs=runs, equal_time=equal_time, equal_samples=equal_spp,
                equal_time_ratio_worst=worst, met=bool(worst is not None and worst <= 1.0),
                illum=stats)


def main():
    quick = "--quick" in sys.argv
    only = None
    if "--only" in sys.argv:
        only = sys.argv[sys.argv.index("--only") + 1].split(",")
    spps = SPPS[:2] if quick else SPPS
    names = [n for n in SCENES if only is None or n in only]
    prev = json.loads(OUT.read_text()) if OUT.exists() else {}
    scenes = dict(prev.get("scenes", {}))
    with tempfile.TemporaryDirectory() as tmp:
        for n in names:
            scenes[n] = bench_scene(n, spps, tmp)
    import numba
    res = dict(
        benchmark=f"PATH vs Cycles on user-built scenes, {W}x{H}, the files' own Cycles light paths "
                  "(denoising and adaptive sampling off)",
        date=datetime.datetime.now().isoformat(timespec="seconds"),
        machine=dict(platform=platform.platform(), processor=platform.processor(),
                     cpus=os.cpu_count(), numba_threads=numba.get_num_threads(),
                     note="shared 2-core box: other jobs may run concurrently"),
        versions=dict(python=platform.python_version(), numpy=np.__version__,
                      numba=numba.__version__, blender=bpy.app.version_string),
        target="equal-time RMSE illum / Cycles <= 1.0 on every scene",
        scenes=scenes,
        met=all(s["met"] for s in scenes.values()),
    )
    OUT.write_text(json.dumps(res, indent=2))
    print(json.dumps({n: s["equal_time_ratio_worst"] for n, s in scenes.items()}))


if __name__ == "__main__":
    main()
