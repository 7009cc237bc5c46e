"""Cold compile and warm render time per mode: inlined helpers or called ones.

engine/_jit.py inlines every small njit helper (numba IR inlining) under
numba >= 0.57 and compiles each as a function of its own under numba 0.56
(Debian's python3-numba, the Blender 3.4 binary), whose inliner is far too
slow.  This measures both choices with the venv's numba (ILLUM_NUMBA_INLINE
overrides) and, where /usr/bin/python3 has numba 0.56, the Blender 3.4 setting
itself.  Each configuration runs in its own process with an empty numba cache:
per mode the first render (compile + render) and the median of 3 warm renders
of the demo scene at 320 x 240 (PREVIEW and PATH 16 spp, others 4).  The image
means must agree across configurations (same kernels, same streams).
Writes bench/results/jit.json.

    .venv/bin/python bench/jit.py
"""
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODES = (("PREVIEW", 16), ("LOCAL", 4), ("WHITTED", 4), ("DISTRIBUTED", 4), ("PATH", 16), ("RADIOSITY", 4))

CHILD = f"""
import json, statistics, sys, time
sys.path.insert(0, {ROOT!r})
import numba
from engine import demo
from engine._jit import INLINE
from engine.render import RenderSettings, render
rows = {{}}
for mode, spp in {MODES!r}:
    sc = demo.demo_scene(320, 240)
    st = RenderSettings(mode=mode, samples=spp, seed=1)
    t = time.perf_counter(); render(sc, st); cold = time.perf_counter() - t
    warm = []
    for _ in range(3):
        t = time.perf_counter(); out = render(sc, st); warm.append(time.perf_counter() - t)
    rows[mode] = dict(samples=spp, cold_seconds=cold, warm_seconds_median=statistics.median(warm),
                      warm_seconds_all=warm, image_mean=float(out.image[..., :3].mean()))
print("JIT_RESULT " + json.dumps(dict(numba=numba.__version__, inline=INLINE, modes=rows)))
"""


def run(python, inline=None):
    cache = tempfile.mkdtemp(prefix="illum-jit-")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    env.pop("ILLUM_NUMBA_INLINE", None)
    if inline:
        env["ILLUM_NUMBA_INLINE"] = inline
    try:
        t = time.perf_counter()
        p = subprocess.run([python, "-c", CHILD], capture_output=True, text=True, env=env, timeout=3600)
        line = next((ln for ln in p.stdout.splitlines() if ln.startswith("JIT_RESULT ")), None)
        if line is None:
            raise RuntimeError(f"{python} {inline}: {p.stdout[-2000:]}{p.stderr[-2000:]}")
        res = json.loads(line[len("JIT_RESULT "):])
        res["python"] = python
        res["process_seconds"] = time.perf_counter() - t
        return res
    finally:
        shutil.rmtree(cache, ignore_errors=True)


def main():
    configs = [run(sys.executable, "always"), run(sys.executable, "never")]
    sysp = "/usr/bin/python3"
    if os.path.exists(sysp) and subprocess.run([sysp, "-c", "import numba"], capture_output=True).returncode == 0:
        configs.append(run(sysp))
    base = configs[0]["modes"]
    print(f"{'numba':8s} {'inline':7s} " + " ".join(f"{m:>22s}" for m, _ in MODES))
    for c in configs:
        cells = []
        for m, _ in MODES:
            r = c["modes"][m]
            cells.append(f"{r['cold_seconds']:6.1f}s/{r['warm_seconds_median']:.3f}s "
                         f"({r['warm_seconds_median'] / base[m]['warm_seconds_median']:.2f}x)")
        print(f"{c['numba']:8s} {c['inline']:7s} " + " ".join(f"{x:>22s}" for x in cells))
        c["same_images"] = all(abs(c["modes"][m]["image_mean"] - base[m]["image_mean"])
                               <= 1e-5 * max(1.0, abs(base[m]["image_mean"])) for m, _ in MODES)
        c["warm_vs_inlined"] = {m: c["modes"][m]["warm_seconds_median"] / base[m]["warm_seconds_median"]
                                for m, _ in MODES}
        c["cold_total_seconds"] = sum(c["modes"][m]["cold_seconds"] for m, _ in MODES)
    print("cold compile, all modes: " + ", ".join(f"{c['numba']} {c['inline']} {c['cold_total_seconds']:.0f} s"
                                                 for c in configs))
    res = {"benchmark": "jit", "date": time.strftime("%Y-%m-%d"),
           "machine": platform.processor() or platform.machine(), "cpu_count": os.cpu_count(),
           "image": [320, 240], "configs": configs}
    with open(os.path.join(ROOT, "bench", "results", "jit.json"), "w") as f:
        json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
