"""Acceleration structures side by side: rays per second and build time
against triangle count for brute force, the uniform grid, the octree and the
BVH (engine/accel/structures.py) — the chapter's "ray tracing costs O(n·m)
without acceleration" (m rays × n triangles) against O(m log n) with a
hierarchy, fitted as time per ray ∝ n^k.

The mesh is a UV sphere of n triangles; the rays start on a sphere three
radii out and aim at random points within 0.8 radii of the centre, so every
ray hits and each structure does its real work (front-to-back walk, early
exit) rather than rejecting rays at the root box.
"""
import math
import time

import numpy as np

from ..accel.structures import KINDS, build_structure
from ..demo import uv_sphere

SIZES = (100, 316, 1000, 3162, 10_000, 31_623, 100_000)
QUICK_SIZES = (100, 400, 1600, 6400)
LABELS = {"brute": "brute force", "grid": "uniform grid (3D-DDA)", "octree": "octree", "bvh": "BVH (binned SAH)"}
COLOURS = {"brute": "tab:blue", "grid": "tab:orange", "octree": "tab:green", "bvh": "tab:red"}


def sphere_mesh(n):
    """A unit UV sphere with about n triangles (2 s (s/2 − 1) for s segments)."""
    s = max(4, int(round(math.sqrt(n + 4) + 1)))
    v, t, _ = uv_sphere((0.0, 0.0, 0.0), 1.0, s, max(2, s // 2))
    return v.astype(np.float32), t


def aimed_rays(m, seed=0):
    """(m, 3) origins on the radius-3 sphere and directions to points within 0.8 of the centre."""
    rng = np.random.default_rng(seed)
    o = rng.normal(size=(m, 3))
    o *= 3.0 / np.linalg.norm(o, axis=1, keepdims=True)
    p = rng.normal(size=(m, 3))
    p *= (0.8 * rng.random((m, 1)) ** (1 / 3)) / np.linalg.norm(p, axis=1, keepdims=True)
    return o.astype(np.float32), (p - o).astype(np.float32)


def fit_exponent(n, y):
    """k of y ∝ n^k (least squares in log-log)."""
    return float(np.polyfit(np.log(n), np.log(y), 1)[0])


def measure(sizes=SIZES, rays=50_000, brute_work=2e7, repeats=3, kinds=KINDS):
    """Per structure and size: build seconds and seconds per closest-hit ray
    (medians of ``repeats`` warm builds / batches), rays/s, cells; and the fitted
    exponents of time per ray and build time.  Brute force traces
    brute_work / n rays (at least 256) so that it finishes.

    Every size checks that all structures return the same t (they share the
    triangle test, engine/accel/structures.py) before it is timed."""
    out = {"sizes": [], "rays": {}, "kinds": list(kinds),
           "mesh": "UV sphere; rays from radius 3 aimed within radius 0.8 (all hit)"}
    per = {k: {"build_s": [], "s_per_ray": [], "rays_per_s": [], "cells": [], "references": []} for k in kinds}
    wo, wd = aimed_rays(64)
    for n in (100, 5000):                              # compile (small and large paths) outside the timings
        warm_v, warm_t = sphere_mesh(n)
        for k in kinds:
            build_structure(k, warm_v, warm_t).intersect(wo, wd)
    for n in sizes:
        v, t = sphere_mesh(n)
        out["sizes"].append(int(len(t)))
        o, d = aimed_rays(rays, seed=len(t))
        ref = None
        for k in kinds:
            m = rays if k != "brute" else int(min(rays, max(256, brute_work / len(t))))
            builds = [build_structure(k, v, t) for _ in range(repeats)]
            s = builds[-1]
            build_s = float(np.median([b.build_seconds for b in builds]))
            del builds
            th, _, _, _ = s.intersect(o[:256], d[:256])
            if ref is None:
                ref = th
            elif not np.array_equal(th, ref):
                raise AssertionError(f"{k} disagrees with {kinds[0]} at {len(t)} triangles")
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                s.intersect(o[:m], d[:m])
                times.append((time.perf_counter() - t0) / m)
            spr = float(np.median(times))
            p = per[k]
            p["build_s"].append(build_s)
            p["s_per_ray"].append(spr)
            p["rays_per_s"].append(1.0 / spr)
            p["cells"].append(int(getattr(s, "cells", getattr(s, "node_count", 0))))
            p["references"].append(int(getattr(s, "references", len(t))))
            out["rays"].setdefault(k, []).append(m)
    n = np.array(out["sizes"], float)
    half = slice(len(n) // 2, None)
    for k in kinds:
        p = per[k]
        p["exponent_s_per_ray"] = fit_exponent(n, p["s_per_ray"])
        p["exponent_s_per_ray_upper_half"] = fit_exponent(n[half], np.array(p["s_per_ray"])[half])
        p["exponent_build"] = fit_exponent(n[half], np.array(p["build_s"])[half])
    out["structures"] = per
    return out


def fig_accel(fig, sizes=SIZES, **kw):
    """Rays/s (left) and build time (right) against triangle count, log-log,
    with each structure's fitted exponent of time per ray."""
    r = measure(sizes, **kw)
    n = np.array(r["sizes"])
    a1 = fig.add_subplot(1, 2, 1)
    a2 = fig.add_subplot(1, 2, 2)
    for k in r["kinds"]:
        p = r["structures"][k]
        a1.loglog(n, p["rays_per_s"], "o-", color=COLOURS[k],
                  label=f"{LABELS[k]}: time/ray ∝ n^{p['exponent_s_per_ray']:.2f}")
        a2.loglog(n, p["build_s"], "o-", color=COLOURS[k],
                  label=LABELS[k] + (" (copying the triangles)" if k == "brute" else ""))
    a1.set_xlabel("triangles n")
    a1.set_ylabel("closest-hit rays per second")
    a1.set_title("Ray casting cost against scene size", fontsize=9)
    a1.legend(fontsize=7)
    a2.set_xlabel("triangles n")
    a2.set_ylabel("build time (s)")
    a2.set_title("Build time", fontsize=9)
    a2.legend(fontsize=7)
    return r
