"""The chapter's cost claims, measured in one run: flat vs Gouraud vs Phong shading,
Phong vs Blinn-Phong, and Blinn-Phong with a constant half vector.

1. LOCAL renders of one scene (a grid of UV spheres under a sun, orthographic
   camera, 1 sample per pixel) with shading FLAT / GOURAUD / PHONG × model
   PHONG / BLINN_PHONG, the six renders interleaved round-robin (the 2-core
   machine is shared: a burst of load hits every variant alike), each timed
   ``--runs`` times after a warm-up; medians of the render loop
   (``stats["timings"]["render"]``, BVH and preparation excluded), and the
   number of model evaluations each technique makes (faces, corners, pixels).
   Two meshes: coarse (pixels ≫ triangles) and fine (triangles ≳ pixels).
2. The model alone (numba, the engine's ``classic_factors`` / ``pow_pos``) over
   N random normals with L and V constant (a sun and an orthographic camera):
   Phong (R·V)^n, Blinn-Phong with H recomputed per point (what the engine
   does), and Blinn-Phong with H computed once — the slides' "Blinn is faster
   with a constant H".  LOCAL itself recomputes H per point (the integrator is
   not changed here); this part measures what the constant-H path would save.

Writes bench/results/chapter_costs.json; docs/chapter.md quotes it.

    python bench/chapter_costs.py [--size 480 --runs 5 --points 20000]
"""
import argparse
import datetime
import json
import math
import os
import platform
import sys
import time

import numba as nb
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from engine.figures.local import ksn_scene                            # noqa: E402
from engine.materials.models import BLINN_PHONG, PHONG, classic_factors, pow_pos  # noqa: E402
from engine.render import RenderSettings, render                      # noqa: E402

SHADINGS = ("FLAT", "GOURAUD", "PHONG")
MODELS = ("PHONG", "BLINN_PHONG")


