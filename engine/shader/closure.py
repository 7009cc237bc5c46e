"""Closures of a node material -> one BSDF row and one classic row.

The evaluator (svm.py) runs a material's closure instructions, each adding its
weighted lobes into an accumulator ``cl`` (CL_SIZE float64).  ``finish``
turns it into a row of the BSDF table (engine/bsdf/layout.py), which PATH
feeds to its BSDFs, and ``classic_row`` derives the Phong 1975 coefficients
that LOCAL / WHITTED / DISTRIBUTED / RADIOSITY use from that row — in the
engine, for node materials and Python-built ones alike.

Closure -> lobes (w = the closure's weight from Mix / Add Shader):

=================  ==================================================================
Principled BSDF    alpha a: transparent += w(1−a), then w ×= a; metal += w m (colour
                   base, Schlick); glass += w (1−m) t (tint base, white reflection);
                   layer += w (1−m)(1−t) (specular of the adjusted η over Lambert base);
                   emission += w · colour · strength; Diffuse Roughness (4.3+): the
                   base's Oren–Nayar as the Diffuse BSDF's.  Coat Weight c > 1e-5:
                   coat += w c (GGX of Coat Roughness², Coat IOR ≥ 1, Coat Tint clamped
                   to [0, 1]; weight-averaged), which scales every lobe of the row but the
                   transparent one per view direction (engine/bsdf/principled.py) and
                   this closure's emission by its factor at normal incidence (the
                   classic modes and radiosity keep that; PATH multiplies by the
                   view-dependent ratio wherever it sees an emitter, as Cycles 5.0.1
                   does: principled.coat_emission_ratio); the coat has its own normal
                   (Coat Normal; unlinked: the shading normal, as Cycles' LINK_NORMAL,
                   so a bumped base under a smooth coat keeps the coat smooth) where it
                   differs from the row's (MT_COATN; PATH; weight-averaged; the classic
                   modes use the row's normal).  Sheen Weight s > 1e-5:
                   sheen += w s · Sheen Tint (microfiber, Sheen Roughness) on top of the
                   coat: the coat and the lobes below it (metal, glass, layer) are scaled per
                   wo by clamp(1 − L · albedo(μ), 0, 1), L = max(s · tint) (Cycles'
                   closure_layering_weight; several Principled sheens and Glossy / Glass
                   closures mixed with them share one weight-averaged L; emission is not
                   dimmed by it).  Subsurface approximated as diffuse (its BSSRDF as the
                   Lambert base).  Specular Tint t (Cycles 4.x/5.x): the layer's
                   Fresnel is F0·t at normal incidence rising to white at grazing
                   (MT_STINT), the metal's edge tint is the F82 model with min(t, 1)
                   (MT_F82B); on the glass part the reflection's Fresnel is F0·t rising to
                   white and the refraction takes 1 − that (MT_GTINT).
                   Anisotropic a > 0 (with Anisotropic Rotation and Tangent, default the
                   Geometry node's Tangent, as Cycles links it): the metal and layer
                   lobes get α_x = r²/k along the rotated tangent, α_y = r² k,
                   k = sqrt(1 − 0.9 a) (MT_ASPECT, MT_TANG; PATH); the glass and coat
                   lobes stay isotropic (Cycles); the classic modes use α = r²
                   (sqrt(α_x α_y)), their Phong lobes have no axis.
Diffuse BSDF       bare diffuse += w colour; roughness σ > 0: Cycles' Oren–Nayar (Fujii's
                   improved model with the OpenPBR multiple-scattering term; σ
                   weight-averaged over the Diffuse BSDFs of a material)
Glossy BSDF        metal += w with colour as a plain tint (no Fresnel, as Cycles);
(and Anisotropic)  Anisotropy a (|a| > 1e-4, clamped to ±0.99) with Rotation and Tangent:
                   α_x = r²(1 − a), α_y = r²/(1 − a) (a < 0: r²/(1 + a), r²(1 + a))
Glass BSDF         glass += w, reflection and refraction tinted by the colour
Refraction BSDF    as Glass (its reflection is not removed: approximate)
Transparent BSDF   transparent += w colour
Translucent BSDF   translucent += w colour: diffuse transmission, colour / π to the other
                   side (PATH; the classic modes and radiosity, which have no diffuse
                   transmission, take it as diffuse reflection kd)
Sheen BSDF         sheen += w colour, roughness weight-averaged; distribution MICROFIBER:
                   Cycles' LTC sheen, ASHIKHMIN: the velvet (engine/bsdf/sheen.py); one
                   kind per material (the weight majority).  No layering.
Velvet (3.x)       the Ashikhmin sheen, Sigma = roughness
Emission           emission += w colour strength
Holdout            holdout += w: with a transparent film the alpha is cut by w (PATH: × the
                   throughput) where camera rays see it (Cycles); the other modes at the
                   camera ray's first hit (integrators/holdout.py); the holdout part is black
=================  ==================================================================

Exact for any mix of closures of different kinds; closures of the same kind
with different roughness, IOR or specular level share one weight-averaged
value (one GGX lobe per kind), and one shading normal (weight-averaged) serves
all lobes.  The coat is the exception to "exact": it layers over the whole row,
so in Mix(coated Principled, other closure) the other closure is attenuated
too (by 1 − w c A instead of not at all; exact for one coated Principled of
weight 1, energy-conserving always).  Anisotropy is the other: the row's GGX
lobes share one aspect k (the weight-geometric mean over the GGX closures, the
isotropic ones counting k = 1) and one tangent (the weighted sum of the
anisotropic closures' tangents).
"""
import math

