"""Generate docs/results.md: error against run time for catalogue scenes,
every mode the catalogue lists for them, against Cycles — one command:

    .venv/bin/python bench/results_doc.py [--budget 8] [--scenes cornell_box,spheres,...] [--merge]

Each scene goes through `illum compare` (engine/compare.py): references are
Cycles renders cached under .cache/cycles; plots, CSV/JSON and an HTML report
land in docs/results/<scene>/, and docs/results.md collects the tables.
Scenes with image textures or mesh attributes (``textured``) get their Cycles
renders from the builder's own bpy scene (``native_cycles``):
addon.cycles_reference rebuilds a scene from its flat material rows, which
drop node graphs, images and attributes.
``--merge`` regenerates only the scenes given: their sections of the existing
docs/results.md are replaced (or added, in DEFAULT_SCENES order) and the other
sections and the header are kept as they were.
"""
import argparse
import contextlib
import hashlib
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from engine.compare import compare, _environment  # noqa: E402

DEFAULT_SCENES = ("cornell_box", "spheres", "soft_shadows", "spotlight", "textured")
DOC = os.path.join(ROOT, "docs", "results.md")


def sections(text):
    """(header lines, {scene: section lines}) of a results.md: sections start at '## name'."""
    head, secs, cur = [], {}, None
    for line in text.splitlines():
        if line.startswith("## "):
            cur = line[3:].strip()
            secs[cur] = []
        (secs[cur] if cur is not None else head).append(line)
    return head, secs


def merged(old_text, new_head, new_secs):
    """The document with ``new_secs`` replacing / added to the sections of ``old_text``."""
    head, secs = sections(old_text) if old_text else (new_head, {})
    secs.update(new_secs)
    order = [n for n in DEFAULT_SCENES if n in secs] + [n for n in secs if n not in DEFAULT_SCENES]
    lines = list(head)
    for n in order:
        lines += secs[n]
    return "\n".join(lines) + "\n"


def needs_native_cycles(scene):
    """True where the exported scene has what cycles_reference.scene_to_bpy drops:
    images or corner attributes (UVs, tangents, colours) that node materials read."""
    return bool(getattr(scene, "images", None)) or bool(getattr(scene, "attributes", None))


@contextlib.contextmanager
def native_cycles(name):
    """While active, ``addon.cycles_reference.render_cycles`` (what engine.compare calls)
    renders catalogue scene ``name`` as its builder builds it, at the exported camera's
    resolution, with the same comparable settings (configure_cycles); cached under
    .cache/cycles/native_* by the builder sources, settings and Blender version."""
    import numpy as np
    from addon import cycles_reference as cy
    from scenes import catalogue
    here = os.path.dirname(catalogue.path(name))
    src = b"".join(open(os.path.join(here, f), "rb").read() for f in (name + ".py", "_common.py"))
    original = cy.render_cycles

    def render_cycles(scene, samples=64, seeds=(0,), cache=True, **settings):
        w, h = scene.camera.width, scene.camera.height
        key = hashlib.sha256(src + json.dumps([name, w, h, samples, list(seeds), settings, cy.blender_version()],
                                              sort_keys=True, default=str).encode()).hexdigest()[:24]
        f = cy.CACHE / f"native_{key}.npz"
        if cache and f.exists():
            d = np.load(f)
            return d["mean"], (d["var"] if d["var"].size else None), float(d["seconds"])
        images, seconds = [], 0.0
        for s in seeds:
            bscene = catalogue.build(name)
            r = bscene.render
            r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
            cy.configure_cycles(bscene, samples, seed=s, **settings)
            t0 = time.perf_counter()
            images.append(cy.render_bpy(bscene))
            seconds += time.perf_counter() - t0
        stack = np.stack(images)
        mean = stack.mean(axis=0).astype(np.float32)
        var = (stack[..., :3].var(axis=0, ddof=1) / len(seeds)).astype(np.float32) if len(seeds) > 1 else None
        if cache:
            cy.CACHE.mkdir(parents=True, exist_ok=True)
            np.savez_compressed(f, mean=mean, var=var if var is not None else np.zeros(0), seconds=seconds)
        return mean, var, seconds / len(seeds)

    cy.render_cycles = render_cycles
    try:
        yield
    finally:
        cy.render_cycles = original


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--budget", type=float, default=8.0, help="seconds per entry")
    p.add_argument("--scenes", default=",".join(DEFAULT_SCENES))
    p.add_argument("--width", type=int, default=96)
    p.add_argument("--height", type=int, default=72)
    p.add_argument("--reference-samples", type=int, default=1024)
    p.add_argument("--merge", action="store_true",
                   help="replace only these scenes' sections of the existing docs/results.md")
    a = p.parse_args(argv)
    from addon.loader import load_scene
    from scenes import catalogue
    out_md = ["# Error against run time: illum's modes versus Cycles", ""]
    env = _environment()
    out_md += [f"Generated by `.venv/bin/python bench/results_doc.py` on {env['date']} — {env['processor']}, "
               f"{env['cores']} cores, Python {env['python']}, numpy {env['numpy']}, numba {env['numba']}, "
               f"Blender {env.get('blender', '?')}. Images {a.width}×{a.height}, {a.budget:.0f} s budget per entry, "
               f"references: Cycles {a.reference_samples} spp (full GI, and each mode's contract settings). "
               "RMSE on linear values; `contract` = against the Cycles configuration the mode converges to, "
               "`full` = against full global illumination (a biased mode's floor shows there).", ""]
    head, new_secs = list(out_md), {}
    for name in a.scenes.split(","):
        t0 = time.perf_counter()
        scene, _ = load_scene(catalogue.path(name), width=a.width, height=a.height)
        modes = [m for m in catalogue.MODES[name]]
        d = os.path.join(ROOT, "docs", "results", name)
        native = needs_native_cycles(scene)
        with native_cycles(name) if native else contextlib.nullcontext():
            rows = compare(scene, modes, a.budget, d, a.reference_samples,
                           progress=lambda m: print(m, file=sys.stderr))
        sec = [f"## {name}", "", catalogue.SCENES[name], ""]
        if native:
            sec += ["Cycles (references and its own runs) renders the scene as the builder makes it "
                    "(node materials, packed images, UVs, tangents, colour attributes), not the "
                    "exported arrays rebuilt by addon/cycles_reference.py, which keeps only flat "
                    "material rows.", ""]
        sec += [f"![error against time](results/{name}/error_vs_time.png)", "",
                f"[report](results/{name}/report.html) · [CSV](results/{name}/results.csv)", "",
                "| renderer | mode | spp | seconds | RMSE contract | RMSE full | relMSE full | FLIP full |",
                "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            def f(k):
                v = r.get(k)
                return "" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
            sec.append(f"| {r['renderer']} | {r['mode']} | {r['samples']} | {r['seconds']:.2f} | {f('rmse_contract')} "
                       f"| {f('rmse_full')} | {f('relmse_full')} | {f('flip_full')} |")
        when = f"; generated on {env['date']}, {a.width}×{a.height}, {a.budget:.0f} s budget" if a.merge else ""
        sec += ["", f"({time.perf_counter() - t0:.0f} s for this scene{when})", ""]
        new_secs[name] = sec
    old = None
    if a.merge and os.path.exists(DOC):
        with open(DOC) as fh:
            old = fh.read()
    with open(DOC, "w") as fh:
        fh.write(merged(old, head, new_secs))
    print("docs/results.md", file=sys.stderr)


if __name__ == "__main__":
    main()
