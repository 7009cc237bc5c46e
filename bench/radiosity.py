"""Radiosity benchmark → bench/results/radiosity.json.

1. Scaling on the Cornell box (the cached Cycles reference scene): patches,
   form factors (ray cast; hemicube at 1k), solve (Gauss–Seidel with the
   stored matrix) and the matrix memory for ~1k and ~10k patches; ~100k
   elements with substructured progressive refinement (solver "auto" when
   the matrix does not fit: ~1.7k coarse shooters of 8 x 8 elements, element-
   to-patch rows on the fly), to 1 % unshot energy or the time cap (default
   300 s), with its unshot-energy log against time.
2. HYBRID vs Cycles, time to error on the same Cornell box at 64 x 64
   (error: relative mean |image − reference| / mean(reference), the
   reference being Cycles at 1024 spp from tests/data/cycles/), both in this
   run.  Targets (issue #6): 10k patches ≤ 30 s; 100k to 1 % unshot ≤ 5 min.

3. Stiff solves (issue 17): the closed 2 m cube of 1200 patches (0.2 m),
   Le = 0.1, at ρ = 0.99 / 0.999 / 0.9999: solve time, iterations, halt and
   the solved radiance against Le / (1 − ρ) for direct (float64 LU), CG
   (two-level preconditioned) and Gauss–Seidel (the chapter's method; capped
   at --gs-cap seconds).  Target: the 1200-patch cube at ρ = 0.999 well under
   a second (Gauss–Seidel took 112 s before, to a wrong 0.134).
   3b. The same closed room with furniture as the tests, lit by a point lamp
   (a non-uniform field), ρ = 0.9 … 0.9999: direct, CG and progressive
   refinement (tol 1e-2 and 1e-3), shots and each patch against the direct
   solve — progressive's stop rule at ρ → 1 (it stopped at the 50·P shot
   cap before the ambient-exact shooting).

    python bench/radiosity.py [--cap 300] [--quick] [--only-100k] [--only-stiff]

--only-100k runs the 100k row alone (in a fresh process, so its peak RSS is
its own) and merges it into the existing bench/results/radiosity.json
(keeping up to the last two earlier 100k rows under "previous_100k").
"""
import argparse
import datetime
import json
import os
import pathlib
import platform
import resource
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from test_radiosity_reference import OUT, engine_scene  # noqa: E402

import engine  # noqa: E402
from engine.accel import build_bvh  # noqa: E402
from engine.radiosity import solve_scene  # noqa: E402
from engine.render import RenderSettings  # noqa: E402


def rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def scaling(scene, bvh, patch, opts, label):
    t0 = time.perf_counter()
    sol = solve_scene(scene, bvh, dict({"patch_size": patch, "cache": False}, **opts))
    wall = time.perf_counter() - t0
    st = sol.stats
    log = st["log"]
    row = {"label": label, "patches": st["patches"], "patch_size": patch, "wall_s": wall,
           "timings": st["timings"], "solver": st["solver"], "ff_method": st["ff_method"],
           "ff_stored": st["ff_stored"], "matrix_mb": st["matrix_mb"],
           "peak_matrix_mb": st["peak_matrix_mb"], "iterations": st["iterations"],
           "halt": st["halt"], "final_residual": log[-1]["residual"],
           "final_unshot": log[-1]["unshot"], "peak_rss_mb": rss_mb()}
    if "substructure" in st:
        row["substructure"] = st["substructure"]
        row["light_patches"] = st.get("light_patches")
        # unshot energy against time (every logged point, at most ~1 per second)
        row["unshot_log"] = [{"time": r["time"], "shots": r["iteration"], "unshot": r["unshot"]}
                             for r in log]
        hit = [r for r in log if r["unshot"] is not None and r["unshot"] < 0.01]
        row["time_to_1pct_unshot_s"] = hit[0]["time"] if hit else None
        row["loadavg_start_end"] = [LOAD0, list(os.getloadavg())]
    print(json.dumps({k: v for k, v in row.items() if k != "unshot_log"}), flush=True)
    return row


