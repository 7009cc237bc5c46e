"""Principled BSDF (Cycles 4.x/5.0 "v2"), lobes layered as Cycles layers them.

Lobes and weights (m = metallic, t = transmission, base = base colour,
W = (1−m)(1−t), μ = cosθo of the view direction wo, r = roughness):

* metal,    weight m:        GGX reflection, F = Schlick(base, wo·h)
  (v2's F82-tint model with the default white tint is plain Schlick);
* glass,    weight (1−m) t:  GGX rough dielectric, exact Fresnel with the
  adjusted η, reflection white, refraction tinted by base;
* specular, weight W:        GGX reflection, exact Fresnel with the adjusted η
  (v2's generalised Schlick with a negative exponent and a white tint is
  exactly the dielectric Fresnel of that η);
* diffuse,  weight W · clamp(1 − d · A(μ), 0, 1) · base / π: Lambert under the
  specular layer by "albedo scaling" (Cycles' ``closure_layering_weight``
  with ``bsdf_albedo`` of the specular closure, ``kernel/svm/closure.h``):
  A(μ) = F0 + (1 − F0) s(r, μ, η) is the specular layer's directional albedo
  estimate, s the tabulated Fresnel interpolation factor (``albedo.py``), and
  d the multiple-scattering "darkening" below (1 without it).

Multiple scattering (MT_MS = 1, Cycles' default "Multiscatter GGX"; Cycles'
``microfacet_ggx_preserve_energy`` in ``kernel/closure/bsdf_microfacet.h``,
after Kulla & Conty 2017, "Revisiting Physically Based Shading at
Imageworks", appendix): with E = E(r, μ) the single-scatter albedo of white
GGX, E_avg(r) its cosine-weighted mean and F_ss the lobe's average Fresnel,

    F_ms = F_ss E_avg / (1 − F_ss (1 − E_avg)),
    f    = f_single · (1 + F_ms (1 − E) / E),
    d    = E + F_ms (1 − E)        (the closure weight's factor, which
                                     Cycles' albedo estimate A includes),

per channel, with F_ss = F0 + (1 − F0)/21 for the (Schlick) metal, F_ss =
the colour for a Glossy BSDF's metal lobe (MT_MFRES = 0: no Fresnel, Cycles'
constant Fresnel), and
F_ss = clamp(F_avg(η), F0, 1), the hemispherical average of the dielectric
Fresnel, for the specular.  A white metal (F0 = 1, F_ms = 1) gets f_single/E:
directional albedo 1 up to the tables' interpolation.  The factor depends on
wo only (like Cycles, not reciprocal).  The glass lobe
is compensated as Cycles does from
the white dielectric's own albedo tables (``albedo.glass_E``; F_ss = the
transmission tint, so a white glass gets f_single / E).  Delta
lobes (α² ≤ 1e-7, Cycles' threshold) need no compensation.

Adjusted η: F0 = ((ior − 1)/(ior + 1))² · 2 · specular_level, η = (1 + √F0)/(1 − √F0)
(specular 0.5 → η = ior; specular 0 → η = 1: no specular at all → exact Lambert).
α = roughness².

Anisotropy (MT_ASPECT = k − 1 ≠ 0): the metal and the dielectric layer are GGX
lobes with α_x = α / k along the tangent and α_y = α k (``ggx.ggx_aniso_*``), in
the frame that the integrator builds from the shading normal and MT_TANG
(``frame.tangent_frame``); the energy compensation, the layering albedo and the
sampling probabilities read α = sqrt(α_x α_y), as Cycles' tables read
sqrt(sqrt(α_x α_y)) for the roughness.  The glass lobe and the coat stay
isotropic, as in Cycles' Principled.

Node materials (engine/shader) generalise the weights: W = MT_WLAYER, m =
MT_METAL, (1−m) t = MT_WGLASS, each lobe with its own colour (MT_MCOL metal,
MT_TCOL / MT_GRCOL glass refraction / reflection tint), plus a bare Lambert
term MT_DIFF (Diffuse BSDF, not under the layer; with roughness MT_ONR > 0
Cycles' Oren–Nayar: Fujii's improved model plus OpenPBR's energy-preserving
multiple-scattering term, ``_oren_nayar``) and a transparent
straight-through lobe MT_TRANSP (Transparent BSDF, 1 − alpha) and a
diffuse transmission lobe MT_TRANSL (Translucent BSDF: f = colour / π for wi
on the other side, Cycles' bsdf_translucent; sampled with the diffuse
probability split by luminance, flags DIFFUSE | TRANSMIT, so it counts as a
transmission bounce as in Cycles).  A Principled row has every colour = base
and MT_DIFF = MT_TRANSP = MT_TRANSL = 0: the lobes above.

Coat (MT_COAT = c > 0, Cycles' Principled "second layer", ``svm/closure.h``):
a GGX reflection lobe of its own alpha α_c (MT_COAT_ALPHA; delta when
α_c² ≤ 1e-7) and IOR η_c (MT_COAT_ETA), exact dielectric Fresnel, always
energy-compensated as above with F_ss = clamp(F_avg(η_c), F0_c, 1) (Cycles'
coat setup calls microfacet_ggx_preserve_energy whatever the Principled's
distribution), f = c (1 + F_ms (1 − E)/E) f_single.  Every other lobe but the
transparent one is under it and gets the per-channel factor

    g(μ) = clamp(1 − c A_c(μ), 0, 1) · (1 − c + c t^(1/cosθt)),

A_c = d (F0_c + (1 − F0_c) s(r_c, μ, η_c)) the coat's albedo estimate (Cycles'
closure_layering_weight with bsdf_albedo; ``coat_albedo``), t = MT_COAT_TINT
and θt the view direction refracted into the coat, cosθt = sqrt(1 − (1 − μ²)/η_c²)
(Cycles' coat tint; t = 1 and η_c = 1 give no factor and no coat lobe: the
coat vanishes exactly, bit for bit).  Like the MS factor, g depends on wo only.
The coat uses the row's one shading normal (Cycles: Coat Normal).

Sheen (MT_SHEEN colour, MT_SHEEN_R roughness, MT_SHEEN_KIND; engine/bsdf/sheen.py):
the microfiber lobe f = colour · albedo(μ, r) · D(wi)/cosθi (Cycles' LTC sheen) or the
Ashikhmin velvet f = colour · f_velvet, a reflection counted as a diffuse bounce
(LOBE_DIFFUSE, Cycles' LABEL_DIFFUSE).  A Principled sheen (MT_SHEEN_L = max(Sheen
Weight × Tint) > 0) sits on top: every lobe below it (metal, glass, specular, the
layered diffuse) is scaled by the per-wo factor S(μ) = clamp(1 − MT_SHEEN_L ·
albedo(μ, r), 0, 1) (Cycles' closure_layering_weight with the sheen's bsdf_albedo);
the bare Diffuse / Translucent / Transparent lobes of other closures are not under it.
``_sheen`` gives S.  As in Cycles (svm/closure.h builds the sheen first) the sheen is the
top layer: the coat lobe is scaled by S too, and the lobes under the coat by S · g(μ)
(the bare Diffuse / Translucent closures by g alone); emission is not dimmed by S.

Sampling picks one lobe with probabilities ∝ (S m, S (1−m) t, S W d A(μ),
S W (1 − d A(μ)) lum(base) + lum(diff)) × lum(g(μ)), lum(transparent), the coat S c A_c(μ),
and lum(sheen colour) · albedo(μ, r) (velvet: · 1); the pdf of a direction is the mixture of the
non-delta lobes, so eval / pdf / sample agree (one-sample MIS over lobes).
"""
import math

