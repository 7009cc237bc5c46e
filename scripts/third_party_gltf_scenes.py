"""Render third-party Blender scenes (glTF-Blender-IO's tests/scenes) with Cycles and illum.

The scenes are other people's: three test files of the Khronos glTF Blender
importer/exporter (https://github.com/KhronosGroup/glTF-Blender-IO, Apache-2.0),
each a Principled BSDF feature built the way that project builds its tests —
a coat with a normal-map texture, transmission, anisotropy from a grayscale
texture through a Tangent node.  None of them was made for illum, so they
check that the exporter, the shader compiler and PATH agree with Cycles on
node trees nobody here chose.  docs/third_party.md has the measured table.

Usage (bpy 5.0 as a module; the .blend files and their textures are read from
the checkout, never copied into this repository):

    PYTHONPATH=. python scripts/third_party_gltf_scenes.py /path/to/glTF-Blender-IO \\
        [--width 160 --height 90] [--cycles-samples 128 --seeds 8] [--illum-samples 512] \\
        [--bounces 8] [--modes PATH,AUTO,LOCAL] [--scenes 08_clearcoat,...] [--out DIR]

CHECKOUT is a working tree (its tests/scenes/ is used) or a bare git
repository (the files are extracted from HEAD into --out first).

Per scene, at the given resolution with the file's own camera, lights and
world: Cycles (reference.cycles.configure_cycles: CPU, no denoising, no
adaptive sampling, no clamping, Filter Glossy 0, Blackman-Harris 1.5 px,
every bounce kind = --bounces, transparent 8) once per seed, giving the mean
and the per-pixel variance of the mean; illum in each mode through the add-on's
exporter (addon.export.export_scene) with the same filter and bounces.  The
table gives the mean RGB ratio illum / Cycles over the image and over the
object's pixels (Cycles' alpha with Film > Transparent), the block Z-test
(engine.stattest.block_test, 4 × 4 blocks, both variances: PATH and AUTO
write a Variance pass) and the seconds.  LOCAL is also compared with its
contract reference (Cycles, max bounces 0: direct light), and its block test
is against that reference.  illum's
``stats["warnings"]`` and ``stats["left_out"]`` are printed per render.
Images (.npz, linear) go to --out, so a reader can look at the disagreement.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

SCENES = ("08_clearcoat", "14_transmission", "33_anisotropy_from_grayscale")
#: the files each scene references by a relative path (//name), beside the .blend
TEXTURES = {
    "08_clearcoat": ("08_img_metal.png", "08_img_occlusion.png", "08_img_rough.png", "08_normal_ribs.png"),
    "14_transmission": (),
    "33_anisotropy_from_grayscale": ("grayscale_anisotropy.png", "grayscale_anisotropy_rotation.png"),
}
TRANSPARENT_BOUNCES = 8


def scene_files(checkout, out, names):
    """{name: path of its .blend}, its textures beside it; from a work tree or a bare repository."""
    work = os.path.join(checkout, "tests", "scenes")
    if os.path.isdir(work):
        try:                                             # the commit, where the work tree is a git one
            commit = subprocess.run(["git", "-C", checkout, "rev-parse", "HEAD"], check=True,
                                    capture_output=True, text=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            commit = None
        return {n: os.path.join(work, n + ".blend") for n in names}, commit
    try:
        commit = subprocess.run(["git", "--git-dir", checkout, "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError) as exc:
        raise ValueError(f"checkout {checkout!r}: neither a work tree with tests/scenes/ nor a git "
                         f"repository ({exc})") from None
    dest = os.path.join(out, "scenes")
    os.makedirs(dest, exist_ok=True)
    paths = {}
    for n in names:
        for f in (n + ".blend",) + TEXTURES[n]:
            blob = subprocess.run(["git", "--git-dir", checkout, "show", f"{commit}:tests/scenes/{f}"],
                                  check=True, capture_output=True).stdout
            with open(os.path.join(dest, f), "wb") as fh:
                fh.write(blob)
        paths[n] = os.path.join(dest, n + ".blend")
    return paths, commit


def open_scene(path, width, height):
    """Open ``path`` at width × height (100 %), its images checked: a missing texture is a ValueError."""
    import bpy
    bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path))
    sc = bpy.context.scene
    r = sc.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = int(width), int(height), 100
    for im in bpy.data.images:
        if im.source == "FILE" and im.users and not im.packed_file:
            f = bpy.path.abspath(im.filepath)
            if not os.path.exists(f):
                raise ValueError(f"{os.path.basename(path)}: image {im.name!r} reads {f!r}, which is missing")
    return sc


def cycles(path, width, height, samples, seeds, bounces):
    """Cycles' mean (H,W,4), variance of the mean (H,W,3), seconds per seed."""
    from reference.cycles import configure_cycles, render_bpy
    imgs, secs = [], 0.0
    for s in seeds:
        sc = open_scene(path, width, height)
        configure_cycles(sc, samples, seed=s, max_bounces=bounces, filter="BLACKMAN_HARRIS", filter_width=1.5)
        sc.cycles.transparent_max_bounces = TRANSPARENT_BOUNCES if bounces else 0
        t0 = time.perf_counter()
        imgs.append(render_bpy(sc))
        secs += time.perf_counter() - t0
    st = np.stack(imgs).astype(np.float64)
    return st.mean(axis=0), st[..., :3].var(axis=0, ddof=1) / len(seeds), secs / len(seeds)