import numba as nb

from ..bsdf import layout as L
from ..bsdf.principled import coat_albedo
from ..bsdf.sheen import sheen_classic_albedo
from .._jit import INLINE

CL_WL, CL_LBASE, CL_WM, CL_MCOL, CL_WG, CL_TCOL, CL_GRCOL, CL_DIFF, CL_TRANSP, CL_EMIT = \
    0, 1, 4, 5, 8, 9, 12, 15, 18, 21
CL_RW, CL_R, CL_IW, CL_IOR, CL_SPEC, CL_MS, CL_NW, CL_N, CL_MFRES, CL_HOLD = \
    24, 25, 26, 27, 28, 29, 30, 31, 34, 35
CL_TRANSL = 36
# bare diffuse closure weight; Oren–Nayar roughness of every diffuse lobe, weighted, and its weight
CL_DW, CL_DR, CL_DRW = 39, 40, 41
# sheen: Σ weight (for the roughness / kind averages), Σ weight × colour, Σ weight × roughness
CL_SHW, CL_SHCOL, CL_SHR = 42, 43, 46
# Principled Coat: summed coat weight w·c, and its weighted roughness, IOR and tint (3)
CL_COW, CL_COR, CL_COIOR, CL_COTINT = 47, 48, 49, 50
# Σ weight × kind (1 Ashikhmin); Principled sheen layering: Σ w · max(Sheen Weight × Tint)
CL_SHK, CL_SHL = 53, 54
# Principled Specular Tint: Σ w_layer · (tint − 1) (3); the metal's F82-tint term: Σ w_metal · b (3)
CL_STINT, CL_F82B = 55, 58
# anisotropy: Σ w · ln k of the anisotropic closures (k the aspect, α_x = α / k) and Σ w · tangent (3)
CL_ALOG, CL_TANG = 61, 62
# Principled Specular Tint of the glass part: Σ w_glass · (tint − 1) (3)
CL_GTINT = 65
# Principled Coat: Σ w·c · linked Coat Normal (3) and Σ w·c of the unlinked ones (the shading
# normal at the hit: svm.eval_closure adds it, so a constant row never stores a stand-in's normal)
CL_COATN, CL_COATD = 68, 71
CL_SIZE = 72
COAT_CUTOFF = 1e-5             # Cycles' CLOSURE_WEIGHT_CUTOFF: a smaller Coat Weight is no coat

