"""Principled BSDF (Cycles 4.x/5.0 "v2") as far as single scattering allows.

Lobes and weights (m = metallic, t = transmission, base = base colour):

* metal,        weight m:             GGX reflection, F = Schlick(base, wo·h)
  (v2's F82-tint model with the default white tint is plain Schlick);
* glass,        weight (1−m) t:       GGX rough dielectric, exact Fresnel with
  the adjusted η, reflection white, refraction tinted by base;
* specular,     weight (1−m)(1−t):    GGX reflection, exact Fresnel with the
  adjusted η (v2's generalised Schlick with a negative exponent and a white
  tint is exactly the dielectric Fresnel of that η);
* diffuse,      weight (1−m)(1−t)(1 − Fs(cosθo)) · base / π: Lambert under the
  specular layer, "albedo scaling" as Cycles does, with the smooth-surface
  Fresnel Fs(cosθo) standing in for Cycles' tabulated rough albedo.

Adjusted η: F0 = ((ior − 1)/(ior + 1))² · 2 · specular_level, η = (1 + √F0)/(1 − √F0)
(specular 0.5 → η = ior; specular 0 → η = 1: no specular at all → exact Lambert).
α = roughness²; α² ≤ 1e-7 (Cycles' threshold) makes every specular lobe a
delta (mirror / smooth dielectric).

Sampling picks one lobe with probabilities ∝ (m, (1−m) t, (1−m)(1−t) Fs,
(1−m)(1−t)(1−Fs) lum(base)); the pdf of a direction is the mixture of the
non-delta lobes, so eval / pdf / sample agree (one-sample MIS over lobes).
"""
import math

import numba as nb

from . import layout as L
from .frame import INV_PI, fresnel_dielectric, luminance, schlick_weight
from .ggx import (ggx_glass_eval, ggx_glass_sample, ggx_reflect_eval, ggx_reflect_sample)
from .lambert import cosine_hemisphere
from .dielectric import dielectric_sample

LOBE_DIFFUSE = 1
LOBE_GLOSSY = 2
LOBE_TRANSMIT = 4
LOBE_DELTA = 8


@nb.njit(cache=True, inline="always")
def _probs(mt, m, woz):
    """(p_metal, p_glass, p_spec, p_diff, Fs) lobe-selection probabilities."""
    metal = mt[m, L.MT_METAL]
    trans = mt[m, L.MT_TRANS]
    layer = (1.0 - metal) * (1.0 - trans)
    Fs = fresnel_dielectric(woz, mt[m, L.MT_ETA]) if mt[m, L.MT_F0] > 0.0 else 0.0
    pm = metal
    pg = (1.0 - metal) * trans
    ps = layer * Fs
    pd = layer * (1.0 - Fs) * luminance(mt[m, L.MT_BASE], mt[m, L.MT_BASE + 1], mt[m, L.MT_BASE + 2])
    tot = pm + pg + ps + pd
    if tot <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, Fs
    return pm / tot, pg / tot, ps / tot, pd / tot, Fs


@nb.njit(cache=True)
def principled_eval(mt, m, front, wox, woy, woz, wix, wiy, wiz):
    """(fr, fg, fb, pdf) of the non-delta lobes; wo above the surface."""
    if woz <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    pm, pg, ps, pd, Fs = _probs(mt, m, woz)
    alpha = mt[m, L.MT_ALPHA]
    delta = mt[m, L.MT_DELTA] > 0.0
    metal = mt[m, L.MT_METAL]
    trans = mt[m, L.MT_TRANS]
    layer = (1.0 - metal) * (1.0 - trans)
    br, bg, bb = mt[m, L.MT_BASE], mt[m, L.MT_BASE + 1], mt[m, L.MT_BASE + 2]
    fr = fg = fb = pdf = 0.0
    if wiz > 0.0:
        if pd > 0.0:
            k = layer * (1.0 - Fs) * INV_PI
            fr += k * br
            fg += k * bg
            fb += k * bb
            pdf += pd * wiz * INV_PI
        if not delta and (pm > 0.0 or ps > 0.0):
            f0, p0, oh = ggx_reflect_eval(wox, woy, woz, wix, wiy, wiz, alpha)
            if f0 > 0.0:
                if pm > 0.0:
                    w = schlick_weight(oh)
                    k = metal * f0
                    fr += k * (br + (1.0 - br) * w)
                    fg += k * (bg + (1.0 - bg) * w)
                    fb += k * (bb + (1.0 - bb) * w)
                    pdf += pm * p0
                if ps > 0.0:
                    k = layer * f0 * fresnel_dielectric(oh, mt[m, L.MT_ETA])
                    fr += k
                    fg += k
                    fb += k
                    pdf += ps * p0
    if not delta and pg > 0.0:
        eta = mt[m, L.MT_ETA] if front else 1.0 / mt[m, L.MT_ETA]
        f_r, f_t, p = ggx_glass_eval(wox, woy, woz, wix, wiy, wiz, alpha, eta)
        wg = (1.0 - metal) * trans
        fr += wg * (f_r + f_t * br)
        fg += wg * (f_r + f_t * bg)
        fb += wg * (f_r + f_t * bb)
        pdf += pg * p
    return fr, fg, fb, pdf


