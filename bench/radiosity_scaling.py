"""Radiosity's O(n²): form-factor and solve time against the patch count, fitted.

The closed box of engine/figures/convergence.py (one red wall, a lamp in the
ceiling) is cut into n patches for ``--sizes`` patch sizes (≥ 5 counts); for
each, the ray-cast form-factor matrix (n² entries) and a Gauss–Seidel solve
(n² per sweep) are timed (median of ``--runs`` warm runs after one that
compiles), and log(time) = k log(n) + c is fitted by least squares over all
sizes and over the largest three (where fixed costs no longer count).  The
chapter claims k = 2.  Writes bench/results/radiosity_scaling.json.

    python bench/radiosity_scaling.py [--sizes 0.3,0.22,0.16,0.12,0.09,0.07,0.055 --runs 3]
"""
import argparse
import datetime
import json
import os
import platform
import sys
import time

import numba as nb
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from engine.figures.convergence import box_patches                    # noqa: E402
from engine.radiosity import solvers                                  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="0.3,0.22,0.16,0.12,0.09,0.07,0.055")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("-o", "--output", default=os.path.join(os.path.dirname(__file__), "results",
                                                           "radiosity_scaling.json"))
    a = ap.parse_args(argv)
    sizes = [float(s) for s in a.sizes.split(",")]
    if len(sizes) < 5:
        raise SystemExit("--sizes: give at least 5 patch sizes (the fit needs them)")
    rows = []
    box_patches(0.5)                                   # compile the kernels once
    for s in sizes:
        p, F, rho, E = box_patches(s)
        tf, ts = [], []
        for k in range(a.runs + 1):
            t0 = time.perf_counter()
            p2, F2, _r, _e = box_patches(s)            # patches + BVH + form factors
            t1 = time.perf_counter()
            sol = solvers.gauss_seidel(F2, rho, E, p2.area, tol=1e-6, max_iter=100000)
            t2 = time.perf_counter()
            if k:
                tf.append(t1 - t0)
                ts.append((t2 - t1) / max(sol.iterations, 1))
        rows.append({"patch_size": s, "patches": int(p.count), "form_factors_s": float(np.median(tf)),
                     "gs_sweep_s": float(np.median(ts)), "all_form_factors_s": tf, "all_gs_sweep_s": ts})
        print(f"size {s}: {p.count} patches, form factors {rows[-1]['form_factors_s']:.3f} s, "
              f"Gauss-Seidel sweep {rows[-1]['gs_sweep_s'] * 1e3:.3f} ms")
    n = np.array([r["patches"] for r in rows], float)
    fit = {}
    for key in ("form_factors_s", "gs_sweep_s"):
        t = np.array([r[key] for r in rows])
        k, c = np.polyfit(np.log(n), np.log(t), 1)
        k3 = np.polyfit(np.log(n[-3:]), np.log(t[-3:]), 1)[0]      # where fixed costs no longer count
        fit[key] = {"exponent": float(k), "log_constant": float(c), "exponent_largest_3": float(k3),
                    "local_exponents": (np.diff(np.log(t)) / np.diff(np.log(n))).tolist()}
    res = {"benchmark": "radiosity O(n^2): form factors and a Gauss-Seidel sweep against the patch count",
           "date": datetime.datetime.now().isoformat(timespec="seconds"),
           "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                       "numba_threads": nb.get_num_threads(),
                       "note": "shared 2-core machine (4-5 sessions): medians of warm runs"},
           "rows": rows, "fit": fit}
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    with open(a.output, "w") as fh:
        json.dump(res, fh, indent=2)
    print(f"fitted exponents (all sizes / largest 3): form factors {fit['form_factors_s']['exponent']:.2f} / "
          f"{fit['form_factors_s']['exponent_largest_3']:.2f}, Gauss-Seidel sweep "
          f"{fit['gs_sweep_s']['exponent']:.2f} / {fit['gs_sweep_s']['exponent_largest_3']:.2f} (claim: 2) -> {a.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
