"""Export benchmark (issue: Blender integration): depsgraph -> engine.Scene.

Targets: a 1M-triangle mesh in <= 1 s; 10k instances in <= 2 s.  Builds the
catalogue scenes large_mesh and instances with bpy, then times
addon.export.export_scene on the evaluated depsgraph (median of 3, after one
warm-up that pays for imports), with Blender's own depsgraph evaluation timed
separately, as the peer cost in the same run.  Writes bench/results/export.json.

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


def main():
    rows = [bench("large_mesh", 1.0), bench("instances", 2.0)]
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "")
    out = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": {"cpu": cpu, "cores": os.cpu_count(),
           "load_average": os.getloadavg()}, "versions": {"python": platform.python_version(),
           "blender": bpy.app.version_string}, "results": rows}
    os.makedirs(os.path.join(ROOT, "bench", "results"), exist_ok=True)
    with open(os.path.join(ROOT, "bench", "results", "export.json"), "w") as f:
        json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
