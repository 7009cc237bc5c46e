"""Local-model figures: the classic Phong figure (ka, kd constant; ks and n
increasing) rendered by LOCAL, Phong vs Blinn-Phong lobes at two incident
angles with the exponent correspondence n_Blinn ≈ 4 n_Phong, and polar plots
of the BSDFs' in-plane lobes.
"""
import math

import numpy as np

from ..demo import uv_sphere
from ..materials.models import BLINN_PHONG, PHONG, classic_factors
from ..scene import CAMERA_ORTHO, Camera, Lights, Materials, Scene

LUMA = np.array([0.2126, 0.7152, 0.0722])
KS = (0.1, 0.3, 0.6)
NS = (5.0, 20.0, 100.0)


def ksn_scene(px=48, ks=KS, ns=NS, scale_ks=1.0, segments=48):
    """len(ks) × len(ns) spheres (rows ks, columns n) seen orthographically, lit by
    one sun from the upper left front (every sphere sees the same L and V, so the
    cells differ only by ks and n); ka = 0.1, kd = 0.5 on every sphere."""
    R, C = len(ks), len(ns)
    verts, tris, normals, mat = [], [], [], []
    off = 0
    for i in range(R):
        for j in range(C):
            v, t, vn = uv_sphere([2.2 * j, 0.0, -2.2 * i], 1.0, segments, segments // 2)
            verts.append(v); tris.append(t + off); normals.append(vn[t])
            mat.append(np.full(len(t), i * C + j, np.int32))
            off += len(v)
    kss = [(k * scale_ks,) * 3 for k in ks for _n in ns]
    mats = Materials.make(kd=[(0.5, 0.5, 0.5)] * (R * C), ka=[(0.1, 0.1, 0.1)] * (R * C), ks=kss,
                          n=[n for _k in ks for n in ns])
    cm = np.eye(4)
    cm[:3, :3] = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float).T
    cm[:3, 3] = (2.2 * (C - 1) / 2, -6.0, -2.2 * (R - 1) / 2)
    cam = Camera(width=px * C, height=px * R, kind=CAMERA_ORTHO, matrix=cm, ortho_scale=2.2 * C,
                 clip_start=0.1, clip_end=100.0)
    sun = np.eye(4)
    d = np.array([-0.45, -0.75, 0.5])                # towards the light: upper left front
    d /= np.linalg.norm(d)
    x = np.cross([0, 0, 1.0], d)
    x /= np.linalg.norm(x)
    sun[:3, 0], sun[:3, 1], sun[:3, 2] = x, np.cross(d, x), d
    lights = Lights.make(["SUN"], power=[3.0], matrix=[sun], angle=[0.0])
    return Scene(vertices=np.concatenate(verts).astype(np.float32), triangles=np.concatenate(tris),
                 normals=np.concatenate(normals).astype(np.float32), smooth=np.ones(sum(len(t) for t in tris), bool),
                 material=np.concatenate(mat), materials=mats, lights=lights, camera=cam,
                 world=np.ones(3, np.float32), name="phong_ks_n")


def fig_ks_n(fig, px=48):
    """The grid, and per sphere the specular image's peak and highlight area (pixels
    above half the peak): ks scales the peak, n shrinks the spot."""
    from ..color import srgb_encode
    from ..render import RenderSettings, render
    st = RenderSettings(mode="LOCAL", samples=1, shading="PHONG", model="PHONG", filter="GAUSSIAN",
                        filter_width=0.01)
    full = render(ksn_scene(px), st).image[..., :3].astype(np.float64)
    diffuse = render(ksn_scene(px, scale_ks=0.0), st).image[..., :3].astype(np.float64)
    spec = (full - diffuse) @ LUMA
    ax = fig.add_subplot()
    ax.imshow(srgb_encode(np.clip(full / max(np.percentile(full, 99.5), 1e-6), 0, 1)))
    ax.set_xticks([px * (j + 0.5) for j in range(len(NS))], [f"n = {n:g}" for n in NS])
    ax.set_yticks([px * (i + 0.5) for i in range(len(KS))], [f"ks = {k:g}" for k in KS])
    ax.set_title("Phong (1975): ka = 0.1, kd = 0.5 fixed; ks and n increasing (LOCAL render)")
    peak, area = [], []
    for i in range(len(KS)):
        prow, arow = [], []
        for j in range(len(NS)):
            cell = spec[i * px:(i + 1) * px, j * px:(j + 1) * px]
            m = float(cell.max())
            prow.append(m)
            arow.append(int((cell > 0.5 * m).sum()) if m > 0 else 0)
        peak.append(prow); area.append(arow)
    return {"ks": list(KS), "n": list(NS), "specular_peak": peak, "highlight_pixels": area}


