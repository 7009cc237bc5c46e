"""Leaving out what a scene does not need: pruned vs unpruned, AUTO vs PATH.

1. Pruning, per mode, on a lone sphere (the plan proves no light can be
   blocked and no bounce ray leaving the body can meet geometry) against the
   same render with options["prune"] = False — the images must be
   bit-identical, the pruned one faster.
2. AUTO vs PATH, each against a converged PATH reference, on a scene where
   AUTO picks LOCAL (a lone Lambert sphere under a point light) and one where
   it picks HYBRID (a diffuse box): time for each to reach a target RMSE.

Writes bench/results/plan.json.   .venv/bin/python bench/plan.py
"""
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))

from engine import Camera, Lights, Materials, RenderSettings, Scene, render  # noqa: E402
from engine.demo import look_at, uv_sphere  # noqa: E402
from engine.metrics import rmse, time_to_error  # noqa: E402
from stability.cases import closed_box  # noqa: E402
from test_plan import convex_room  # noqa: E402


def lone_sphere(w=320, h=240):
    v, t, n = uv_sphere([0, 0, 0], 1.0, 96, 48)
    cam = Camera(width=w, height=h, matrix=look_at([0, -4, 1], [0, 0, 0]), clip_start=0.05)
    return Scene(vertices=v.astype(np.float32), triangles=t, normals=n[t].astype(np.float32),
                 smooth=np.ones(len(t), bool), materials=Materials.make(1, kd=[[0.8, 0.7, 0.6]], specular=[0.0]),
                 lights=Lights.make(["POINT", "POINT"], power=[800, 300], position=[[2, -3, 3], [-3, -1, 1]]),
                 camera=cam, name="lone_sphere")


def timed(scene, **kw):
    t0 = time.perf_counter()
    out = render(scene, RenderSettings(**kw))
    return out, time.perf_counter() - t0


def lit_lone_sphere(w=160, h=120):
    """The lone sphere, glossy Principled, under a point light with radius and
    a dim world: PATH's NEE and bounce rays are what the plan removes."""
    sc = lone_sphere(w, h)
    sc.materials = Materials.make(1, base_color=[[0.8, 0.7, 0.6]], kd=[[0.8, 0.7, 0.6]], specular=[0.5],
                                  roughness=[0.4])
    sc.lights.radius[:] = 0.3
    sc.world = np.array([0.2, 0.25, 0.3], np.float32)
    return sc


def mirror_lone_sphere(w=160, h=120):
    """The lone sphere with a glossy classic mirror (ks, n, mirror reflectance)."""
    sc = lit_lone_sphere(w, h)
    sc.materials = Materials.make(1, kd=[[0.6, 0.5, 0.4]], ks=[[0.3, 0.3, 0.3]], n=[40.0],
                                  mirror=[[0.3, 0.3, 0.3]], roughness=[0.3])
    return sc


def pruning(label, sc, counter, timing="render", runs=5, **kw):
    """Median time (stats["timings"][timing]) pruned vs options["prune"] = False
    (``runs`` alternating runs)."""
    o = dict(kw.get("options", {}))
    timed(sc, **dict(kw, samples=1, options=dict(o)))                      # compile
    timed(sc, **dict(kw, samples=1, options=dict(o, prune=False)))
    tp, tu = [], []
    opts = kw.pop("options", {})
    for _ in range(runs):
        a, dt = timed(sc, **dict(kw, options=dict(opts)))
        tp.append(a.stats["timings"][timing])
        b, dt = timed(sc, **dict(kw, options=dict(opts, prune=False)))
        tu.append(b.stats["timings"][timing])
    same = bool(np.array_equal(a.image, b.image))
    row = {"scene": label, "pruned_render_s": statistics.median(tp),
           "unpruned_render_s": statistics.median(tu), "speedup": statistics.median(tu) / statistics.median(tp),
           "bit_identical": same, "left_out": a.stats["left_out"],
           "rays_pruned": counter(a.stats), "rays_unpruned": counter(b.stats)}
    print(f"pruning {label}: {row['unpruned_render_s']:.3f} s -> {row['pruned_render_s']:.3f} s "
          f"(x{row['speedup']:.2f}), bit-identical {same}, rays {row['rays_unpruned']} -> {row['rays_pruned']}")
    return row


def pruning_rows():
    return [
        pruning("lone_sphere 320x240, LOCAL + shadows, 4 spp (shadow rays)", lone_sphere(),
                lambda st: st["local"]["shadow_rays"], mode="LOCAL", samples=4, shadows=True),
        pruning("lone_sphere 160x120, PATH glossy, point light r 0.3 + world, 16 spp (all rays)",
                lit_lone_sphere(), lambda st: st["rays"], mode="PATH", samples=16),
        pruning("lone_sphere 160x120, DISTRIBUTED glossy mirror, point light r 0.3, 16 spp (all rays)",
                mirror_lone_sphere(), lambda st: st["rays"], mode="DISTRIBUTED", samples=16),
        pruning("convex room (lights inside, black world), RADIOSITY 0.1 m patches, solve + display "
                "(total time; counter: patches)", convex_room(), lambda st: st["radiosity"]["patches"],
                timing="total", runs=3, mode="RADIOSITY", samples=4,
                options={"patch_size": 0.1, "cache": False}),
    ]


def auto_vs_path(scene, target, ref_spp, spps):
    ref = render(scene, RenderSettings(mode="PATH", samples=ref_spp, seed=99)).image
    curves = {}
    for mode in ("AUTO", "PATH"):
        render(scene, RenderSettings(mode=mode, samples=1))               # compile / warm
        rows = []
        for spp in spps:
            out, dt = timed(scene, mode=mode, samples=spp)
            rows.append({"samples": spp, "seconds": dt, "rmse": rmse(out.image, ref),
                         "chosen": out.stats.get("auto", {}).get("mode", mode)})
        curves[mode] = rows
    tt = {m: time_to_error([r["seconds"] for r in rs], [r["rmse"] for r in rs], target) for m, rs in curves.items()}
    chosen = curves["AUTO"][0]["chosen"]
    print(f"{scene.name}: AUTO -> {chosen}; time to RMSE {target}: AUTO {tt['AUTO']}, PATH {tt['PATH']}")
    return {"scene": scene.name, "auto_chose": chosen, "target_rmse": target, "reference_path_spp": ref_spp,
            "curves": curves, "time_to_target": tt,
            "auto_faster": (tt["AUTO"] is not None and (tt["PATH"] is None or tt["AUTO"] < tt["PATH"]))}


def main():
    import numba
    box = closed_box(0.6)
    box.camera.width, box.camera.height = 96, 96
    box.camera.validate()
    box.name = "diffuse_closed_box_0.6"
    out = {"date": time.strftime("%Y-%m-%d %H:%M:%S"),
           "machine": {"cores": os.cpu_count(), "load_average": os.getloadavg(), "python": platform.python_version(),
                       "numba": numba.__version__},
           "pruning": pruning_rows(),
           "auto_vs_path": [auto_vs_path(lone_sphere(160, 120), 0.03, 1024, [1, 4, 16, 64, 256]),
                            auto_vs_path(box, 0.1, 4096, [1, 4, 16, 64, 256])]}
    with open(os.path.join(ROOT, "bench", "results", "plan.json"), "w") as f:
        json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
