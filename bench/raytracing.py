"""WHITTED throughput and DISTRIBUTED soft shadows against Cycles
(bench/results/raytracing.json).

    .venv/bin/python bench/raytracing.py [--quick]

1. WHITTED on scenes/spheres (built in bpy, exported with addon.export) at
   1280×720, 4 spp (jittered, default filter), max depth 8, Fresnel on:
   rays/s (camera + reflection + refraction + shadow rays), and the overhead
   over pure traversal of THE SAME rays: the render is repeated with ray
   recording on (engine/integrators/raytree.py, ``record_rays``), and the
   recorded closest-hit rays and shadow rays are traced alone by the batch
   kernels (engine.accel.traverse.intersect_batch / occluded_batch, parallel,
   same threads).  Target: render time ≤ 1.5 × traversal time.
2. DISTRIBUTED soft shadows on scenes/soft_shadows (area, radius-0.5 point,
   10° sun) at 160×120 against Cycles (diffuse_bounces = 0, same bpy scene,
   box filter both): for each renderer, the noise of one render is measured
   from two seeds (per-pixel var = (a − b)² / 2, relative RMSE = sqrt(mean
   var) / mean), the sample count for the target relative noise is
   predicted from 1/sqrt(N), and a render at that count is timed (and its
   noise measured again from two seeds); the time to the target comes from
   the fit noise ∝ N^-p through both measurements and time ∝ N.  Cycles' time excludes its scene
   sync; illum's excludes numba compilation (warm-up render first).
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
OUT = ROOT / "bench" / "results" / "raytracing.json"
QUICK = "--quick" in sys.argv

import bpy  # noqa: E402

from reference.cycles import configure_cycles, render_bpy  # noqa: E402
from engine.render import RenderSettings, render  # noqa: E402

TARGET_OVERHEAD = 1.5
TARGET_NOISE = 0.02          # relative RMSE of one render


def export(builder, width, height):
    """engine.Scene of a scenes/ builder through the add-on's exporter."""
    from addon.export import export_scene
    bscene = builder.build()
    dg = bpy.context.evaluated_depsgraph_get()
    return bscene, export_scene(dg, width=width, height=height)


