"""LOCAL on a ~1M-triangle scene at 1920x1080, 1 sample: seconds per frame.

The scene is built in numpy: a finely tessellated smooth UV sphere (~1M
triangles) on a ground quad, a point, a spot and a sun light, Phong
shading (AUTO: smooth faces with corner normals).  The first render compiles
and warms caches; the reported frame is the best of the warm runs.  Target:
<= 2 s per frame on 2 cores.  Writes bench/results/local.json.

    python bench/local.py [--width 1920 --height 1080 --rings 500 --segments 1000 --runs 2]
"""
import argparse
import datetime
import json
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from engine import render                                      # noqa: E402
from engine.demo import look_at                                # noqa: E402
from engine.render import RenderSettings                       # noqa: E402
from engine.scene import Camera, Lights, Materials, Scene      # noqa: E402


def sphere(rings, segments, radius=1.0, center=(0, 0, 1.0)):
    """Vectorised UV sphere, CCW from outside: vertices, triangles, per-vertex normals."""
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    a = i * segments + j
    b = i * segments + (j + 1) % segments
    c = (i + 1) * segments + j
    d = (i + 1) * segments + (j + 1) % segments
    t1 = np.stack([a, d, b], -1)[1:].reshape(-1, 3)          # skip the degenerate pole rows
    t2 = np.stack([a, c, d], -1)[:-1].reshape(-1, 3)
    return np.asarray(center) + radius * n, np.concatenate([t1, t2]).astype(np.int32), n


def scene(width, height, rings, segments):
    v, t, n = sphere(rings, segments)
    g = np.array([[-6, -6, 0], [6, -6, 0], [6, 6, 0], [-6, 6, 0]], float)
    gt = np.array([[0, 1, 2], [0, 2, 3]]) + len(v)
    verts = np.concatenate([v, g]).astype(np.float32)
    tris = np.concatenate([t, gt]).astype(np.int32)
    normals = np.concatenate([n[t], np.tile([0, 0, 1.0], (2, 3, 1))]).astype(np.float32)
    smooth = np.r_[np.ones(len(t), bool), np.zeros(2, bool)]
    material = np.r_[np.zeros(len(t), np.int32), np.ones(2, np.int32)]
    mats = Materials.make(kd=[(0.7, 0.3, 0.2), (0.6, 0.6, 0.6)], ka=[(0.1, 0.05, 0.03), (0.1, 0.1, 0.1)],
                          ks=[(0.4, 0.4, 0.4), (0.0, 0.0, 0.0)], n=[60, 1])
    spot = look_at([2.5, -2.0, 4.0], [0, 0, 1])
    sun = look_at([0, 0, 0], [-0.3, 0.5, -1.0])
    lights = Lights.make(["POINT", "SPOT", "SUN"], power=[800.0, 1500.0, 2.0],
                         matrix=[np.eye(4), spot, sun], spot_size=[0.8, 0.8, 0.8],
                         spot_blend=[0.2, 0.2, 0.2])
    lights.matrix[0, :3, 3] = (-2.0, -3.0, 3.0)
    cam = Camera(width=width, height=height, matrix=look_at([0, -4.2, 1.6], [0, 0, 0.9]), lens_mm=35)
    return Scene(vertices=verts, triangles=tris, normals=normals, smooth=smooth, material=material,
                 materials=mats, lights=lights, camera=cam, world=np.array([0.05, 0.05, 0.06], np.float32),
                 name="local_bench")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--rings", type=int, default=500)
    ap.add_argument("--segments", type=int, default=1000)
    ap.add_argument("--runs", type=int, default=2, help="warm runs after the first (compiling) one")
    ap.add_argument("--shading", default="AUTO")
    ap.add_argument("--model", default="PHONG")
    ap.add_argument("-o", "--output", default=os.path.join(os.path.dirname(__file__), "results", "local.json"))
    a = ap.parse_args(argv)
    import numba
    t0 = time.perf_counter()
    sc = scene(a.width, a.height, a.rings, a.segments)
    t_build = time.perf_counter() - t0
    st = RenderSettings(mode="LOCAL", samples=1, shading=a.shading, model=a.model)
    runs = []
    for k in range(a.runs + 1):
        out = render(sc, st)
        tm = out.stats["timings"]
        runs.append({"total_s": tm["total"], "bvh_s": tm["bvh"], "prepare_s": tm["prepare"],
                     "render_s": tm["render"]})
        print(f"run {k}{' (cold: compiles)' if k == 0 else ''}: total {tm['total']:.3f} s "
              f"(bvh {tm['bvh']:.3f}, prepare {tm['prepare']:.3f}, render {tm['render']:.3f})")
    warm = runs[1:] or runs
    best = min(warm, key=lambda r: r["render_s"])
    mpix = a.width * a.height / 1e6
    res = {
        "benchmark": "LOCAL 1 spp, Phong shading, 3 lights, no shadows",
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "numba_threads": numba.get_num_threads()},
        "versions": {"python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__},
        "scene": {"triangles": int(sc.triangle_count), "width": a.width, "height": a.height,
                  "shading": a.shading, "model": a.model, "scene_build_s": t_build},
        "seconds_per_frame": best["render_s"],
        "seconds_per_frame_median": float(np.median([r["render_s"] for r in warm])),
        "seconds_per_frame_with_bvh": best["total_s"],
        "mpixels_per_second": mpix / best["render_s"],
        "target_seconds_per_frame": 2.0,
        "meets_target": best["render_s"] <= 2.0,
        "runs": runs,
        "stats_local": out.stats.get("local"),
        "note": "seconds_per_frame = the render loop (camera rays, traversal, shading, film) of the "
                "best warm run (median of the warm runs beside it: the 2-core machine is shared, timings vary by ~30 %); seconds_per_frame_with_bvh adds the BVH build and LOCAL's preparation.",
    }
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    with open(a.output, "w") as f:
        json.dump(res, f, indent=2)
    print(f"{res['seconds_per_frame']:.3f} s/frame ({res['mpixels_per_second']:.2f} Mpixel/s), "
          f"{res['seconds_per_frame_with_bvh']:.3f} s with BVH build; target 2 s -> "
          f"{'met' if res['meets_target'] else 'NOT met'}; {a.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
