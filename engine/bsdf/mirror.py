"""Perfect specular reflection (a delta lobe): wi = reflect(wo) about +z.

The integrator multiplies the path throughput by the reflectance (Fresnel
term of the caller) and skips MIS: a delta lobe has no pdf in solid angle.
"""
import numba as nb
from .._jit import INLINE


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def mirror_sample(wox, woy, woz):
    """The mirror direction of wo about the local normal."""
    return -wox, -woy, woz
