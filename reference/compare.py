"""``illum compare SCENE``: error against run time, illum's modes versus Cycles.

For every mode asked for, illum renders at increasing budgets (samples per
pixel doubling until the time budget is spent) and so does Cycles; each run's
wall time and its error against a converged Cycles reference are measured on
linear values — RMSE, relMSE and HDR-FLIP — against two references:

* the mode's **contract** reference: Cycles configured as the mode's
  "converges to" column says (shared/DESIGN.md, "Modes"), e.g. WHITTED against
  Cycles with diffuse_bounces = 0.  A correct mode's error keeps falling here;
* the **full** reference: Cycles with full global illumination.  A biased
  mode's error flattens out here at its floor: what the mode leaves out.

With ``--denoise`` every illum run is also denoised with OIDN (engine.denoise,
guided by the Denoising Albedo / Normal passes the run writes) and entered as
its own series, "MODE+OIDN", beside the raw one: same samples, its time the
run's plus the denoise time, its error measured on the denoised image.

Outputs in DIR: results.csv, results.json, error_vs_time.png (log-log, every
entry), report.html (images side by side with error maps).  References are
cached by scene content, Blender version and settings (reference/cycles.py).

This module never imports bpy itself: the Cycles side (reference/cycles.py) is
imported only when a comparison runs.  It lives outside ``engine`` (which never imports
Blender or the add-on) and is reached through ``illum compare``.
"""
from __future__ import annotations

import argparse
import csv
import html
import json
import os
import platform
import sys
import time

import numpy as np

from engine import metrics
from engine.imageio import atomic_path, write_text
from engine.modespec import SPECS

FULL = dict(max_bounces=12)
#: Cycles settings each mode converges to (its contract), given max_depth d (engine/modespec.py).
CONTRACTS = {m: spec.cycles for m, spec in SPECS.items()}
DETERMINISTIC = tuple(m for m, spec in SPECS.items() if spec.deterministic)


def _cycles():
    try:
        from reference import cycles as cycles_reference
    except ImportError as exc:
        raise ValueError(f"illum compare needs Blender's bpy module (pip install -e '.[blender]'): {exc}") from None
    return cycles_reference


def _errors(img, ref):
    return {"rmse": metrics.rmse(img, ref), "relmse": metrics.relmse(img, ref), "flip": metrics.flip(img, ref)}


def _schedule(budget, first=1, limit=4096):
    s = first
    while s <= limit:
        yield s
        s *= 2