def lobe(model, n, theta_i_deg, theta_v_deg):
    """In-plane specular factor (R·V)^n (PHONG) or (N·H)^n (BLINN_PHONG) of the
    engine's classic_factors, N = +z, the light at θi on the −x side, the view at
    θv (positive towards +x, the mirror side)."""
    ti = math.radians(theta_i_deg)
    lx, lz = -math.sin(ti), math.cos(ti)
    out = []
    for tv in np.radians(np.asarray(theta_v_deg, float)):
        out.append(classic_factors(model, float(n), lx, 0.0, lz, 0.0, 0.0, 1.0, math.sin(tv), 0.0, math.cos(tv))[1])
    return np.array(out)


def half_width(theta, f):
    """Full width (degrees) of the lobe above half its maximum (linear interpolation)."""
    m = f.max()
    above = np.flatnonzero(f >= 0.5 * m)
    lo, hi = above[0], above[-1]
    def cross(a, b):
        return theta[a] + (0.5 * m - f[a]) * (theta[b] - theta[a]) / (f[b] - f[a]) if f[b] != f[a] else theta[a]
    left = cross(lo - 1, lo) if lo > 0 else theta[0]
    right = cross(hi, hi + 1) if hi + 1 < len(theta) else theta[-1]
    return float(right - left)


def lobe_across(model, n, theta_i_deg, phi_deg):
    """The specular factor for views V = cos φ R + sin φ ŷ: leaving the plane of
    incidence sideways from the mirror direction R."""
    ti = math.radians(theta_i_deg)
    lx, lz = -math.sin(ti), math.cos(ti)
    rx, rz = math.sin(ti), math.cos(ti)
    out = []
    for p in np.radians(np.asarray(phi_deg, float)):
        vx, vy, vz = math.cos(p) * rx, math.sin(p), math.cos(p) * rz
        out.append(classic_factors(model, float(n), lx, 0.0, lz, 0.0, 0.0, 1.0, vx, vy, vz)[1])
    return np.array(out)


def lobe_widths(n_phong=20.0, angles=(0.0, 30.0, 60.0), ratio=4.0):
    """Half-maximum widths (degrees) of the two lobes in the plane of incidence
    and across it, and the in-plane peak direction.  Phong's lobe is one cone
    about R: the same widths for every θi.  Blinn's (N·H)^(4n) matches it at
    normal incidence, and towards grazing light it stays as wide in the plane
    but narrows across it (an elongated highlight)."""
    th = np.linspace(-89.9, 89.9, 3599)
    out = {"n_phong": n_phong, "n_blinn": ratio * n_phong, "angles": list(angles), "phong": [], "blinn": []}
    for a in angles:
        for key, model, n in (("phong", PHONG, n_phong), ("blinn", BLINN_PHONG, ratio * n_phong)):
            f = lobe(model, n, a, th)
            g = lobe_across(model, n, a, th)
            out[key].append({"theta_i": a, "width": half_width(th, f), "width_across": half_width(th, g),
                             "peak": float(th[np.argmax(f)])})
    return out


def fig_lobes(fig, n_phong=20.0):
    """Polar plots of the in-plane lobes for θi = 30° and 60°: Phong (R·V)^n keeps
    one cone about R whatever L (clipped by the horizon at grazing light), Blinn's
    (N·H)^{4n} has the same width at normal incidence and stretches towards grazing."""
    th = np.linspace(-89.9, 89.9, 1799)
    for k, a in enumerate((30.0, 60.0)):
        ax = fig.add_subplot(1, 2, k + 1, projection="polar")
        ax.set_theta_zero_location("N"); ax.set_theta_direction(-1)
        ax.set_thetamin(-90); ax.set_thetamax(90)
        ax.plot(np.radians(th), lobe(PHONG, n_phong, a, th), label=f"Phong n = {n_phong:g}")
        ax.plot(np.radians(th), lobe(BLINN_PHONG, 4 * n_phong, a, th), "--", label=f"Blinn n = {4 * n_phong:g}")
        ax.plot([np.radians(-a)] * 2, [0, 1], "k:", lw=0.8)
        ax.set_title(f"θi = {a:g}° (light on the left)", fontsize=9)
        if k == 0:
            ax.legend(fontsize=7, loc="lower left")
    return lobe_widths(n_phong)


