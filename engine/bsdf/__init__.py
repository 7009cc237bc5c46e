"""BSDFs of the Monte Carlo modes, dispatched by a type id (Cycles' habit: a
plain record plus one switch).

``pack_materials(materials, model="PRINCIPLED") -> mt (M, MT_SIZE) float64``
maps the Materials table to one BSDF per material (columns in ``layout``):

=====================  =====================================================
Materials column        use
=====================  =====================================================
base_color              Lambert albedo; metal F0 (Schlick); glass tint
roughness               GGX α = roughness² (α² ≤ 1e-7: delta lobes)
metallic                weight of the metal lobe
specular                Principled "Specular IOR Level": dielectric
                        F0 = ((ior−1)/(ior+1))² · 2 · specular, η from F0
transmission            weight of the glass lobe (of the non-metal part)
multiscatter            1: Multiscatter GGX energy compensation of the metal
                        and specular lobes (``principled`` module doc)
ior                     index of refraction (inside over outside)
emission                emitted radiance, two-sided (integrator)
kd, ks, n               only with model "PHONG" / "BLINN_PHONG": Lambert kd
                        plus ks times the normalised Phong / Blinn-Phong lobe
=====================  =====================================================

Type ids: BSDF_LAMBERT where the Principled mix reduces to exact Lambert
(metallic = transmission = 0 and specular = 0 — Blender's Diffuse BSDF as
exported), BSDF_PRINCIPLED otherwise; BSDF_PHONG / BSDF_BLINN_PHONG for the
classic models.

Kernel functions, local shading frame (n = +z, wo towards the viewer,
``front``: wo is on the side the geometric normal points to, which decides η):

* ``bsdf_eval(mt, m, front, wo, wi) -> (fr, fg, fb, pdf)`` (no cosine);
* ``bsdf_pdf(mt, m, front, wo, wi) -> pdf`` (solid angle, non-delta lobes);
* ``bsdf_sample(mt, m, front, wo, u1, u2, u3) -> (wi, weight rgb, pdf, flags)``,
  weight = f |cosθi| / pdf; flags LOBE_DIFFUSE / GLOSSY / TRANSMIT | DELTA
  (0 when no direction was produced).
"""
import math

import numba as nb
import numpy as np

from .frame import INV_PI, luminance, make_frame  # noqa: F401
from .lambert import cosine_hemisphere, lambert_eval
from .layout import (BSDF_BLINN_PHONG, BSDF_LAMBERT, BSDF_PHONG, BSDF_PRINCIPLED,  # noqa: F401
                     DELTA_ALPHA2, MT_ALPHA, MT_BASE, MT_DELTA, MT_EMIT, MT_ETA, MT_F0, MT_KD,
                     MT_KS, MT_METAL, MT_MS, MT_N, MT_SIZE, MT_TRANS, MT_TYPE, MT_WLAYER,
                     MT_WGLASS, MT_MCOL, MT_TCOL, MT_GRCOL, MT_DIFF, MT_TRANSP, MT_MFRES, MT_HOLD,
                     MT_COAT, MT_COAT_ALPHA, MT_COAT_ETA, MT_COAT_TINT)
from .phong import blinn_eval, blinn_sample, phong_eval, phong_sample
from .principled import (LOBE_DELTA, LOBE_DIFFUSE, LOBE_GLOSSY, LOBE_TRANSMIT, LOBE_TRANSPARENT,  # noqa: F401,E501
                         principled_eval, principled_sample)
from .._jit import INLINE

MODELS = ("PRINCIPLED", "PHONG", "BLINN_PHONG")


def adjusted_eta(ior, specular):
    """(F0, η) of Principled v2's specular level (arrays or scalars)."""
    ior = np.asarray(ior, np.float64)
    f0 = ((ior - 1.0) / (ior + 1.0)) ** 2 * 2.0 * np.asarray(specular, np.float64)
    f0 = np.clip(f0, 0.0, 0.9999)
    s = np.sqrt(f0)
    eta = (1.0 + s) / (1.0 - s)
    eta = np.where(ior < 1.0, 1.0 / eta, eta)
    return f0, eta