@nb.njit(cache=True)
def principled_sample(mt, m, front, wox, woy, woz, u1, u2, u3):
    """(wix, wiy, wiz, weight_r, weight_g, weight_b, pdf, lobe flags).

    weight = f cosθi / pdf (the throughput factor); pdf = 0 and LOBE_DELTA for
    a delta lobe; flags 0 (and zero weight) when no direction was produced."""
    if woz <= 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
    pm, pg, ps, pd, Fs = _probs(mt, m, woz)
    delta = mt[m, L.MT_DELTA] > 0.0
    alpha = mt[m, L.MT_ALPHA]
    metal = mt[m, L.MT_METAL]
    trans = mt[m, L.MT_TRANS]
    br, bg, bb = mt[m, L.MT_BASE], mt[m, L.MT_BASE + 1], mt[m, L.MT_BASE + 2]
    eta = mt[m, L.MT_ETA] if front else 1.0 / mt[m, L.MT_ETA]
    flags = 0
    if u3 < pd:
        wix, wiy, wiz, _p = cosine_hemisphere(u1, u2)
        flags = LOBE_DIFFUSE
    elif u3 < pd + pm + ps:
        if delta:
            wix, wiy, wiz = -wox, -woy, woz
            if u3 < pd + pm:     # mirror metal: Schlick(base, cosθo)
                w = schlick_weight(woz)
                k = metal / pm
                return (wix, wiy, wiz, k * (br + (1.0 - br) * w), k * (bg + (1.0 - bg) * w),
                        k * (bb + (1.0 - bb) * w), 0.0, LOBE_GLOSSY | LOBE_DELTA)
            k = (1.0 - metal) * (1.0 - trans) * fresnel_dielectric(woz, mt[m, L.MT_ETA]) / ps
            return wix, wiy, wiz, k, k, k, 0.0, LOBE_GLOSSY | LOBE_DELTA
        wix, wiy, wiz, ok = ggx_reflect_sample(wox, woy, woz, alpha, u1, u2)
        if not ok:
            return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
        flags = LOBE_GLOSSY
    elif pg > 0.0:
        u = min((u3 - (pd + pm + ps)) / pg, 0.99999999)
        wg = (1.0 - metal) * trans / pg
        if delta:
            wix, wiy, wiz, w, refr = dielectric_sample(wox, woy, woz, eta, u)
            if refr:
                return wix, wiy, wiz, wg * w * br, wg * w * bg, wg * w * bb, 0.0, LOBE_TRANSMIT | LOBE_DELTA
            return wix, wiy, wiz, wg, wg, wg, 0.0, LOBE_GLOSSY | LOBE_DELTA
        wix, wiy, wiz, ok, refr = ggx_glass_sample(wox, woy, woz, alpha, eta, u1, u2, u)
        if not ok:
            return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
        flags = LOBE_TRANSMIT if refr else LOBE_GLOSSY
    else:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
    fr, fg, fb, pdf = principled_eval(mt, m, front, wox, woy, woz, wix, wiy, wiz)
    if pdf <= 0.0:
        return wix, wiy, wiz, 0.0, 0.0, 0.0, 0.0, 0
    c = abs(wiz) / pdf
    return wix, wiy, wiz, fr * c, fg * c, fb * c, pdf, flags