def cycles_time_to_error(ref, spps):
    import bpy  # noqa: F401
    from test_radiosity_reference import make
    rows = []
    for spp in spps:
        path = pathlib.Path("/tmp/illum_bench_cycles_%d.npz" % spp)
        make(spp=spp, size=ref["image"].shape[0], out=path)
        r = dict(np.load(path))
        err = float(np.abs(r["image"] - ref["image"]).mean() / ref["image"].mean())
        rows.append({"renderer": "cycles", "spp": spp, "seconds": float(r["seconds"]),
                     "rel_mean_error": err})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def hybrid_time_to_error(scene, ref, spps, patch):
    rows = []
    for spp in spps:
        t0 = time.perf_counter()
        out = engine.render(scene, RenderSettings(mode="HYBRID", samples=spp, filter="GAUSSIAN",
                                                  filter_width=0.01,
                                                  options={"patch_size": patch, "cache": False}))
        sec = time.perf_counter() - t0
        err = float(np.abs(out.image[..., :3] - ref["image"]).mean() / ref["image"].mean())
        rows.append({"renderer": "illum HYBRID", "spp": spp, "patch_size": patch, "seconds": sec,
                     "prepare_s": out.stats["timings"]["prepare"], "rel_mean_error": err})
        print(json.dumps(rows[-1]), flush=True)
    out = engine.render(scene, RenderSettings(mode="RADIOSITY", samples=1, filter="GAUSSIAN",
                                              filter_width=0.01,
                                              options={"patch_size": patch, "cache": False}))
    err = float(np.abs(out.image[..., :3] - ref["image"]).mean() / ref["image"].mean())
    rows.append({"renderer": "illum RADIOSITY", "spp": 1, "patch_size": patch,
                 "seconds": out.stats["timings"]["total"], "rel_mean_error": err})
    print(json.dumps(rows[-1]), flush=True)
    return rows


LOAD0 = list(os.getloadavg())
ROW_100K = "100k substructured progressive (auto: coarse shooters, element rows on the fly)"


def run_100k(scene, bvh, cap):
    return scaling(scene, bvh, 0.0063, {"ff_memory_mb": 0, "tol": 0.01, "solve_time_limit": cap},
                   ROW_100K)


def only_100k(cap):
    ref = dict(np.load(OUT))
    scene = engine_scene(ref)
    bvh = build_bvh(scene.vertices, scene.triangles)
    solve_scene(scene, bvh, {"patch_size": 0.2, "cache": False, "ff_memory_mb": 0, "tol": 0.5,
                             "shoot_from": "patches", "substructure": 2})      # warm the JIT
    row = run_100k(scene, bvh, cap)
    out = ROOT / "bench" / "results" / "radiosity.json"
    res = json.loads(out.read_text()) if out.exists() else {"scaling": []}
    sc = res.setdefault("scaling", [])
    prev = [r for r in sc if str(r.get("label", "")).startswith("100k")]
    keep = [r for r in sc if not str(r.get("label", "")).startswith("100k")]
    row["date"] = datetime.datetime.now().isoformat(timespec="seconds")
    res["scaling"] = keep + [row]
    hist = res.get("previous_100k", []) + [{k: v for k, v in r.items() if k != "unshot_log"} for r in prev]
    res["previous_100k"] = hist[-2:]
    out.write_text(json.dumps(res, indent=1, default=float))
    print("merged into", out)


def stiff_cube(rho, le=0.1):
    from engine import Camera, Lights, Materials, Scene
    from engine.demo import box, look_at
    v, t = box([-1, -1, -1], [1, 1, 1])
    m = Materials.make(1, kd=[[rho] * 3], specular=[0.0], emission=[[le] * 3])
    cam = Camera(width=8, height=8, matrix=look_at([0, 0, 0], [0, 1, 0]), clip_start=1e-3)
    return Scene(vertices=v.astype(np.float32), triangles=t[:, ::-1].copy(), materials=m,
                 lights=Lights.empty(), camera=cam)


