"""``illum sheet SCENE [-o OUT.png]``: the LOCAL comparison sheet.

One labelled PNG: a grid of LOCAL renders, rows flat / Gouraud / Phong
shading x columns Phong (1975) / Blinn–Phong (1977) reflection, all with one
common exposure, plus a Mach-band plot — the intensity profile of one
scanline across the flat-shaded image (intensity vs x: the steps between
faces that the eye exaggerates into bands), with the Gouraud and Phong
profiles of the same scanline for comparison.  The scanline is drawn on the
flat panel; by default it is the row with the most intensity steps.

The Blinn–Phong column renders with ``BLINN_EXPONENT_RATIO`` (4) times each
material's exponent: (N·H)^(4n) has about the highlight of (R·V)^n (the angle
between N and H is about half the one between R and V; docs/chapter.md
measures 30.0° against 30.1° at normal incidence), so the two columns compare
the models' shapes, not two highlight sizes.

SCENE is 'demo', a .blend or a scenes/*.py builder (engine.cli._load_scene).

    illum sheet demo -o sheet.png [--width 480 --height 360] [--samples 4]
                     [--shadows] [--row Y] [--exposure STOPS] [--frame F]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

SHADINGS = (("FLAT", "flat"), ("GOURAUD", "Gouraud"), ("PHONG", "Phong shading"))
MODELS = (("PHONG", "Phong 1975  (R·V)^n"), ("BLINN_PHONG", "Blinn–Phong 1977  (N·H)^4n"))
LUMA = np.array([0.2126, 0.7152, 0.0722])          # Rec.709 luminance of linear RGB
BLINN_EXPONENT_RATIO = 4.0                         # n_Blinn = 4 n_Phong (module doc)


def blinn_scene(scene, ratio=BLINN_EXPONENT_RATIO):
    """A shallow copy of ``scene`` whose materials have ``ratio`` times the
    exponent n (the scene itself is left as it is)."""
    import copy
    import dataclasses
    out = copy.copy(scene)
    out.materials = dataclasses.replace(scene.materials, n=(scene.materials.n * ratio).astype(scene.materials.n.dtype))
    return out


def render_grid(scene, samples=4, shadows=False, seed=0, options=None):
    """{(shading, model): RenderOutput} for the six LOCAL renders of the sheet
    (Blinn–Phong with BLINN_EXPONENT_RATIO times the exponents)."""
    from .render import RenderSettings, render
    scenes = {"PHONG": scene, "BLINN_PHONG": blinn_scene(scene)}
    out = {}
    for sh, _ in SHADINGS:
        for mo, _ in MODELS:
            st = RenderSettings(mode="LOCAL", samples=samples, shading=sh, model=mo, shadows=shadows,
                                seed=seed, options=dict({"film_transparent": True}, **(options or {})))
            # (a transparent film: the sheet reads coverage, and shows the background, from alpha)
            out[sh, mo] = render(scenes[mo], st)
    return out


def steps_row(img):
    """The row of a flat-shaded image with the most intensity steps (Mach-band candidates)."""
    lum = img[..., :3] @ LUMA
    d = np.abs(np.diff(lum, axis=1)) > 1e-4 * max(float(lum.max()), 1e-12)
    covered = img[..., 3] > 0
    score = d.sum(axis=1) + 1e-3 * covered.sum(axis=1)
    return int(np.argmax(score))


def make_sheet(results, path, title="", row=None, exposure=None):
    """Draw the sheet for ``render_grid`` results; returns (path, row used, scale)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.gridspec import GridSpec
    from .color import srgb_encode

    ref = results["PHONG", "PHONG"].image
    H, W = ref.shape[:2]
    if exposure is None:
        lum = ref[..., :3] @ LUMA
        lum = lum[ref[..., 3] > 0] if (ref[..., 3] > 0).any() else lum.ravel()
        p = float(np.percentile(lum, 99)) if lum.size else 1.0
        scale = 1.0 / p if p > 0 else 1.0
    else:
        scale = 2.0 ** exposure
    flat = results["FLAT", "PHONG"].image
    if row is None:
        row = steps_row(flat)
    row = int(min(max(row, 0), H - 1))

    aspect = H / W
    fig_w = 10.0
    panel_h = fig_w / 2 * aspect
    fig = plt.figure(figsize=(fig_w, 3 * panel_h + 3.2 + 0.6), dpi=110)
    gs = GridSpec(4, 2, figure=fig, height_ratios=[panel_h] * 3 + [3.0], hspace=0.25, wspace=0.04,
                  top=0.95, bottom=0.05)
    for i, (sh, sh_label) in enumerate(SHADINGS):
        for j, (mo, mo_label) in enumerate(MODELS):
            ax = fig.add_subplot(gs[i, j])
            r = results[sh, mo]
            rgb = srgb_encode(np.clip(r.image[..., :3] * scale, 0.0, 1.0))
            ax.imshow(rgb, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(mo_label, fontsize=11)
            if j == 0:
                ax.set_ylabel(sh_label, fontsize=11)
            t = r.stats["timings"]["render"]
            ax.text(0.99, 0.02, f"{t * 1000:.0f} ms", transform=ax.transAxes, ha="right", va="bottom",
                    fontsize=7, color="w", bbox=dict(facecolor="k", alpha=0.4, pad=1, lw=0))
            if sh == "FLAT" and mo == "PHONG":
                ax.axhline(row, color="yellow", lw=0.8, ls="--")
    ax = fig.add_subplot(gs[3, :])
    x = np.arange(W)
    for (sh, label), style in zip(SHADINGS, ("-", "--", ":")):
        prof = results[sh, "PHONG"].image[row, :, :3] @ LUMA
        ax.plot(x, prof, style, lw=1.6 if sh == "FLAT" else 1.0,
                drawstyle="steps-mid" if sh == "FLAT" else "default", label=label)
    ax.set_xlim(0, W - 1)
    ax.set_xlabel(f"x (pixels), scanline y = {row}")
    ax.set_ylabel("intensity (linear luminance)")
    ax.set_title("Mach bands: intensity profile across the flat-shaded image (Phong model)", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=12, y=0.985)
    from .imageio import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, bbox_inches="tight", format=os.path.splitext(str(path))[1][1:].lower() or "png")
    plt.close(fig)
    return path, row, scale


