"""``illum figures [--out docs/figures] [--quick] [--only NAME,...]``: the chapter's
figures regenerated from the engine, each NAME.png with NAME.json (the numbers
behind it) beside it, and index.json listing them with their run times.

Figures (NAME: what):

    rgb_cube, hsv_hexcone, cmy, xy_diagram, bit_depth   colour (engine/figures/colour.py)
    phong_ks_n, lobes, bsdf_polar                       local models (engine/figures/local.py)
    mach_bands                                          shading (engine/figures/mach.py)
    raytree                                             one pixel's WHITTED ray tree (engine/inspect_raytree.py)
    accel_structures                                    brute force / grid / octree / BVH: rays/s against triangles
    hemicube_buffer                                     one patch's hemicube item buffer (engine/figures/hemicube.py)
    radiosity_convergence                               Jacobi / Gauss–Seidel / progressive
    path_error                                          PATH error against samples

``--quick`` uses small sizes (what tests/test_figures.py runs).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time


def _raytree(fig, quick):
    from .scenes import whitted_scene
    from ..inspect_raytree import RayTreeInspector
    from ..render import RenderSettings
    w, h = (32, 24) if quick else (64, 48)
    sc = whitted_scene(w, h)
    tree = RayTreeInspector(sc, RenderSettings(mode="WHITTED", samples=1, max_depth=6,
                                               options={"fresnel": True})).trace(int(w * 0.625), int(h * 0.58))
    ax = fig.add_subplot()
    colours = {"camera": "k", "reflection": "tab:blue", "refraction": "tab:green", "shadow": "tab:orange"}
    kids = {}
    for n in tree.nodes:
        kids.setdefault(n.parent, []).append(n.id)
    pos, nxt = {}, [0]

    def place(i, level):                                  # leaves left to right, parents centred
        ch = kids.get(i, [])
        if not ch:
            pos[i] = (nxt[0], -level)
            nxt[0] += 1
        else:
            for c in ch:
                place(c, level + 1)
            pos[i] = (sum(pos[c][0] for c in ch) / len(ch), -level)
    place(0, 0)
    for n in tree.nodes:
        x, y = pos[n.id]
        if n.parent >= 0:
            px, py = pos[n.parent]
            ax.plot([px, x], [py, y], color=colours.get(n.kind, "0.5"), lw=1)
        lab = n.kind if n.kind != "shadow" else f"shadow→{n.light}"
        sub = (n.hit["object"] if n.hit else "") + (f"\n{n.cut}" if n.cut else "")
        ax.annotate(f"{lab}\nw={max(n.weight):.3g} c={sum(n.contribution) / 3:.3g}\n{sub}", (x, y), fontsize=6,
                    ha="center", va="center", bbox=dict(fc="w", ec=colours.get(n.kind, "0.5"), lw=0.8))
    ax.set_axis_off()
    ax.margins(0.15)
    ax.set_title(f"Ray tree of pixel {tree.pixel} (WHITTED, Fresnel glass): Σ contributions = "
                 f"{sum(tree.radiance) / 3:.4g}", fontsize=9)
    return tree.as_dict()


def figure_table(quick):
    from . import accel, colour, convergence, hemicube, local, mach
    return {
        "rgb_cube": (lambda f: colour.fig_rgb_cube(f, 12 if quick else 24), (5, 5)),
        "hsv_hexcone": (lambda f: colour.fig_hsv_hexcone(f, 128 if quick else 400), (5, 5)),
        "cmy": (colour.fig_cmy, (5, 5)),
        "xy_diagram": (colour.fig_xy, (6, 6)),
        "bit_depth": (colour.fig_8bit, (7, 4)),
        "phong_ks_n": (lambda f: local.fig_ks_n(f, 32 if quick else 96), (7, 7)),
        "lobes": (local.fig_lobes, (9, 4)),
        "bsdf_polar": (local.fig_bsdf_polar, (6, 4)),
        "mach_bands": (lambda f: mach.fig_mach(f, width=256 if quick else 512), (9, 6)),
        "raytree": (lambda f: _raytree(f, quick), (12, 6)),
        "accel_structures": (lambda f: accel.fig_accel(f, **(dict(sizes=accel.QUICK_SIZES, rays=20_000, brute_work=2e7)
                                                              if quick else {})), (11, 4.5)),
        "hemicube_buffer": (lambda f: hemicube.fig_hemicube(f, 0.34 if quick else 0.25, 32 if quick else 64), (6, 6)),
        "radiosity_convergence": (lambda f: convergence.fig_radiosity(f, 0.34 if quick else 0.2), (7, 4.5)),
        "path_error": (lambda f: convergence.fig_path(f, **(dict(width=16, height=12, spp=(1, 2, 4, 8), ref_spp=64)
                                                            if quick else {})), (6, 4.5)),
    }


def make_figures(out, quick=False, only=None):
    """Write the figures (all, or the names in ``only``) to ``out``; returns the index."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    table = figure_table(quick)
    names = list(table) if not only else list(only)
    bad = [n for n in names if n not in table]
    if bad:
        raise ValueError(f"figures: unknown figure {bad[0]!r}; expected one of {', '.join(table)}")
    os.makedirs(out, exist_ok=True)
    index = {"quick": quick, "figures": {}}
    ipath = os.path.join(out, "index.json")
    if only and os.path.exists(ipath):            # a partial run keeps the other figures' entries
        with open(ipath) as fh:
            old = json.load(fh)
        if old.get("quick") == quick:
            index["figures"].update(old.get("figures", {}))
    for name in names:
        draw, size = table[name]
        t0 = time.perf_counter()
        fig = plt.figure(figsize=size, dpi=100)
        data = draw(fig)
        fig.savefig(os.path.join(out, f"{name}.png"), bbox_inches="tight")
        plt.close(fig)
        with open(os.path.join(out, f"{name}.json"), "w") as fh:
            json.dump(data, fh, indent=1)
        index["figures"][name] = {"png": f"{name}.png", "json": f"{name}.json",
                                  "seconds": round(time.perf_counter() - t0, 3)}
    with open(ipath, "w") as fh:
        json.dump(index, fh, indent=1)
    return index


def main(argv=None):
    ap = argparse.ArgumentParser(prog="illum figures", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="docs/figures", help="output folder (default docs/figures)")
    ap.add_argument("--quick", action="store_true", help="small sizes (seconds, for tests)")
    ap.add_argument("--only", help="comma-separated figure names")
    a = ap.parse_args(argv)
    only = [s for s in a.only.split(",") if s] if a.only else None
    try:
        idx = make_figures(a.out, a.quick, only)
    except ValueError as exc:
        print(f"illum figures: error: {exc}", file=sys.stderr)
        return 2
    for name, d in idx["figures"].items():
        if only and name not in only:
            continue
        print(f"{os.path.join(a.out, d['png'])}  ({d['seconds']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