import numba as nb

from . import layout as L
from .albedo import fresnel_avg, ggx_E, ggx_Eavg, glass_E, spec_s
from .frame import INV_PI, fresnel_dielectric, luminance, make_frame, schlick_weight
from .ggx import (ggx_glass_eval_fresnel, ggx_glass_sample, ggx_reflect_eval, ggx_reflect_eval_aspect,
                  ggx_reflect_sample, ggx_reflect_sample_aspect)
from .lambert import cosine_hemisphere
from .sheen import microfiber_eval, microfiber_sample, sheen_ltc, uniform_hemisphere, velvet_eval
from .dielectric import dielectric_sample
from .._jit import INLINE

LOBE_DIFFUSE = 1
LOBE_GLOSSY = 2
LOBE_TRANSMIT = 4
LOBE_DELTA = 8
LOBE_TRANSPARENT = 16      # straight through (Transparent BSDF / alpha): not a bounce in Cycles


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _fms(fss, eavg):
    """Kulla–Conty multiple-scattering Fresnel (one F_ss cancelled, as Cycles)."""
    return fss * eavg / (1.0 - fss * (1.0 - eavg))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def coat_albedo(alpha, eta, mu):
    """(A, ms) of a coat lobe with GGX alpha, IOR eta >= 1 seen at cosθo = mu:
    A its directional albedo estimate (Cycles' bsdf_albedo of the coat,
    d (F0 + (1 − F0) s(r, μ, η)), d = E + F_ms (1 − E) with F_ss =
    clamp(F_avg(η), F0, 1)), ms = 1 + F_ms (1 − E)/E the factor on its single
    scattering (Cycles' coat is always energy-compensated: its setup calls
    microfacet_ggx_preserve_energy whatever the distribution).  η <= 1: (0, 1)."""
    if eta <= 1.0:
        return 0.0, 1.0
    rough = math.sqrt(max(alpha, 0.0))
    f0 = ((eta - 1.0) / (eta + 1.0)) ** 2
    ms = 1.0
    dark = 1.0
    if alpha * alpha > L.DELTA_ALPHA2:
        E = ggx_E(rough, mu)
        if E > 0.0:
            missing = (1.0 - E) / E
            fss = min(max(fresnel_avg(eta), f0), 1.0)
            ms = 1.0 + _fms(fss, ggx_Eavg(rough)) * missing
            dark = ms * E
    return min(dark * (f0 + (1.0 - f0) * spec_s(rough, mu, eta)), 1.0), ms


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def coat_tint_factor(t, c, eta, mu):
    """Cycles' coat absorption of one channel: mix(1, t^(1/cosθt), c), θt the
    view direction refracted into the coat of IOR η (t = 1: exactly 1)."""
    if t == 1.0:
        return 1.0
    s2 = (1.0 - mu * mu) / (eta * eta)
    ct = math.sqrt(max(1.0 - s2, 0.0))
    p = 0.0
    if ct > 0.0 and t > 0.0:
        p = t ** (1.0 / ct)
    return 1.0 - c + c * p


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _coat_layer(mt, m, woz):
    """(c A_c, g_r, g_g, g_b, ms_c): the coat's selection weight and the
    per-channel factor g = clamp(1 − c A_c(μ), 0, 1) · mix(1, tint^(1/cosθt), c)
    on every lobe below it (all but the transparent one), as Cycles'
    closure_layering_weight and coat tint; c = MT_COAT = 0: (0, 1, 1, 1, 1)."""
    c = mt[m, L.MT_COAT]
    if c <= 0.0:
        return 0.0, 1.0, 1.0, 1.0, 1.0
    eta = mt[m, L.MT_COAT_ETA]
    A, ms = coat_albedo(mt[m, L.MT_COAT_ALPHA], eta, woz)
    k = min(max(1.0 - c * A, 0.0), 1.0)
    cc = min(c, 1.0)
    e = max(eta, 1.0)
    gr = k * coat_tint_factor(mt[m, L.MT_COAT_TINT], cc, e, woz)
    gg = k * coat_tint_factor(mt[m, L.MT_COAT_TINT + 1], cc, e, woz)
    gb = k * coat_tint_factor(mt[m, L.MT_COAT_TINT + 2], cc, e, woz)
    return c * A, gr, gg, gb, ms


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _coat_normal(mt, m, wox, woy, woz):
    """(own, n_x, n_y, n_z, μ_c): whether the coat has its own normal (MT_COATN, in the local
    frame: PATH rewrites it there) and the view cosine the coat's terms read — wo · n_c, or
    cosθo without one."""
    if mt[m, L.MT_COAT] <= 0.0:
        return False, 0.0, 0.0, 1.0, woz
    x, y, z = mt[m, L.MT_COATN], mt[m, L.MT_COATN + 1], mt[m, L.MT_COATN + 2]
    if x == 0.0 and y == 0.0 and z == 0.0:
        return False, 0.0, 0.0, 1.0, woz
    mu = wox * x + woy * y + woz * z
    return True, x, y, z, min(max(mu, 1e-6), 1.0)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def coat_emission_ratio(mt, m, mu, layered):
    """(r, g, b): the coat's factor on emission seen at |cosθ| = mu over its factor
    g(1) at normal incidence, which closure.py already applied to the row's MT_EMIT.
    layered: the factor is g(μ) = clamp(1 − c A_c(μ)) · tint(μ), else tint(μ) alone.
    Cycles 5.0.1 computes the coat's albedo only where it allocates closures: a
    camera ray or a continuing path that hits the emitter sees g(μ); next-event
    estimation and a path that ends at this hit (PATH_RAY_EMISSION / _TERMINATE:
    max_closures 0, so no coat closure and no layering, the tint still applied)
    see tint(μ) only (Cycles bug #158969, fixed after 5.1).  PATH multiplies by
    this ratio where it sees an emitter: exact for the emission of one coated
    Principled, and it scales the rest of the row's emission too.  (1, 1, 1)
    without a coat, and exactly 1 at mu = 1 when layered."""
    c = mt[m, L.MT_COAT]
    if c <= 0.0:
        return 1.0, 1.0, 1.0
    mu = min(max(abs(mu), 1e-9), 1.0)
    eta = mt[m, L.MT_COAT_ETA]
    alpha = mt[m, L.MT_COAT_ALPHA]
    cc = min(c, 1.0)
    e = max(eta, 1.0)
    k1 = min(max(1.0 - c * coat_albedo(alpha, eta, 1.0)[0], 0.0), 1.0)
    km = min(max(1.0 - c * coat_albedo(alpha, eta, mu)[0], 0.0), 1.0) if layered else 1.0
    out0 = out1 = out2 = 0.0
    t1 = k1 * coat_tint_factor(mt[m, L.MT_COAT_TINT], cc, e, 1.0)
    if t1 > 0.0:
        out0 = km * coat_tint_factor(mt[m, L.MT_COAT_TINT], cc, e, mu) / t1
    t1 = k1 * coat_tint_factor(mt[m, L.MT_COAT_TINT + 1], cc, e, 1.0)
    if t1 > 0.0:
        out1 = km * coat_tint_factor(mt[m, L.MT_COAT_TINT + 1], cc, e, mu) / t1
    t1 = k1 * coat_tint_factor(mt[m, L.MT_COAT_TINT + 2], cc, e, 1.0)
    if t1 > 0.0:
        out2 = km * coat_tint_factor(mt[m, L.MT_COAT_TINT + 2], cc, e, mu) / t1
    return out0, out1, out2


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _transl_lum(mt, m):
    return luminance(mt[m, L.MT_TRANSL], mt[m, L.MT_TRANSL + 1], mt[m, L.MT_TRANSL + 2])


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _transl_frac(mt, m, kdw):
    """Of the diffuse probability pd, the part that samples the translucent
    (diffuse transmission) lobe: its luminance over all diffuse luminance."""
    lt = _transl_lum(mt, m)
    if lt <= 0.0:
        return 0.0
    ld = mt[m, L.MT_WLAYER] * kdw * luminance(mt[m, L.MT_BASE], mt[m, L.MT_BASE + 1], mt[m, L.MT_BASE + 2]) \
        + luminance(mt[m, L.MT_DIFF], mt[m, L.MT_DIFF + 1], mt[m, L.MT_DIFF + 2])
    return lt / (ld + lt)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _sheen(mt, m, woz):
    """(p weight, a, b, albedo, below) of the sheen lobe at cosθo = woz: its selection
    weight (luminance of its colour × albedo; × 1 for the velvet, as Cycles' sample
    weight), the microfiber LTC (a, b, albedo) and the layering factor of the lobes
    below a Principled sheen, clamp(1 − MT_SHEEN_L · albedo, 0, 1) (Cycles'
    closure_layering_weight with bsdf_albedo of the sheen closure)."""
    lum = luminance(mt[m, L.MT_SHEEN], mt[m, L.MT_SHEEN + 1], mt[m, L.MT_SHEEN + 2])
    if lum <= 0.0:
        return 0.0, 1.0, 0.0, 0.0, 1.0
    a, b, alb = sheen_ltc(woz, mt[m, L.MT_SHEEN_R])
    below = min(max(1.0 - mt[m, L.MT_SHEEN_L] * alb, 0.0), 1.0)
    if mt[m, L.MT_SHEEN_KIND] > 0.5:
        return lum, a, b, alb, below
    return lum * alb, a, b, alb, below


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _tinted_layer(f0t, savg, E, eavg, s):
    """(A, ms) of one channel of a Specular-Tinted dielectric layer: F0' = clamp(F0 · tint, 0, 1)
    at normal incidence rising to 1 at grazing along the real Fresnel curve's interpolation
    factor (Cycles' generalised Schlick with a negative exponent); A = d (F0' + (1 − F0') s) its
    albedo estimate (s the tabulated factor), ms the multiple-scattering factor with
    F_ss = F0' + (1 − F0') s_avg, s_avg = (clamp(F_avg(η), F0, 1) − F0)/(1 − F0) the same for
    every channel (Cycles' bsdf_microfacet_setup_fresnel_generalized_schlick).  E = 0: no
    compensation."""
    f0t = min(max(f0t, 0.0), 1.0)
    ms = 1.0
    dark = 1.0
    if E > 0.0:
        ms = 1.0 + _fms(f0t + (1.0 - f0t) * savg, eavg) * ((1.0 - E) / E)
        dark = ms * E
    return min(dark * (f0t + (1.0 - f0t) * s), 1.0), ms


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def tinted_fresnel(s, f0t):
    """The tinted layer's Fresnel of one channel, F0' + (1 − F0') s with F0' = clamp(F0 · tint)
    and s = ``fresnel_factor`` of the microfacet (the same for every channel)."""
    f0t = min(max(f0t, 0.0), 1.0)
    return f0t + (1.0 - f0t) * s


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def fresnel_factor(f_real, f0):
    """clamp((F_real − F0)/(1 − F0), 0, 1): where the real dielectric Fresnel ``f_real`` lies
    between its normal-incidence value F0 and 1 (the generalised Schlick interpolation)."""
    return min(max((f_real - f0) / (1.0 - f0), 0.0), 1.0)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _glass_tint(mt, m, F):
    """Per-channel factors (reflection r, refraction t) of the glass part's Specular Tint on a
    microfacet whose real Fresnel is F: the reflection becomes F_c = lerp(F0 · tint_c, 1, s),
    s = fresnel_factor(F, F0), and the refraction 1 − F_c (Cycles' generalised Schlick with
    reflection_tint = the tint): r_c = F_c / F, t_c = (1 − F_c)/(1 − F).  White tint: 1s."""
    g0, g1, g2 = mt[m, L.MT_GTINT], mt[m, L.MT_GTINT + 1], mt[m, L.MT_GTINT + 2]
    if g0 == 0.0 and g1 == 0.0 and g2 == 0.0:
        return 1.0, 1.0, 1.0, 1.0, 1.0, 1.0
    eta = mt[m, L.MT_ETA]
    f0 = ((eta - 1.0) / (eta + 1.0)) ** 2
    sf = fresnel_factor(F, f0)
    c0, c1, c2 = tinted_fresnel(sf, f0 * (1.0 + g0)), tinted_fresnel(sf, f0 * (1.0 + g1)), \
        tinted_fresnel(sf, f0 * (1.0 + g2))
    ir = 1.0 / F if F > 0.0 else 0.0
    it = 1.0 / (1.0 - F) if F < 1.0 else 0.0
    return c0 * ir, c1 * ir, c2 * ir, (1.0 - c0) * it, (1.0 - c1) * it, (1.0 - c2) * it


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def metal_fresnel(c, w, b, oh):
    """The metal lobe's Fresnel of one channel: c + (1 − c) w (w = (1 − cosθ)^5 × the Schlick
    fraction) minus the F82-tint term b cosθ (1 − cosθ)^6, clamped to [0, 1] (Cycles'
    fresnel_f82); b = 0: exactly c + (1 − c) w."""
    if b == 0.0:
        return c + (1.0 - c) * w
    x = min(max(1.0 - oh, 0.0), 1.0)
    return min(max(c + (1.0 - c) * w - b * oh * x ** 6, 0.0), 1.0)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _probs(mt, m, woz, cmu):
    """(p_metal, p_glass, p_spec, p_diff, p_transparent, p_sheen, diffuse weight,
    specular MS factor, (1 − E)/E, E_avg, sheen layering factor, sheen a, b, albedo,
    p_coat, g_r, g_g, g_b, coat MS factor): lobe-selection probabilities and the
    layering terms.  The diffuse weight and the metal / glass / specular
    probabilities include the sheen's layering factor S; p_coat includes S, and
    pm..pd the coat's factor g's luminance (``_coat_layer``)."""
    metal = mt[m, L.MT_METAL]
    layer = mt[m, L.MT_WLAYER]
    f0 = mt[m, L.MT_F0]
    eta = mt[m, L.MT_ETA]
    rough = math.sqrt(mt[m, L.MT_ALPHA])
    missing = 0.0
    eavg = 1.0
    ms_s = 1.0
    dark = 1.0
    E = 0.0
    if mt[m, L.MT_MS] > 0.0 and mt[m, L.MT_DELTA] == 0.0:
        E = ggx_E(rough, woz)
        eavg = ggx_Eavg(rough)
        if E > 0.0:
            missing = (1.0 - E) / E
            if f0 > 0.0:
                fss = min(max(fresnel_avg(eta), f0), 1.0)
                ms_s = 1.0 + _fms(fss, eavg) * missing
                dark = ms_s * E
    A = 0.0
    ar = ag = ab = 0.0
    msr = msg = msb = ms_s
    if f0 > 0.0:
        ss = spec_s(rough, woz, eta)
        A = min(dark * (f0 + (1.0 - f0) * ss), 1.0)
        ar = ag = ab = A
        t0, t1, t2 = mt[m, L.MT_STINT], mt[m, L.MT_STINT + 1], mt[m, L.MT_STINT + 2]
        if t0 != 0.0 or t1 != 0.0 or t2 != 0.0:      # Specular Tint: per channel
            savg = fresnel_factor(min(max(fresnel_avg(eta), f0), 1.0), f0) if E > 0.0 else 0.0
            ar, msr = _tinted_layer(f0 * (1.0 + t0), savg, E, eavg, ss)
            ag, msg = _tinted_layer(f0 * (1.0 + t1), savg, E, eavg, ss)
            ab, msb = _tinted_layer(f0 * (1.0 + t2), savg, E, eavg, ss)
            A = max(ar, max(ag, ab))     # Cycles' closure_layering_weight: 1 − the largest channel
    psh, sa, sb, salb, below = _sheen(mt, m, woz)
    kdw = (1.0 - A) * below
    pm = metal * below
    pg = mt[m, L.MT_WGLASS] * below
    ps = layer * A * below
    pd = layer * kdw * luminance(mt[m, L.MT_BASE], mt[m, L.MT_BASE + 1], mt[m, L.MT_BASE + 2]) \
        + luminance(mt[m, L.MT_DIFF], mt[m, L.MT_DIFF + 1], mt[m, L.MT_DIFF + 2]) \
        + _transl_lum(mt, m)
    pt = luminance(mt[m, L.MT_TRANSP], mt[m, L.MT_TRANSP + 1], mt[m, L.MT_TRANSP + 2])
    pc, gr, gg, gb, ms_c = _coat_layer(mt, m, cmu)
    pc *= below                                 # the coat lies under the sheen (Cycles' order)
    if gr != 1.0 or gg != 1.0 or gb != 1.0:     # the lobes under the coat, by its factor's luminance
        lg = luminance(gr, gg, gb)
        pm *= lg
        pg *= lg
        ps *= lg
        pd *= lg
    tot = pm + pg + ps + pd + pt + psh + pc
    if tot <= 0.0:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, kdw, ms_s, missing, eavg, below, sa, sb, salb,
                0.0, gr, gg, gb, ms_c, msr, msg, msb)
    return (pm / tot, pg / tot, ps / tot, pd / tot, pt / tot, psh / tot, kdw, ms_s, missing, eavg,
            below, sa, sb, salb, pc / tot, gr, gg, gb, ms_c, msr, msg, msb)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _metal_ms(c, mfres, missing, eavg):
    """MS factor of the metal channel with F0 = c: F_ss = c + (1 − c)/21 for
    the Schlick part (mfres = 1, Principled), F_ss = c for Glossy BSDF's
    constant Fresnel (mfres = 0; Cycles' bsdf_microfacet_setup_fresnel_constant
    passes the colour itself to microfacet_ggx_preserve_energy)."""
    if missing == 0.0:
        return 1.0
    c = min(c, 1.0)
    return 1.0 + _fms(c + (1.0 - c) * (1.0 / 21.0) * mfres, eavg) * missing


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _metal_ms_b(c, b, mfres, missing, eavg):
    """``_metal_ms`` with the F82-tint term b: F_ss = c + (1 − c)/21 − b/126 (Cycles'
    fresnel_f82_Fss); b = 0: exactly ``_metal_ms``."""
    if b == 0.0 or missing == 0.0:
        return _metal_ms(c, mfres, missing, eavg)
    c = min(c, 1.0)
    return 1.0 + _fms(min(max(c + (1.0 - c) * (1.0 / 21.0) * mfres - b * (1.0 / 126.0), 0.0), 1.0),
                      eavg) * missing


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _on_G(c):
    """Fujii's G(θ) for the directional albedo of the improved Oren–Nayar
    model, E(μ) = A π + B G(μ) (a series near grazing, where tanθ blows up)."""
    if c < 1e-6:
        return (0.5 * math.pi - 2.0 / 3.0) - c
    s = math.sqrt(max(0.0, 1.0 - c * c))
    th = math.acos(min(c, 1.0))
    return s * (th - 2.0 / 3.0 - s * c) + 2.0 / 3.0 * (s / c) * (1.0 - s * s * s)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _on_ms(c, eavg, ev, el):
    """The multiple-scattering term of colour c (OpenPBR's energy-preserving
    Oren–Nayar): (1/π) c² E_avg/(1 − E_avg) / (1 − c (1 − E_avg)) (1 − E_v)(1 − E_l)."""
    c = min(max(c, 0.0), 1.0)
    return INV_PI * c * c * (eavg / (1.0 - eavg)) / (1.0 - c * (1.0 - eavg)) * (1.0 - ev) * (1.0 - el)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _oren_nayar(mt, m, wox, woy, woz, wix, wiy, wiz):
    """(f_ss, E_avg, E_v, E_l) of the diffuse lobes with roughness σ = MT_ONR
    (Cycles' bsdf_oren_nayar: Fujii's improved Oren–Nayar, A = 1/(π + (π/2 −
    2/3) σ), B = σ A, f_ss = A + B s/t); f / colour = f_ss + ``_on_ms`` of the
    lobe's colour (the base, or the Diffuse BSDFs' MT_DIFF / MT_DWT)."""
    sigma = min(mt[m, L.MT_ONR], 1.0)
    a = 1.0 / (math.pi + sigma * (0.5 * math.pi - 2.0 / 3.0))
    b = sigma * a
    nl, nv = max(wiz, 0.0), max(woz, 0.0)
    t = wix * wox + wiy * woy
    if t > 0.0:
        t /= max(nl, nv) + 1e-38
    ss = a + b * t
    eavg = a * math.pi + ((2.0 * math.pi - 5.6) / 3.0) * b
    el = a * math.pi + b * _on_G(nl)
    ev = a * math.pi + b * _on_G(nv)
    return ss, eavg, ev, el


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _glass_ms(mt, m, rough, woz, eta):
    """Per-channel multiple-scattering factor of the rough glass lobe (Cycles'
    microfacet_ggx_preserve_energy for glass): 1 + F_ms (1 − E)/E with E, E_avg
    the white dielectric's albedo tables (``albedo.glass_E``) and F_ss the
    transmission tint (the reflection tint × F_avg(η) where there is none); a
    white glass gets f_single / E."""
    E, eavg = glass_E(rough, woz, eta)
    if E <= 0.0 or E >= 1.0:
        return 1.0, 1.0, 1.0
    missing = (1.0 - E) / E
    c = L.MT_TCOL
    k = 1.0
    if mt[m, L.MT_TCOL] + mt[m, L.MT_TCOL + 1] + mt[m, L.MT_TCOL + 2] <= 0.0:
        c = L.MT_GRCOL
        k = fresnel_avg(eta)
    out0 = 1.0 + _fms(min(k * mt[m, c], 1.0), eavg) * missing
    out1 = 1.0 + _fms(min(k * mt[m, c + 1], 1.0), eavg) * missing
    out2 = 1.0 + _fms(min(k * mt[m, c + 2], 1.0), eavg) * missing
    return out0, out1, out2


