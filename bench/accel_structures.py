"""Acceleration structures side by side: brute force, uniform grid (3D-DDA),
octree and BVH on UV spheres of 10² … 10⁵ triangles — closest-hit rays per
second and build time against triangle count, each fitted as time ∝ n^k
(engine/figures/accel.py measures; this writes the numbers).

The chapter's claim: without acceleration ray casting costs O(n·m) (every
ray tests every triangle: k ≈ 1); a hierarchy makes it O(m log n) (k ≈ 0).
Every structure is checked to return the same t as the others before it is
timed.  Writes bench/results/accel_structures.json; docs/chapter.md quotes it.

    python bench/accel_structures.py [--max 100000] [--rays 50000] [--repeats 3]
"""
import argparse
import datetime
import json
import os
import platform
import sys

import numba as nb
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from engine.figures.accel import SIZES, measure  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--max", type=int, default=SIZES[-1], help="largest triangle count (default 100000)")
    ap.add_argument("--rays", type=int, default=50_000, help="rays per timed batch (brute force: fewer)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("-o", "--output", default=os.path.join(os.path.dirname(__file__), "results",
                                                           "accel_structures.json"))
    a = ap.parse_args(argv)
    sizes = [n for n in SIZES if n <= a.max]
    res = {"benchmark": "acceleration structures: rays/s and build time against triangle count",
           "date": datetime.datetime.now().isoformat(timespec="seconds"),
           "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                       "numba_threads": nb.get_num_threads(),
                       "note": "shared 2-core machine: medians of warm batches"},
           "versions": {"python": platform.python_version(), "numpy": np.__version__, "numba": nb.__version__}}
    res.update(measure(sizes, rays=a.rays, repeats=a.repeats))
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    with open(a.output, "w") as fh:
        json.dump(res, fh, indent=2)
    print("triangles     " + "".join(f"{n:>10d}" for n in res["sizes"]))
    for k in res["kinds"]:
        p = res["structures"][k]
        print(f"{k:8s} rays/s" + "".join(f"{r:10.3g}" for r in p["rays_per_s"])
              + f"   k = {p['exponent_s_per_ray']:.2f} (upper half {p['exponent_s_per_ray_upper_half']:.2f})")
    for k in res["kinds"]:
        p = res["structures"][k]
        print(f"{k:8s} build " + "".join(f"{b:10.3g}" for b in p["build_s"])
              + f"   k = {p['exponent_build']:.2f}")
    print(f"-> {a.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
