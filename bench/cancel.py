"""Esc to cancelled: a long F12 render in Blender 3.4's GUI, Illum against Cycles.

Runs Debian's Blender 3.4 on a virtual X display (xvfb-run) with the add-on
registered; the default cube scene at 64 x 48 renders a million samples with
Illum (PREVIEW) or Cycles (CPU, no denoising, no adaptive sampling), and 4 s
into each render a real Esc key press (xdotool, through X) goes to the render
window.  The time from the key to Blender's render_cancel handler is what a
user waits; for Illum also the time until its render() returned.  REPS renders
per engine, alternating, in one Blender session.  Writes bench/results/cancel.json.

    .venv/bin/python bench/cancel.py     (needs blender, xvfb-run and xdotool)
"""
import json
import os
import shutil
import statistics
import subprocess
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPS = 5

SCRIPT = f"""
import json, os, subprocess, sys, time
sys.path.insert(0, {ROOT!r})
import bpy, addon
from addon import engine as ae
addon.register()
sc = bpy.context.scene
sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 48, 100
sc.illum.mode = 'PREVIEW'
sc.illum.samples = 1000000
sc.cycles.device = 'CPU'
sc.cycles.samples = 1000000
sc.cycles.use_denoising = False
sc.cycles.use_adaptive_sampling = False
st = dict(phase=0, esc=None, cancel=None, started=None)
bpy.app.handlers.render_cancel.append(lambda *a: st.__setitem__("cancel", time.time()))
bpy.app.handlers.render_init.append(lambda *a: st.__setitem__("started", time.time()))
order = ['ILLUM', 'CYCLES'] * {REPS}
rows = []
def tick():
    wm = bpy.context.window_manager
    win = wm.windows[0]
    if st["phase"] == 0:
        if not order:
            print("CANCEL_RESULT " + json.dumps(rows), flush=True)
            os._exit(0)
        sc.render.engine = order.pop(0)
        area = next(a for a in win.screen.areas if a.type == 'PROPERTIES')
        st.update(cancel=None, started=None, esc=None, phase=1)
        ae.LAST_RENDER.clear()
        with bpy.context.temp_override(window=win, area=area):
            bpy.ops.render.render('INVOKE_DEFAULT')
        return 0.5
    if st["phase"] == 1:
        if st["started"] and time.time() - st["started"] > 4.0:
            w = wm.windows[-1]
            subprocess.run(["xdotool", "mousemove", str(w.x + w.width // 2), str(w.y + w.height // 2)])
            time.sleep(0.3)
            subprocess.run(["xdotool", "key", "Escape"])
            st["esc"] = time.time()
            st["phase"] = 2
        return 0.05
    if st["cancel"] or time.time() - st["esc"] > 30:
        r = dict(engine=sc.render.engine, esc_to_cancel=(st["cancel"] - st["esc"]) if st["cancel"] else None)
        if sc.render.engine == 'ILLUM':
            r["engine_returned"] = ae.LAST_RENDER.get("returned_at", st["esc"]) - st["esc"]
        rows.append(r)
        st["phase"] = 0
        return 1.0
    return 0.02
bpy.app.timers.register(tick, first_interval=2.0)
"""


def main():
    blender, xvfb = shutil.which("blender"), shutil.which("xvfb-run")
    if not (blender and xvfb and shutil.which("xdotool")):
        raise SystemExit("needs blender, xvfb-run and xdotool (apt install blender xvfb xdotool)")
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "illum", "numba-blender34"))
    p = subprocess.run([xvfb, "-a", "-s", "-screen 0 1600x1000x24", blender, "--factory-startup",
                        "--python-expr", SCRIPT], capture_output=True, text=True, timeout=1800, env=env)
    line = next((ln for ln in p.stdout.splitlines() if ln.startswith("CANCEL_RESULT ")), None)
    if line is None:
        raise SystemExit(p.stdout[-3000:] + p.stderr[-3000:])
    rows = json.loads(line[len("CANCEL_RESULT "):])
    res = {"benchmark": "cancel", "date": time.strftime("%Y-%m-%d"), "blender": "3.4 (Debian)", "rows": rows}
    for eng in ("ILLUM", "CYCLES"):
        t = [r["esc_to_cancel"] for r in rows if r["engine"] == eng and r["esc_to_cancel"] is not None]
        res[eng.lower()] = {"median_seconds": statistics.median(t) if t else None, "all": t,
                            "cancelled": len(t), "renders": sum(r["engine"] == eng for r in rows)}
    ill, cyc = res["illum"]["median_seconds"], res["cycles"]["median_seconds"]
    res["ratio_illum_over_cycles"] = ill / cyc if ill and cyc else None
    print(f"Esc to cancelled, median of {REPS}: Illum {ill:.2f} s {res['illum']['all']}, "
          f"Cycles {cyc:.2f} s {res['cycles']['all']} -> {ill / cyc:.2f}x")
    with open(os.path.join(ROOT, "bench", "results", "cancel.json"), "w") as f:
        json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