def compare(scene, modes=("PATH",), budget=30.0, out_dir="compare", reference_samples=1024,
            max_depth=8, cycles_runs=True, progress=print, settings_overrides=None, source=None,
            denoise=False):
    """Run the comparison; returns the list of result rows (also written to out_dir).
    source: the .blend / builder the scene came from — Cycles renders it itself
    where the scene has node materials (reference.cycles.render_cycles)."""
    from engine.imageio import write_png
    from engine.render import RenderSettings, available_modes, render
    if denoise:
        from engine.denoise import _oidn, denoise_output
        _oidn()                 # missing pyoidn: say so before any reference is rendered
    cy = _cycles()
    os.makedirs(out_dir, exist_ok=True)
    img_dir = os.path.join(out_dir, "images")
    os.makedirs(img_dir, exist_ok=True)
    built = available_modes()
    refs = {}

    def reference(name, settings):
        key = json.dumps(settings, sort_keys=True)
        if key not in refs:
            progress(f"reference {name}: Cycles {reference_samples} spp {settings}")
            img, _, secs = cy.render_cycles(scene, samples=reference_samples, seeds=(7919,),
                                            filter="BLACKMAN_HARRIS", filter_width=1.5, source=source,
                                            **settings)
            refs[key] = img
            write_png(os.path.join(img_dir, f"reference_{name}.png"), img)
        return refs[key]

    full_ref = reference("full", FULL)
    rows = []
    for mode in modes:
        if mode not in built:
            progress(f"{mode}: not built yet, skipped")
            continue
        contract = CONTRACTS[mode](max_depth) if CONTRACTS.get(mode) else None
        cref = reference(mode.lower(), contract) if contract else None
        spent = 0.0
        for spp in _schedule(budget):
            over = dict(settings_overrides or {})
            if denoise:
                over["options"] = dict(over.get("options") or {}, denoising_passes=True)
            st = RenderSettings(mode=mode, samples=spp, max_depth=max_depth, **over)
            t0 = time.perf_counter()
            out = render(scene, st)
            dt = time.perf_counter() - t0
            spent += dt

            def series(label, image, seconds, **extra):
                """One row of the table (errors against both references), its progress
                line and its image: the raw render, or its denoised copy."""
                r = {"renderer": "illum", "mode": label, "samples": spp, "seconds": seconds,
                     "render_seconds": out.stats["timings"]["render"], **extra}
                r.update({f"{k}_full": v for k, v in _errors(image, full_ref).items()})
                if cref is not None:
                    r.update({f"{k}_contract": v for k, v in _errors(image, cref).items()})
                rows.append(r)
                note = f" (denoise {extra['denoise_seconds']:.2f} s)" if extra else ""
                progress(f"illum {label} {spp} spp: {seconds:.2f} s{note}, rmse contract "
                         f"{r.get('rmse_contract', float('nan')):.4g} full {r['rmse_full']:.4g}")
                write_png(os.path.join(img_dir, f"illum_{label}_{spp}.png"), image)

            series(mode, out.image, dt)
            if denoise:
                denoise_output(out)
                dd = out.stats["denoise"]["time"]
                spent += dd
                series(f"{mode}+OIDN", out.image, dt + dd, denoise_seconds=dd)
            if mode in DETERMINISTIC and spp >= 16:
                break
            if spent + 2.2 * dt > budget:
                break
    if cycles_runs:
        spent = 0.0
        for spp in _schedule(budget):
            t0 = time.perf_counter()
            img, _, secs = cy.render_cycles(scene, samples=spp, seeds=(1,), cache=False,
                                            filter="BLACKMAN_HARRIS", filter_width=1.5, source=source,
                                            **FULL)
            dt = time.perf_counter() - t0
            spent += dt
            row = {"renderer": "cycles", "mode": "CYCLES", "samples": spp, "seconds": dt, "render_seconds": secs}
            row.update({f"{k}_full": v for k, v in _errors(img, full_ref).items()})
            rows.append(row)
            progress(f"cycles {spp} spp: {dt:.2f} s, rmse {row['rmse_full']:.4g}")
            write_png(os.path.join(img_dir, f"cycles_{spp}.png"), img)
            if spent + 2.2 * dt > budget:
                break
    _write_outputs(rows, out_dir, scene, modes, budget, reference_samples)
    return rows


def _environment():
    import numba
    env = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": platform.machine(),
           "processor": platform.processor() or _cpu_model(), "cores": os.cpu_count(),
           "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__}
    try:
        env["blender"] = _cycles().blender_version()
    except ValueError:
        pass
    return env


def _cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def _write_outputs(rows, out_dir, scene, modes, budget, reference_samples):
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("renderer", "mode", "samples", "seconds"), k))
    import io
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    for r in rows:
        w.writerow(r)
    write_text(os.path.join(out_dir, "results.csv"), buf.getvalue())
    meta = {"scene": scene.name, "resolution": [scene.camera.width, scene.camera.height],
            "modes": list(modes), "budget_seconds": budget, "reference_samples": reference_samples,
            "environment": _environment(), "rows": rows}
    write_text(os.path.join(out_dir, "results.json"), json.dumps(meta, indent=2))
    plot_error_vs_time(rows, os.path.join(out_dir, "error_vs_time.png"), title=f"{scene.name}: error against run time")
    _write_html(rows, out_dir, meta)


def plot_error_vs_time(rows, path, title=""):
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    fig = Figure(figsize=(7, 4.5), dpi=110)
    ax = fig.add_subplot(111)
    series = {}
    for r in rows:
        series.setdefault((r["renderer"], r["mode"]), []).append(r)
    for (renderer, mode), rs in series.items():
        rs = sorted(rs, key=lambda r: r["seconds"])
        t = [r["seconds"] for r in rs]
        ax.loglog(t, [r["rmse_full"] for r in rs], "o-", label=f"{renderer} {mode} vs full Cycles")
        if "rmse_contract" in rs[0]:
            ax.loglog(t, [r["rmse_contract"] for r in rs], "s--", label=f"{renderer} {mode} vs its contract")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("RMSE (linear)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")


