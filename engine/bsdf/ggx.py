"""Rough microfacet lobes with the GGX distribution (Walter et al. 2007),
α = roughness² (Cycles), height-correlated Smith masking-shadowing
G2 = 1 / (1 + Λ(wo) + Λ(wi)) (Heitz 2014), visible-normal sampling
(Heitz 2018, "Sampling the GGX Distribution of Visible Normals", JCGT 7(4)).

These are the single-scattering lobes; Cycles' default MULTI_GGX energy
compensation (from albedo tables, ``albedo.py``) is applied on top by the
Principled BSDF for its metal and specular lobes (``principled.py``).

Reflection:   f = D(h) G2 F / (4 cosθo cosθi),   pdf = Dwo(h) / (4 wo·h)
Refraction (pbrt-v4's generalised half vector h ∝ wo + η wi):
   f = D G2 (1 − F) |wi·h||wo·h| / (cosθo |cosθi| (wi·h + wo·h/η)²) / η²
   pdf = Dwo(h) |wi·h| / (wi·h + wo·h/η)²
with Dwo(h) = G1(wo) max(0, wo·h) D(h) / cosθo the visible-normal density.

Anisotropic reflection (Cycles' Anisotropic / Glossy with Anisotropy and the
Principled's Anisotropic): separate roughnesses α_x along the local x axis (the
tangent) and α_y along y (Heitz 2014, eq. 85 and 86):
   D(h) = 1 / (π α_x α_y (h_x²/α_x² + h_y²/α_y² + h_z²)²),
   Λ(w) = (−1 + sqrt(1 + (α_x² w_x² + α_y² w_y²) / w_z²)) / 2,
and the visible normals sampled in the space stretched by (α_x, α_y) (Heitz 2018,
whose listing is anisotropic already).  ``ggx_aniso_*`` take (α_x, α_y); with
α_x = α_y they are the isotropic lobes, which are kept as they were (the callers
pick the isotropic functions then, so isotropic renders stay bit-identical).
"""
import math

import numba as nb

from .frame import fresnel_dielectric
from .._jit import INLINE


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_D(hz, alpha):
    """GGX normal distribution for the microfacet normal's local cosine hz."""
    if hz <= 0.0:
        return 0.0
    a2 = alpha * alpha
    d = (a2 - 1.0) * hz * hz + 1.0
    return a2 / (math.pi * d * d)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_lambda(z, alpha):
    """Smith Λ for a direction with local cosine z."""
    z2 = z * z
    if z2 >= 1.0:
        return 0.0
    tan2 = (1.0 - z2) / max(z2, 1e-300)
    return 0.5 * (-1.0 + math.sqrt(1.0 + alpha * alpha * tan2))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_G1(z, alpha):
    return 1.0 / (1.0 + ggx_lambda(z, alpha))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_G2(zo, zi, alpha):
    """Height-correlated Smith masking-shadowing."""
    return 1.0 / (1.0 + ggx_lambda(zo, alpha) + ggx_lambda(zi, alpha))


@nb.njit(cache=True)
def ggx_sample_vndf(wox, woy, woz, alpha, u1, u2):
    """Visible microfacet normal for wo (woz > 0): Heitz 2018, listing 1."""
    return ggx_aniso_sample_vndf(wox, woy, woz, alpha, alpha, u1, u2)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_aniso_sample_vndf(wox, woy, woz, ax, ay, u1, u2):
    """Visible microfacet normal for wo (woz > 0) of the GGX with α_x, α_y
    (Heitz 2018, listing 1)."""
    vx, vy, vz = ax * wox, ay * woy, woz
    ln = math.sqrt(vx * vx + vy * vy + vz * vz)
    vx, vy, vz = vx / ln, vy / ln, vz / ln
    lensq = vx * vx + vy * vy
    if lensq > 0.0:
        il = 1.0 / math.sqrt(lensq)
        t1x, t1y, t1z = -vy * il, vx * il, 0.0
    else:
        t1x, t1y, t1z = 1.0, 0.0, 0.0
    t2x = vy * t1z - vz * t1y
    t2y = vz * t1x - vx * t1z
    t2z = vx * t1y - vy * t1x
    r = math.sqrt(u1)
    phi = 2.0 * math.pi * u2
    p1 = r * math.cos(phi)
    p2 = r * math.sin(phi)
    s = 0.5 * (1.0 + vz)
    p2 = (1.0 - s) * math.sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2
    p3 = math.sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2))
    nx = p1 * t1x + p2 * t2x + p3 * vx
    ny = p1 * t1y + p2 * t2y + p3 * vy
    nz = p1 * t1z + p2 * t2z + p3 * vz
    hx, hy, hz = ax * nx, ay * ny, max(0.0, nz)
    ln = math.sqrt(hx * hx + hy * hy + hz * hz)
    if ln == 0.0:
        return 0.0, 0.0, 1.0
    return hx / ln, hy / ln, hz / ln


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_vndf_pdf(woz, oh, hz, alpha):
    """Density of visible normals Dwo(h) (per solid angle of h)."""
    if oh <= 0.0 or woz <= 0.0:
        return 0.0
    return ggx_G1(woz, alpha) * oh * ggx_D(hz, alpha) / woz


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _reflection_half(wox, woy, woz, wix, wiy, wiz):
    """(ok, h, wo·h): the unit half vector of a reflection with both directions above the
    surface and wo on h's front; ok False otherwise."""
    if woz <= 0.0 or wiz <= 0.0:
        return False, 0.0, 0.0, 1.0, 0.0
    hx, hy, hz = wox + wix, woy + wiy, woz + wiz
    ln = math.sqrt(hx * hx + hy * hy + hz * hz)
    if ln == 0.0:
        return False, 0.0, 0.0, 1.0, 0.0
    hx, hy, hz = hx / ln, hy / ln, hz / ln
    oh = wox * hx + woy * hy + woz * hz
    return oh > 0.0, hx, hy, hz, oh