def main(argv=None):
    ap = argparse.ArgumentParser(prog="illum sheet", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default="demo", help="'demo', a .blend or a scenes/*.py builder")
    ap.add_argument("-o", "--output", help="output PNG (default: SCENE_NAME_sheet.png)")
    ap.add_argument("--width", type=int)
    ap.add_argument("--height", type=int)
    ap.add_argument("--samples", type=int, default=4, help="AA samples per pixel (default 4)")
    ap.add_argument("--shadows", action="store_true", help="shadow rays")
    ap.add_argument("--row", type=int, help="scanline for the Mach-band profile (default: most steps)")
    ap.add_argument("--exposure", type=float, help="stops (default: 99th percentile to white)")
    ap.add_argument("-f", "--frame", type=int)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    from .cli import _load_scene
    try:
        scene, _ = _load_scene(a.scene, a.frame, a.width, a.height)
    except ValueError as exc:
        print(f"illum sheet: error: {exc}", file=sys.stderr)
        return 2
    if a.width and a.height and (scene.camera.width, scene.camera.height) != (a.width, a.height):
        scene.camera.width, scene.camera.height = a.width, a.height
    t0 = time.perf_counter()
    res = render_grid(scene, a.samples, a.shadows, a.seed)
    path = a.output or f"{scene.name}_sheet.png"
    _, row, _ = make_sheet(res, path, title=f"{scene.name}: LOCAL shading x reflection model "
                                            f"({scene.camera.width}x{scene.camera.height}, {a.samples} spp"
                                            f"{', shadows' if a.shadows else ''})",
                           row=a.row, exposure=a.exposure)
    print(f"{path}: 6 LOCAL renders in {time.perf_counter() - t0:.1f} s, Mach-band scanline y = {row}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