def object_mask(path, width, height):
    """Pixels that see the scene's geometry: Cycles' alpha > 0.5 with Film > Transparent (16 spp)."""
    from reference.cycles import configure_cycles, render_bpy
    sc = open_scene(path, width, height)
    configure_cycles(sc, 16, seed=0, max_bounces=0, filter="BLACKMAN_HARRIS", filter_width=1.5)
    sc.render.film_transparent = True
    return render_bpy(sc)[..., 3] > 0.5


def illum(path, width, height, mode, samples, bounces):
    """illum's RenderOutput of the file in ``mode`` (exported as the add-on exports it) and seconds."""
    import bpy
    import engine
    from addon.export import export_scene
    open_scene(path, width, height)
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    opts = {}
    if mode in ("PATH", "AUTO"):
        opts = dict(diffuse_bounces=bounces, glossy_bounces=bounces, transmission_bounces=bounces,
                    transparent_bounces=TRANSPARENT_BOUNCES)
    st = engine.RenderSettings(mode=mode, samples=samples, max_depth=bounces, seed=1,
                               filter="BLACKMAN_HARRIS", filter_width=1.5, options=opts)
    t0 = time.perf_counter()
    out = engine.render(scene, st)
    return out, time.perf_counter() - t0


def ratio(a, b, mask=None):
    """Mean RGB of a over mean RGB of b (over mask's pixels)."""
    a, b = np.asarray(a)[..., :3], np.asarray(b)[..., :3]
    if mask is not None:
        a, b = a[mask], b[mask]
    return a.reshape(-1, 3).mean(axis=0) / b.reshape(-1, 3).mean(axis=0)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkout", help="a glTF-Blender-IO work tree or bare git repository")
    p.add_argument("--width", type=int, default=160)
    p.add_argument("--height", type=int, default=90)
    p.add_argument("--cycles-samples", type=int, default=128)
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--illum-samples", type=int, default=512)
    p.add_argument("--bounces", type=int, default=8)
    p.add_argument("--modes", default="PATH,AUTO,LOCAL")
    p.add_argument("--scenes", default=",".join(SCENES))
    p.add_argument("--out", default="third_party_out")
    a = p.parse_args(argv)
    names = [n for n in a.scenes.split(",") if n]
    bad = [n for n in names if n not in SCENES]
    if bad:
        raise ValueError(f"--scenes: unknown {bad} (known: {', '.join(SCENES)})")
    modes = [m.strip().upper() for m in a.modes.split(",") if m.strip()]
    os.makedirs(a.out, exist_ok=True)
    from engine.modespec import SPECS
    from engine.stattest import block_test
    paths, commit = scene_files(a.checkout, a.out, names)
    if commit:
        print(f"glTF-Blender-IO commit {commit}")
    rows = []
    seeds = tuple(range(1, a.seeds + 1))
    for n in names:
        f = paths[n]
        mask = object_mask(f, a.width, a.height)
        ref, var, csec = cycles(f, a.width, a.height, a.cycles_samples, seeds, a.bounces)
        print(f"\n== {n}: {a.width}x{a.height}, Cycles {len(seeds)} x {a.cycles_samples} spp "
              f"{csec:.1f} s/seed, object pixels {int(mask.sum())}", flush=True)
        save = dict(cycles=ref.astype(np.float32), cycles_var=var.astype(np.float32), mask=mask)
        for mode in modes:
            out, sec = illum(f, a.width, a.height, mode, a.illum_samples, a.bounces)
            row = dict(scene=n, mode=mode, ran=out.stats.get("mode", mode), samples=a.illum_samples,
                       seconds=round(sec, 2), cycles_seconds_per_seed=round(csec, 2),
                       ratio_image=ratio(out.image, ref).round(4).tolist(),
                       ratio_object=ratio(out.image, ref, mask).round(4).tolist(),
                       warnings=list(out.stats.get("warnings", [])), left_out=list(out.stats.get("left_out", [])))
            v = out.passes.get("Variance")
            tref, tvar = ref, var                   # what the block test compares with
            if mode == "LOCAL":                     # its contract: Cycles' direct light (max bounces 0)
                contract = SPECS[mode].cycles(a.bounces)
                cref, cvar, _ = cycles(f, a.width, a.height, a.cycles_samples, seeds, contract["max_bounces"])
                row["contract"] = contract
                row["ratio_image_contract"] = ratio(out.image, cref).round(4).tolist()
                row["ratio_object_contract"] = ratio(out.image, cref, mask).round(4).tolist()
                save["cycles_contract_LOCAL"] = cref.astype(np.float32)
                tref, tvar = cref, cvar
            if v is not None:
                res = block_test(out.image, v, tref, tvar, k=4)
                row["block_test"] = str(res)
                row["passed"] = bool(res.passed)
            save[f"illum_{mode}"] = out.image.astype(np.float32)
            rows.append(row)
            print(json.dumps(row), flush=True)
        np.savez_compressed(os.path.join(a.out, f"{n}.npz"), **save)
    with open(os.path.join(a.out, "results.json"), "w") as fh:
        json.dump(dict(commit=commit, rows=rows, settings=vars(a)), fh, indent=1)
    print("\n| scene | mode | image R/G/B | object R/G/B | block test | s |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        fmt = lambda x: " / ".join(f"{c:.3f}" for c in x)  # noqa: E731
        print(f"| {r['scene']} | {r['mode']}→{r['ran']} | {fmt(r['ratio_image'])} | {fmt(r['ratio_object'])} | "
              f"{r.get('block_test', '—')} | {r['seconds']} |")
    return rows


if __name__ == "__main__":
    try:
        main()
    except ValueError as exc:
        sys.exit(f"third_party_gltf_scenes: {exc}")
