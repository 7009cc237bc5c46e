"""Energy-normalised specular lobes for the Monte Carlo modes.

* Phong lobe, normalised as Lafortune & Willems 1994 ("modified Phong"):
  f = (n + 2)/(2π) · cos^n α, α the angle between wi and the mirror direction
  of wo.  Its albedo at normal incidence is ≤ 1 and falls towards grazing
  (part of the lobe dips below the horizon).  Sampled exactly from
  (n + 1)/(2π) cos^n α about the mirror direction.
* Blinn-Phong lobe (Blinn 1977) with the exact normalisation of F. Giesen,
  "Derivation of Phong and Blinn-Phong BRDF normalization factors" (2009):
  f = (n + 2)(n + 4) / (8π (2^(−n/2) + n)) · cos^n θh, albedo exactly 1 at
  normal incidence.  Sampled by drawing h from (n + 1)/(2π) cos^n θh and
  reflecting: pdf(wi) = pdf(h) / (4 wo·h).
"""
import math

import numba as nb
from .._jit import INLINE


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _lobe_dir(cx, cy, cz, n, u1, u2):
    """Direction about the unit axis c with density (n+1)/(2π) cos^n."""
    cos_t = u1 ** (1.0 / (n + 1.0))
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    phi = 2.0 * math.pi * u2
    s = 1.0 if cz >= 0.0 else -1.0
    a = -1.0 / (s + cz)
    b = cx * cy * a
    tx, ty, tz = 1.0 + s * cx * cx * a, s * b, -s * cx
    bx, by, bz = b, s + cy * cy * a, -cy
    x = sin_t * math.cos(phi)
    y = sin_t * math.sin(phi)
    return (x * tx + y * bx + cos_t * cx, x * ty + y * by + cos_t * cy,
            x * tz + y * bz + cos_t * cz)


@nb.njit(cache=True)
def phong_eval(wox, woy, woz, wix, wiy, wiz, n):
    """(f, pdf) of the normalised Phong lobe (ks = 1)."""
    if woz <= 0.0 or wiz <= 0.0:
        return 0.0, 0.0
    c = -wox * wix - woy * wiy + woz * wiz        # wi · reflect(wo)
    if c <= 0.0:
        return 0.0, 0.0
    cn = c ** n
    return (n + 2.0) / (2.0 * math.pi) * cn, (n + 1.0) / (2.0 * math.pi) * cn


@nb.njit(cache=True)
def phong_sample(wox, woy, woz, n, u1, u2):
    """(wix, wiy, wiz, f, pdf); f = pdf = 0 when the sample is below the horizon."""
    wix, wiy, wiz = _lobe_dir(-wox, -woy, woz, n, u1, u2)
    f, pdf = phong_eval(wox, woy, woz, wix, wiy, wiz, n)
    return wix, wiy, wiz, f, pdf


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def blinn_norm(n):
    """Giesen's exact normalisation (n+2)(n+4) / (8π (2^(−n/2) + n))."""
    return (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (2.0 ** (-0.5 * n) + n))


@nb.njit(cache=True)
def blinn_eval(wox, woy, woz, wix, wiy, wiz, n):
    """(f, pdf) of the normalised Blinn-Phong lobe (ks = 1)."""
    if woz <= 0.0 or wiz <= 0.0:
        return 0.0, 0.0
    hx, hy, hz = wox + wix, woy + wiy, woz + wiz
    ln = math.sqrt(hx * hx + hy * hy + hz * hz)
    if ln == 0.0:
        return 0.0, 0.0
    hz /= ln
    oh = (wox * hx + woy * hy + woz * hz * ln) / ln
    if oh <= 0.0 or hz <= 0.0:
        return 0.0, 0.0
    cn = hz ** n
    return blinn_norm(n) * cn, (n + 1.0) / (2.0 * math.pi) * cn / (4.0 * oh)


@nb.njit(cache=True)
def blinn_sample(wox, woy, woz, n, u1, u2):
    """(wix, wiy, wiz, f, pdf); f = pdf = 0 when the reflection is below the horizon."""
    hx, hy, hz = _lobe_dir(0.0, 0.0, 1.0, n, u1, u2)
    oh = wox * hx + woy * hy + woz * hz
    wix, wiy, wiz = 2.0 * oh * hx - wox, 2.0 * oh * hy - woy, 2.0 * oh * hz - woz
    f, pdf = blinn_eval(wox, woy, woz, wix, wiy, wiz, n)
    return wix, wiy, wiz, f, pdf
