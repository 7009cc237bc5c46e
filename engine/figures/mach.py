"""Mach bands measured: luminance and its derivative along one scanline of a
low-poly sphere under flat, Gouraud and Phong shading (LOCAL mode).

The eye exaggerates a change of SLOPE of the intensity into a bright or dark
band (Mach 1865); Gouraud shading is piecewise linear inside each triangle,
so its intensity has a slope discontinuity at the edges the scanline
crosses, while Phong shading (interpolated normals, the model per pixel)
keeps the slope nearly continuous.  Flat shading has steps (value
discontinuities) instead.  This module renders the three on the same mesh
with an orthographic camera (so screen-space and object-space linear
interpolation agree and Gouraud's profile is exactly piecewise linear), one
sample at each pixel centre, finds where the scanline crosses triangle edges
(the BVH's primitive ids at the pixel centres) and measures, at each
crossing between pixels x and x+1, the slope jump

    jump(x) = | (L[x+2] − L[x+1]) − (L[x] − L[x−1]) |

(a 4-pixel stencil that never differences across the edge itself), and the
same stencil three pixels either side, inside the faces, as the local
smooth-curvature reference ref(x) = max(jump(x−3), jump(x+3)).  The edge's
excess kink = jump(x) − ref(x).  A crossing is a slope discontinuity when its
kink exceeds both ref(x) (more than twice the curvature around it) and
``KINK_ABS`` × the luminance range (float32 rounding).  A flat-shading step is
a crossing whose difference L[x+1] − L[x] departs from the mean of its
neighbours' differences by more than ``KINK_ABS`` × range plus half their
difference (what a mere kink between the two pixel centres can leak in).

``measure(width=..., segments=..., rings=...) -> dict`` (JSON-ready):
profiles (luminance, derivative), edge positions, and per technique the
kinks, their count, locations and sum, the steps, and ``interior_max``: the
largest stencil value more than 2 pixels from every crossing (0 to rounding
for Gouraud: linear inside each face).
"""
import math

import numpy as np

from ..demo import uv_sphere
from ..scene import CAMERA_ORTHO, Camera, Lights, Materials, Scene

LUMA = np.array([0.2126, 0.7152, 0.0722])
SHADINGS = ("FLAT", "GOURAUD", "PHONG")
KINK_ABS = 1e-3         # a kink or step smaller than this fraction of the luminance range is rounding


