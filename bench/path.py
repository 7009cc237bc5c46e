"""PATH against Cycles on the Cornell box, 128x128 (bench/results/path.json).

    .venv/bin/python bench/path.py [--quick]

Both renderers see the same box (scenes/cornell_box.py's published numbers:
the engine.Scene is built here from the same constants, the bpy scene by its
build()), the same camera matrix (read back from bpy), max 8 bounces (all
kinds), the default Blackman-Harris 1.5 px filter, and Cycles is configured
per shared/CYCLES.md (tests/make_cycles_refs.py: denoising / adaptive
sampling / clamping / light threshold off).  The lamp is shown to the camera
by neither: cornell_box sets visible_camera, but Cycles 5.0 renders the area lamp
invisible to camera rays regardless (checked: no lamp pixels in the reference).

Reference: Cycles at 4096 spp, cached in bench/results/ref_cornell_128.npz.
Then illum and Cycles each render 4, 16, 64, 256, 1024 spp in this run; for
each: wall time, RMSE against the reference (all pixels, RGB), paths/s; and the
time each needs to reach RMSE 0.0137 (log-log interpolation between runs).
Target: illum's time <= 2x Cycles'.  Then both with adaptive sampling at the
same Noise Threshold (0.2 … 0.01, capped at 4096 spp; Cycles' automatic min
samples, illum's engine.render.adaptive_min_samples): time, RMSE, and the
time to the same RMSE from those curves.
"""
import datetime
import json
import math
import os
import pathlib
import platform
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import bpy  # noqa: E402

from scenes import cornell_box as CB  # noqa: E402
from make_cycles_refs import configure_cycles, render_exr  # noqa: E402
from engine.render import RenderSettings, render  # noqa: E402
from engine.scene import Camera, Lights, Materials, Scene  # noqa: E402

SIZE = 128
MAX_BOUNCES = 8
REF_SPP = 4096
SPPS = [4, 16, 64, 256, 1024]
TARGET_RMSE = 0.0137
THRESHOLDS = [0.2, 0.1, 0.05, 0.02, 0.01]     # adaptive sampling runs (both renderers)
ADAPTIVE_CAP = 4096
REF = ROOT / "bench" / "results" / "ref_cornell_128.npz"
OUT = ROOT / "bench" / "results" / "path.json"


def engine_cornell(camera_matrix):
    """engine.Scene of cornell_box 'default' from its published constants."""
    parts = [(CB.FLOOR, 0), (CB.CEILING, 0), (CB.BACK_WALL, 0), (CB.LEFT_WALL, 1), (CB.RIGHT_WALL, 2)]
    parts += [(q, 0) for q in CB.SHORT_BLOCK] + [(q, 0) for q in CB.TALL_BLOCK]
    verts, tris, mats = [], [], []
    for q, m in parts:
        v = CB.to_blender(q)
        n = len(verts) * 4
        verts.append(v)
        tris += [[n, n + 1, n + 2], [n, n + 2, n + 3]]
        mats += [m, m]
    materials = Materials.make(3, base_color=[CB.WHITE, CB.RED, CB.GREEN], specular=[0.0] * 3)
    peak = max(CB.LIGHT_RADIANCE)
    centre = CB.to_blender(CB.LIGHT).mean(axis=0)
    centre[2] -= 0.001
    m = np.eye(4)
    m[:3, 3] = centre
    lights = Lights.make(["AREA"], power=[peak * math.pi * CB.light_area_m2()],
                         color=[[c / peak for c in CB.LIGHT_RADIANCE]], matrix=[m],
                         shape=["RECTANGLE"], size_x=[0.130], size_y=[0.105])
    cam = Camera(width=SIZE, height=SIZE, matrix=camera_matrix, lens_mm=CB.LENS_MM,
                 sensor_width=CB.SENSOR_MM)
    return Scene(vertices=np.concatenate(verts), triangles=np.array(tris, np.int32),
                 materials=materials, lights=lights, camera=cam,
                 material=np.array(mats, np.int32))


def cycles_scene():
    scene = CB.build()
    bpy.context.view_layer.update()
    return scene


def cycles_render(scene, spp, seed=0):
    configure_cycles(scene, spp, MAX_BOUNCES, seed, SIZE, SIZE, filter_width=1.5,
                     filter_type="BLACKMAN_HARRIS")
    t0 = time.perf_counter()
    img = render_exr(scene)[..., :3]
    return img, time.perf_counter() - t0


def cycles_adaptive(scene, threshold, cap=ADAPTIVE_CAP, seed=0):
    """Cycles with its own adaptive sampling (Noise Threshold, automatic Min Samples)."""
    configure_cycles(scene, cap, MAX_BOUNCES, seed, SIZE, SIZE, filter_width=1.5,
                     filter_type="BLACKMAN_HARRIS")
    scene.cycles.use_adaptive_sampling = True
    scene.cycles.adaptive_threshold = threshold
    scene.cycles.adaptive_min_samples = 0
    t0 = time.perf_counter()
    img = render_exr(scene)[..., :3]
    dt = time.perf_counter() - t0
    scene.cycles.use_adaptive_sampling = False
    return img, dt


def illum_render(sc, spp, seed=0, **kw):
    s = RenderSettings(mode="PATH", samples=spp, max_depth=MAX_BOUNCES, seed=seed,
                       options={"lights_visible_camera": False}, **kw)
    t0 = time.perf_counter()
    out = render(sc, s)
    return out.image[..., :3], time.perf_counter() - t0, out


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a, np.float64) - b) ** 2)))