def stiff(gs_cap=120.0):
    """Section 3 (module doc): rows of {rho, solver, solve_s, iterations, halt, value, exact}."""
    rows = []
    for solver in ("direct", "cg", "gauss_seidel"):          # warm the JIT on a small cube
        solve_scene(stiff_cube(0.9), None, {"patch_size": 1.0, "cache": False, "solver": solver})
    for rho in (0.99, 0.999, 0.9999):
        sc = stiff_cube(rho)
        exact = float(np.float32(0.1)) / (1 - float(np.float32(rho)))
        for solver in ("direct", "cg", "gauss_seidel"):
            sol = solve_scene(sc, None, {"patch_size": 0.2, "cache": False, "solver": solver,
                                         "solve_time_limit": gs_cap})
            st = sol.stats
            L = sol.display_B()[:, 0] / np.pi
            row = {"rho": rho, "solver": solver, "patches": st["patches"],
                   "solve_s": st["timings"]["solve"], "form_factors_s": st["timings"]["form_factors"],
                   "iterations": st["iterations"], "halt": st["halt"], "error_bound": st["error_bound"],
                   "value_min": float(L.min()), "value_max": float(L.max()), "exact": exact,
                   "max_rel_error": float(np.max(np.abs(L / exact - 1))),
                   "row_sum_raw": st["row_sum_raw"], "row_sum": st["row_sum"],
                   "reciprocity": st["reciprocity"]}
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def lamp_room(rho):
    """A closed 4 x 3 x 2.5 m room (normals in) with a table top and a cabinet
    (closed boxes, normals out), lit by a 100 W point lamp under the ceiling, no
    emission: a non-uniform stiff field (tests/test_radiosity_stiff.py's)."""
    from engine import Camera, Lights, Materials, Scene
    from engine.demo import box, look_at
    parts = [box([-2, -1.5, 0], [2, 1.5, 2.5]), box([-0.8, -0.5, 0.7], [0.6, 0.4, 0.78]),
             box([1.0, 0.6, 0.2], [1.8, 1.3, 1.6])]
    vs, ts, off = [], [], 0
    for k, (v, t) in enumerate(parts):
        vs.append(v)
        ts.append((t[:, ::-1] if k == 0 else t) + off)
        off += len(v)
    m = Materials.make(1, kd=[[rho] * 3], specular=[0.0])
    lm = np.eye(4)
    lm[:3, 3] = (0, 0, 2.4)
    cam = Camera(width=8, height=8, matrix=look_at([-1.5, -1.2, 1.8], [0.5, 0.5, 0.8]), clip_start=1e-3)
    return Scene(vertices=np.concatenate(vs).astype(np.float32), triangles=np.concatenate(ts).astype(np.int32),
                 materials=m, lights=Lights.make(["POINT"], power=[100.0], matrix=[lm]), camera=cam)


def stiff_lamp():
    """Section 3b: the lamp-lit room at rho 0.9 ... 0.9999, each solver's patch
    values against the direct solve (max relative error), progressive refinement
    at its default tol 1e-2 and at 1e-3."""
    rows = []
    runs = [("direct", {}), ("cg", {}), ("progressive", {}), ("progressive", {"tol": 1e-3})]
    for solver, extra in runs:                                 # warm the JIT
        solve_scene(lamp_room(0.9), None, {"patch_size": 1.0, "cache": False, "solver": solver, **extra})
    for rho in (0.9, 0.99, 0.999, 0.9999):
        sc = lamp_room(rho)
        ref = None
        for solver, extra in runs:
            sol = solve_scene(sc, None, {"patch_size": 0.35, "cache": False, "solver": solver, **extra})
            st = sol.stats
            D = sol.display_B()
            ref = D if ref is None else ref
            row = {"rho": rho, "solver": solver, "tol": extra.get("tol"), "patches": st["patches"],
                   "solve_s": st["timings"]["solve"], "iterations": st["iterations"], "halt": st["halt"],
                   "max_rel_error_vs_direct": float(np.max(np.abs(D / ref - 1)))}
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


LAMP_SCENE = "closed room with furniture lit by a point lamp, 0.35 m patches; values against the direct solve"