@nb.njit(cache=True)
def ggx_reflect_eval(wox, woy, woz, wix, wiy, wiz, alpha):
    """(D G2 / (4 cosθo cosθi), pdf, wo·h) of GGX reflection without the
    Fresnel factor (the caller multiplies its own F(wo·h))."""
    ok, hx, hy, hz, oh = _reflection_half(wox, woy, woz, wix, wiy, wiz)
    if not ok:
        return 0.0, 0.0, 0.0
    D = ggx_D(hz, alpha)
    f = D * ggx_G2(woz, wiz, alpha) / (4.0 * woz * wiz)
    pdf = ggx_G1(woz, alpha) * D / (4.0 * woz)     # Dwo(h) / (4 wo·h)
    return f, pdf, oh


@nb.njit(cache=True)
def ggx_reflect_sample(wox, woy, woz, alpha, u1, u2):
    """Reflected direction about a visible normal: (wix, wiy, wiz, valid)."""
    hx, hy, hz = ggx_sample_vndf(wox, woy, woz, alpha, u1, u2)
    oh = wox * hx + woy * hy + woz * hz
    wix, wiy, wiz = 2.0 * oh * hx - wox, 2.0 * oh * hy - woy, 2.0 * oh * hz - woz
    return wix, wiy, wiz, wiz > 0.0


@nb.njit(cache=True)
def ggx_glass_eval(wox, woy, woz, wix, wiy, wiz, alpha, eta):
    """(f_reflect, f_refract, pdf) of a rough dielectric for wo above (woz > 0);
    f_refract is to be tinted by the caller.  Lobe choice is by the Fresnel
    term at the sampled microfacet, so pdf covers both lobes."""
    f_r, f_t, pdf, _F = ggx_glass_eval_fresnel(wox, woy, woz, wix, wiy, wiz, alpha, eta)
    return f_r, f_t, pdf


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_glass_eval_fresnel(wox, woy, woz, wix, wiy, wiz, alpha, eta):
    """``ggx_glass_eval`` and the Fresnel term F of the microfacet it used (f_reflect
    carries F, f_refract 1 − F: a caller with another Fresnel rescales them)."""
    if woz <= 0.0 or wiz == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    reflect = wiz > 0.0
    etap = 1.0 if reflect else eta
    hx, hy, hz = wix * etap + wox, wiy * etap + woy, wiz * etap + woz
    ln = math.sqrt(hx * hx + hy * hy + hz * hz)
    if ln == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    hx, hy, hz = hx / ln, hy / ln, hz / ln
    if hz < 0.0:
        hx, hy, hz = -hx, -hy, -hz
    oh = wox * hx + woy * hy + woz * hz
    ih = wix * hx + wiy * hy + wiz * hz
    if oh <= 0.0 or ih * wiz <= 0.0:       # back-facing microfacets
        return 0.0, 0.0, 0.0, 0.0
    F = fresnel_dielectric(oh, eta)
    D = ggx_D(hz, alpha)
    G = ggx_G2(woz, abs(wiz), alpha)
    dwo = ggx_vndf_pdf(woz, oh, hz, alpha)
    if reflect:
        return D * G * F / (4.0 * woz * wiz), 0.0, dwo / (4.0 * oh) * F, F
    denom = ih + oh / eta
    denom2 = denom * denom
    if denom2 == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    ft = D * G * (1.0 - F) * abs(ih * oh / (woz * wiz * denom2)) / (eta * eta)
    return 0.0, ft, dwo * abs(ih) / denom2 * (1.0 - F), F


