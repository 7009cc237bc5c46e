"""Ray throughput of engine.accel against Embree (embreex), same rays, same run.

Meshes: a displaced lat-long sphere (radius ~1, bumps of +-0.2, not convex),
~10k and ~1M triangles, generated in numpy. Rays: incoherent = origins
uniform in the mesh bounds, directions uniform on the sphere (closest hit and
any hit); coherent = a 512 x 512 pinhole camera at distance 3 looking at the
mesh. illum runs with 1 and 2 numba threads; embreex 4.4's EmbreeScene.run is
a single-threaded loop over rtcIntersect1 / rtcOccluded1 (checked below as
process CPU time / wall time). Each number is the median of REPS runs.
illum's any-hit rays walk a 4-wide copy of the binary tree (engine/accel/wide.py);
the build time includes that collapse.

Writes bench/results/rays.json and prints a table. Usage:
    python bench/rays.py [--quick]
"""
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
try:
    from engine.accel import build_bvh
except ImportError:  # engine/__init__ pulls in modules still being written
    import types
    for k in [k for k in sys.modules if k == "engine" or k.startswith("engine.")]:
        del sys.modules[k]
    pkg = types.ModuleType("engine")
    pkg.__path__ = [str(ROOT / "engine")]
    sys.modules["engine"] = pkg
    from engine.accel import build_bvh

import numba

REPS = 3


def bumpy_sphere(n):
    """(V, 3) float32, (2 n (2 n), 3) int32: displaced lat-long sphere."""
    th = np.linspace(0, np.pi, n + 1)
    ph = np.linspace(0, 2 * np.pi, 2 * n + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    r = 1 + 0.15 * np.sin(7 * T) * np.cos(5 * P) + 0.05 * np.sin(23 * T + 3 * P)
    v = np.stack([r * np.sin(T) * np.cos(P), r * np.sin(T) * np.sin(P), r * np.cos(T)], -1)
    i = np.arange(n)[:, None] * (2 * n + 1) + np.arange(2 * n)[None]
    f = np.concatenate([np.stack([i, i + 2 * n + 1, i + 1], -1).reshape(-1, 3),
                        np.stack([i + 1, i + 2 * n + 1, i + 2 * n + 2], -1).reshape(-1, 3)])
    return v.reshape(-1, 3).astype(np.float32), f.astype(np.int32)


def incoherent_rays(v, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = v.min(0), v.max(0)
    o = (lo + (hi - lo) * rng.random((n, 3))).astype(np.float32)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return o, d.astype(np.float32)


def camera_rays(res=512, dist=3.0, fov_deg=40.0):
    s = np.tan(np.radians(fov_deg) / 2)
    x = (np.arange(res) + 0.5) / res * 2 - 1
    px, py = np.meshgrid(x * s, -x * s)
    d = np.stack([px, py, -np.ones_like(px)], -1).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.broadcast_to(np.float32([0.1, 0.2, dist]), d.shape)
    return np.ascontiguousarray(o, np.float32), d.astype(np.float32)


def median_time(fn):
    fn()  # warm (compile, commit)
    ts = []
    for _ in range(REPS):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def embree_scene(v, tris):
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, np.ascontiguousarray(v[tris], np.float32))
    return scene


def compile_times():
    """Cold: fresh NUMBA_CACHE_DIR; warm: the same dir again (import + build + trace)."""
    code = ("import time; t0 = time.perf_counter()\n"
            "import sys, types; sys.path.insert(0, %r)\n"
            "try:\n    import engine.accel\n"
            "except ImportError:\n"
            "    [sys.modules.pop(k) for k in list(sys.modules) if k.split('.')[0] == 'engine']\n"
            "    m = types.ModuleType('engine'); m.__path__ = [%r]; sys.modules['engine'] = m\n"
            "import numpy as np\nfrom engine.accel import build_bvh\n"
            "v = np.random.rand(300, 3).astype(np.float32)\n"
            "b = build_bvh(v, np.arange(300, dtype=np.int32).reshape(-1, 3))\n"
            "b.intersect(v, v); b.occluded(v, v, 1.0)\n"
            "print(time.perf_counter() - t0)\n") % (str(ROOT), str(ROOT / "engine"))
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for name in ("cold", "warm"):
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                               text=True, check=True)
            out[name + "_seconds"] = float(r.stdout.strip().splitlines()[-1])
            out[name + "_process_seconds"] = time.perf_counter() - t0
    return out


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def bench_mesh(label, n_grid, n_rays):
    v, tris = bumpy_sphere(n_grid)
    row = {"mesh": label, "triangles": int(len(tris)), "rays": n_rays}
    builds = {}
    for threads in (1, 2):
        numba.set_num_threads(threads)
        build_bvh(v, tris)
        builds[threads] = float(np.median([build_bvh(v, tris).build_seconds for _ in range(REPS)]))
    bvh = build_bvh(v, tris)
    row["build_s_per_mtri"] = {str(k): b / len(tris) * 1e6 for k, b in builds.items()}
    row["nodes"] = bvh.node_count
    scene = embree_scene(v, tris)
    oi, di = incoherent_rays(v, n_rays)
    oc, dc = camera_rays()
    work = {"incoherent_closest": (oi, di, "closest"), "incoherent_any": (oi, di, "any"),
            "coherent_closest": (oc, dc, "closest")}
    for name, (o, d, kind) in work.items():
        res = {}
        if kind == "closest":
            t_e = median_time(lambda: scene.run(o, d, output=1))
            c0, w0 = time.process_time(), time.perf_counter()
            ref = scene.run(o, d, output=1)
            res["embree_cpu_per_wall"] = (time.process_time() - c0) / (time.perf_counter() - w0)
        else:
            t_e = median_time(lambda: scene.run(o, d, query="OCCLUDED"))
            ref = scene.run(o, d, query="OCCLUDED")
        res["embree_mrays"] = len(o) / t_e / 1e6
        for threads in (1, 2):
            numba.set_num_threads(threads)
            if kind == "closest":
                t_i = median_time(lambda: bvh.intersect(o, d))
            else:
                t_i = median_time(lambda: bvh.occluded(o, d))
            res[f"illum_{threads}t_mrays"] = len(o) / t_i / 1e6
            res[f"ratio_{threads}t"] = res[f"illum_{threads}t_mrays"] / res["embree_mrays"]
        if kind == "closest":
            _, prim, _, _ = bvh.intersect(o, d)
            res["agree_prim_with_embree"] = float(np.mean(prim == ref["primID"]))
        else:
            res["agree_with_embree"] = float(np.mean(bvh.occluded(o, d) == (ref != -1)))
        row[name] = res
    return row


