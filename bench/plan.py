"""Leaving out what a scene does not need: pruned vs unpruned, AUTO vs PATH.

1. Pruning, every mode, on the plan scenes — a lone sphere (the plan proves
   no light can be blocked and no bounce ray leaving the body can meet
   geometry) and a convex room with its lights inside (no segment can be
   blocked) — against the same render with options["prune"] = False: the
   images must be bit-identical, the pruned one faster.
2. AUTO vs PATH, each against a converged PATH reference, on a scene where
   AUTO picks LOCAL (a lone Lambert sphere under a point light) and one where
   it picks HYBRID (a diffuse box): time for each to reach a target RMSE.

Writes bench/results/plan.json.   .venv/bin/python bench/plan.py [--pruning-only]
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


def pruning(label, sc, counter, timing="render", runs=3, **kw):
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


def glass_lone_sphere(w=160, h=120):
    """The lone sphere as classic glass (transmittance, Fresnel): refraction
    rays inside are traced, shadow rays and rays leaving it outwards are not."""
    sc = lit_lone_sphere(w, h)
    sc.materials = Materials.make(1, kd=[[0.1, 0.1, 0.1]], ks=[[0.2, 0.2, 0.2]], n=[60.0],
                                  transmittance=[[0.9, 0.9, 0.9]], ior=[1.5])
    return sc


def hybrid_lone_sphere(w=160, h=120):
    """The lone sphere with a Principled mirror part (metallic 0.3) for HYBRID."""
    sc = lone_sphere(w, h)
    sc.materials = Materials.make(1, base_color=[[0.8, 0.7, 0.6]], kd=[[0.8, 0.7, 0.6]], specular=[0.0],
                                  metallic=[0.3], roughness=[0.0])
    sc.world = np.array([0.2, 0.25, 0.3], np.float32)
    return sc


def room(n):
    """tests/test_plan.py's convex room at n x n pixels."""
    sc = convex_room()
    sc.camera.width = sc.camera.height = n
    sc.camera.validate()
    return sc


def _rays(st):
    return st["rays"]


def pruning_rows():
    ropt = {"patch_size": 0.1, "cache": False}
    return [
        pruning("LOCAL: lone_sphere 320x240 + shadows, 4 spp (counter: shadow rays)", lone_sphere(),
                lambda st: st["local"]["shadow_rays"], mode="LOCAL", samples=4, shadows=True),
        pruning("WHITTED: lone_sphere 160x120 classic mirror, 16 spp (all rays)", mirror_lone_sphere(),
                _rays, mode="WHITTED", samples=16),
        pruning("WHITTED: lone_sphere 160x120 classic glass (Fresnel), 16 spp (all rays)", glass_lone_sphere(),
                _rays, mode="WHITTED", samples=16),
        pruning("DISTRIBUTED: lone_sphere 160x120 glossy mirror, point light r 0.3, 16 spp (all rays)",
                mirror_lone_sphere(), _rays, mode="DISTRIBUTED", samples=16),
        pruning("PATH: lone_sphere 160x120 glossy, point light r 0.3 + world, 16 spp (all rays)",
                lit_lone_sphere(), _rays, mode="PATH", samples=16),
        pruning("PATH: convex room 96x96 (lights inside, black world), 16 spp (all rays)", room(96),
                _rays, mode="PATH", samples=16),
        pruning("RADIOSITY: convex room 96x96, 0.1 m patches, solve + display (total time; counter: patches)",
                room(96), lambda st: st["radiosity"]["patches"], timing="total", runs=3,
                mode="RADIOSITY", samples=4, options=dict(ropt)),
        pruning("RADIOSITY: lone_sphere 160x120 + world, solve + display (total time; counter: patches)",
                lit_lone_sphere(), lambda st: st["radiosity"]["patches"], timing="total", runs=3,
                mode="RADIOSITY", samples=4, options={"cache": False}),
        pruning("HYBRID: convex room 96x96, 0.1 m patches, solve + display (total time; counter: patches)",
                room(96), lambda st: st["radiosity"]["patches"], timing="total", runs=3,
                mode="HYBRID", samples=4, options=dict(ropt)),
        pruning("HYBRID: lone_sphere 160x120 metallic 0.3 + world, solve + display, 16 spp (total time; "
                "counter: patches)", hybrid_lone_sphere(), lambda st: st["radiosity"]["patches"],
                timing="total", runs=3, mode="HYBRID", samples=16, options={"cache": False}),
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
    """``--pruning-only``: rerun the pruning rows and keep the file's AUTO vs
    PATH curves (with their own date)."""
    import numba
    path = os.path.join(ROOT, "bench", "results", "plan.json")
    machine = {"cores": os.cpu_count(), "load_average": os.getloadavg(), "python": platform.python_version(),
               "numba": numba.__version__}
    if "--pruning-only" in sys.argv[1:]:
        with open(path) as f:
            out = json.load(f)
        out.setdefault("auto_vs_path_date", out.get("date"))
        out.update({"date": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": machine, "pruning": pruning_rows()})
        with open(path, "w") as f:
            json.dump(out, f, indent=2)
        return
    box = closed_box(0.6)
    box.camera.width, box.camera.height = 96, 96
    box.camera.validate()
    box.name = "diffuse_closed_box_0.6"
    out = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": machine,
           "pruning": pruning_rows(),
           "auto_vs_path": [auto_vs_path(lone_sphere(160, 120), 0.03, 1024, [1, 4, 16, 64, 256]),
                            auto_vs_path(box, 0.1, 4096, [1, 4, 16, 64, 256])]}
    out["auto_vs_path_date"] = out["date"]
    with open(path, "w") as f:
        json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
