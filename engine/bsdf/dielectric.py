"""Smooth dielectric interface (delta lobes): exact Fresnel, total internal
reflection.

Reflection is chosen with probability R = F(cos θo, η), refraction with
1 − R, so the sample weight is 1 for reflection and 1/η² for refraction
(radiance is compressed by η² entering a denser medium; pbrt-v4's convention —
for a closed object the factors cancel on the way out).  η is the index
behind the surface over the index on wo's side.
"""
import math

import numba as nb

from .frame import fresnel_dielectric


@nb.njit(cache=True)
def dielectric_sample(wox, woy, woz, eta, u):
    """(wix, wiy, wiz, weight, is_refraction) for wo with woz > 0."""
    R = fresnel_dielectric(woz, eta)
    if u < R:
        return -wox, -woy, woz, 1.0, False
    sin2_t = max(0.0, 1.0 - woz * woz) / (eta * eta)
    cos_t = math.sqrt(max(0.0, 1.0 - sin2_t))
    return -wox / eta, -woy / eta, -cos_t, 1.0 / (eta * eta), True