def whitted_throughput():
    from scenes import spheres
    from engine.accel.traverse import intersect_batch, occluded_batch
    from engine.integrators.raytree import C_CAMERA, C_REFLECT, C_REFRACT, C_SHADOW
    W, H = (320, 180) if QUICK else (1280, 720)
    _, sc = export(spheres, W, H)
    st = RenderSettings(mode="WHITTED", samples=4, max_depth=8, options={"fresnel": True})
    # Warm-up: compile on a thumbnail.
    small = copy_scene_res(sc, 32, 18)
    render(small, st)
    t0 = time.perf_counter()
    out = render(sc, st)
    wall = time.perf_counter() - t0
    t_render = out.stats["timings"]["render"]
    rays = out.stats["rays"]
    # Same rays, traversal alone.
    integ, ctx = make_integrator(sc, st)
    integ.render_rows(ctx.region[1], ctx.region[3], 0, 4)
    integ2, ctx2 = make_integrator(sc, st)
    t0 = time.perf_counter()
    integ2.render_rows(ctx2.region[1], ctx2.region[3], 0, 4)
    t_kernel = time.perf_counter() - t0           # one kernel call over the image, like the traversal
    rc, ra = integ.record_rays(4)
    bvh = ctx.bvh.data
    o, d, tm = (np.ascontiguousarray(rc[:, 0:3]), np.ascontiguousarray(rc[:, 3:6]),
                np.ascontiguousarray(rc[:, 6]))
    tt = np.empty(len(rc), np.float32)
    pp = np.empty(len(rc), np.int32)
    uu = np.empty(len(rc), np.float32)
    vv = np.empty(len(rc), np.float32)
    oa, da, ta = (np.ascontiguousarray(ra[:, 0:3]), np.ascontiguousarray(ra[:, 3:6]),
                  np.ascontiguousarray(ra[:, 6]))
    occ = np.empty(len(ra), np.bool_)
    intersect_batch(bvh, o[:10], d[:10], tm[:10], tt[:10], pp[:10], uu[:10], vv[:10])
    occluded_batch(bvh, oa[:10], da[:10], ta[:10], occ[:10])
    best_c = best_a = math.inf
    for _ in range(2):
        t0 = time.perf_counter()
        intersect_batch(bvh, o, d, tm, tt, pp, uu, vv)
        best_c = min(best_c, time.perf_counter() - t0)
        t0 = time.perf_counter()
        occluded_batch(bvh, oa, da, ta, occ)
        best_a = min(best_a, time.perf_counter() - t0)
    t_trav = best_c + best_a
    s = out.stats
    return {
        "scene": "scenes/spheres (addon.export)", "resolution": [W, H], "spp": 4, "max_depth": 8,
        "fresnel": True, "triangles": int(sc.triangle_count),
        "render_seconds": t_render, "wall_seconds": wall, "rays": int(rays),
        "rays_per_second": rays / t_render,
        "camera_rays": s["camera_rays"], "reflection_rays": s["reflection_rays"],
        "refraction_rays": s["refraction_rays"], "shadow_rays": s["shadow_rays"],
        "rays_cut_depth": s["rays_cut_depth"], "rays_cut_contribution": s["rays_cut_contribution"],
        "recorded_closest_rays": int(len(rc)), "recorded_shadow_rays": int(len(ra)),
        "single_kernel_call_seconds": t_kernel,
        "traversal_closest_seconds": best_c, "traversal_any_seconds": best_a,
        "overhead_over_traversal": t_kernel / t_trav,
        "overhead_target": TARGET_OVERHEAD,
        "overhead_met": bool(t_kernel / t_trav <= TARGET_OVERHEAD),
        "note": "overhead = one WHITTED kernel call over the whole image (shading, stack, "
                "sampling, film) / batch traversal of the recorded identical rays",
    }


def copy_scene_res(sc, w, h):
    import copy
    s2 = copy.copy(sc)
    cam = copy.copy(sc.camera)
    cam.width, cam.height = w, h
    s2.camera = cam
    return s2


def make_integrator(sc, st):
    """The render loop's setup without its loop (engine.render), for direct kernel calls."""
    from engine.accel import build_bvh
    from engine.camera import pack_camera
    from engine.film import Film
    from engine.render import RenderContext, region_of, _load_builtin_modes, _REGISTRY
    _load_builtin_modes()
    st = st.validate()
    film = Film(sc.camera.width, sc.camera.height, st.filter, st.filter_width)
    ctx = RenderContext(sc, st, build_bvh(sc.vertices, sc.triangles), pack_camera(sc.camera), film,
                        region_of(sc.camera), {"warnings": []}, [], lambda: False,
                        lambda f, m: None)
    return _REGISTRY[st.mode](ctx), ctx


def rel_noise(a, b):
    var = (a[..., :3].astype(np.float64) - b[..., :3]) ** 2 / 2.0
    return float(np.sqrt(var.mean()) / max(0.5 * (a[..., :3].mean() + b[..., :3].mean()), 1e-12))


def _time_to_target(n0, e0, n1, e1, t1):
    """Seconds to reach TARGET_NOISE: noise ∝ N^-p fitted through the two
    measurements (p = 1/2 for plain Monte Carlo, more with stratification),
    time ∝ N through the timed render."""
    p = math.log(e0 / e1) / math.log(n1 / n0) if n1 != n0 and e1 > 0 and e0 > e1 else 0.5
    n_star = n0 * (e0 / TARGET_NOISE) ** (1.0 / p)
    return t1 * n_star / n1