@nb.njit(cache=True)
def ggx_glass_sample(wox, woy, woz, alpha, eta, u1, u2, u3):
    """(wix, wiy, wiz, valid, is_refraction) for wo above (woz > 0)."""
    hx, hy, hz = ggx_sample_vndf(wox, woy, woz, alpha, u1, u2)
    oh = wox * hx + woy * hy + woz * hz
    F = fresnel_dielectric(oh, eta)
    if u3 < F:
        wix, wiy, wiz = 2.0 * oh * hx - wox, 2.0 * oh * hy - woy, 2.0 * oh * hz - woz
        return wix, wiy, wiz, wiz > 0.0, False
    sin2_t = max(0.0, 1.0 - oh * oh) / (eta * eta)
    if sin2_t >= 1.0:
        return 0.0, 0.0, 1.0, False, True
    cos_t = math.sqrt(1.0 - sin2_t)
    k = oh / eta - cos_t
    wix, wiy, wiz = -wox / eta + k * hx, -woy / eta + k * hy, -woz / eta + k * hz
    return wix, wiy, wiz, wiz < 0.0, True


# ------------------------------------------------------------ anisotropic reflection
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_aniso_D(hx, hy, hz, ax, ay):
    """GGX normal distribution with α_x, α_y for the local microfacet normal h."""
    if hz <= 0.0:
        return 0.0
    ex, ey = hx / ax, hy / ay
    d = ex * ex + ey * ey + hz * hz
    return 1.0 / (math.pi * ax * ay * d * d)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_aniso_lambda(x, y, z, ax, ay):
    """Smith Λ of the local direction (x, y, z) for α_x, α_y."""
    z2 = z * z
    s = (ax * x) * (ax * x) + (ay * y) * (ay * y)
    if s <= 0.0:
        return 0.0
    return 0.5 * (-1.0 + math.sqrt(1.0 + s / max(z2, 1e-300)))


@nb.njit(cache=True)
def ggx_aniso_reflect_eval(wox, woy, woz, wix, wiy, wiz, ax, ay):
    """(D G2 / (4 cosθo cosθi), pdf, wo·h) of anisotropic GGX reflection without
    the Fresnel factor (as ``ggx_reflect_eval``)."""
    ok, hx, hy, hz, oh = _reflection_half(wox, woy, woz, wix, wiy, wiz)
    if not ok:
        return 0.0, 0.0, 0.0
    D = ggx_aniso_D(hx, hy, hz, ax, ay)
    lo = ggx_aniso_lambda(wox, woy, woz, ax, ay)
    li = ggx_aniso_lambda(wix, wiy, wiz, ax, ay)
    f = D / ((1.0 + lo + li) * 4.0 * woz * wiz)
    pdf = D / ((1.0 + lo) * 4.0 * woz)              # Dwo(h) / (4 wo·h), G1 = 1 / (1 + Λ)
    return f, pdf, oh


@nb.njit(cache=True)
def ggx_aniso_reflect_sample(wox, woy, woz, ax, ay, u1, u2):
    """Reflected direction about a visible normal of the anisotropic GGX:
    (wix, wiy, wiz, valid)."""
    hx, hy, hz = ggx_aniso_sample_vndf(wox, woy, woz, ax, ay, u1, u2)
    oh = wox * hx + woy * hy + woz * hz
    wix, wiy, wiz = 2.0 * oh * hx - wox, 2.0 * oh * hy - woy, 2.0 * oh * hz - woz
    return wix, wiy, wiz, wiz > 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_reflect_eval_aspect(wox, woy, woz, wix, wiy, wiz, alpha, k):
    """GGX reflection of α = sqrt(α_x α_y) and aspect k (α_x = α / k, α_y = α k): the
    isotropic ``ggx_reflect_eval`` at k = 1 (bit for bit), else the anisotropic one."""
    if k != 1.0:
        return ggx_aniso_reflect_eval(wox, woy, woz, wix, wiy, wiz, alpha / k, alpha * k)
    return ggx_reflect_eval(wox, woy, woz, wix, wiy, wiz, alpha)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_reflect_sample_aspect(wox, woy, woz, alpha, k, u1, u2):
    """``ggx_reflect_sample`` of α and aspect k, as ``ggx_reflect_eval_aspect``."""
    if k != 1.0:
        return ggx_aniso_reflect_sample(wox, woy, woz, alpha / k, alpha * k, u1, u2)
    return ggx_reflect_sample(wox, woy, woz, alpha, u1, u2)
