"""Export benchmark (issue: Blender integration): depsgraph -> engine.Scene.

Targets: a 1M-triangle mesh in <= 1 s; 10k instances in <= 2 s.  Builds the
catalogue scenes large_mesh and instances with bpy, then times
addon.export.export_scene on the evaluated depsgraph (median of 3, after one
warm-up that pays for imports), with Blender's own depsgraph evaluation timed
separately, as the peer cost in the same run.  Writes bench/results/export.json.

Instancing (``instancing`` rows): 10,000 vertex instances of a 20,000-triangle
mesh, exported as instances (one prototype + matrices) and rendered (PREVIEW,
small image): export, BVH build (two levels), render time and peak traced
memory (tracemalloc: numpy arrays, which hold all mesh and BVH data).  The
flattened peer runs in the same process on the same mesh, but its 200M
triangles (> 16 GB) do not fit this machine, so it runs at FLAT_INSTANCES
instances with ``export_scene(instancing=False)`` and its numbers are also
given scaled linearly to 10,000 instances (marked ``extrapolated``).

    .venv/bin/python bench/export.py
"""
import json
import os
import platform
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import bpy  # noqa: E402

from addon.export import export_scene  # noqa: E402
from scenes import catalogue  # noqa: E402


def bench(name, target):
    catalogue.build(name)
    t0 = time.perf_counter()
    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()
    t_eval = time.perf_counter() - t0
    export_scene(dg)                          # warm-up: imports, first numpy paths
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        sc = export_scene(dg)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    n_inst = sum(1 for i in dg.object_instances if i.is_instance)
    row = {"scene": name, "triangles": int(sc.triangle_count), "instances": n_inst,
           "export_seconds_median": med, "export_seconds_all": times,
           "blender_depsgraph_eval_seconds": t_eval, "target_seconds": target, "meets_target": med <= target}
    print(f"{name:12s} {sc.triangle_count:>9d} tris {n_inst:>6d} instances: export {med:.3f} s "
          f"(target {target} s, {'met' if med <= target else 'MISSED'}); Blender's depsgraph eval {t_eval:.3f} s")
    return row


INSTANCES = 10_000
FLAT_INSTANCES = 100
PROTO_GRID = 100          # 100 x 100 quads = 20,000 triangles


def _instancing_scene(n_instances):
    """n_instances vertex instances of a 20k-triangle wavy tile; a sun; a camera."""
    import numpy as np
    from scenes import _common as C
    scene = C.begin(None, "instancing_bench")
    C.set_render(scene, 64, 48)
    side = int(round(n_instances ** 0.5))
    c = (np.arange(side) - (side - 1) / 2) * 0.12
    X, Y = np.meshgrid(c, c)
    pts = np.stack([X, Y, 0.02 * np.sin(7 * X) * np.cos(5 * Y)], -1).reshape(-1, 3)[:n_instances]
    holder = C.vertex_instancer(scene, "instancer", pts)
    gv, gf = C.grid(PROTO_GRID, PROTO_GRID, 0.1, 0.1, height=lambda x, y: 0.01 * np.sin(60 * x) * np.cos(50 * y))
    tile = C.mesh_object(scene, "tile", gv, gf, [C.diffuse("tile", (0.7, 0.6, 0.5))], smooth=True)
    tile.parent = holder
    C.light(scene, "SUN", "sun", (0.0, 0.0, 5.0), target=(0.3, 0.2, 0.0), energy=3.0, angle=0.0)
    f = side / 100.0                      # the camera frames the field alike at every size
    C.camera(scene, (0.0, -10.0 * f, 8.0 * f), (0.0, 0.0, 0.0), lens=40.0)
    bpy.context.view_layer.update()
    return scene


def _instancing_run(n_instances, instancing):
    import tracemalloc
    from engine import RenderSettings, render
    _instancing_scene(n_instances)
    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()
    export_scene(dg, instancing=instancing)               # warm-up (imports)
    tracemalloc.start()
    t0 = time.perf_counter()
    sc = export_scene(dg, instancing=instancing)
    t_export = time.perf_counter() - t0
    out = render(sc, RenderSettings(mode="PREVIEW", samples=1, options={"film_transparent": True}))  # alpha: coverage
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    tm = out.stats["timings"]
    return {"instances": n_instances, "as_instances": instancing, "stored_triangles": int(sc.triangle_count),
            "rendered_triangles": int(sc.flattened_triangle_count), "export_seconds": t_export,
            "bvh_seconds": tm["bvh"], "render_seconds": tm["render"], "peak_traced_bytes": int(peak),
            "pixels_hit": float((out.image[..., 3] > 0).mean()),
            "image": "64x48 PREVIEW 1 spp"}


def bench_instancing():
    from engine import RenderSettings, render
    _instancing_scene(4)
    render(export_scene(bpy.context.evaluated_depsgraph_get()), RenderSettings(mode="PREVIEW", samples=1))
    render(export_scene(bpy.context.evaluated_depsgraph_get(), instancing=False),
           RenderSettings(mode="PREVIEW", samples=1))                  # compile both paths untraced
    inst = _instancing_run(INSTANCES, True)
    flat = _instancing_run(FLAT_INSTANCES, False)
    k = INSTANCES / FLAT_INSTANCES
    extra = {"instances": INSTANCES, "as_instances": False, "extrapolated": True,
             "rendered_triangles": flat["rendered_triangles"] * k,
             **{f: flat[f] * k for f in ("export_seconds", "bvh_seconds", "peak_traced_bytes")}}
    for r in (inst, flat, extra):
        print(f"instancing {r['instances']:>6d} {'instances' if r['as_instances'] else 'flattened'}"
              f"{' (extrapolated)' if r.get('extrapolated') else ''}: "
              f"{r['rendered_triangles'] / 1e6:.1f}M triangles, export {r['export_seconds']:.3f} s, "
              f"BVH {r['bvh_seconds']:.3f} s, render {r.get('render_seconds', float('nan')):.3f} s, "
              f"peak {r['peak_traced_bytes'] / 1e6:.0f} MB")
    return {"scene": "instancing", "instanced": inst, "flattened": flat, "flattened_extrapolated": extra,
            "peak_memory_ratio_flattened_over_instanced": extra["peak_traced_bytes"] / inst["peak_traced_bytes"]}


def main():
    rows = [bench("large_mesh", 1.0), bench("instances", 2.0), bench_instancing()]
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "")
    out = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": {"cpu": cpu, "cores": os.cpu_count(),
           "load_average": os.getloadavg()}, "versions": {"python": platform.python_version(),
           "blender": bpy.app.version_string}, "results": rows}
    os.makedirs(os.path.join(ROOT, "bench", "results"), exist_ok=True)
    with open(os.path.join(ROOT, "bench", "results", "export.json"), "w") as f:
        json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