def pack_materials(materials, model="PRINCIPLED"):
    """(M, MT_SIZE) float64 table of the materials (see the module doc)."""
    model = str(model).upper()
    if model not in MODELS:
        raise ValueError(f"bsdf model {model!r}: expected one of {MODELS}")
    M = materials.count
    mt = np.zeros((max(M, 1), MT_SIZE), np.float64)
    if M == 0:
        return mt
    rough = materials.roughness.astype(np.float64)
    alpha = rough * rough
    f0, eta = adjusted_eta(materials.ior, materials.specular)
    mt[:, MT_BASE:MT_BASE + 3] = materials.base_color
    mt[:, MT_ALPHA] = alpha
    mt[:, MT_DELTA] = alpha * alpha <= DELTA_ALPHA2
    mt[:, MT_METAL] = materials.metallic
    mt[:, MT_TRANS] = materials.transmission
    metal = mt[:, MT_METAL]
    trans = mt[:, MT_TRANS]
    mt[:, MT_WLAYER] = (1.0 - metal) * (1.0 - trans)
    mt[:, MT_WGLASS] = (1.0 - metal) * trans
    mt[:, MT_MCOL:MT_MCOL + 3] = mt[:, MT_BASE:MT_BASE + 3]
    # Cycles' Principled tints each refraction by sqrt(base): a glass body (two refractions)
    # shows the base colour
    mt[:, MT_TCOL:MT_TCOL + 3] = np.sqrt(np.clip(mt[:, MT_BASE:MT_BASE + 3], 0.0, 1.0))
    mt[:, MT_GRCOL:MT_GRCOL + 3] = 1.0
    mt[:, MT_MFRES] = 1.0
    mt[:, MT_ETA] = eta
    mt[:, MT_F0] = f0
    mt[:, MT_KD:MT_KD + 3] = materials.kd
    mt[:, MT_KS:MT_KS + 3] = materials.ks
    mt[:, MT_N] = np.maximum(materials.n, 0.0)
    mt[:, MT_EMIT:MT_EMIT + 3] = materials.emission
    ms = getattr(materials, "multiscatter", None)
    mt[:, MT_MS] = 0.0 if ms is None else np.asarray(ms) > 0.5
    if model == "PRINCIPLED":
        lam = (materials.metallic == 0) & (materials.transmission == 0) & (f0 == 0)
        mt[:, MT_TYPE] = np.where(lam, BSDF_LAMBERT, BSDF_PRINCIPLED)
    else:
        mt[:, MT_TYPE] = BSDF_PHONG if model == "PHONG" else BSDF_BLINN_PHONG
    return mt


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _classic_probs(mt, m):
    kd = luminance(mt[m, MT_KD], mt[m, MT_KD + 1], mt[m, MT_KD + 2])
    ks = luminance(mt[m, MT_KS], mt[m, MT_KS + 1], mt[m, MT_KS + 2])
    if kd + ks <= 0.0:
        return 0.0, 0.0
    return kd / (kd + ks), ks / (kd + ks)


@nb.njit(cache=True)
def bsdf_eval(mt, m, front, wox, woy, woz, wix, wiy, wiz):
    """(fr, fg, fb, pdf) of material m for local wo, wi (see the module doc)."""
    t = int(mt[m, MT_TYPE])
    if t == BSDF_LAMBERT:
        f, pdf = lambert_eval(woz, wiz)
        return f * mt[m, MT_BASE], f * mt[m, MT_BASE + 1], f * mt[m, MT_BASE + 2], pdf
    if t == BSDF_PRINCIPLED:
        return principled_eval(mt, m, front, wox, woy, woz, wix, wiy, wiz)
    pd, ps = _classic_probs(mt, m)
    fd, pdfd = lambert_eval(woz, wiz)
    n = mt[m, MT_N]
    if t == BSDF_PHONG:
        fs, pdfs = phong_eval(wox, woy, woz, wix, wiy, wiz, n)
    else:
        fs, pdfs = blinn_eval(wox, woy, woz, wix, wiy, wiz, n)
    return (mt[m, MT_KD] * fd + mt[m, MT_KS] * fs, mt[m, MT_KD + 1] * fd + mt[m, MT_KS + 1] * fs,
            mt[m, MT_KD + 2] * fd + mt[m, MT_KS + 2] * fs, pd * pdfd + ps * pdfs)


@nb.njit(cache=True)
def bsdf_pdf(mt, m, front, wox, woy, woz, wix, wiy, wiz):
    """Solid-angle pdf of bsdf_sample producing wi (non-delta lobes)."""
    return bsdf_eval(mt, m, front, wox, woy, woz, wix, wiy, wiz)[3]


@nb.njit(cache=True)
def bsdf_sample(mt, m, front, wox, woy, woz, u1, u2, u3):
    """(wix, wiy, wiz, wr, wg, wb, pdf, flags); see the module doc."""
    t = int(mt[m, MT_TYPE])
    if woz <= 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
    if t == BSDF_LAMBERT:
        x, y, z, pdf = cosine_hemisphere(u1, u2)
        return x, y, z, mt[m, MT_BASE], mt[m, MT_BASE + 1], mt[m, MT_BASE + 2], pdf, LOBE_DIFFUSE
    if t == BSDF_PRINCIPLED:
        return principled_sample(mt, m, front, wox, woy, woz, u1, u2, u3)
    pd, ps = _classic_probs(mt, m)
    if pd + ps <= 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0
    if u3 < pd:
        x, y, z, _p = cosine_hemisphere(u1, u2)
        flags = LOBE_DIFFUSE
    else:
        n = mt[m, MT_N]
        if t == BSDF_PHONG:
            x, y, z, _f, _p = phong_sample(wox, woy, woz, n, u1, u2)
        else:
            x, y, z, _f, _p = blinn_sample(wox, woy, woz, n, u1, u2)
        flags = LOBE_GLOSSY
    fr, fg, fb, pdf = bsdf_eval(mt, m, front, wox, woy, woz, x, y, z)
    if pdf <= 0.0 or z <= 0.0:
        return x, y, z, 0.0, 0.0, 0.0, 0.0, 0
    c = z / pdf
    return x, y, z, fr * c, fg * c, fb * c, pdf, flags