def shading_costs(size, runs, segments):
    """Median render-loop seconds of the 6 variants (interleaved), and counts."""
    sc = ksn_scene(size // 3, segments=segments)
    variants = [(sh, mo) for sh in SHADINGS for mo in MODELS]
    times = {v: [] for v in variants}
    for k in range(runs + 1):                       # run 0 compiles and warms: dropped
        for sh, mo in variants:
            st = RenderSettings(mode="LOCAL", samples=1, shading=sh, model=mo, filter="GAUSSIAN",
                                filter_width=0.01, options={"film_transparent": True})
            out = render(sc, st)
            if k:
                times[sh, mo].append(out.stats["timings"]["render"])
    covered = int((out.image[..., 3] > 0).sum())
    res = {"triangles": int(sc.triangle_count), "corners": int(3 * sc.triangle_count),
           "pixels": size * size, "covered_pixels": covered, "segments": segments, "runs": runs,
           "median_render_s": {f"{sh}/{mo}": float(np.median(times[sh, mo])) for sh, mo in variants},
           "all_render_s": {f"{sh}/{mo}": times[sh, mo] for sh, mo in variants}}
    m = res["median_render_s"]
    res["ratio_to_flat"] = {f"{sh}/{mo}": m[f"{sh}/{mo}"] / m[f"FLAT/{mo}"] for sh, mo in variants}
    res["blinn_over_phong"] = {sh: m[f"{sh}/BLINN_PHONG"] / m[f"{sh}/PHONG"] for sh in SHADINGS}
    return res


@nb.njit(cache=True, parallel=True)
def _model(nrm, model, n, reps, lx, ly, lz, vx, vy, vz, out):
    for i in nb.prange(nrm.shape[0]):
        acc = 0.0
        for r in range(reps):                 # the exponent varies so nothing is hoisted
            acc += classic_factors(model, n + 1e-3 * r, lx, ly, lz, nrm[i, 0], nrm[i, 1], nrm[i, 2],
                                   vx, vy, vz)[1]
        out[i] = acc


@nb.njit(cache=True, parallel=True)
def _blinn_const_h(nrm, n, reps, lx, ly, lz, hx, hy, hz, out):
    for i in nb.prange(nrm.shape[0]):
        nx, ny, nz = nrm[i, 0], nrm[i, 1], nrm[i, 2]
        acc = 0.0
        for r in range(reps):
            if lx * nx + ly * ny + lz * nz > 0.0:
                acc += pow_pos(hx * nx + hy * ny + hz * nz, n + 1e-3 * r)
        out[i] = acc


def model_costs(points, runs, n=40.0, reps=200):
    """ns per evaluation; ``points`` normals small enough to stay in cache, each
    evaluated ``reps`` times (compute, not memory, is what the claim is about)."""
    rng = np.random.default_rng(0)
    nrm = rng.normal(size=(points, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    L = np.array([-0.4, -0.6, 0.7]); L /= np.linalg.norm(L)
    V = np.array([0.0, -1.0, 0.0])
    H = (L + V) / np.linalg.norm(L + V)
    outs = {k: np.empty(points) for k in ("phong", "blinn_h_per_point", "blinn_constant_h")}
    calls = {
        "phong": lambda o: _model(nrm, PHONG, n, reps, *L, *V, o),
        "blinn_h_per_point": lambda o: _model(nrm, BLINN_PHONG, n, reps, *L, *V, o),
        "blinn_constant_h": lambda o: _blinn_const_h(nrm, n, reps, *L, *H, o),
    }
    times = {k: [] for k in calls}
    for k in range(runs + 1):
        for name, f in calls.items():
            t0 = time.perf_counter()
            f(outs[name])
            if k:
                times[name].append(time.perf_counter() - t0)
    assert np.allclose(outs["blinn_h_per_point"], outs["blinn_constant_h"], rtol=1e-9, atol=1e-9)
    med = {k: float(np.median(v)) for k, v in times.items()}
    return {"points": points, "reps": reps, "n": n, "runs": runs, "median_s": med, "all_s": times,
            "ns_per_evaluation": {k: v / (points * reps) * 1e9 for k, v in med.items()},
            "blinn_h_per_point_over_phong": med["blinn_h_per_point"] / med["phong"],
            "blinn_constant_h_over_phong": med["blinn_constant_h"] / med["phong"],
            "blinn_constant_h_over_blinn": med["blinn_constant_h"] / med["blinn_h_per_point"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=480, help="image side (pixels)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--points", type=int, default=20_000)
    ap.add_argument("-o", "--output", default=os.path.join(os.path.dirname(__file__), "results",
                                                           "chapter_costs.json"))
    a = ap.parse_args(argv)
    res = {"benchmark": "chapter cost claims: shading techniques, Phong vs Blinn-Phong, constant H",
           "date": datetime.datetime.now().isoformat(timespec="seconds"),
           "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                       "numba_threads": nb.get_num_threads(),
                       "note": "shared 2-core machine (4-5 sessions): medians of interleaved runs"},
           "versions": {"python": platform.python_version(), "numpy": np.__version__, "numba": nb.__version__}}
    res["shading_coarse"] = shading_costs(a.size, a.runs, 48)
    res["shading_fine"] = shading_costs(a.size, a.runs, 160)
    res["model"] = model_costs(a.points, a.runs)
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    with open(a.output, "w") as fh:
        json.dump(res, fh, indent=2)
    for key in ("shading_coarse", "shading_fine"):
        r = res[key]
        print(f"{key}: {r['triangles']} triangles, {r['covered_pixels']} covered pixels")
        for v, t in r["median_render_s"].items():
            print(f"  {v:22s} {t * 1000:8.1f} ms   x{r['ratio_to_flat'][v]:.2f} of flat")
    m = res["model"]
    print("model alone (ns/evaluation): " + ", ".join(f"{k} {v:.2f}" for k, v in m["ns_per_evaluation"].items()))
    print(f"  Blinn (H per point) / Phong = {m['blinn_h_per_point_over_phong']:.2f}, "
          f"Blinn (constant H) / Phong = {m['blinn_constant_h_over_phong']:.2f}  -> {a.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