def only_stiff(gs_cap):
    out = ROOT / "bench" / "results" / "radiosity.json"
    res = json.loads(out.read_text()) if out.exists() else {}
    res["stiff"] = {"date": datetime.datetime.now().isoformat(timespec="seconds"),
                    "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count()},
                    "scene": "closed 2 m cube, normals in, Le 0.1, 0.2 m patches (1200)",
                    "target": "1200-patch cube at rho 0.999 in well under 1 s",
                    "rows": stiff(gs_cap)}
    res["stiff_lamp"] = {"date": res["stiff"]["date"], "scene": LAMP_SCENE, "rows": stiff_lamp()}
    out.write_text(json.dumps(res, indent=1, default=float))
    print("merged into", out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cap", type=float, default=300.0, help="time cap of the 100k solve, s")
    ap.add_argument("--quick", action="store_true", help="skip the 100k run")
    ap.add_argument("--only-100k", action="store_true",
                    help="run only the 100k row and merge it into the existing json")
    ap.add_argument("--only-stiff", action="store_true",
                    help="run only the stiff-cube solves and merge them into the existing json")
    ap.add_argument("--gs-cap", type=float, default=120.0, help="time cap of a Gauss-Seidel stiff solve, s")
    a = ap.parse_args()
    if a.only_stiff:
        only_stiff(a.gs_cap)
        return
    if a.only_100k:
        only_100k(a.cap)
        return
    ref = dict(np.load(OUT))
    scene = engine_scene(ref)
    bvh = build_bvh(scene.vertices, scene.triangles)
    import numba
    res = {"machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(),
                       "numba_threads": numba.get_num_threads(),
                       "processor": platform.processor()},
           "date": datetime.datetime.now().isoformat(timespec="seconds"),
           "versions": {"python": platform.python_version(), "numpy": np.__version__,
                        "numba": numba.__version__},
           "scene": "Cornell box (scenes/cornell_box.py default, area lamp), 64x64",
           "targets": {"10k_patches_s": 30, "100k_patches_to_1pct_unshot_s": 300}}
    # warm the JIT so compile time is not timed
    solve_scene(scene, bvh, {"patch_size": 0.2, "cache": False})
    solve_scene(scene, bvh, {"patch_size": 0.2, "cache": False, "ff_method": "hemicube"})
    solve_scene(scene, bvh, {"patch_size": 0.2, "cache": False, "ff_memory_mb": 0, "tol": 0.5})
    solve_scene(scene, bvh, {"patch_size": 0.2, "cache": False, "ff_memory_mb": 0, "tol": 0.5,
                             "shoot_from": "patches", "substructure": 2})
    sc = []
    sc.append(scaling(scene, bvh, 0.07, {}, "1k raycast + Gauss-Seidel"))
    sc.append(scaling(scene, bvh, 0.07, {"ff_method": "hemicube", "hemicube_res": 128},
                      "1k hemicube(128) + Gauss-Seidel"))
    sc.append(scaling(scene, bvh, 0.07, {"solver": "jacobi"}, "1k raycast + Jacobi"))
    sc.append(scaling(scene, bvh, 0.02, {}, "10k raycast + Gauss-Seidel"))
    if not a.quick:
        sc.append(run_100k(scene, bvh, a.cap))
    res["scaling"] = sc
    tte = hybrid_time_to_error(scene, ref, [4, 16, 64], 0.05)
    try:
        tte += cycles_time_to_error(ref, [16, 64, 256])
    except ImportError as exc:
        tte.append({"renderer": "cycles", "skipped": str(exc)})
    res["time_to_error"] = tte
    res["stiff"] = {"scene": "closed 2 m cube, normals in, Le 0.1, 0.2 m patches (1200)",
                    "target": "1200-patch cube at rho 0.999 in well under 1 s", "rows": stiff(a.gs_cap)}
    res["stiff_lamp"] = {"scene": LAMP_SCENE, "rows": stiff_lamp()}
    res["reference"] = {"renderer": "Cycles", "spp": int(ref["spp"]), "seconds": float(ref["seconds"]),
                        "blender": str(ref["blender"])}
    out = ROOT / "bench" / "results" / "radiosity.json"
    out.write_text(json.dumps(res, indent=1, default=float))
    print("wrote", out)


if __name__ == "__main__":
    main()