def _write_html(rows, out_dir, meta):
    from engine.imageio import write_png  # noqa: F401  (images were written during the runs)
    lines = [f"<html><head><meta charset='utf-8'><title>illum compare: {html.escape(meta['scene'])}</title>",
             "<style>body{font-family:sans-serif} td,th{padding:2px 8px;text-align:right} img{image-rendering:pixelated;width:256px}</style>",
             "</head><body>", f"<h1>{html.escape(meta['scene'])}: error against run time</h1>",
             f"<p>{html.escape(json.dumps(meta['environment']))}</p>",
             "<img src='error_vs_time.png' style='width:640px'>", "<table><tr>"]
    cols = ["renderer", "mode", "samples", "seconds", "rmse_contract", "rmse_full", "relmse_full", "flip_full"]
    lines.append("".join(f"<th>{c}</th>" for c in cols) + "</tr>")
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            cells.append(f"<td>{v:.4g}</td>" if isinstance(v, float) else f"<td>{html.escape(str(v))}</td>")
        lines.append("<tr>" + "".join(cells) + "</tr>")
    lines.append("</table><h2>Images (sRGB; last run of each entry, then the references)</h2><p>")
    last = {}
    for r in rows:
        last[(r["renderer"], r["mode"])] = r
    for (renderer, mode), r in last.items():
        name = f"illum_{mode}_{r['samples']}.png" if renderer == "illum" else f"cycles_{r['samples']}.png"
        lines.append(f"<figure style='display:inline-block'><img src='images/{name}'><figcaption>{renderer} {mode} "
                     f"{r['samples']} spp, {r['seconds']:.2f} s</figcaption></figure>")
    for f in sorted(os.listdir(os.path.join(out_dir, "images"))):
        if f.startswith("reference_"):
            lines.append(f"<figure style='display:inline-block'><img src='images/{f}'><figcaption>{f[:-4]}</figcaption></figure>")
    lines.append("</p></body></html>")
    write_text(os.path.join(out_dir, "report.html"), "\n".join(lines))


def main(argv):
    p = argparse.ArgumentParser(prog="illum compare", description=__doc__.split("\n")[0])
    p.add_argument("scene", help="'demo', a .blend or a scenes/*.py builder")
    p.add_argument("--modes", default="PATH", help="comma-separated modes (default PATH)")
    p.add_argument("--budget", type=float, default=30.0, help="seconds per entry (default 30)")
    p.add_argument("-o", "--output", default=None, help="output folder (default compare_<scene>)")
    p.add_argument("--reference-samples", type=int, default=1024)
    p.add_argument("--max-depth", type=int, default=8)
    p.add_argument("--width", type=int)
    p.add_argument("--height", type=int)
    p.add_argument("--no-cycles-runs", action="store_true", help="only the references, no Cycles error curve")
    p.add_argument("--denoise", action="store_true",
                   help="also denoise every illum run with OIDN (pyoidn) and plot it beside the raw one")
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    from engine.cli import _load_scene
    from engine.denoise import DenoiseUnavailable
    try:
        modes = [m.strip().upper() for m in args.modes.split(",") if m.strip()]
        for m in modes:              # before the scene loads and any reference renders
            if m not in SPECS:
                import difflib
                close = difflib.get_close_matches(m, list(SPECS), n=1)
                raise ValueError(f"--modes: {m!r} is not a mode"
                                 + (f"; did you mean {close[0]!r}?" if close else "")
                                 + f" (modes: {', '.join(SPECS)})")
        scene, _ = _load_scene(args.scene, None, args.width, args.height)
        out = args.output or f"compare_{scene.name}"
        source = args.scene if os.path.splitext(args.scene)[1].lower() in (".blend", ".py") else None
        compare(scene, modes, args.budget, out, args.reference_samples, args.max_depth,
                cycles_runs=not args.no_cycles_runs, progress=lambda m: print(m, file=sys.stderr),
                source=source, denoise=args.denoise)
    except (ValueError, DenoiseUnavailable) as exc:
        print(f"illum compare: error: {exc}", file=sys.stderr)
        return 2
    print(f"{out}/report.html", file=sys.stderr)
    return 0