def main():
    quick = "--quick" in sys.argv
    t_start = time.perf_counter()
    import embreex
    info = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "load_average_at_start": os.getloadavg()},
        "versions": {"python": platform.python_version(), "numpy": np.__version__,
                     "numba": numba.__version__,
                     "embreex": getattr(embreex, "__version__", "4.4.0.post1")},
        "mesh": "displaced lat-long sphere (bench/rays.py:bumpy_sphere)",
        "embree_threads": "1 (embreex EmbreeScene.run loops rays on one thread)",
        "reps": REPS,
    }
    info["compile"] = compile_times()
    rows = [bench_mesh("10k", 50, 200_000 if quick else 500_000),
            bench_mesh("1M", 500, 100_000 if quick else 300_000)]
    info["results"] = rows
    info["machine"]["load_average_at_end"] = os.getloadavg()
    info["bench_seconds"] = time.perf_counter() - t_start
    out = ROOT / "bench" / "results" / "rays.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(info, indent=2))

    print(f"{info['machine']['cpu']}, {info['machine']['cores']} cores, {info['date']}")
    print(f"numba cold compile {info['compile']['cold_seconds']:.1f} s, "
          f"warm start {info['compile']['warm_seconds']:.2f} s (target <= 2 s)")
    print(f"{'mesh':>4} {'work':<20} {'embree':>8} {'illum 1t':>9} {'illum 2t':>9} "
          f"{'ratio 1t':>9} {'ratio 2t':>9}   (Mrays/s)")
    for r in rows:
        for name in ("incoherent_closest", "incoherent_any", "coherent_closest"):
            x = r[name]
            print(f"{r['mesh']:>4} {name:<20} {x['embree_mrays']:8.2f} {x['illum_1t_mrays']:9.2f} "
                  f"{x['illum_2t_mrays']:9.2f} {x['ratio_1t']:9.2f} {x['ratio_2t']:9.2f}")
        b = r["build_s_per_mtri"]
        print(f"{r['mesh']:>4} build s per M triangles: 1 thread {b['1']:.3f}, "
              f"2 threads {b['2']:.3f} (target <= 0.5)")
    print(f"wrote {out.relative_to(ROOT)} in {info['bench_seconds']:.0f} s")


if __name__ == "__main__":
    main()
