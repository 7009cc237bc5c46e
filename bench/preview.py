"""Material previews (issue: Blender integration, "fast enough to be pleasant").

Blender renders a material preview whenever a material changes: a sphere on a
checker floor, at most 128 x 128 pixels, with the engine's preview settings.
This benchmark builds such a scene with bpy (a smooth 64 x 32 UV sphere, a
12 x 12 checker floor, an area key light, a point fill light, a dim world) and
times what ``IllumRenderEngine.render`` does for a preview: the add-on's
``job_settings(scene, preview=True)`` (the preview sample count, default 4;
the mode the scene has, if built) and ``export_scene`` at the preview size,
then ``engine.render``.  Each (mode, material) row is the median of RUNS warm
previews after one that pays for the numba compile (cached on disk after the
first run).  The peer is Cycles rendering the same scene at the same size with
as many samples as illum's preview (denoising and adaptive sampling off;
``bpy.ops.render.render``, scene sync included as illum's export is), in the
same process.  Target: a warm preview within TARGET_S seconds (an edit redraws its
preview before the next one).  Writes bench/results/preview.json.

    .venv/bin/python bench/preview.py [--runs 5]
"""
import argparse
import datetime
import json
import os
import platform
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import addon  # noqa: E402
from addon.engine import _size, job_settings, make_render_settings  # noqa: E402
from addon.export import export_scene  # noqa: E402
from scenes import _common as C  # noqa: E402

TARGET_S = 1.0
SIZE = 128
MODES = ("PREVIEW", "LOCAL", "WHITTED", "PATH")


def materials():
    return {"plastic": C.principled("plastic", (0.8, 0.1, 0.1), roughness=0.4),
            "metal": C.principled("metal", (0.9, 0.7, 0.3), roughness=0.2, metallic=1.0),
            "glass": C.glass("glass", (1.0, 1.0, 1.0), 1.45, 0.0),
            "emission": C.emission("emission", (1.0, 0.6, 0.2), 3.0)}


def preview_scene():
    scene = C.begin(None, "preview")
    C.set_render(scene, SIZE, SIZE)
    C.set_world(scene, (0.05, 0.05, 0.05), 1.0)
    n = 12
    verts, faces = C.grid(n, n, 8.0, 8.0)
    C.mesh_object(scene, "floor", verts, faces,
                  materials=[C.diffuse("light", (0.8, 0.8, 0.8)), C.diffuse("dark", (0.1, 0.1, 0.1))],
                  material_index=[(i + j) % 2 for i in range(n) for j in range(n)])
    sv, sf = C.uv_sphere(1.0, 64, 32)
    ball = C.mesh_object(scene, "ball", sv, sf, smooth=True, location=(0.0, 0.0, 1.0))
    C.light(scene, "AREA", "key", (3.0, -3.0, 5.0), target=(0, 0, 1), energy=800.0, size=2.0)
    C.light(scene, "POINT", "fill", (-4.0, -2.0, 3.0), energy=200.0, shadow_soft_size=0.5)
    C.camera(scene, (0.0, -5.5, 2.2), (0.0, 0.0, 0.9), lens=50.0)
    return C.finish(scene), ball


def illum_preview(scene, eng, runs):
    """(first seconds, median warm seconds, all warm) of the add-on's preview path."""
    def once():
        t0 = time.perf_counter()
        d = job_settings(scene, True)
        settings = make_render_settings(eng, d)
        W, H = _size(scene, True)
        sc = export_scene(bpy.context.evaluated_depsgraph_get(), width=W, height=H)
        out = eng.render(sc, settings)
        img = out.image[..., :3]
        assert out.image.shape[:2] == (H, W) and np.isfinite(img).all() and img.max() > 0.01
        return time.perf_counter() - t0, out
    first, _ = once()
    times = [once()[0] for _ in range(runs)]
    return first, statistics.median(times), times


def cycles_preview(scene, runs):
    scene.render.engine = "CYCLES"
    scene.cycles.samples = int(scene.illum.preview_samples)
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.device = "CPU"
    bpy.ops.render.render()                      # warm-up: kernels, scene sync
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        bpy.ops.render.render()
        times.append(time.perf_counter() - t0)
    scene.render.engine = "ILLUM"
    return statistics.median(times), times


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("-o", "--output", default=os.path.join(ROOT, "bench", "results", "preview.json"))
    a = ap.parse_args(argv)
    scene, ball = preview_scene()             # (reads factory settings: register after)
    addon.register()
    eng = addon._vendor.load_engine()
    scene.render.engine = "ILLUM"
    rows = []
    for mname, mat in materials().items():
        ball.data.materials.clear()
        ball.data.materials.append(mat)
        peer, peer_all = cycles_preview(scene, a.runs)
        for mode in MODES:
            scene.illum.mode = mode
            first, med, times = illum_preview(scene, eng, a.runs)
            row = {"material": mname, "mode": mode, "preview_samples": int(scene.illum.preview_samples),
                   "first_seconds": first, "warm_seconds_median": med, "warm_seconds_all": times,
                   "cycles_seconds_median": peer, "cycles_seconds_all": peer_all,
                   "ratio_to_cycles": med / peer, "target_seconds": TARGET_S, "meets_target": med <= TARGET_S}
            rows.append(row)
            print(f"{mname:9s} {mode:8s} illum {med:.3f} s (first {first:.2f} s)  Cycles {scene.illum.preview_samples} spp "
                  f"{peer:.3f} s  ratio {med / peer:.2f}x  target {TARGET_S} s "
                  f"{'met' if med <= TARGET_S else 'MISSED'}", flush=True)
    res = {"benchmark": "preview", "size": SIZE, "runs": a.runs,
           "rows": rows, "all_met": all(r["meets_target"] for r in rows),
           "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                       "python": platform.python_version(), "blender": bpy.app.version_string},
           "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    with open(a.output, "w") as f:
        json.dump(res, f, indent=2)
    print("wrote", a.output)


if __name__ == "__main__":
    main()
