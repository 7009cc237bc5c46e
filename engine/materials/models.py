"""The classic local reflection models, per RGB channel.

Phong (1975)::

    I = ka·Ia + Σ_lights Ii · ( kd·(L·N) + ks·(R·V)^n ),   R = 2(L·N)N − L

Blinn–Phong (1977) replaces (R·V)^n by (N·H)^n with H = (L+V)/|L+V|.

All vectors are unit: N the shading normal (turned towards the viewer by the
caller), L towards the light, V towards the viewer.  A light behind the
surface (L·N ≤ 0) contributes nothing, diffuse or specular; negative cosines
are clamped to 0, so no term is ever negative.  ``(x)^n`` is ``pow_pos``:
x clamped to [0, 1], and n = 0 gives 1 (0^0 := 1, a uniform specular term);
n = 1e6 underflows cleanly to 0 off the mirror direction (no NaN, no overflow).

Coefficient normalisation (``normalize_coefficients``): the seed's rule
ks + kd + ka = 1 is enforced per RGB channel by dividing the three scalars by
their sum (a channel whose three coefficients are all 0 stays 0).  LOCAL
applies it when ``settings.options["normalize_coefficients"]`` is true.

Energy-normalised lobes for the Monte Carlo modes (BRDF values, 1/sr):

* Phong lobe ``(n+2)/(2π) · (R·V)^n`` (Lafortune & Willems 1994): directional
  albedo ∫ f cos θ_l dω_l = 1 at normal incidence and < 1 elsewhere.
* Blinn–Phong lobe ``c(n) · (N·H)^n`` with the EXACT factor
  ``c(n) = (n+2)(n+4) / (8π (2^(−n/2) + n))`` (F. Giesen, "A Phong/Blinn-Phong
  normalization factor derivation", 2009): it makes the albedo exactly 1 at
  normal incidence, which is where the albedo is largest (checked numerically
  in tests/test_models.py for n in [0, 1000]), so the albedo is ≤ 1 for every
  view.  The popular ``(n+8)/(8π)`` (``blinn_phong_norm_approx``) is larger
  than c(n) for every n > 0 — e.g. albedo 1.075 at n = 10 — and does not
  conserve energy.
"""
import math

import numba as nb
import numpy as np
from .._jit import INLINE

PHONG = 0
BLINN_PHONG = 1
_MODELS = {"PHONG": PHONG, "BLINN_PHONG": BLINN_PHONG}


def model_id(name):
    """PHONG / BLINN_PHONG (a settings.model string) -> its integer id."""
    try:
        return _MODELS[str(name).upper()]
    except KeyError:
        raise ValueError(f"model {name!r}: expected PHONG or BLINN_PHONG") from None


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def pow_pos(x, n):
    """max(min(x, 1), 0) ** n with 0**0 = 1: never negative, NaN or > 1."""
    if n == 0.0:
        return 1.0
    if not (x > 0.0):
        return 0.0
    if x >= 1.0:
        return 1.0
    return x ** n


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def classic_factors(model, n, lx, ly, lz, nx, ny, nz, vx, vy, vz):
    """(diffuse, specular) geometric factors of the classic models.

    diffuse = max(L·N, 0); specular = (R·V)^n (PHONG) or (N·H)^n (BLINN_PHONG),
    both 0 when the light is behind the surface (L·N ≤ 0).
    """
    cos_ln = lx * nx + ly * ny + lz * nz
    if not (cos_ln > 0.0):
        return 0.0, 0.0
    if cos_ln > 1.0:
        cos_ln = 1.0
    if model == BLINN_PHONG:
        hx = lx + vx
        hy = ly + vy
        hz = lz + vz
        hl = math.sqrt(hx * hx + hy * hy + hz * hz)
        if hl < 1e-12:
            return cos_ln, 0.0
        c = (hx * nx + hy * ny + hz * nz) / hl
    else:
        rx = 2.0 * cos_ln * nx - lx
        ry = 2.0 * cos_ln * ny - ly
        rz = 2.0 * cos_ln * nz - lz
        c = rx * vx + ry * vy + rz * vz
    return cos_ln, pow_pos(c, n)


