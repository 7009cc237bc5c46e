"""Rendering on a Dask cluster (engine/cluster.py): measured on this machine, simulated beyond it.

1. A 24-frame animation (the demo box, the camera moving) and a 1024-spp still, PATH:
   rendered here with all threads (the peer, same run), then on a LocalCluster of 1 worker
   (all threads) and of 2 workers (threads split between them) — the same total threads.
   Speed-up = local time / cluster time; every cluster image is checked bit-identical to
   the local one.  Overhead: for frames, the wall time the workers did not spend rendering
   (client export, transfers, scheduling); for the still, the scatter and the merge as a
   fraction of the render, and the tile-split cost (each tile builds its own BVH).
2. A simulation of 8 and 64 workers from the measured per-task times and data sizes, each
   transfer at 1 Gbit/s through the client's link (full duplex: uploads and downloads are
   two serial queues), so the scaling beyond this machine is argued in figures: frames
   (the client exports and uploads one frame after another; also with the export time of
   the 1M-triangle mesh from export.json, where the client becomes the bottleneck) and the
   still at 1920 x 1080 (the scene scattered to every worker, 2 tiles per worker).

3. ``--radiosity``: what scattering the radiosity solution saves (engine/cluster.py): a
   RADIOSITY still in tiles and a RADIOSITY animation where only the camera moves, on 2
   workers, with the solution solved once and shared against every worker solving it
   itself (``scatter_radiosity=False``; the workers' caches emptied before each run) —
   wall time, and the worker-seconds spent preparing (solving).  Merged into cluster.json
   under "radiosity_scatter" (the rest of the file is kept).

Writes bench/results/cluster.json.   .venv/bin/python bench/cluster.py [--quick] [--radiosity]
"""
import heapq
import json
import os
import pickle
import platform
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from engine import RenderSettings, render               # noqa: E402
from engine import cluster                              # noqa: E402
from engine.demo import demo_scene                      # noqa: E402
from engine.imageio import read_exr                     # noqa: E402

QUICK = "--quick" in sys.argv
FW, FH, FRAME_SPP = (48, 36, 8) if QUICK else (96, 72, 16)          # animation frames
SW, SH, STILL_SPP = (32, 24, 64) if QUICK else (64, 48, 1024)       # the still
ROUNDS = 2 if QUICK else 3          # local / 1 worker / 2 workers take turns this many times
FRAMES = list(range(1, 7 if QUICK else 25))
LINK = 1e9 / 8          # bytes per second: 1 Gbit/s
THREADS = os.cpu_count() or 1


def frame_scene(f, w=FW, h=FH):
    s = demo_scene(w, h)
    s.camera.matrix = s.camera.matrix.copy()
    s.camera.matrix[0, 3] += 0.02 * f
    return s


def big_scene(w=FW, h=FH):
    """The demo box with a 1M-triangle sphere in it: what a heavy frame weighs on the wire."""
    from engine import Scene
    from engine.demo import uv_sphere
    d = demo_scene(w, h)
    v, t, n = uv_sphere([0.3, 1.0, 0.8], 0.3, 1440, 360)
    off = len(d.vertices)
    return Scene(vertices=np.concatenate([d.vertices, v.astype(np.float32)]),
                 triangles=np.concatenate([d.triangles, t + off]),
                 normals=np.concatenate([d.normals, n[t].astype(np.float32)]),
                 smooth=np.concatenate([d.smooth, np.ones(len(t), bool)]),
                 material=np.concatenate([d.material, np.full(len(t), 3, np.int32)]),
                 materials=d.materials, lights=d.lights, camera=d.camera, world=d.world, name="heavy")


def settings(samples, threads):
    return RenderSettings(mode="PATH", samples=samples, seed=1, max_depth=4, threads=threads)


def local_frames(out_dir):
    t0 = time.perf_counter()
    images, per = {}, []
    for f in FRAMES:
        tf = time.perf_counter()
        images[f] = render(frame_scene(f), settings(FRAME_SPP, THREADS)).image
        per.append(time.perf_counter() - tf)
    return time.perf_counter() - t0, images, per


def warm(client):
    """Every worker loads the kernels (numba cache) before anything is timed."""
    def one():
        render(frame_scene(0, 8, 6), settings(1, 1))
        return os.getpid()
    return client.run(one)