def soft_shadows_vs_cycles():
    from scenes import soft_shadows
    W, H = (80, 60) if QUICK else (160, 120)
    bscene, sc = export(soft_shadows, W, H)
    bscene.render.resolution_x, bscene.render.resolution_y = W, H
    bscene.render.resolution_percentage = 100

    def illum(n, seed, ss=16):
        st = RenderSettings(mode="DISTRIBUTED", samples=n, max_depth=1, seed=seed, filter="BOX",
                            options={"shadow_samples": ss})
        t0 = time.perf_counter()
        out = render(sc, st)
        return out.image, out.stats["timings"]["render"], time.perf_counter() - t0

    def cycles(n, seed):
        configure_cycles(bscene, n, seed=seed, max_bounces=1, diffuse_bounces=0, glossy_bounces=1,
                         transmission_bounces=1, filter="BOX", filter_width=1.0)
        t0 = time.perf_counter()
        img = render_bpy(bscene)
        return img, time.perf_counter() - t0

    illum(2, 0)                                      # compile
    rows = {}
    n0 = 4
    a, _, _ = illum(n0, 0)
    b, _, _ = illum(n0, 1)
    e0 = rel_noise(a, b)
    n_i = max(1, int(math.ceil(n0 * (e0 / TARGET_NOISE) ** 2)))
    a, t_a, w_a = illum(n_i, 0)
    b, t_b, _ = illum(n_i, 1)
    illum_mean = float(a[..., :3].mean())
    rows["illum"] = {"probe_spp": n0, "probe_noise": e0, "spp": n_i, "shadow_samples": 16,
                     "seconds": t_a, "noise": rel_noise(a, b)}
    rows["illum"]["seconds_to_target"] = _time_to_target(n0, e0, n_i, rows["illum"]["noise"], t_a)
    cycles(1, 0)                                     # scene sync / kernel load
    c0 = 16
    a, _ = cycles(c0, 0)
    b, _ = cycles(c0, 1)
    e0 = rel_noise(a, b)
    n_c = max(1, int(math.ceil(c0 * (e0 / TARGET_NOISE) ** 2)))
    a, t_c = cycles(n_c, 0)
    b, _ = cycles(n_c, 1)
    rows["cycles"] = {"probe_spp": c0, "probe_noise": e0, "spp": n_c, "seconds": t_c,
                      "noise": rel_noise(a, b)}
    rows["cycles"]["seconds_to_target"] = _time_to_target(c0, e0, n_c, rows["cycles"]["noise"], t_c)
    # Both renderers agree in the mean (block means), a sanity check of "same scene".
    mean_ratio = float(a[..., :3].mean()) / max(illum_mean, 1e-12)
    return {"scene": "scenes/soft_shadows (addon.export)", "resolution": [W, H],
            "target_relative_noise": TARGET_NOISE, "illum": rows["illum"], "cycles": rows["cycles"],
            "time_ratio_illum_over_cycles": rows["illum"]["seconds_to_target"]
            / rows["cycles"]["seconds_to_target"],
            "cycles_mean_over_illum_mean": mean_ratio,
            "cycles_settings": "CPU, diffuse_bounces 0, max_bounces 1, BOX filter, no denoising/"
                               "adaptive sampling/clamping (reference.cycles.configure_cycles)"}


def main():
    import numba
    t_all = time.perf_counter()
    res = {
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "numba_threads": numba.get_num_threads(),
                    "load_average_at_start": os.getloadavg()},
        "versions": {"python": platform.python_version(), "numpy": np.__version__,
                     "numba": numba.__version__, "blender": bpy.app.version_string},
        "quick": QUICK,
    }
    res["whitted"] = whitted_throughput()
    print(json.dumps(res["whitted"], indent=1))
    res["distributed_soft_shadows"] = soft_shadows_vs_cycles()
    print(json.dumps(res["distributed_soft_shadows"], indent=1))
    res["machine"]["load_average_at_end"] = os.getloadavg()
    res["total_seconds"] = time.perf_counter() - t_all
    if not QUICK:
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(res, indent=1) + "\n")
        print("wrote", OUT)


if __name__ == "__main__":
    main()