@nb.njit(cache=True)
def principled_eval(mt, m, front, wox, woy, woz, wix, wiy, wiz):
    """(fr, fg, fb, pdf) of the non-delta lobes; wo above the surface."""
    if woz <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    cn, cnx, cny, cnz, cmu = _coat_normal(mt, m, wox, woy, woz)
    pm, pg, ps, pd, _pt, psh, kdw, ms_s, missing, eavg, below, sa, sb, salb, pc, gr, gg, gb, ms_c, \
        msr, msg, msb = _probs(mt, m, woz, cmu)
    alpha = mt[m, L.MT_ALPHA]
    delta = mt[m, L.MT_DELTA] > 0.0
    metal = mt[m, L.MT_METAL]
    layer = mt[m, L.MT_WLAYER]
    br, bg, bb = mt[m, L.MT_BASE], mt[m, L.MT_BASE + 1], mt[m, L.MT_BASE + 2]
    fr = fg = fb = pdf = 0.0
    q = _transl_frac(mt, m, kdw) if pd > 0.0 else 0.0
    if wiz < 0.0 and q > 0.0:      # Translucent BSDF: colour / π to the other side (Cycles)
        fr += mt[m, L.MT_TRANSL] * INV_PI
        fg += mt[m, L.MT_TRANSL + 1] * INV_PI
        fb += mt[m, L.MT_TRANSL + 2] * INV_PI
        pdf += pd * q * (-wiz) * INV_PI
    if wiz > 0.0:
        if pd > 0.0 and q < 1.0:
            if mt[m, L.MT_ONR] > 0.0:
                k = layer * kdw
                ss, eavg, ev, el = _oren_nayar(mt, m, wox, woy, woz, wix, wiy, wiz)
                w = mt[m, L.MT_DWT]
                inv = 1.0 / w if w > 0.0 else 0.0
                dr, dg, db = mt[m, L.MT_DIFF], mt[m, L.MT_DIFF + 1], mt[m, L.MT_DIFF + 2]
                fr += k * br * (ss + _on_ms(br, eavg, ev, el)) + dr * (ss + _on_ms(dr * inv, eavg, ev, el))
                fg += k * bg * (ss + _on_ms(bg, eavg, ev, el)) + dg * (ss + _on_ms(dg * inv, eavg, ev, el))
                fb += k * bb * (ss + _on_ms(bb, eavg, ev, el)) + db * (ss + _on_ms(db * inv, eavg, ev, el))
            else:
                k = layer * kdw * INV_PI
                fr += k * br + mt[m, L.MT_DIFF] * INV_PI
                fg += k * bg + mt[m, L.MT_DIFF + 1] * INV_PI
                fb += k * bb + mt[m, L.MT_DIFF + 2] * INV_PI
            pdf += pd * (1.0 - q) * wiz * INV_PI
        if not delta and (pm > 0.0 or ps > 0.0):
            # anisotropic where MT_ASPECT != 0: α_x = α / k along the tangent (local x)
            f0, p0, oh = ggx_reflect_eval_aspect(wox, woy, woz, wix, wiy, wiz, alpha, 1.0 + mt[m, L.MT_ASPECT])
            if f0 > 0.0:
                if pm > 0.0:
                    mf = mt[m, L.MT_MFRES]
                    w = schlick_weight(oh) * mf
                    k = metal * f0 * below
                    mr, mg, mb = mt[m, L.MT_MCOL], mt[m, L.MT_MCOL + 1], mt[m, L.MT_MCOL + 2]
                    b0, b1, b2 = mt[m, L.MT_F82B], mt[m, L.MT_F82B + 1], mt[m, L.MT_F82B + 2]
                    fr += k * metal_fresnel(mr, w, b0, oh) * _metal_ms_b(mr, b0, mf, missing, eavg)
                    fg += k * metal_fresnel(mg, w, b1, oh) * _metal_ms_b(mg, b1, mf, missing, eavg)
                    fb += k * metal_fresnel(mb, w, b2, oh) * _metal_ms_b(mb, b2, mf, missing, eavg)
                    pdf += pm * p0
                if ps > 0.0:
                    fd = fresnel_dielectric(oh, mt[m, L.MT_ETA])
                    t0, t1, t2 = mt[m, L.MT_STINT], mt[m, L.MT_STINT + 1], mt[m, L.MT_STINT + 2]
                    if t0 != 0.0 or t1 != 0.0 or t2 != 0.0:
                        fz = mt[m, L.MT_F0]
                        k = layer * f0 * below
                        sf = fresnel_factor(fd, fz)
                        fr += k * tinted_fresnel(sf, fz * (1.0 + t0)) * msr
                        fg += k * tinted_fresnel(sf, fz * (1.0 + t1)) * msg
                        fb += k * tinted_fresnel(sf, fz * (1.0 + t2)) * msb
                    else:
                        k = layer * f0 * fd * ms_s * below
                        fr += k
                        fg += k
                        fb += k
                    pdf += ps * p0
    if not delta and pg > 0.0:
        eta = mt[m, L.MT_ETA] if front else 1.0 / mt[m, L.MT_ETA]
        f_r, f_t, p, F = ggx_glass_eval_fresnel(wox, woy, woz, wix, wiy, wiz, alpha, eta)
        if f_r > 0.0 or f_t > 0.0:
            wg = mt[m, L.MT_WGLASS] * below
            sr = sg = sb = 1.0
            if mt[m, L.MT_MS] > 0.0:
                sr, sg, sb = _glass_ms(mt, m, math.sqrt(alpha), woz, eta)
            rr, rg, rb, tr, tg, tb = _glass_tint(mt, m, F)
            fr += wg * (f_r * mt[m, L.MT_GRCOL] * rr + f_t * mt[m, L.MT_TCOL] * tr) * sr
            fg += wg * (f_r * mt[m, L.MT_GRCOL + 1] * rg + f_t * mt[m, L.MT_TCOL + 1] * tg) * sg
            fb += wg * (f_r * mt[m, L.MT_GRCOL + 2] * rb + f_t * mt[m, L.MT_TCOL + 2] * tb) * sb
        pdf += pg * p
    if gr != 1.0 or gg != 1.0 or gb != 1.0:
        fr *= gr                     # the lobes under the coat (their pdfs carry it in pm..pd)
        fg *= gg
        fb *= gb
    if pc > 0.0 and wiz > 0.0:
        ac = mt[m, L.MT_COAT_ALPHA]
        if ac * ac > L.DELTA_ALPHA2:
            if cn:                   # the coat's own normal: its lobe in its own frame
                tx, ty, tz, bx, by, bz = make_frame(cnx, cny, cnz)
                f0, p0, oh = ggx_reflect_eval(wox * tx + woy * ty + woz * tz, wox * bx + woy * by + woz * bz,
                                              cmu, wix * tx + wiy * ty + wiz * tz,
                                              wix * bx + wiy * by + wiz * bz,
                                              wix * cnx + wiy * cny + wiz * cnz, ac)
                f0 *= max(wix * cnx + wiy * cny + wiz * cnz, 0.0) / wiz    # its cosine, not the row's
            else:
                f0, p0, oh = ggx_reflect_eval(wox, woy, woz, wix, wiy, wiz, ac)
            if f0 > 0.0:
                k = mt[m, L.MT_COAT] * below * f0 * fresnel_dielectric(oh, mt[m, L.MT_COAT_ETA]) * ms_c
                fr += k
                fg += k
                fb += k
                pdf += pc * p0
    if wiz > 0.0 and psh > 0.0:      # sheen (Cycles' LABEL_DIFFUSE reflection)
        if mt[m, L.MT_SHEEN_KIND] > 0.5:
            f, p = velvet_eval(wox, woy, woz, wix, wiy, wiz, mt[m, L.MT_SHEEN_R])
        else:
            f, p = microfiber_eval(wox, woy, woz, wix, wiy, wiz, sa, sb)
            f *= salb
        fr += mt[m, L.MT_SHEEN] * f
        fg += mt[m, L.MT_SHEEN + 1] * f
        fb += mt[m, L.MT_SHEEN + 2] * f
        pdf += psh * p
    return fr, fg, fb, pdf