def time_to(runs, target):
    """Time at which RMSE reaches target, log-log interpolation (None if never)."""
    t = np.array([r["time_s"] for r in runs])
    e = np.array([r["rmse"] for r in runs])
    for i in range(len(runs) - 1):
        if e[i] >= target >= e[i + 1]:
            f = (math.log(target) - math.log(e[i])) / (math.log(e[i + 1]) - math.log(e[i]))
            return float(math.exp(math.log(t[i]) + f * (math.log(t[i + 1]) - math.log(t[i]))))
    if e[0] <= target:
        return float(t[0])
    # extrapolate with the last two points' slope
    s = (math.log(e[-1]) - math.log(e[-2])) / (math.log(t[-1]) - math.log(t[-2]))
    if s > -0.1:                      # not converging towards the reference (bias floor)
        return None
    try:
        return float(math.exp(math.log(t[-1]) + (math.log(target) - math.log(e[-1])) / s))
    except OverflowError:
        return None


def main():
    quick = "--quick" in sys.argv
    spps = SPPS[:3] if quick else SPPS
    scene = cycles_scene()
    cam_m = np.array(scene.camera.matrix_world, np.float64)
    sc = engine_cornell(cam_m)
    if REF.exists():
        ref = np.load(REF)["image"].astype(np.float64)
        ref_time = None
    else:
        print(f"rendering the Cycles reference ({REF_SPP} spp) ...", flush=True)
        ref, ref_time = cycles_render(scene, REF_SPP, seed=1234)
        np.savez_compressed(REF, image=ref.astype(np.float32), spp=REF_SPP)
    illum_render(sc, 1)                       # JIT warm-up (cached kernels load here)
    runs = {"illum": [], "cycles": []}
    for spp in spps:
        img, dt = cycles_render(scene, spp)
        runs["cycles"].append(dict(spp=spp, time_s=dt, rmse=rmse(img, ref),
                                   paths_per_s=SIZE * SIZE * spp / dt))
        img, dt, out = illum_render(sc, spp)
        runs["illum"].append(dict(spp=spp, time_s=dt, rmse=rmse(img, ref),
                                  paths_per_s=SIZE * SIZE * spp / dt,
                                  rays_per_s=out.stats["rays_per_second"]))
        print(spp, runs["cycles"][-1], runs["illum"][-1], flush=True)
    t_i = time_to(runs["illum"], TARGET_RMSE)
    t_c = time_to(runs["cycles"], TARGET_RMSE)
    # adaptive sampling: the same Noise Threshold in both renderers
    adaptive = {"illum": [], "cycles": []}
    for thr in (THRESHOLDS[:2] if quick else THRESHOLDS):
        img, dt = cycles_adaptive(scene, thr)
        adaptive["cycles"].append(dict(threshold=thr, time_s=dt, rmse=rmse(img, ref)))
        img, dt, out = illum_render(sc, ADAPTIVE_CAP, noise_threshold=thr)
        ad = out.stats["adaptive"]
        adaptive["illum"].append(dict(threshold=thr, time_s=dt, rmse=rmse(img, ref),
                                      mean_spp=ad["mean_samples"], min_spp=ad["min_pixel_samples"],
                                      max_spp=ad["max_pixel_samples"], halt=out.stats["halt"]))
        print("adaptive", thr, adaptive["cycles"][-1], adaptive["illum"][-1], flush=True)
    ta_i = time_to(adaptive["illum"], TARGET_RMSE)
    ta_c = time_to(adaptive["cycles"], TARGET_RMSE)
    import numba
    res = dict(
        benchmark="PATH vs Cycles, Cornell box 128x128, max 8 bounces, Blackman-Harris 1.5 px",
        date=datetime.datetime.now().isoformat(timespec="seconds"),
        machine=dict(platform=platform.platform(), processor=platform.processor(),
                     cpus=os.cpu_count(), numba_threads=numba.get_num_threads(),
                     note="shared 2-core box: other jobs may run concurrently"),
        versions=dict(python=platform.python_version(), numpy=np.__version__,
                      numba=numba.__version__, blender=bpy.app.version_string),
        reference=dict(renderer="Cycles CPU", spp=REF_SPP, seed=1234, render_time_s=ref_time,
                       file=str(REF.relative_to(ROOT))),
        target_rmse=TARGET_RMSE, runs=runs,
        time_to_target_s=dict(illum=t_i, cycles=t_c),
        ratio_illum_over_cycles=(t_i / t_c) if (t_i and t_c) else None,
        target="illum time to RMSE 0.0137 <= 2x Cycles'",
        met=bool(t_i and t_c and t_i <= 2 * t_c),
        adaptive=dict(runs=adaptive, cap_spp=ADAPTIVE_CAP,
                      time_to_target_s=dict(illum=ta_i, cycles=ta_c),
                      ratio_illum_over_cycles=(ta_i / ta_c) if (ta_i and ta_c) else None,
                      illum_adaptive_over_fixed=(ta_i / t_i) if (ta_i and t_i) else None),
    )
    OUT.write_text(json.dumps(res, indent=2))
    print(json.dumps({k: res[k] for k in ("time_to_target_s", "ratio_illum_over_cycles", "met")}))


if __name__ == "__main__":
    main()