# classic row (the ray-tree and local modes' table): Phong 1975 coefficients
CT_KA, CT_KD, CT_KS, CT_N, CT_MIRROR, CT_TRANS, CT_IOR, CT_EMIT, CT_ROUGH, CT_TROUGH, CT_SIZE = \
    0, 3, 6, 9, 10, 13, 16, 17, 20, 21, 22
# CT_TROUGH: roughness of the transmitted part (0 when it is only Transparent: straight through)
MIRROR_ROUGHNESS = 0.05        # below this roughness a lobe is an ideal mirror / refractor


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def cl_clear(cl):
    for i in range(CL_SIZE):
        cl[i] = 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _add3(cl, at, w, r, g, b):
    cl[at] += w * r
    cl[at + 1] += w * g
    cl[at + 2] += w * b


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _spec_params(cl, w, rough, ior, spec, ms, nx, ny, nz):
    cl[CL_RW] += w
    cl[CL_R] += w * min(max(rough, 0.0), 1.0)
    cl[CL_MS] += w * ms
    if ior > 0.0:
        cl[CL_IW] += w
        cl[CL_IOR] += w * ior
        cl[CL_SPEC] += w * max(spec, 0.0)
    _normal(cl, w, nx, ny, nz)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _normal(cl, w, nx, ny, nz):
    if nx != 0.0 or ny != 0.0 or nz != 0.0:
        cl[CL_NW] += w
        _add3(cl, CL_N, w, nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def cl_principled(cl, w, r, g, b, metallic, rough, ior, alpha, nx, ny, nz, spec, trans, er, eg, eb,
                  estr, ms, drough=0.0, coat=0.0, coat_rough=0.03, coat_ior=1.5, ctr=1.0, ctg=1.0,
                  ctb=1.0, sheen_w=0.0, sheen_rough=0.5, sheen_r=1.0, sheen_g=1.0, sheen_b=1.0,
                  tint_r=1.0, tint_g=1.0, tint_b=1.0, cnx=0.0, cny=0.0, cnz=0.0):
    if w <= 0.0:
        return
    a = min(max(alpha, 0.0), 1.0)
    if a < 1.0:
        _add3(cl, CL_TRANSP, w * (1.0 - a), 1.0, 1.0, 1.0)
    w *= a
    if w <= 0.0:
        return
    m = min(max(metallic, 0.0), 1.0)
    t = min(max(trans, 0.0), 1.0)
    r, g, b = max(r, 0.0), max(g, 0.0), max(b, 0.0)
    wm = w * m
    wg = w * (1.0 - m) * t
    wl = w * (1.0 - m) * (1.0 - t)
    cl[CL_WM] += wm
    _add3(cl, CL_MCOL, wm, r, g, b)
    cl[CL_MFRES] += wm
    cl[CL_WG] += wg
    # Cycles' Principled tints each refraction by sqrt(base) (two refractions: base)
    _add3(cl, CL_TCOL, wg, math.sqrt(min(r, 1.0)), math.sqrt(min(g, 1.0)), math.sqrt(min(b, 1.0)))
    _add3(cl, CL_GRCOL, wg, 1.0, 1.0, 1.0)
    cl[CL_WL] += wl
    _add3(cl, CL_LBASE, wl, r, g, b)
    tint_r, tint_g, tint_b = max(tint_r, 0.0), max(tint_g, 0.0), max(tint_b, 0.0)
    if tint_r != 1.0 or tint_g != 1.0 or tint_b != 1.0:
        # Specular Tint (Cycles 4.x/5.x): the dielectric layer's F0 times the tint (its F90
        # stays white), and the metal's F82 tint min(tint, 1) over the clamped base colour
        _add3(cl, CL_STINT, wl, tint_r - 1.0, tint_g - 1.0, tint_b - 1.0)
        _add3(cl, CL_GTINT, wg, tint_r - 1.0, tint_g - 1.0, tint_b - 1.0)
        if wm > 0.0:
            _add3(cl, CL_F82B, wm, f82_tint_b(min(r, 1.0), min(tint_r, 1.0)),
                  f82_tint_b(min(g, 1.0), min(tint_g, 1.0)), f82_tint_b(min(b, 1.0), min(tint_b, 1.0)))
    cl[CL_DRW] += wl
    cl[CL_DR] += wl * min(max(drough, 0.0), 1.0)
    _spec_params(cl, w, rough, ior, spec, ms, nx, ny, nz)
    ek = ekr = ekg = ekb = 1.0
    c = max(coat, 0.0)
    if c > COAT_CUTOFF:
        cr = min(max(coat_rough, 0.0), 1.0)
        ci = max(coat_ior, 1.0)
        ctr, ctg, ctb = min(max(ctr, 0.0), 1.0), min(max(ctg, 0.0), 1.0), min(max(ctb, 0.0), 1.0)
        wc = w * c
        cl[CL_COW] += wc
        if cnx == 0.0 and cny == 0.0 and cnz == 0.0:
            cl[CL_COATD] += wc
        else:
            _add3(cl, CL_COATN, wc, cnx, cny, cnz)
        cl[CL_COR] += wc * cr
        cl[CL_COIOR] += wc * ci
        _add3(cl, CL_COTINT, wc, ctr, ctg, ctb)
        # Cycles attenuates the Principled's own emission by the coat per view direction:
        # here at normal incidence (cosθo = 1: optical depth 1); PATH applies the angular
        # part (engine/bsdf/principled.py coat_emission_ratio)
        if estr != 0.0:
            cc = min(c, 1.0)
            ek = min(max(1.0 - cc * coat_albedo(cr * cr, ci, 1.0)[0], 0.0), 1.0)
            ekr, ekg, ekb = 1.0 - cc + cc * ctr, 1.0 - cc + cc * ctg, 1.0 - cc + cc * ctb
    if estr != 0.0:
        _add3(cl, CL_EMIT, w * estr * ek, max(er, 0.0) * ekr, max(eg, 0.0) * ekg, max(eb, 0.0) * ekb)
    sw = max(sheen_w, 0.0)
    if sw > 1e-5:                                # Cycles' CLOSURE_WEIGHT_CUTOFF
        sr, sg, sb = max(sheen_r, 0.0) * sw, max(sheen_g, 0.0) * sw, max(sheen_b, 0.0) * sw
        _add3(cl, CL_SHCOL, w, sr, sg, sb)
        cl[CL_SHW] += w * sw
        cl[CL_SHR] += w * sw * min(max(sheen_rough, 0.0), 1.0)
        cl[CL_SHL] += w * max(sr, max(sg, sb))


@nb.njit(cache=True, error_model="numpy")
def cl_aniso(cl, w, k, tx, ty, tz):
    """An anisotropic Principled / Glossy closure of weight w: its aspect k (α_x = α / k along
    the world tangent t, α_y = α k) joins the weight-averaged ln k of the GGX lobes (the
    isotropic ones count with ln 1 = 0, as their roughness joins the averaged roughness) and
    its tangent the weighted tangent sum."""
    if w <= 0.0 or k <= 0.0 or (tx == 0.0 and ty == 0.0 and tz == 0.0):
        return
    cl[CL_ALOG] += w * math.log(k)
    _add3(cl, CL_TANG, w, tx, ty, tz)


@nb.njit(cache=True, error_model="numpy")
def cl_sheen(cl, w, r, g, b, rough, nx, ny, nz, kind):
    """Sheen BSDF (kind 0: microfiber; 1: Ashikhmin velvet): an additive lobe, no layering."""
    if w <= 0.0:
        return
    _add3(cl, CL_SHCOL, w, max(r, 0.0), max(g, 0.0), max(b, 0.0))
    cl[CL_SHW] += w
    cl[CL_SHR] += w * min(max(rough, 0.0), 1.0)
    cl[CL_SHK] += w * kind
    _normal(cl, w, nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def cl_diffuse(cl, w, r, g, b, nx, ny, nz, rough=0.0):
    if w <= 0.0:
        return
    _add3(cl, CL_DIFF, w, max(r, 0.0), max(g, 0.0), max(b, 0.0))
    cl[CL_DW] += w
    cl[CL_DRW] += w
    cl[CL_DR] += w * min(max(rough, 0.0), 1.0)
    _normal(cl, w, nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def cl_translucent(cl, w, r, g, b, nx, ny, nz):
    if w <= 0.0:
        return
    _add3(cl, CL_TRANSL, w, max(r, 0.0), max(g, 0.0), max(b, 0.0))
    _normal(cl, w, nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def cl_glossy(cl, w, r, g, b, rough, nx, ny, nz, ms):
    if w <= 0.0:
        return
    cl[CL_WM] += w
    _add3(cl, CL_MCOL, w, max(r, 0.0), max(g, 0.0), max(b, 0.0))
    _spec_params(cl, w, rough, -1.0, 0.0, ms, nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def cl_glass(cl, w, r, g, b, rough, ior, nx, ny, nz, ms):
    if w <= 0.0:
        return
    r, g, b = max(r, 0.0), max(g, 0.0), max(b, 0.0)
    cl[CL_WG] += w
    _add3(cl, CL_TCOL, w, r, g, b)
    _add3(cl, CL_GRCOL, w, r, g, b)
    _spec_params(cl, w, rough, max(ior, 1e-3), 0.5, ms, nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def cl_transparent(cl, w, r, g, b):
    if w > 0.0:
        _add3(cl, CL_TRANSP, w, max(r, 0.0), max(g, 0.0), max(b, 0.0))


@nb.njit(cache=True, error_model="numpy")
def cl_emission(cl, w, r, g, b, strength):
    """Emission += w · colour · strength, negative values kept (as Cycles: a
    negative emitter darkens what it is added to; the light sampler never picks
    it, BSDF rays still find it)."""
    if w > 0.0 and strength != 0.0:
        _add3(cl, CL_EMIT, w * strength, r, g, b)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def f82_tint_b(f0, tint):
    """The b of the F82-tint metal model, F(μ) = Schlick(F0, μ) − b μ (1 − μ)^6, chosen so
    that F at cosθ = 1/7 (about 82°) is Schlick's value there times ``tint`` (Cycles'
    fresnel_f82tint_B; tint 1: b = 0, plain Schlick)."""
    if tint == 1.0:
        return 0.0
    f = 6.0 / 7.0
    f5 = f ** 5
    return (f0 + (1.0 - f0) * f5) * (7.0 / (f5 * f)) * (1.0 - tint)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def adjusted_f0_eta(ior, spec):
    """(F0, η) of Principled v2's specular level (engine.bsdf.adjusted_eta)."""
    f0 = ((ior - 1.0) / (ior + 1.0)) ** 2 * 2.0 * spec
    f0 = min(max(f0, 0.0), 0.9999)
    s = math.sqrt(f0)
    eta = (1.0 + s) / (1.0 - s)
    if ior < 1.0:
        eta = 1.0 / eta
    return f0, eta


@nb.njit(cache=True, error_model="numpy")
def finish(cl, row, m):
    """BSDF row ``row[m]`` (engine/bsdf/layout.py) from the accumulator."""
    for i in range(L.MT_SIZE):
        row[m, i] = 0.0
    wl, wm, wg = cl[CL_WL], cl[CL_WM], cl[CL_WG]
    for k in range(3):
        row[m, L.MT_BASE + k] = cl[CL_LBASE + k] / wl if wl > 0.0 else 0.0
        row[m, L.MT_MCOL + k] = cl[CL_MCOL + k] / wm if wm > 0.0 else 0.0
        row[m, L.MT_TCOL + k] = cl[CL_TCOL + k] / wg if wg > 0.0 else 0.0
        row[m, L.MT_GRCOL + k] = cl[CL_GRCOL + k] / wg if wg > 0.0 else 0.0
        row[m, L.MT_DIFF + k] = cl[CL_DIFF + k]
        row[m, L.MT_TRANSP + k] = cl[CL_TRANSP + k]
        row[m, L.MT_TRANSL + k] = cl[CL_TRANSL + k]
        row[m, L.MT_EMIT + k] = cl[CL_EMIT + k]
        row[m, L.MT_STINT + k] = cl[CL_STINT + k] / wl if wl > 0.0 else 0.0
        row[m, L.MT_F82B + k] = cl[CL_F82B + k] / wm if wm > 0.0 else 0.0
        row[m, L.MT_GTINT + k] = cl[CL_GTINT + k] / wg if wg > 0.0 else 0.0
    row[m, L.MT_DWT] = cl[CL_DW]
    shw = cl[CL_SHW]
    if shw > 0.0:
        for k in range(3):
            row[m, L.MT_SHEEN + k] = cl[CL_SHCOL + k]
        row[m, L.MT_SHEEN_R] = cl[CL_SHR] / shw
        row[m, L.MT_SHEEN_KIND] = 1.0 if cl[CL_SHK] >= 0.5 * shw else 0.0
        under = wl + wm + wg
        row[m, L.MT_SHEEN_L] = cl[CL_SHL] / under if under > 0.0 else 0.0
    row[m, L.MT_HOLD] = min(max(cl[CL_HOLD], 0.0), 1.0)
    row[m, L.MT_ONR] = cl[CL_DR] / cl[CL_DRW] if cl[CL_DRW] > 0.0 else 0.0
    if row[m, L.MT_ONR] < 1e-5:          # Cycles' diffuse_roughness_is_almost_zero
        row[m, L.MT_ONR] = 0.0
    rough = cl[CL_R] / cl[CL_RW] if cl[CL_RW] > 0.0 else 0.5
    ior = cl[CL_IOR] / cl[CL_IW] if cl[CL_IW] > 0.0 else 1.5
    spec = cl[CL_SPEC] / cl[CL_IW] if cl[CL_IW] > 0.0 else 0.5
    f0, eta = adjusted_f0_eta(ior, spec)
    alpha = rough * rough
    row[m, L.MT_ALPHA] = alpha
    row[m, L.MT_DELTA] = 1.0 if alpha * alpha <= L.DELTA_ALPHA2 else 0.0
    if cl[CL_ALOG] != 0.0 and cl[CL_RW] > 0.0:
        tx, ty, tz = cl[CL_TANG], cl[CL_TANG + 1], cl[CL_TANG + 2]
        ln = math.sqrt(tx * tx + ty * ty + tz * tz)
        if ln > 1e-12:
            row[m, L.MT_ASPECT] = math.exp(cl[CL_ALOG] / cl[CL_RW]) - 1.0
            row[m, L.MT_TANG] = tx / ln
            row[m, L.MT_TANG + 1] = ty / ln
            row[m, L.MT_TANG + 2] = tz / ln
    row[m, L.MT_METAL] = wm
    row[m, L.MT_WLAYER] = wl
    row[m, L.MT_WGLASS] = wg
    row[m, L.MT_TRANS] = wg / (wg + wl) if wg + wl > 0.0 else 0.0
    row[m, L.MT_ETA] = eta
    row[m, L.MT_F0] = f0 if wl + wg > 0.0 else 0.0
    row[m, L.MT_MS] = 1.0 if cl[CL_RW] > 0.0 and cl[CL_MS] >= 0.5 * cl[CL_RW] else 0.0
    row[m, L.MT_MFRES] = cl[CL_MFRES] / wm if wm > 0.0 else 0.0
    cow = cl[CL_COW]
    if cow > 0.0:
        cr = cl[CL_COR] / cow
        row[m, L.MT_COAT] = min(cow, 1.0)
        row[m, L.MT_COAT_ALPHA] = cr * cr
        row[m, L.MT_COAT_ETA] = max(cl[CL_COIOR] / cow, 1.0)
        for k in range(3):
            row[m, L.MT_COAT_TINT + k] = min(max(cl[CL_COTINT + k] / cow, 0.0), 1.0)
        x, y, z = cl[CL_COATN], cl[CL_COATN + 1], cl[CL_COATN + 2]
        ln = math.sqrt(x * x + y * y + z * z)
        if ln > 1e-12:                 # the linked ones; svm.eval_closure completes it at a hit
            row[m, L.MT_COATN] = x / ln
            row[m, L.MT_COATN + 1] = y / ln
            row[m, L.MT_COATN + 2] = z / ln
    a = max(alpha, 1e-4)
    n = 2.0 / (a * a) - 2.0
    row[m, L.MT_N] = max(n, 1.0)
    for k in range(3):
        row[m, L.MT_KD + k] = wl * row[m, L.MT_BASE + k] + row[m, L.MT_DIFF + k] + row[m, L.MT_TRANSL + k]
        row[m, L.MT_KS + k] = wl * min(row[m, L.MT_F0] * (1.0 + row[m, L.MT_STINT + k]), 1.0) + \
            wm * row[m, L.MT_MCOL + k]
    lambert = wm == 0.0 and wg == 0.0 and cow <= 0.0 and (wl == 0.0 or row[m, L.MT_F0] == 0.0) and \
        cl[CL_TRANSP] + cl[CL_TRANSP + 1] + cl[CL_TRANSP + 2] == 0.0 and \
        cl[CL_TRANSL] + cl[CL_TRANSL + 1] + cl[CL_TRANSL + 2] == 0.0 and row[m, L.MT_ONR] == 0.0 and \
        shw == 0.0
    if lambert:
        for k in range(3):
            row[m, L.MT_BASE + k] = row[m, L.MT_KD + k]
            row[m, L.MT_DIFF + k] = 0.0
        row[m, L.MT_WLAYER] = 1.0
        row[m, L.MT_TYPE] = L.BSDF_LAMBERT
    else:
        row[m, L.MT_TYPE] = L.BSDF_PRINCIPLED


@nb.njit(cache=True, error_model="numpy")
def closure_normal(cl, sd_n):
    """Weight-averaged closure normal, or the shading normal ``sd_n`` (3,)."""
    if cl[CL_NW] <= 0.0:
        return sd_n[0], sd_n[1], sd_n[2]
    x, y, z = cl[CL_N], cl[CL_N + 1], cl[CL_N + 2]
    ln = math.sqrt(x * x + y * y + z * z)
    if ln < 1e-12:
        return sd_n[0], sd_n[1], sd_n[2]
    return x / ln, y / ln, z / ln


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def coat_under(bsdf, m, k):
    """The classic modes' factor of a Principled Coat on what lies under it, channel k:
    (1 − c F0(η_c)) · (1 − c + c t_k) (Cycles' layering and tint at normal incidence);
    exactly 1 without a coat."""
    c = min(max(bsdf[m, L.MT_COAT], 0.0), 1.0)
    if c <= 0.0:
        return 1.0
    ceta = max(bsdf[m, L.MT_COAT_ETA], 1.0)
    cf0 = ((ceta - 1.0) / (ceta + 1.0)) ** 2
    return (1.0 - c * cf0) * (1.0 - c + c * bsdf[m, L.MT_COAT_TINT + k])


@nb.njit(cache=True, error_model="numpy")
def classic_row(bsdf, m, out, o):
    """Phong 1975 coefficients ``out[o]`` (CT_* layout) of BSDF row ``bsdf[m]``:

    kd = W_layer · base + diff + translucent (ka = kd: the world as ambient Ia reproduces an
    unoccluded world), ks = W_layer · F0 + W_metal · metal colour, n = 2/α² − 2;
    a sheen adds its colour × its hemispherical mean albedo Ā (engine.bsdf.sheen) to kd, and a
    Principled sheen scales the layer and metal parts of kd and ks by 1 − MT_SHEEN_L · Ā;
    (the Phong exponent whose lobe width matches GGX α; α = max(r², 0.01)),
    roughness < 0.05: the specular part is ideal, mirror = ks and ks = 0;
    transmittance = W_glass · tint + transparent, mirror += W_glass · min(F0 · Specular Tint, 1).

    A Principled Coat (weight c, IOR η_c, roughness r_c, tint t) adds c · F0(η_c) to
    mirror (r_c < 0.05) or to ks, and scales every other term but the transparent one
    by (1 − c F0(η_c)) · (1 − c + c t) (``coat_under``: Cycles' layering and tint at normal
    incidence; radiosity's diffuse albedo gets the same factor); when both the coat and the
    base put a glossy ks, n is their ks-weighted mean."""
    wl = bsdf[m, L.MT_WLAYER]
    wm = bsdf[m, L.MT_METAL]
    wg = bsdf[m, L.MT_WGLASS]
    f0 = bsdf[m, L.MT_F0]
    rough = math.sqrt(bsdf[m, L.MT_ALPHA])
    a = max(rough * rough, 0.01)
    ideal = rough < MIRROR_ROUGHNESS
    lam = bsdf[m, L.MT_TYPE] == L.BSDF_LAMBERT
    # sheen: its hemispherical mean albedo Ā joins kd; a Principled sheen scales the lobes below
    # (the coat included) by 1 − L Ā (the mean of Cycles' per-wo layering factor, to first order)
    sh_a = sheen_classic_albedo(bsdf[m, L.MT_SHEEN_R], bsdf[m, L.MT_SHEEN_KIND])
    below = min(max(1.0 - bsdf[m, L.MT_SHEEN_L] * sh_a, 0.0), 1.0)
    c = min(max(bsdf[m, L.MT_COAT], 0.0), 1.0)
    ceta = max(bsdf[m, L.MT_COAT_ETA], 1.0)
    cf0 = ((ceta - 1.0) / (ceta + 1.0)) ** 2
    c_ideal = math.sqrt(max(bsdf[m, L.MT_COAT_ALPHA], 0.0)) < MIRROR_ROUGHNESS
    ks_base = 0.0
    for k in range(3):
        base = bsdf[m, L.MT_BASE + k]
        if lam:
            kd = base
            ks = 0.0
        else:
            kd = below * wl * base + bsdf[m, L.MT_DIFF + k] + bsdf[m, L.MT_TRANSL + k]
            ks = below * (wl * min(f0 * (1.0 + bsdf[m, L.MT_STINT + k]), 1.0) + wm * bsdf[m, L.MT_MCOL + k])
        mirror = 0.0
        if ideal:
            mirror, ks = ks, 0.0
        mirror += min(f0 * (1.0 + bsdf[m, L.MT_GTINT + k]), 1.0) * wg
        trans = wg * bsdf[m, L.MT_TCOL + k]
        if c > 0.0:                    # under the coat
            g = coat_under(bsdf, m, k)
            kd *= g
            ks *= g
            mirror *= g
            trans *= g
            ks_base += ks
            if c_ideal:
                mirror += below * c * cf0
            else:
                ks += below * c * cf0
        if not lam:                    # the sheen, on top of the coat
            kd += sh_a * bsdf[m, L.MT_SHEEN + k]
        out[o, CT_KA + k] = kd
        out[o, CT_KD + k] = kd
        out[o, CT_KS + k] = ks
        out[o, CT_MIRROR + k] = mirror
        out[o, CT_TRANS + k] = trans + bsdf[m, L.MT_TRANSP + k]
        out[o, CT_EMIT + k] = bsdf[m, L.MT_EMIT + k]
    n = max(2.0 / (a * a) - 2.0, 1.0)
    if c * cf0 > 0.0 and not c_ideal:
        ac = max(bsdf[m, L.MT_COAT_ALPHA], 0.01)
        nc = max(2.0 / (ac * ac) - 2.0, 1.0)
        ks_coat = 3.0 * below * c * cf0
        n = (ks_base * n + ks_coat * nc) / (ks_base + ks_coat)
    out[o, CT_N] = n
    ior = bsdf[m, L.MT_ETA]
    if wg == 0.0 and (bsdf[m, L.MT_TRANSP] + bsdf[m, L.MT_TRANSP + 1] + bsdf[m, L.MT_TRANSP + 2]) > 0.0:
        ior = 1.0                                   # transparent only: straight through
    out[o, CT_IOR] = ior
    out[o, CT_ROUGH] = rough
    out[o, CT_TROUGH] = rough if wg > 0.0 else 0.0