def bsdf_polar(theta_o_deg=45.0):
    """In-plane f(wo, wi)·cosθi for every BSDF of the Monte Carlo modes at one view."""
    from ..bsdf import bsdf_eval, pack_materials
    th = np.linspace(-89.5, 89.5, 359)
    to = math.radians(theta_o_deg)
    wo = (-math.sin(to), 0.0, math.cos(to))
    cases = {
        "Lambert": (dict(base_color=[(0.8,) * 3], specular=[0.0]), "PRINCIPLED"),
        "Phong n=20": (dict(kd=[(0.0,) * 3], ks=[(1.0,) * 3], n=[20.0]), "PHONG"),
        "Blinn-Phong n=80": (dict(kd=[(0.0,) * 3], ks=[(1.0,) * 3], n=[80.0]), "BLINN_PHONG"),
        "GGX metal r=0.3": (dict(base_color=[(0.9,) * 3], metallic=[1.0], roughness=[0.3]), "PRINCIPLED"),
        "Principled dielectric r=0.3": (dict(base_color=[(0.8,) * 3], roughness=[0.3]), "PRINCIPLED"),
    }
    out = {}
    for name, (cols, model) in cases.items():
        mt = pack_materials(Materials.make(**cols), model)
        f = []
        for t in np.radians(th):
            wi = (math.sin(t), 0.0, math.cos(t))
            r, g, b, _pdf = bsdf_eval(mt, 0, True, *wo, *wi)
            f.append((r + g + b) / 3.0 * wi[2])
        f = np.array(f)
        out[name] = {"theta_i": th.tolist(), "f_cos": f.tolist(), "peak": float(th[np.argmax(f)])}
    return out


def fig_bsdf_polar(fig, theta_o_deg=45.0):
    data = bsdf_polar(theta_o_deg)
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N"); ax.set_theta_direction(-1)
    ax.set_thetamin(-90); ax.set_thetamax(90)
    for name, d in data.items():
        f = np.array(d["f_cos"])
        ax.plot(np.radians(d["theta_i"]), f / f.max(), label=name)
    ax.set_title(f"BSDF lobes in the plane of incidence, view at {theta_o_deg:g}° (each f·cosθi / its max)",
                 fontsize=9)
    ax.legend(fontsize=6, loc="lower left")
    return {k: {"peak": v["peak"]} for k, v in data.items()} | {"theta_o": theta_o_deg}


def principled_asymmetry(roughness=0.5, multiscatter=0.0, seed=7, n=2000):
    """max and median over random direction pairs (z > 0.02) of
    |f(wo,wi) − f(wi,wo)| / max(f(wo,wi), f(wi,wo)) (mean of RGB) for Blender's default
    Principled dielectric (base 0.8, IOR 1.5, specular 0.5) — not reciprocal, as in Cycles."""
    from ..bsdf import bsdf_eval, pack_materials
    rng = np.random.default_rng(seed)

    def hemi(k):
        d = rng.normal(size=(k, 3))
        d[:, 2] = np.abs(d[:, 2]) + 0.05
        return d / np.linalg.norm(d, axis=1, keepdims=True)
    wo, wi = hemi(n), hemi(n)
    mt = pack_materials(Materials.make(base_color=[(0.8, 0.8, 0.8)], roughness=[roughness],
                                       multiscatter=[multiscatter]), "PRINCIPLED")
    a = np.array([np.mean(bsdf_eval(mt, 0, True, *o, *i)[:3]) for o, i in zip(wo, wi)])
    b = np.array([np.mean(bsdf_eval(mt, 0, True, *i, *o)[:3]) for o, i in zip(wo, wi)])
    rel = np.abs(a - b) / np.maximum(np.maximum(a, b), 1e-12)
    return float(rel.max()), float(np.median(rel))
