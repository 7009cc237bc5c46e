"""Lambert (1760) diffuse reflection: f = ρ/π, cosine-weighted sampling
(Malley's method: a uniform disk point lifted to the hemisphere)."""
import math

import numba as nb

from .frame import INV_PI
from .._jit import INLINE


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def lambert_eval(woz, wiz):
    """(f / ρ, pdf) for local cosines: 1/π and cosθi/π on the same side."""
    if woz <= 0.0 or wiz <= 0.0:
        return 0.0, 0.0
    return INV_PI, wiz * INV_PI


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def cosine_hemisphere(u1, u2):
    """Cosine-distributed direction about +z: (x, y, z, pdf = z/π)."""
    r = math.sqrt(u1)
    phi = 2.0 * math.pi * u2
    z = math.sqrt(max(0.0, 1.0 - u1))
    return r * math.cos(phi), r * math.sin(phi), z, z * INV_PI