@nb.njit(cache=True)
def classic_shade(model, ka, kd, ks, n, ia, ii, l, nrm, v):
    """One evaluation for numpy callers: ka, kd, ks, ia, ii (3,) arrays, n a
    scalar, l / nrm / v unit (3,) vectors -> (3,) RGB = ka·Ia + Ii·(kd·diff + ks·spec)."""
    d, s = classic_factors(model, n, l[0], l[1], l[2], nrm[0], nrm[1], nrm[2], v[0], v[1], v[2])
    out = np.empty(3, np.float64)
    for c in range(3):
        out[c] = ka[c] * ia[c] + ii[c] * (kd[c] * d + ks[c] * s)
    return out


def normalize_coefficients(ka, kd, ks):
    """Enforce ka + kd + ks = 1 per RGB channel (arrays (..., 3)): each is
    divided by the channel's sum; channels whose sum is 0 are left at 0."""
    ka, kd, ks = (np.asarray(a, np.float64) for a in (ka, kd, ks))
    s = ka + kd + ks
    inv = np.where(s > 0, 1.0 / np.where(s > 0, s, 1.0), 0.0)
    return ka * inv, kd * inv, ks * inv


# ------------------------------------------------ energy-normalised lobes
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def phong_lobe_norm(n):
    """(n+2)/(2π): the Phong lobe's albedo is 1 at normal incidence, < 1 elsewhere."""
    return (n + 2.0) / (2.0 * math.pi)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def blinn_phong_norm(n):
    """Exact Blinn–Phong factor (n+2)(n+4) / (8π (2^(−n/2) + n)) (module docstring)."""
    return (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (2.0 ** (-0.5 * n) + n))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def blinn_phong_norm_approx(n):
    """(n+8)/(8π): the common approximation; NOT energy conserving (albedo > 1)."""
    return (n + 8.0) / (8.0 * math.pi)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def phong_lobe(n, cos_rv):
    """Energy-normalised Phong specular BRDF value (n+2)/(2π) (R·V)^n."""
    return phong_lobe_norm(n) * pow_pos(cos_rv, n)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def blinn_phong_lobe(n, cos_nh):
    """Energy-normalised Blinn–Phong specular BRDF value c(n) (N·H)^n."""
    return blinn_phong_norm(n) * pow_pos(cos_nh, n)


def directional_albedo(model, n, theta_v, norm=None, res=400):
    """∫_hemisphere f(l, v) cos θ_l dω_l for a view at polar angle ``theta_v``.

    f is the lobe with factor ``norm`` (default: the exact one of ``model``).
    Quadrature in the lobe's own frame (about R for Phong, about N over the
    half vector for Blinn–Phong, with dω_l = 4 (h·v) dω_h), and the lobe
    cosine c drawn as c = s^(1/(n+1)) for uniform s so that c^n dc = ds/(n+1):
    accurate for any n (checked against brute force for small n)."""
    model = model_id(model) if isinstance(model, str) else model
    if norm is None:
        norm = phong_lobe_norm(n) if model == PHONG else blinn_phong_norm(n)
    v = np.array([math.sin(theta_v), 0.0, math.cos(theta_v)])
    axis = np.array([-v[0], 0.0, v[2]]) if model == PHONG else np.array([0.0, 0.0, 1.0])
    t1 = np.array([axis[2], 0.0, -axis[0]])
    t2 = np.cross(axis, t1)
    s = (np.arange(res) + 0.5) / res
    ph = (np.arange(2 * res) + 0.5) / (2 * res) * 2 * np.pi
    total = 0.0
    ranges = [(0.0, 1.0)] + ([(-1.0, 0.0)] if (n == 0 and model == PHONG) else [])
    for lo, hi in ranges:
        if lo == 0.0:
            c = s ** (1.0 / (n + 1.0))        # ∫ c^n g dc = 1/(n+1) ∫ g ds
            w = 1.0 / (n + 1.0) / res
        else:
            c = lo + (hi - lo) * s
            w = (hi - lo) / res
        C, P = np.meshgrid(c, ph, indexing="ij")
        S = np.sqrt(np.maximum(1 - C * C, 0))
        d = (C[..., None] * axis + S[..., None] * (np.cos(P)[..., None] * t1 + np.sin(P)[..., None] * t2))
        if model == PHONG:
            g = np.maximum(d[..., 2], 0.0)
        else:
            hv = d @ v
            lz = 2 * hv * d[..., 2] - v[2]
            g = np.where((hv > 0) & (lz > 0), lz * 4 * hv, 0.0)
        total += np.sum(g) * w * (2 * np.pi / (2 * res))
    return float(norm * total)