@nb.njit(cache=True)
def principled_sample(mt, m, front, wox, woy, woz, u1, u2, u3):
    """(wix, wiy, wiz, weight_r, weight_g, weight_b, pdf, lobe flags).

    weight = f cosθi / pdf (the throughput factor); pdf = 0 and LOBE_DELTA for
    a delta lobe; flags 0 (and zero weight) when no direction was produced."""
    if woz <= 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
    cn, cnx, cny, cnz, cmu = _coat_normal(mt, m, wox, woy, woz)
    pm, pg, ps, pd, pt, psh, kdw, _ms, _miss, _eavg, below, sa, sb, _salb, pc, gr, gg, gb, _msc, \
        _mr, _mg, _mb = _probs(mt, m, woz, cmu)
    delta = mt[m, L.MT_DELTA] > 0.0
    alpha = mt[m, L.MT_ALPHA]
    metal = mt[m, L.MT_METAL]
    eta = mt[m, L.MT_ETA] if front else 1.0 / mt[m, L.MT_ETA]
    flags = 0
    if u3 < pc:                  # the coat: GGX reflection of its own alpha and IOR
        ac = mt[m, L.MT_COAT_ALPHA]
        if ac * ac <= L.DELTA_ALPHA2:
            k = mt[m, L.MT_COAT] * below * fresnel_dielectric(cmu, mt[m, L.MT_COAT_ETA]) / pc
            if cn:                   # the mirror about the coat's normal
                return (2.0 * cmu * cnx - wox, 2.0 * cmu * cny - woy, 2.0 * cmu * cnz - woz, k, k, k, 0.0,
                        LOBE_GLOSSY | LOBE_DELTA)
            return -wox, -woy, woz, k, k, k, 0.0, LOBE_GLOSSY | LOBE_DELTA
        if cn:
            tx, ty, tz, bx, by, bz = make_frame(cnx, cny, cnz)
            lx, ly, lz, ok = ggx_reflect_sample(wox * tx + woy * ty + woz * tz, wox * bx + woy * by + woz * bz,
                                                cmu, ac, u1, u2)
            wix, wiy, wiz = lx * tx + ly * bx + lz * cnx, lx * ty + ly * by + lz * cny, lx * tz + ly * bz + lz * cnz
            ok = ok and wiz > 0.0
        else:
            wix, wiy, wiz, ok = ggx_reflect_sample(wox, woy, woz, ac, u1, u2)
        if not ok:
            return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
        fr, fg, fb, pdf = principled_eval(mt, m, front, wox, woy, woz, wix, wiy, wiz)
        if pdf <= 0.0:
            return wix, wiy, wiz, 0.0, 0.0, 0.0, 0.0, 0
        c = abs(wiz) / pdf
        return wix, wiy, wiz, fr * c, fg * c, fb * c, pdf, LOBE_GLOSSY
    u3 -= pc                     # the lobes below (pc = 0: u3 unchanged)
    if u3 < pd:
        wix, wiy, wiz, _p = cosine_hemisphere(u1, u2)
        flags = LOBE_DIFFUSE
        q = _transl_frac(mt, m, kdw)
        if q > 0.0 and u3 < pd * q:            # the translucent part: the other side
            wiz = -wiz
            flags = LOBE_DIFFUSE | LOBE_TRANSMIT
    elif u3 < pd + pm + ps:
        if delta:
            wix, wiy, wiz = -wox, -woy, woz
            if u3 < pd + pm:     # mirror metal: Schlick(colour, cosθo)
                w = schlick_weight(woz) * mt[m, L.MT_MFRES]
                k = metal * below / pm
                mr, mg, mb = mt[m, L.MT_MCOL], mt[m, L.MT_MCOL + 1], mt[m, L.MT_MCOL + 2]
                return (wix, wiy, wiz, k * metal_fresnel(mr, w, mt[m, L.MT_F82B], woz) * gr,
                        k * metal_fresnel(mg, w, mt[m, L.MT_F82B + 1], woz) * gg,
                        k * metal_fresnel(mb, w, mt[m, L.MT_F82B + 2], woz) * gb, 0.0, LOBE_GLOSSY | LOBE_DELTA)
            fd = fresnel_dielectric(woz, mt[m, L.MT_ETA])
            t0, t1, t2 = mt[m, L.MT_STINT], mt[m, L.MT_STINT + 1], mt[m, L.MT_STINT + 2]
            if t0 != 0.0 or t1 != 0.0 or t2 != 0.0:
                fz = mt[m, L.MT_F0]
                k = mt[m, L.MT_WLAYER] * below / ps
                sf = fresnel_factor(fd, fz)
                return (wix, wiy, wiz, k * tinted_fresnel(sf, fz * (1.0 + t0)) * gr,
                        k * tinted_fresnel(sf, fz * (1.0 + t1)) * gg,
                        k * tinted_fresnel(sf, fz * (1.0 + t2)) * gb, 0.0, LOBE_GLOSSY | LOBE_DELTA)
            k = mt[m, L.MT_WLAYER] * below * fd / ps
            return wix, wiy, wiz, k * gr, k * gg, k * gb, 0.0, LOBE_GLOSSY | LOBE_DELTA
        wix, wiy, wiz, ok = ggx_reflect_sample_aspect(wox, woy, woz, alpha, 1.0 + mt[m, L.MT_ASPECT], u1, u2)
        if not ok:
            return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
        flags = LOBE_GLOSSY
    elif pg > 0.0 and (u3 < pd + pm + ps + pg or (pt == 0.0 and psh == 0.0)):
        u = min((u3 - (pd + pm + ps)) / pg, 0.99999999)
        wg = mt[m, L.MT_WGLASS] * below / pg
        if delta:
            wix, wiy, wiz, w, refr = dielectric_sample(wox, woy, woz, eta, u)
            rr, rg, rb, tr, tg, tb = _glass_tint(mt, m, fresnel_dielectric(woz, eta))
            if refr:
                return (wix, wiy, wiz, wg * w * mt[m, L.MT_TCOL] * tr * gr,
                        wg * w * mt[m, L.MT_TCOL + 1] * tg * gg,
                        wg * w * mt[m, L.MT_TCOL + 2] * tb * gb, 0.0, LOBE_TRANSMIT | LOBE_DELTA)
            return (wix, wiy, wiz, wg * mt[m, L.MT_GRCOL] * rr * gr, wg * mt[m, L.MT_GRCOL + 1] * rg * gg,
                    wg * mt[m, L.MT_GRCOL + 2] * rb * gb, 0.0, LOBE_GLOSSY | LOBE_DELTA)
        wix, wiy, wiz, ok, refr = ggx_glass_sample(wox, woy, woz, alpha, eta, u1, u2, u)
        if not ok:
            return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
        flags = LOBE_TRANSMIT if refr else LOBE_GLOSSY
    elif pt > 0.0 and (u3 < pd + pm + ps + pg + pt or psh == 0.0):
        # transparent: straight through, weight = its colour / p
        return (-wox, -woy, -woz, mt[m, L.MT_TRANSP] / pt, mt[m, L.MT_TRANSP + 1] / pt,
                mt[m, L.MT_TRANSP + 2] / pt, 0.0, LOBE_TRANSMIT | LOBE_DELTA | LOBE_TRANSPARENT)
    elif psh > 0.0:              # sheen: the LTC (microfiber) or the uniform hemisphere (velvet)
        if mt[m, L.MT_SHEEN_KIND] > 0.5:
            wix, wiy, wiz = uniform_hemisphere(u1, u2)
        else:
            wix, wiy, wiz, ok = microfiber_sample(wox, woy, woz, sa, sb, u1, u2)
            if not ok:
                return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
        flags = LOBE_DIFFUSE
    else:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
    fr, fg, fb, pdf = principled_eval(mt, m, front, wox, woy, woz, wix, wiy, wiz)
    if pdf <= 0.0:
        return wix, wiy, wiz, 0.0, 0.0, 0.0, 0.0, 0
    c = abs(wiz) / pdf
    return wix, wiy, wiz, fr * c, fg * c, fb * c, pdf, flags