def sphere_scene(width=256, segments=12, rings=8, ks=0.0, n=20.0):
    """A UV sphere (radius 1 at the origin, exact vertex normals) seen by an
    orthographic camera from −Y, lit by a sun from the upper left front.
    Returns (scene, scanline row): the row runs through the middle of the
    ring of faces just above the equator, so it crosses only the ring's
    triangle edges (quad edges and diagonals)."""
    v, t, vn = uv_sphere([0.0, 0.0, 0.0], 1.0, segments, rings)
    height = max(8, width // 2)
    ortho = 2.3                                    # view width in metres (the larger side)
    cam_m = np.eye(4)
    cam_m[:3, :3] = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float).T   # look along +Y, Z up
    cam_m[:3, 3] = (0.0, -5.0, 0.0)
    cam = Camera(width=width, height=height, kind=CAMERA_ORTHO, matrix=cam_m, ortho_scale=ortho,
                 clip_start=0.1, clip_end=100.0)
    sun = np.eye(4)
    d = np.array([-0.6, -0.5, 0.62])              # towards the light
    d /= np.linalg.norm(d)
    z = d
    x = np.cross([0, 0, 1.0], z); x /= np.linalg.norm(x)
    y = np.cross(z, x)
    sun[:3, 0], sun[:3, 1], sun[:3, 2] = x, y, z   # a sun emits along local −Z
    lights = Lights.make(["SUN"], power=[3.0], matrix=[sun], angle=[0.0])
    mats = Materials.make(kd=[(0.8, 0.8, 0.8)], ks=[(ks, ks, ks)], n=[n], ka=[(0.0, 0.0, 0.0)])
    scene = Scene(vertices=v.astype(np.float32), triangles=t, normals=vn[t].astype(np.float32),
                  smooth=np.ones(len(t), bool), material=np.zeros(len(t), np.int32),
                  materials=mats, lights=lights, camera=cam, world=np.zeros(3, np.float32),
                  name="mach_sphere")
    # ring i spans polar angles [i, i+1] π / rings; the one above the equator is i = rings/2 − 1
    theta = (rings // 2 - 0.5) * math.pi / rings
    zc = math.cos(theta)
    row = int(round((0.5 - zc / (ortho * height / width)) * height - 0.5))
    return scene, row


def scanline_prims(scene, row):
    """(W,) int: triangle index seen by each pixel centre of ``row`` (−1: background)."""
    from ..accel import build_bvh
    from ..camera import generate_rays, pack_camera
    W = scene.camera.width
    fx = np.arange(W, dtype=np.float64) + 0.5
    fy = np.full(W, row + 0.5)
    o, d, _t0, _t1 = generate_rays(pack_camera(scene.camera), fx, fy, np.zeros(W), np.zeros(W))
    bvh = build_bvh(scene.vertices, scene.triangles)
    _t, prim, _u, _v = bvh.intersect(o.astype(np.float32), d.astype(np.float32))
    return np.asarray(prim)


def render_shading(scene, shading, model="PHONG"):
    """(H, W, 4) LOCAL render, one sample at each pixel centre (a 0.01 px Gaussian filter)."""
    from ..render import RenderSettings, render
    st = RenderSettings(mode="LOCAL", samples=1, filter="GAUSSIAN", filter_width=0.01,
                        shading=shading, model=model, seed=0)
    return render(scene, st).image


def stencil(lum, x):
    """|(L[x+2] − L[x+1]) − (L[x] − L[x−1])| (x an int array)."""
    return np.abs((lum[x + 2] - lum[x + 1]) - (lum[x] - lum[x - 1]))


def measure(width=256, segments=12, rings=8, ks=0.0, n=20.0, model="PHONG"):
    """The Mach-band measurement (module doc) as a JSON-ready dict."""
    scene, row = sphere_scene(width, segments, rings, ks, n)
    prim = scanline_prims(scene, row)
    inside = np.flatnonzero(prim >= 0)
    lo, hi = int(inside[0]) + 1, int(inside[-1]) - 1      # a pixel margin off the silhouette
    # crossings between x and x+1 with room for the stencils at x − 3 and x + 3
    edges = np.array([x for x in range(lo + 4, hi - 5) if prim[x] != prim[x + 1]], np.int64)
    out = {"width": width, "height": scene.camera.height, "row": row, "segments": segments,
           "rings": rings, "ks": ks, "n": n, "model": model, "span": [lo, hi],
           "edges": edges.tolist(), "kink_abs": KINK_ABS, "shading": {}}
    for sh in SHADINGS:
        img = render_shading(scene, sh, model)
        lum = img[row, :, :3].astype(np.float64) @ LUMA
        rng = float(lum[lo:hi + 1].max() - lum[lo:hi + 1].min())
        jump = stencil(lum, edges)
        ref = np.maximum(stencil(lum, edges - 3), stencil(lum, edges + 3))
        kink = np.maximum(jump - ref, 0.0)
        is_kink = (kink > ref) & (kink > KINK_ABS * rng)
        d = np.diff(lum)
        xs = np.arange(lo + 1, hi - 2)
        away = np.min(np.abs(xs[:, None] - edges[None, :]), axis=1) > 2 if edges.size else np.ones(xs.size, bool)
        interior = stencil(lum, xs[away])
        step = np.abs(d[edges] - 0.5 * (d[edges - 1] + d[edges + 1]))
        # a kink between two pixel centres leaks up to half its size into this stencil
        is_step = step > KINK_ABS * rng + 0.5 * np.abs(d[edges + 1] - d[edges - 1])
        out["shading"][sh] = {
            "luminance": lum.tolist(), "derivative": np.diff(lum).tolist(),
            "luminance_range": rng, "interior_max": float(interior.max(initial=0.0)),
            "edge_jump": jump.tolist(), "edge_reference": ref.tolist(), "edge_kink": kink.tolist(),
            "discontinuities": int(is_kink.sum()), "locations": edges[is_kink].tolist(),
            "kink_sum": float(kink.sum()),
            "steps": int(is_step.sum()), "step_locations": edges[is_step].tolist(),
            "edge_step": step.tolist(),
        }
    return out


def fig_mach(fig, **kw):
    """Luminance and its derivative along the scanline for the three techniques,
    the triangle-edge crossings dotted and Gouraud's slope discontinuities marked."""
    data = measure(**kw)
    lo, hi = data["span"]
    ax1 = fig.add_subplot(2, 1, 1)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax1)
    x = np.arange(data["width"])
    for sh, style in zip(SHADINGS, ("-", "--", ":")):
        d = data["shading"][sh]
        lum = np.array(d["luminance"])
        ax1.plot(x[lo:hi + 1], lum[lo:hi + 1], style, drawstyle="steps-mid" if sh == "FLAT" else "default",
                 label=f"{sh.lower()}: {d['discontinuities']} slope discontinuities, {d['steps']} steps")
        der = np.array(d["derivative"])
        ax2.plot(x[lo:hi] + 0.5, der[lo:hi], style, label=sh.lower())
    for e in data["edges"]:
        for ax in (ax1, ax2):
            ax.axvline(e + 0.5, color="0.8", lw=0.6, zorder=0)
    for e in data["shading"]["GOURAUD"]["locations"]:
        ax2.plot(e + 0.5, 0, "rv", ms=5)
    ax1.set_ylabel("luminance"); ax2.set_ylabel("dL/dx per pixel")
    ax2.set_xlabel(f"x (pixels) along scanline y = {data['row']}; grey: triangle edges, red: Gouraud kinks")
    ax1.set_title(f"Mach bands on a {data['segments']}×{data['rings']} UV sphere (LOCAL, orthographic)")
    ax1.legend(fontsize=7); ax2.legend(fontsize=7)
    return {k: v for k, v in data.items() if k != "shading"} | {
        "shading": {sh: {k: v for k, v in d.items() if k not in ("luminance", "derivative")}
                    for sh, d in data["shading"].items()}}