def cluster_frames(client, n_workers, out_dir, ref):
    threads = max(1, THREADS // n_workers)
    pattern = os.path.join(out_dir, f"w{n_workers}_####.exr")
    t0 = time.perf_counter()
    rep = cluster.render_frames(client, FRAMES, frame_scene, settings(FRAME_SPP, threads), pattern)
    wall = time.perf_counter() - t0
    same = all(np.array_equal(read_exr(cluster.frame_path(pattern, f))[0], ref[f]) for f in FRAMES)
    busy = {}
    for r in rep["records"]:
        busy[r["worker"]] = busy.get(r["worker"], 0.0) + r["seconds"]
    rendering = max(busy.values())
    return {"workers": n_workers, "threads_per_worker": threads, "wall_s": wall,
            "task_seconds": [r["seconds"] for r in rep["records"]],
            "busiest_worker_render_s": rendering, "overhead_s": wall - rendering,
            "overhead_fraction": (wall - rendering) / wall, "export_s": rep["export_seconds"],
            "throughput": rep["throughput"], "bit_identical": same}


def cluster_still(client, n_workers, ref, tiles):
    threads = max(1, THREADS // n_workers)
    t0 = time.perf_counter()
    out = cluster.render_tiles(client, frame_scene(0, SW, SH), settings(STILL_SPP, threads), tiles=tiles)
    wall = time.perf_counter() - t0
    c = out.stats["cluster"]
    secs = [r["seconds"] for r in c["records"]]
    busy = {}
    for r in c["records"]:
        busy[r["worker"]] = busy.get(r["worker"], 0.0) + r["seconds"]
    return {"workers": n_workers, "threads_per_worker": threads, "tiles": c["tiles"], "wall_s": wall,
            "scatter_s": c["scatter_seconds"], "merge_s": c["merge_seconds"],
            "scatter_merge_fraction": (c["scatter_seconds"] + c["merge_seconds"]) / wall,
            "busiest_worker_render_s": max(busy.values()), "tile_seconds": secs,
            "overhead_fraction": (wall - max(busy.values())) / wall,
            "throughput": c["throughput"],
            "bit_identical": bool(np.array_equal(out.image, ref.image)
                                  and all(np.array_equal(out.passes[k], ref.passes[k]) for k in ref.passes))}


# ------------------------------------------------------------------ radiosity
RAD_W, RAD_H, RAD_FRAMES, RAD_PATCH = (48, 36, 4, 0.4) if QUICK else (96, 72, 8, None)   # None: the default patches
CLEAR = "from engine.radiosity import cache; cache.clear()"


def rad_settings(threads):
    return RenderSettings(mode="RADIOSITY", samples=4, seed=1, threads=threads, options={"patch_size": RAD_PATCH})


def radiosity_scatter():
    """Scattered vs per-worker radiosity solutions on a 2-worker LocalCluster (module doc, 3)."""
    from dask.distributed import Client, LocalCluster
    import tempfile
    from engine.radiosity import cache
    out_dir = tempfile.mkdtemp(prefix="illum-bench-rad-")
    lc = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    client = Client(lc)
    warm(client)
    threads = max(1, THREADS // 2)
    frames = list(range(1, RAD_FRAMES + 1))
    load0 = os.getloadavg()
    cache.clear()
    t0 = time.perf_counter()
    ref_still = render(frame_scene(0, RAD_W, RAD_H), rad_settings(THREADS))
    local_still = time.perf_counter() - t0
    # the frames' references reuse the still's solution (the same as solving again:
    # tests/test_cluster.py compares cluster frames with renders that solve for themselves)
    refs = {f: render(frame_scene(f, RAD_W, RAD_H), rad_settings(THREADS)).image for f in frames}
    # one warm-up of each path on the workers (the radiosity kernels load from the numba cache)
    warm_st = RenderSettings(mode="RADIOSITY", samples=1, seed=1, threads=threads, options={"patch_size": 1.0})
    cluster.render_tiles(client, frame_scene(0, 16, 12), warm_st, tiles=2, scatter_radiosity=False)
    out = {"scene": "demo box, camera moving 2 cm per frame", "size": [RAD_W, RAD_H], "patch_size": RAD_PATCH,
           "mode": "RADIOSITY", "spp": 4, "workers": 2, "threads_per_worker": threads,
           "local_still_s": local_still, "local_solve_s": ref_still.stats["timings"]["prepare"],
           "patches": ref_still.stats["radiosity"].get("patches"), "still": {}, "frames": {}}
    for scatter in (True, False):
        name = "scattered" if scatter else "per_worker"
        client.run(exec, CLEAR, {})
        cache.clear()
        t0 = time.perf_counter()
        r = cluster.render_tiles(client, frame_scene(0, RAD_W, RAD_H), rad_settings(threads), tiles=4,
                                 scatter_radiosity=scatter)
        wall = time.perf_counter() - t0
        c = r.stats["cluster"]
        out["still"][name] = {"wall_s": wall, "tiles": c["tiles"], "client_solve_s": c["radiosity_solve_seconds"],
                              "solution_scatter_s": c["radiosity_scatter_seconds"],
                              "worker_task_s": sum(x["seconds"] for x in c["records"]),
                              "bit_identical": bool(np.array_equal(r.image, ref_still.image))}
        client.run(exec, CLEAR, {})
        pattern = os.path.join(out_dir, f"{name}_####.exr")
        t0 = time.perf_counter()
        rep = cluster.render_frames(client, frames, lambda f: frame_scene(f, RAD_W, RAD_H), rad_settings(threads),
                                    pattern, scatter_radiosity=scatter)
        wall = time.perf_counter() - t0
        out["frames"][name] = {"wall_s": wall, "frames": len(frames), "solutions": rep["radiosity_solutions"],
                               "worker_prepare_s": sum(x["prepare_seconds"] for x in rep["records"]),
                               "worker_task_s": sum(x["seconds"] for x in rep["records"]),
                               "frames_that_solved": sum(not x["radiosity_reused"] for x in rep["records"]),
                               "bit_identical": all(np.array_equal(read_exr(cluster.frame_path(pattern, f))[0],
                                                                   refs[f]) for f in frames)}
        print(name, json.dumps({"still": out["still"][name], "frames": out["frames"][name]}), flush=True)
    for k in ("still", "frames"):
        a, b = out[k]["scattered"], out[k]["per_worker"]
        a["wall_saved_s"] = b["wall_s"] - a["wall_s"]
        a["worker_s_saved"] = b["worker_task_s"] - a["worker_task_s"]
    out["loadavg_before_after"] = [load0[0], os.getloadavg()[0]]
    out["when"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    client.close()
    lc.close()
    return out


# ------------------------------------------------------------------ simulation
def simulate_frames(n_workers, task_s, export_s, up_bytes, down_bytes, n_frames):
    """Makespan of n_frames frames: the client exports and uploads one after another
    (upload queue), a frame starts on the first free worker once uploaded, its result
    comes back through the download queue.  task_s: measured frame times, cycled."""
    up_free = 0.0
    workers = [0.0] * n_workers
    heapq.heapify(workers)
    finishes = []
    client_t = 0.0
    for i in range(n_frames):
        client_t += export_s
        up_start = max(client_t, up_free)
        up_free = up_start + up_bytes / LINK
        w = heapq.heappop(workers)
        start = max(w, up_free)
        end = start + task_s[i % len(task_s)]
        heapq.heappush(workers, end)
        finishes.append(end)
    down_free = 0.0
    for end in sorted(finishes):
        down_free = max(end, down_free) + down_bytes / LINK
    return down_free


def simulate_still(n_workers, fixed_s, per_pixel_sample_s, width, height, spp, scene_bytes, bytes_per_pixel,
                   merge_s_per_byte, tiles_per_worker=2):
    """Makespan of a still in 2 tiles per worker: scatter to every worker (serial from the
    client), tiles by list scheduling (each a fixed per-task cost plus its pixel-samples),
    results through the download queue, merge at the measured rate."""
    scatter = n_workers * scene_bytes / LINK
    tiles = cluster.tile_grid((0, 0, width, height), tiles_per_worker * n_workers)
    workers = [scatter] * n_workers
    ends = []
    for (y0, y1, x0, x1) in sorted(tiles, key=lambda t: -(t[1] - t[0]) * (t[3] - t[2])):
        w = heapq.heappop(workers)
        px = (y1 - y0) * (x1 - x0)
        end = w + fixed_s + per_pixel_sample_s * px * spp
        heapq.heappush(workers, end)
        ends.append((end, px * bytes_per_pixel))
    down = 0.0
    for end, b in sorted(ends):
        down = max(end, down) + b / LINK
    merge = width * height * bytes_per_pixel * merge_s_per_byte
    one = fixed_s + per_pixel_sample_s * width * height * spp
    return {"workers": n_workers, "tiles": len(tiles), "makespan_s": down + merge, "scatter_s": scatter,
            "merge_s": merge, "speedup_vs_one_worker": one / (down + merge),
            "efficiency": one / (down + merge) / n_workers}


def main():
    if "--radiosity" in sys.argv:
        doc = radiosity_scatter()
        path = os.path.join(ROOT, "bench", "results", "cluster.json")
        if not QUICK:
            with open(path) as f:
                full = json.load(f)
            full["radiosity_scatter"] = doc
            with open(path, "w") as f:
                json.dump(full, f, indent=1)
            print("wrote", path, "(radiosity_scatter)")
        return
    from dask.distributed import Client, LocalCluster
    import tempfile
    load0 = os.getloadavg()
    out_dir = tempfile.mkdtemp(prefix="illum-bench-cluster-")
    # The machine is shared: the local peer and the 1- and 2-worker clusters take turns, ROUNDS
    # times, and the ratios are medians over the rounds (each ratio from one round).
    render(frame_scene(0, 8, 6), settings(1, THREADS))
    clusters = {}
    for n in (1, 2):
        lc = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
        clusters[n] = (lc, Client(lc))
        warm(clusters[n][1])
    rounds = {"local_frames_s": [], "local_still_s": [], "frames": {1: [], 2: []}, "still": {1: [], 2: []}}
    for k in range(ROUNDS):
        local_wall, ref_frames, local_per = local_frames(out_dir)
        rounds["local_frames_s"].append(local_wall)
        for n in (1, 2):
            fr = cluster_frames(clusters[n][1], n, out_dir, ref_frames)
            fr["speedup_vs_local"] = local_wall / fr["wall_s"]
            rounds["frames"][n].append(fr)
        t0 = time.perf_counter()
        ref_still = render(frame_scene(0, SW, SH), settings(STILL_SPP, THREADS))
        local_still = time.perf_counter() - t0
        rounds["local_still_s"].append(local_still)
        for n in (1, 2):
            st = cluster_still(clusters[n][1], n, ref_still, tiles=2 * n)
            st["speedup_vs_local"] = local_still / st["wall_s"]
            rounds["still"][n].append(st)
        print(f"round {k + 1}: local frames {local_wall:.2f} s, still {local_still:.2f} s; " + "; ".join(
            f"{n} worker(s): frames {rounds['frames'][n][-1]['speedup_vs_local']:.2f}x, still "
            f"{rounds['still'][n][-1]['speedup_vs_local']:.2f}x" for n in (1, 2)), flush=True)
    for lc, client in clusters.values():
        client.close()
        lc.close()
    results = {"frames": [], "still": []}
    for kind in ("frames", "still"):
        for n in (1, 2):
            runs = rounds[kind][n]
            summary = {"workers": n, "threads_per_worker": runs[0]["threads_per_worker"],
                       "bit_identical": all(r["bit_identical"] for r in runs), "rounds": runs}
            for key in ("speedup_vs_local", "wall_s", "overhead_fraction") + \
                    (("scatter_merge_fraction", "scatter_s", "merge_s") if kind == "still" else ()):
                summary[key + "_median"] = statistics.median(r[key] for r in runs)
            results[kind].append(summary)
            print(f"{kind}, {n} worker(s): {summary['speedup_vs_local_median']:.2f}x local (median of {ROUNDS}), "
                  f"overhead {100 * summary['overhead_fraction_median']:.2f} %, identical {summary['bit_identical']}")
    local_wall = statistics.median(rounds["local_frames_s"])
    local_still = statistics.median(rounds["local_still_s"])
    # ---- data sizes and per-task costs, for the simulation
    scene_bytes = len(pickle.dumps(frame_scene(1)))
    ref = render(frame_scene(1), settings(1, 1))
    down_bytes = ref.image.nbytes + sum(v.nbytes for v in ref.passes.values())
    task_s = [t for r in results["frames"][1]["rounds"] for t in r["task_seconds"]]
    t0 = time.perf_counter()
    for f in FRAMES:
        frame_scene(f)
    export_s = (time.perf_counter() - t0) / len(FRAMES)
    export_json = os.path.join(ROOT, "bench", "results", "export.json")
    big_export = next(r["export_seconds_median"] for r in json.load(open(export_json))["results"]
                      if r.get("scene") == "large_mesh")
    big_bytes = len(pickle.dumps(big_scene()))
    # still: fixed per-task cost and per pixel-sample cost from a 1-thread render (as one worker of the 2)
    st2 = results["still"][1]["rounds"][-1]
    w2 = st2["threads_per_worker"]
    probe = render(frame_scene(0, SW, SH), settings(STILL_SPP, w2))
    fixed = probe.stats["timings"]["total"] - probe.stats["timings"]["render"]
    per_ps = probe.stats["timings"]["render"] / (SW * SH * STILL_SPP)
    bpp = down_bytes / (ref.image.shape[0] * ref.image.shape[1])
    merge_rate = st2["merge_s"] / max(1, SW * SH * bpp)
    heavy = render(big_scene(8, 6), settings(1, w2))
    heavy_fixed = heavy.stats["timings"]["total"] - heavy.stats["timings"]["render"]
    heavy_task = heavy_fixed + per_ps * 1920 * 1080 * 64
    cases = (("this animation (measured tasks, export and bytes)", task_s, export_s, scene_bytes, down_bytes),
             ("1M triangles at 1920x1080, 64 spp: export.json's export time, that Scene's bytes, its measured "
              "BVH + prepare plus the measured cost per pixel-sample", [heavy_task], big_export, big_bytes,
             1920 * 1080 * bpp))
    sim_frames = []
    for label, tasks, ex, up, down in cases:
        for frames in (24, 250):
            m1 = simulate_frames(1, tasks, ex, up, down, frames)
            for n in (1, 2, 8, 64):
                m = simulate_frames(n, tasks, ex, up, down, frames)
                sim_frames.append({"case": label, "workers": n, "frames": frames, "export_s_per_frame": ex,
                                   "task_s_median": statistics.median(tasks), "upload_bytes": up,
                                   "download_bytes": down, "makespan_s": m, "speedup_vs_one_worker": m1 / m,
                                   "efficiency": m1 / m / n})
    sim_still = [simulate_still(n, fixed, per_ps, 1920, 1080, 1024, scene_bytes, bpp, merge_rate)
                 for n in (1, 2, 8, 64)]
    load1 = os.getloadavg()
    doc = {
        "what": "bench/cluster.py: frames as Dask tasks and a tiled still, LocalCluster of 1 and 2 workers vs a "
                "local render with the same total threads, and a simulation of 8 / 64 workers at 1 Gbit/s",
        "machine": f"{platform.processor() or platform.machine()}, {THREADS} cores, shared with other sessions "
                   f"(load average {load0[0]:.1f} before, {load1[0]:.1f} after)",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "numba_inline": os.environ.get("ILLUM_NUMBA_INLINE", "default"),
        "versions": {"python": platform.python_version(), "numpy": np.__version__,
                     "dask": __import__("dask").__version__, "distributed": __import__("distributed").__version__},
        "animation": {"frames": len(FRAMES), "size": [FW, FH], "spp": FRAME_SPP, "mode": "PATH",
                      "local_wall_s_median": local_wall, "local_wall_s": rounds["local_frames_s"],
                      "local_threads": THREADS, "local_frame_s_last_round": local_per,
                      "cluster": results["frames"]},
        "still": {"size": [SW, SH], "spp": STILL_SPP, "mode": "PATH", "local_wall_s_median": local_still,
                  "local_wall_s": rounds["local_still_s"],
                  "local_threads": THREADS, "cluster": results["still"]},
        "data": {"scene_bytes": scene_bytes, "frame_result_bytes": down_bytes, "result_bytes_per_pixel": bpp,
                 "link_bytes_per_s": LINK},
        "simulation": {
            "model": "client exports + uploads frames serially, results come back through one download queue "
                     "(1 Gbit/s each way); workers as the measured 1-thread workers; task times cycled from the "
                     "measured 2-worker run; the still: scatter to every worker serially, 2 tiles per worker, "
                     "fixed per-task cost (plan + BVH + prepare) and per pixel-sample cost measured here",
            "frame_task_s_median": statistics.median(task_s), "export_s_per_frame": export_s,
            "export_1M_triangles_s": big_export, "scene_1M_triangles_bytes": big_bytes,
            "task_1M_triangles_1080p_64spp_s": heavy_task, "fixed_1M_triangles_s": heavy_fixed,
            "still_fixed_task_s": fixed, "still_s_per_pixel_sample": per_ps,
            "frames": sim_frames, "still_1920x1080_1024spp": sim_still},
    }
    path = os.path.join(ROOT, "bench", "results", "cluster.json")
    if not QUICK:
        if os.path.exists(path):        # the --radiosity section is measured apart: keep it
            with open(path) as f:
                old = json.load(f)
            if "radiosity_scatter" in old:
                doc["radiosity_scatter"] = old["radiosity_scatter"]
        with open(path, "w") as f:
            json.dump(doc, f, indent=1)
        print("wrote", path)
    else:
        print(json.dumps(doc["simulation"]["still_1920x1080_1024spp"], indent=1))
    for r in sim_frames:
        if r["frames"] == 250:
            print(f"sim {r['workers']:3d} workers, 250 frames, {r['case'][:24]}: {r['makespan_s']:.1f} s, "
                  f"speed-up {r['speedup_vs_one_worker']:.1f}")
    for r in sim_still:
        print(f"sim still {r['workers']:3d} workers: {r['makespan_s']:.1f} s, speed-up {r['speedup_vs_one_worker']:.1f}")


if __name__ == "__main__":
    main()
