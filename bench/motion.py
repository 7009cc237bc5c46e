"""Motion blur of 10,000 moving instances (issue: Blender integration, export).

The catalogue scene ``instances`` (10,000 vertex instances of a 12-triangle
cube) with its instancer turning about +Z (0.2 rad per frame, linear keys), so
that every instance moves on its own arc; motion blur on, shutter 0.5 frame.
Per run, in one process:

* export: ``export_scene`` with motion blur (3 depsgraph samples) against the
  same export without motion blur — the cube stays ONE prototype either way;
* Illum DISTRIBUTED (4 spp, 160 x 120): moving vs the same scene still;
* Cycles (CPU, same samples and size, path tracing with diffuse_bounces 0),
  the peer, moving vs still.

The figure of merit is each renderer's motion-blur overhead (moving / still
time), and illum's moving time against Cycles'.  Medians of 3 after a warm-up.
Writes bench/results/motion.json.

    .venv/bin/python bench/motion.py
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
import numpy as np  # noqa: E402

from reference.cycles import configure_cycles  # noqa: E402
from addon.export import export_scene  # noqa: E402
from scenes import _common as C  # noqa: E402
from scenes import catalogue  # noqa: E402

W, H, SPP, REPS = 160, 120, 4, 3


def _median(f, reps=REPS):
    f()                                           # warm-up (imports, kernel cache)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def build():
    sc = catalogue.build("instances")
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = W, H, 100
    ob = bpy.data.objects["instancer"]
    for f, a in ((1, 0.0), (3, 0.4)):
        ob.rotation_euler.z = a
        ob.keyframe_insert("rotation_euler", frame=f)
    C.linear_keys(ob)
    sc.frame_set(2)
    sc.render.motion_blur_shutter = 0.5
    return sc


def main():
    from engine import RenderSettings, render
    sc = build()
    rows = {}
    for moving in (False, True):
        sc.render.use_motion_blur = moving
        dg = bpy.context.evaluated_depsgraph_get()
        med, all_t, s = _median(lambda: export_scene(dg))
        st = RenderSettings(mode="DISTRIBUTED", samples=SPP, seed=1)
        rmed, rall, out = _median(lambda: render(s, st))
        configure_cycles(sc, SPP, diffuse_bounces=0)
        sc.render.use_motion_blur = moving
        sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = W, H, 100
        cmed, call, _ = _median(lambda: bpy.ops.render.render(write_still=False))
        key = "moving" if moving else "still"
        rt = out.stats["raytree"]
        rows[key] = {"export_seconds_median": med, "export_seconds_all": all_t,
                     "triangles": int(s.triangle_count), "instances": int(s.instances.count),
                     "moving_instances": rt["moving_instances"], "moving_objects": rt["moving_objects"],
                     "illum_render_seconds_median": rmed, "illum_render_seconds_all": rall,
                     "illum_image_finite": bool(np.isfinite(out.image).all()),
                     "cycles_render_seconds_median": cmed, "cycles_render_seconds_all": call,
                     "illum_over_cycles": rmed / cmed}
        print(f"{key:6s}: export {med:.3f} s ({s.triangle_count} tris, {s.instances.count} instances, "
              f"{rt['moving_instances']} moving); illum DISTRIBUTED {rmed:.2f} s, Cycles {cmed:.2f} s "
              f"-> {rmed / cmed:.2f}x")
    ov_i = rows["moving"]["illum_render_seconds_median"] / rows["still"]["illum_render_seconds_median"]
    ov_c = rows["moving"]["cycles_render_seconds_median"] / rows["still"]["cycles_render_seconds_median"]
    print(f"motion-blur overhead (moving / still): illum {ov_i:.2f}x, Cycles {ov_c:.2f}x")
    res = {"benchmark": "motion", "date": time.strftime("%Y-%m-%d"), "machine": platform.processor() or
           platform.machine(), "cpu_count": os.cpu_count(), "numba_threads": int(__import__("numba").get_num_threads()),
           "image": [W, H], "samples": SPP, "rows": rows,
           "overhead_illum": ov_i, "overhead_cycles": ov_c}
    os.makedirs(os.path.join(ROOT, "bench", "results"), exist_ok=True)
    with open(os.path.join(ROOT, "bench", "results", "motion.json"), "w") as f:
        json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
